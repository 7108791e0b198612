"""The fronts' figure and report (:mod:`semiactive.studies.front`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from semiactive.studies.benchmark_report import law_styles
from semiactive.studies.front import FRONTS, PAPER_CASES, FrontResults

__all__ = ["front_figure", "front_markdown", "VIEW_FACTOR"]

VIEW_FACTOR = 1.5
"""A panel shows the controllers whose comfort is at most this many times passive's; the
others are counted in its title (and listed in the report)."""
CORNER_VIEW = 1.06
"""The zoomed panels (``corner=True``) end at this many times the region's comfort limit."""
_COMFORT_LABEL = {"J4": "J4 = rms x2'' [m/s^2]", "a_w": "a_w (Wk-weighted) [m/s^2]"}
_INDEX_LABEL = {"J1": "J1 = ||x2|| / ||d|| [-]",
                "tyre_load": "tyre load, rms dynamic / static [-]"}  # fmt: skip


def _title(spec: str, seed: int) -> str:
    if spec in PAPER_CASES:
        stage = spec.removeprefix("paper-")
        return f"paper's {stage} stage, from rest" + (f" (seed {seed})" if stage == "cgrade"
                                                      else "")  # fmt: skip
    return f"{spec} (seed {seed})" if spec.startswith("iso-") else spec


