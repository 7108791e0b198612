"""The summary of a Monte Carlo study (:mod:`semiactive.studies.sweep`): statistics per controller
and index, the probability of beating passive on the same vehicles, box plots and the HTML
report. Everything here reads the study's table (a pyarrow ``Table`` of one row per run) and the
study (:mod:`semiactive.studies.study`); the sweep calls it, never the reverse."""

from __future__ import annotations

import numpy as np

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.io.html import figures, markdown_html, page, table
from semiactive.studies.study import STATUS_OK, Study

__all__ = ["NO_DATA", "summarize", "summary_markdown", "boxplot_figures", "boxplots", "report_html"]


def summarize(table, study: Study) -> list[dict]:
    """One row per controller and index column: ``n_ok``, ``n_failed``, ``mean``, ``p5``,
    ``p50``, ``p95`` over the successful runs, and ``p_beats_passive``: the fraction of the
    vehicles on which both ran where the controller's index is strictly below passive's
    (None without passive in the study, or for passive itself)."""
    cols = table.to_pydict()
    ctrl = np.array(cols["controller"])
    run = np.array(cols["run"])
    ok = np.array(cols["status"]) == STATUS_OK
    rows = []
    for c in study.controllers:
        sel = ctrl == c
        for col in study.index_columns():
            x = np.array(cols[col], dtype=float)
            good = sel & ok & np.isfinite(x)
            v = x[good]
            row = {"controller": c, "index": col, "n_ok": int(good.sum()),
                   "n_failed": int((sel & ~ok).sum())}  # fmt: skip
            if v.size:
                p5, p50, p95 = np.percentile(v, [5, 50, 95])
                row.update(mean=float(v.mean()), p5=float(p5), p50=float(p50), p95=float(p95))
            else:
                row.update(mean=None, p5=None, p50=None, p95=None)
            row["p_beats_passive"] = None
            if "passive" in study.controllers and c != "passive":
                ps = (ctrl == "passive") & ok & np.isfinite(x)
                mine = dict(zip(run[good], v, strict=True))
                theirs = dict(zip(run[ps], x[ps], strict=True))
                both = sorted(set(mine) & set(theirs))
                if both:
                    row["p_beats_passive"] = float(np.mean([mine[r] < theirs[r] for r in both]))
            rows.append(row)
    return rows


def _fmt(v) -> str:
    return "–" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))