def front_figure(results: FrontResults, corner: bool = False) -> Figure:
    """One panel per road (columns) and front (rows): the bound's front (checked points
    filled, a point that failed a check hollow), every controller from rest as a point, the
    adaptive ones also from the paper's timeline (star), and the target region shaded.
    ``corner``: each panel zoomed on the target region's corner (comfort from the front's
    least to :data:`CORNER_VIEW` times the region's limit)."""
    cfg = results.config
    roads = [s for s in cfg.roads if any((s, f) in results.fronts for f in cfg.fronts)]
    fronts = [f for f in cfg.fronts if any((s, f) in results.fronts for s in roads)]
    rows, cols = max(1, len(fronts)), max(1, len(roads))
    fig = Figure(figsize=(4.2 * cols + 0.5, 3.8 * rows + 2.4), layout="constrained")
    axes = np.atleast_2d(fig.subplots(rows, cols, squeeze=False))
    names = sorted({n for tr in results.fronts.values() for n in tr["controllers"]
                    if not n.startswith("constant")},
                   key=lambda n: list(cfg.controllers).index(n)
                   if n in cfg.controllers else 99)  # fmt: skip
    style = law_styles(names)
    handles: dict[str, Any] = {}
    for i, front in enumerate(fronts):
        for j, spec in enumerate(roads):
            ax = axes[i, j]
            tr = results.fronts.get((spec, front))
            if tr is None:
                ax.set_axis_off()
                continue
            index = FRONTS[front][0]
            passive = tr["controllers"]["passive"]["comfort"]
            reg = results.region(spec, front)
            right = CORNER_VIEW * reg["comfort_limit"] if corner else VIEW_FACTOR * passive
            shown: list[tuple[float, float]] = []
            off = []
            for name, row in tr["controllers"].items():
                if row["comfort"] > right:
                    off.append(name)
                    continue
                shown.append((row["comfort"], row[index]))
                if name.startswith("constant"):
                    h = ax.plot(row["comfort"], row[index], "s", color="0.6", ms=4, zorder=2)[0]
                    handles.setdefault("constant voltage (0.5, 1, 2.5, 5 V)", h)
                    continue
                colour, marker = style[name]
                h = ax.plot(row["comfort"], row[index], marker, color=colour, ms=7, mec="k",
                            mew=0.5, zorder=3)[0]  # fmt: skip
                handles.setdefault(name, h)
            for name, row in results.timeline.get(spec, {}).items():
                if name not in style or row["comfort"] > right:
                    continue
                shown.append((row["comfort"], row[index]))
                h = ax.plot(row["comfort"], row[index], "*", color=style[name][0], ms=11,
                            mec="k", mew=0.5, zorder=4)[0]  # fmt: skip
                star = Line2D([], [], marker="*", ls="", color="0.3", ms=11)
                handles.setdefault("* = from the paper's settled timeline (adaptive laws, "
                                   "passive, hinf)", star)  # fmt: skip
            pts = [p for p in tr["points"] if "comfort" in p]
            good = [p for p in pts if p.get("ok")]
            if good:
                ax.plot([p["comfort"] for p in good], [p[index] for p in good], "-o",
                        color="k", ms=5, lw=1.5, zorder=5)  # fmt: skip
                handles.setdefault("the bound's front (checked points)", Line2D(
                    [], [], color="k", marker="o", ms=5, lw=1.5))  # fmt: skip
            bad = [p for p in pts if not p.get("ok")]
            if bad:
                h = ax.plot([p["comfort"] for p in bad], [p[index] for p in bad], "o",
                            mfc="none", mec="r", ms=7, zorder=5)[0]  # fmt: skip
                handles.setdefault("a front point that failed a check", h)
            shown += [(p["comfort"], p[index]) for p in pts if p["comfort"] <= right or not corner]
            xs, ys = np.array([p[0] for p in shown]), np.array([p[1] for p in shown])
            pad_x, pad_y = 0.06 * np.ptp(xs) + 1e-9, 0.06 * np.ptp(ys) + 1e-9
            ax.set_xlim(xs.min() - pad_x, xs.max() + pad_x)
            ax.set_ylim(ys.min() - pad_y, ys.max() + pad_y)
            if corner:  # the region's corner, and the front's points near it
                near = [y for x, y in shown if x <= right] + [reg["index_limit"]]
                ax.set_xlim(min(x for x, _ in shown) - pad_x / 3, right)
                ax.set_ylim(0.95 * min(near), 1.05 * max(near))
            x0, y0 = ax.get_xlim()[0], ax.get_ylim()[0]
            ax.add_patch(Rectangle((x0, y0), reg["comfort_limit"] - x0, reg["index_limit"] - y0,
                                   color="tab:green", alpha=0.15, zorder=0, lw=0))  # fmt: skip
            label = ("target region: J4 (a_w) <= passive, J1 < 0.9 x H-inf (1 x on the sine)"
                     if front == "displacement" else
                     "tyre-load rows: comfort and tyre load <= passive")  # fmt: skip
            handles.setdefault(label, Patch(color="tab:green", alpha=0.3))
            ax.set_xlabel(_COMFORT_LABEL[tr["comfort"]])
            ax.set_ylabel(_INDEX_LABEL[index])
            title = _title(spec, cfg.seed)
            if off:
                title += f"\n{len(off)} controllers off the view (front.md lists them)"
            ax.set_title(title, fontsize=8)
            ax.grid(alpha=0.3)
    fig.legend(list(handles.values()), list(handles), loc="outside lower center",
               ncol=4, fontsize=7, frameon=False)  # fmt: skip
    rows_said = " and ".join({"displacement": "body displacement", "tyre": "tyre load"}[f]
                             for f in fronts)  # fmt: skip
    zoom = " (zoomed on the target region's corner)" if corner else ""
    fig.suptitle(f"The bound's fronts{zoom} of comfort against {rows_said} (rows), road seed "
                 f"{cfg.seed}: weighted sums, every point replayed in the engine and checked;\n"
                 "each controller a point (from rest; a star: from the paper's timeline with "
                 f"{cfg.settle:g} s of settling before the bump)", fontsize=9)  # fmt: skip
    return fig


def _num(x: float, fmt: str = ".4g") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def front_markdown(results: FrontResults) -> str:
    """The report: per front its points and checks, the verdict on its target region, and the
    paper's targets."""
    cfg = results.config
    out = ["# The bound's fronts", "",
           f"Road seed {cfg.seed}; weights {', '.join(f'{f:g}' for f in cfg.factors)} times "
           "passive's comfort^2 / other^2; every point replayed in the engine and checked "
           "(replay within 0.5 %, at or below every causal law and constant voltage, halving "
           f"the interval and the step within 1 %{'' if cfg.refine else ': not run'}). Wall "
           f"time {results.seconds:.0f} s.", ""]  # fmt: skip
    for (spec, front), tr in results.fronts.items():
        index = tr["index"]
        v = results.verdict(spec, front)
        out += [f"## {_title(spec, cfg.seed)}: {tr['comfort']} against {index}", "",
                f"| factor | weight {tr['weight']} | {tr['comfort']} [m/s^2] | {index} | J6 [V] | "
                "replay error | refine error | best causal | checked | solve [s] |",
                "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for p in tr["points"]:
            if "comfort" not in p:
                out.append(f"| {p['factor']:g} | {p['weight']:.4g} | failed: {p['failure']} |"
                           " | | | | | | |")  # fmt: skip
                continue
            out.append(f"| {p['factor']:g} | {p['weight']:.4g} | {p['comfort']:.4f} | "
                       f"{p[index]:.4f} | {p['J6']:.3f} | {p['replay_error']:+.2e} | "
                       f"{_num(p.get('refine_error', math.nan), '+.2e')} | {p['best_causal']} "
                       f"({p['best_causal_cost']:.4g}) | {'yes' if p['ok'] else 'NO'} | "
                       f"{p['seconds'] + p.get('refine_seconds', 0.0):.0f} |")  # fmt: skip
        out += ["", f"| controller, from rest | {tr['comfort']} [m/s^2] | {index} | J6 [V] |",
                "|---|---|---|---|"]  # fmt: skip
        for name, row in sorted(tr["controllers"].items(), key=lambda kv: kv[1]["comfort"]):
            out.append(f"| {name} | {row['comfort']:.4f} | {row[index]:.4f} | {row['J6']:.3f} |")
        for name, row in results.timeline.get(spec, {}).items():
            out.append(f"| {name} (paper's timeline) | {row['comfort']:.4f} | {row[index]:.4f} | "
                       f"{row['J6']:.3f} |")  # fmt: skip
        lim = (
            f"{tr['comfort']} <= {v['comfort_limit']:.4f} ({v['comfort_of']}), {index} "
            f"{'<' if v['strict'] else '<='} {v['index_limit']:.4f} ({v['index_of']})"
        )
        reach = "reaches" if v["bound_reaches"] else "does not reach"
        inside = ", ".join(f"{f:g}" for f in v["bound_points_inside"]) or "none"
        rest = ", ".join(v["controllers_inside"]) or "none"
        timeline = ", ".join(v["timeline_inside"]) or "none"
        out += ["", f"Region: {lim}. The bound {reach} it (factors of the checked points "
                f"inside: {inside}); its least {index} at comfort within the limit is "
                f"{_num(v['bound_least_index_at_comfort'])}. Controllers inside, from rest: "
                f"{rest}" + (f"; from the paper's timeline: {timeline}" if spec in PAPER_CASES
                             else "") + ".", ""]  # fmt: skip
    targets = results.paper_targets()
    if targets:
        out += ["## The paper's targets", "",
                "| target | limit | met alone by (from rest) | the bound meets it with J4 <= "
                "passive and J1 in the region |", "|---|---|---|---|"]  # fmt: skip
        for t in targets:
            who = ", ".join(t["met_alone_by"]) or "none"
            joint = "yes" if t["bound_meets_with_J4_and_J1"] else "no"
            out.append(f"| {t['text']} | {t['limit']:.4g} | {who} | {joint} |")
        out.append("")
    if results.failures:
        out += ["## Failures", ""] + [f"- {k}: {why}" for k, why in results.failures.items()]
    return "\n".join(out) + "\n"