def summary_markdown(rows: list[dict], study: Study, step=None) -> str:
    """The summary as one table per window: a row per index, a column per controller with the
    median and the 5th-95th percentiles, then P(beats passive) per controller; with ``step``
    (the step check, :class:`~semiactive.studies.step_error.StepError`) a cell whose index
    changes by more than its tolerance at ``dt / 2`` is marked ``†``."""
    by = {(r["controller"], r["index"]): r for r in rows}
    others = [c for c in study.controllers if c != "passive"] if "passive" in study.controllers \
        else []  # fmt: skip
    lines = [f"Study: {study.runs} vehicles x {len(study.controllers)} controllers on road "
             f"{study.road!r}, {study.duration} s at dt = {study.dt} s, seed {study.seed}. "
             "Cells: median (5th - 95th percentile) over the successful runs; P: the fraction "
             "of vehicles on which the index is below passive's. J1-J3 are ratios to the "
             "road's RMS, J4 in m/s², J5 the peak force over the weight, J6 in V.", ""]  # fmt: skip
    for w in study.windows():
        head = ["index", *study.controllers, *(f"P({c} < passive)" for c in others)]
        lines += [f"**{w}**", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for j in INDEX_NAMES:
            cells = [j]
            for c in study.controllers:
                r = by[(c, f"{w}.{j}")]
                mark = "" if step is None else step.mark(c, w, j)
                cells.append("–" if r["p50"] is None else
                             f"{r['p50']:.4g} ({r['p5']:.4g} - {r['p95']:.4g}){mark}")  # fmt: skip
            cells += [_fmt(by[(c, f"{w}.{j}")]["p_beats_passive"]) for c in others]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    failed = {c: by[(c, study.index_columns()[0])]["n_failed"] for c in study.controllers}
    lines.append("Failed runs: " + ", ".join(f"{c} {n}" for c, n in failed.items()) + ".")
    if step is not None:
        lines += ["", step.sentence(dt_option="dt =", control_option="control_dt =")
                  + f" The first {len({k.seed for k in step.runs})} vehicles of every "
                  "controller were repeated."]  # fmt: skip
        lines += step.failure_lines()
    return "\n".join(lines) + "\n"


NO_DATA = "no successful runs"
"""What a box plot shows for a controller (or a whole panel) without a value to plot."""


def boxplots(table, study: Study) -> dict[str, bytes]:
    """``box_WINDOW.png``: the PNG of each figure of :func:`boxplot_figures`."""
    from semiactive.io.plotting import figure_png

    return {f"box_{w}.png": figure_png(fig) for w, fig in boxplot_figures(table, study).items()}


def boxplot_figures(table, study: Study) -> dict:
    """One figure per window: box plots of J1-J6, a box per controller over its successful
    runs with a finite index; a controller without one says :data:`NO_DATA` in its place (a
    panel without any, in the middle), and a label ``(n of N)`` counts the runs in a box when
    some failed."""
    from matplotlib.transforms import blended_transform_factory

    from semiactive.io.plotting import new_figure

    cols = table.to_pydict()
    ctrl = np.array(cols["controller"])
    ok = np.array(cols["status"]) == STATUS_OK
    names = list(study.controllers)
    where = range(1, len(names) + 1)
    out = {}
    for w in study.windows():
        fig, axes = new_figure(2, 3, figsize=(11, 6.5))
        counted = False
        for ax, j in zip(axes.ravel(), INDEX_NAMES, strict=True):
            col = np.array(cols[f"{w}.{j}"], dtype=float)
            data = {}
            for c in names:
                x = col[(ctrl == c) & ok]
                data[c] = x[np.isfinite(x)]
            labels = [c if data[c].size == study.runs else f"{c} ({data[c].size} of "
                      f"{study.runs})" for c in names]  # fmt: skip
            counted |= any(data[c].size != study.runs for c in names)
            have = [(p, data[c]) for p, c in zip(where, names, strict=True) if data[c].size]
            if have:
                ax.boxplot([x for _, x in have], positions=[p for p, _ in have], whis=(5, 95),
                           showfliers=True, flierprops={"markersize": 2})  # fmt: skip
                ax.grid(True, axis="y", alpha=0.3)
                mixed = blended_transform_factory(ax.transData, ax.transAxes)
                for p, c in zip(where, names, strict=True):
                    if not data[c].size:
                        ax.text(p, 0.5, NO_DATA, transform=mixed, rotation=90, ha="center",
                                va="center", color="0.35", fontsize=8)  # fmt: skip
            else:
                ax.text(0.5, 0.5, NO_DATA, transform=ax.transAxes, ha="center", va="center",
                        color="0.35", fontsize=10)  # fmt: skip
                ax.set_yticks([])
            ax.set_xlim(0.5, len(names) + 0.5)
            ax.set_xticks(list(where), labels, rotation=30, ha="right", fontsize=8)
            ax.set_title(f"{j} ({_INDEX_MEANING[j]})", fontsize=9)
        note = "; (n of N): the runs in the box" if counted else ""
        fig.suptitle(f"window {w!r}: {study.runs} vehicles per controller (boxes: quartiles, "
                     f"whiskers: 5th-95th percentile{note})", fontsize=10)  # fmt: skip
        fig.tight_layout()
        out[w] = fig
    return out


_INDEX_MEANING = {
    "J1": "body displacement / road, RMS",
    "J2": "stroke / road, RMS",
    "J3": "wheel displacement / road, RMS",
    "J4": "body acceleration RMS [m/s²]",
    "J5": "peak damper force / weight",
    "J6": "voltage RMS [V]",
}


def report_html(study: Study, md: str, pngs: dict[str, bytes], failures: list[str]) -> str:
    """A self-contained page (box plots embedded, a caption each): the study, the varied
    parameters, the summary ``md`` of :func:`summary_markdown`, the failed runs."""
    import html

    vary = table([(k, "values", f"{min(v[1]):.6g} (least)", f"{max(v[1]):.6g} (greatest)")
                  if v[0] == "values" else (k, v[0], f"{v[1]:.6g}", f"{v[2]:.6g}")
                  for k, v in study.vary.items()] or [("nothing varied",)],
                 head=("parameter", "distribution", "low / mean", "high / std"))  # fmt: skip
    fail = "".join(f"<li>{html.escape(f)}</li>" for f in failures) or "<li>none</li>"
    intro = html.escape(
        f"{study.runs} vehicles, controllers {', '.join(study.controllers)}; road {study.road!r} "
        f"(seed {study.seed}), {study.duration} s at dt = {study.dt} s. Each controller is "
        "designed for the nominal car and damper and drives every drawn vehicle."
    )

    def caption(name: str) -> str:
        return (f"{name}: J1-J6 in window {name[4:-4]!r}; J1-J3 are RMS ratios to the road's RMS "
                "(dimensionless), J4 in m/s², J5 the peak damper force over the vehicle's "
                "weight, J6 in V.")  # fmt: skip

    return page("semiactive sweep", "Monte Carlo study", [
        f"<p>{intro}</p>", "<h2>Varied parameters (SI units)</h2>", vary,
        "<h2>Summary</h2>", markdown_html(md, bold_heading=3),
        "<h2>Failed runs</h2>", f"<ul>{fail}</ul>",
        "<h2>Distributions</h2>", figures(pngs, caption),
    ])  # fmt: skip
