"""Outputs of the paper's experiment: Table 3, the claims, the targets, Figs 3-9 and an offline
HTML report (everything the page says is in it: no reference to files the reader lacks)."""

from __future__ import annotations

import numpy as np

from semiactive.analysis.metrics import INDEX_NAMES, improvement, voltage_variation
from semiactive.control.adaptive import ESTIMATE_MEANINGS, ESTIMATE_NAMES, ESTIMATE_UNITS
from semiactive.io.html import figures, markdown_html, page, table
from semiactive.models.dampers import LUGRE_UNITS
from semiactive.models.roads import PaperRoad
from semiactive.studies.paper import TARGETS, TUNING_SEEDS, claim_value_text

__all__ = [
    "FIG_CAPTIONS",
    "table3_markdown",
    "improvement_markdown",
    "claims_markdown",
    "claims_text",
    "targets_markdown",
    "settling_markdown",
    "chattering",
    "markdown_html",
    "paper_markdown",
    "paper_figures",
    "paper_figure_objects",
    "report_html",
]

STAGE_TITLES = {
    name: f"{label} ({t0:g}-{t1:g} s)"
    for (name, (t0, t1)), label in zip(
        PaperRoad().stages().items(),
        ("adaptation", "bump", "sine", "C-grade"),
        strict=True,
    )
}
STAGE_TITLES["adaptation"] = STAGE_TITLES["adaptation"].replace(" s)", " s, random road)")
INDEX_TITLES = {"J1": "J1 body displ. / road", "J2": "J2 susp. defl. / road",
                "J3": "J3 wheel displ. / road", "J4": "J4 rms body accel. [m/s^2]",
                "J5": "J5 max force / weight", "J6": "J6 rms voltage [V]"}  # fmt: skip
_THETA = "; ".join(f"{n} = {m}" for n, m in zip(ESTIMATE_NAMES[5:], ESTIMATE_MEANINGS[5:],
                                                  strict=True))  # fmt: skip
FIG_CAPTIONS = {
    "fig3.png": "Fig 3. The paper's rig experiment, simulated: (a) displacement input x [mm], "
    "random plus a bump; (b) voltage v [V] to the damper; (c) the force [N] measured on the "
    "simulated rig (2 % noise, grey) and the force of the damper model identified from it.",
    "fig4.png": "Fig 4. Quarter-car parameter estimates divided by their true values [-] "
    "against time [s] during adaptation (0-11 s), one row per parameter and one column per "
    "adaptive controller: masses m1 (wheel) and m2 (body), suspension damping c, tyre "
    "stiffness k1 and suspension stiffness k2. The estimates start 15 % high; the black line "
    "is the true value, the grey band +-5 % of it.",
    "fig5.png": "Fig 5. Damper parameter estimates divided by their true values [-] against "
    "time [s] during adaptation, one row per parameter and one column per adaptive controller. "
    "In the force f = theta11 z + theta12 v z - theta13 |x'| z + theta21 x' + theta22 v x' of "
    f"(2)-(3): {_THETA}. The estimates start 10 % high; the black line is the true value, the "
    "grey band +-5 % of it.",
    "fig6.png": "Fig 6. Body (sprung-mass) acceleration x2'' [m/s^2] against time [s], one row "
    "per controller (named at its right), passive in grey behind each: (a) the end of the "
    "adaptation stage, (b) bump (11-11.25 s), sine (14-16.5 s) and C-grade (19-22 s) tests.",
    "fig7.png": "Fig 7. Body displacement x2 [mm] against time [s], one row per controller "
    "(named at its right), passive in grey behind each: (a) the end of the adaptation stage, "
    "(b) the test stages.",
    "fig8.png": "Fig 8. Voltage v [V] to the MR damper against time [s], one row per "
    "controller (named at its right), H-infinity in grey behind each: (a) the end of the "
    "adaptation stage, (b) the bump and the 2.75 s after it.",
    "fig9.png": "Fig 9. Damper force f [N] against time [s], one row per controller (named at "
    "its right), H-infinity in grey behind each: (a) the end of the adaptation stage, (b) the "
    "bump and the 2.75 s after it.",
}
"""A caption per figure, every symbol defined (report.html prints them under the figures)."""


def _fmt(x: float) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.4g}"


def _pct(x: float) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:+.1f}"


def table3_markdown(table: dict, half: dict | None = None, dt: float | None = None,
                    step=None) -> str:  # fmt: skip
    """Table 3's layout: per stage, J1-J6 of every controller; with ``half`` (the same at
    ``dt / 2``, the same control period) each cell is ``value at dt (value at dt/2)``: the step
    uncertainty; with ``step`` (:class:`~semiactive.studies.step_error.StepError`) a cell that
    changes by more than its tolerance is marked ``†``."""
    names = list(table)
    lines = []
    if half is not None:
        at = f"dt = {dt:g} s" if dt else "dt"
        lines += [f"Each cell: the value at {at} (in brackets: at dt/2 with the same control "
                  "period, the step uncertainty).", ""]  # fmt: skip
    if step is not None:
        lines += [step.sentence(), ""]
    for stage, title in STAGE_TITLES.items():
        if not all(stage in table[n] for n in names):
            continue
        lines += [f"### {title}", "", "| index | " + " | ".join(names) + " |",
                  "|---" * (len(names) + 1) + "|"]  # fmt: skip
        for j in INDEX_NAMES:
            cells = []
            for n in names:
                cell = _fmt(table[n][stage][j])
                if half is not None and n in half:
                    cell += f" ({_fmt(half[n][stage][j])})"
                if step is not None:
                    cell += step.mark(n, stage, j)
                cells.append(cell)
            lines.append(f"| {INDEX_TITLES[j]} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def improvement_markdown(table: dict) -> str:
    """Per test stage, the improvement [%] of every other controller against passive, hinf and
    (when run) hinf-offset, for J1, J4 and J6 (positive = better)."""
    refs = [r for r in ("passive", "hinf", "hinf-offset") if r in table]
    others = [n for n in table if n not in refs]
    if not refs or not others:
        return ""
    cols = [f"{j} vs {r}" for j in ("J1", "J4", "J6") for r in refs]
    lines = []
    for stage in ("bump", "sine", "cgrade"):
        if not all(stage in table[n] for n in table):
            continue
        lines += [
            f"### Improvement [%], {STAGE_TITLES[stage]}",
            "",
            "| controller | " + " | ".join(cols) + " |",
            "|---" * (len(cols) + 1) + "|",
        ]
        for n in others:
            cells = [_pct(improvement(table[r][stage][j], table[n][stage][j]))
                     for j in ("J1", "J4", "J6") for r in refs]  # fmt: skip
            lines.append(f"| {n} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _fraction_text(f: dict | None) -> str:
    return "n/a" if not f or not f["of"] else f"{f['passes']}/{f['of']}"


def claims_markdown(claims: list[dict], heldout: dict | None = None) -> str:
    """The paper's claims with our numbers and verdicts; against hinf-offset too when it ran,
    and the fraction of held-out seeds on which each holds."""
    offset = any("vs_offset" in c for c in claims)
    head = "| controller | claim | paper | ours (vs hinf) |"
    head += " vs hinf-offset |" if offset else ""
    head += " verdict |" + (" held-out seeds |" if heldout else "")
    lines = [head, "|---" * (head.count("|") - 1) + "|"]
    for c in claims:
        verdict = "holds" if c["holds"] else "does not hold"
        row = f"| {c['controller']} | {c['text']} | {c['claimed_text']} | {claim_value_text(c)} |"
        if offset:
            row += f" {_pct(c['vs_offset'])} % |" if "vs_offset" in c else " |"
        row += f" {verdict} |"
        if heldout:
            row += f" {_fraction_text(heldout['claims'].get(c['controller'], {}).get(c['id']))} |"
        lines.append(row)
    return "\n".join(lines)


def claims_text(claims: list[dict]) -> str:
    """Plain-text claims section for the terminal."""
    out = []
    for c in claims:
        verdict = "holds" if c["holds"] else "does not hold"
        out.append(f"  {c['controller']:20s} {c['id']:22s} paper {c['claimed_text']:>18s}   "
                   f"ours {claim_value_text(c):>26s}   {verdict}")  # fmt: skip
    return "\n".join(out)


def targets_markdown(targets: dict, heldout: dict | None, seed: int) -> str:
    """The chattering-free targets per adaptive controller: on ``seed``, our value
    against its limit, and the pass fraction over the held-out seeds."""
    if not targets:
        return ""
    names = list(targets)
    seeds = f"held-out seeds {heldout['seeds'][0]}-{heldout['seeds'][-1]}" if heldout else ""
    lines = [
        f"Each cell: on seed {seed} our value / the limit, met or not"
        + (f"; then the fraction of the {seeds} on which it is met." if heldout else "."),
        "",
        "| target | " + " | ".join(names) + " |",
        "|---" * (len(names) + 1) + "|",
    ]
    for k, (tid, text, *_rest) in enumerate(TARGETS):
        cells = []
        for n in names:
            t = targets[n][k]
            cell = f"{_fmt(t['ours'])} / {_fmt(t['limit'])}: {'yes' if t['holds'] else 'no'}"
            if heldout:
                cell += f"; {_fraction_text(heldout['targets'].get(n, {}).get(tid))}"
            cells.append(cell)
        lines.append(f"| {text} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def settling_markdown(table: dict, settled: dict | None) -> str:
    """The bump stage's inherited motion and what a settling gap changes."""
    if not settled:
        return ""
    gap = settled["settle"]
    lines = ["The bump starts at 11 s, when the random road has just ended, so every controller "
             "meets it with motion left over (body x2 [mm] and x2' [mm/s] at 11 s). With a "
             f"{gap:g} s settling gap (the random road ends {gap:g} s earlier) the car meets the "
             "bump nearly at rest:", "",
             "| controller | x2 at 11 s [mm] | x2' at 11 s [mm/s] | bump J1 | bump J1, gap | "
             "bump J4 [m/s^2] | bump J4, gap |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for n, s in settled["carried_over"].items():
        if n not in settled["table"]:
            continue
        g = settled["table"][n]["bump"]
        b = table[n]["bump"]
        lines.append(f"| {n} | {1e3 * s['x2']:+.3g} | {1e3 * s['x2_dot']:+.3g} | "
                     f"{_fmt(b['J1'])} | {_fmt(g['J1'])} | {_fmt(b['J4'])} | "
                     f"{_fmt(g['J4'])} |")  # fmt: skip
    return "\n".join(lines)


def chattering(runs: dict) -> dict:
    """Voltage total variation per second [V/s]
    (:func:`~semiactive.analysis.metrics.voltage_variation`)
    per controller and test stage."""
    stages = PaperRoad().stages()
    return {n: {st: voltage_variation(r.t, r.v, *stages[st]) for st in ("bump", "sine", "cgrade")}
            for n, r in runs.items()}  # fmt: skip


def _chattering_markdown(tv: dict) -> str:
    lines = ["| controller | bump [V/s] | sine [V/s] | C-grade [V/s] |", "|---|---|---|---|"]
    for n, by in tv.items():
        lines.append(f"| {n} | " + " | ".join(_fmt(by[s]) for s in ("bump", "sine", "cgrade"))
                     + " |")  # fmt: skip
    return "\n".join(lines)


def _estimate_figure(results, adaptive, names, title):
    """Estimates / true value, one row per parameter of ``names`` (so no line hides another;
    its meaning at the row's right), one column per adaptive controller; the true value and
    the +-5 % band in a legend."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from semiactive.io.plotting import new_figure

    adapt_end = results.config.adapt_until
    ncol, nrow = len(adaptive), len(names)
    meanings = {n: ESTIMATE_MEANINGS[ESTIMATE_NAMES.index(n)] for n in names}
    right = 0.3 + 0.07 * max(len(m) for m in meanings.values())  # [in] the rows' meanings
    width, height = 3.0 * ncol + 0.9 + right, 1.3 * nrow + 1.2
    fig, ax = new_figure(nrow, ncol, (width, height), squeeze=False, sharex=True,
                         sharey="row")  # fmt: skip
    for row, n in enumerate(names):
        true = {cname: results.estimates[cname][n]["true"] for cname in adaptive}
        for col, (cname, res) in enumerate(adaptive.items()):
            a = ax[row, col]
            m = res.t <= adapt_end
            a.axhspan(0.95, 1.05, color="0.88", zorder=0)
            a.axhline(1.0, color="k", lw=0.6)
            a.plot(res.t[m], res.record[n][m] / true[cname], color=f"C{row % 10}", lw=1.0,
                   label=n)  # fmt: skip
            a.grid(alpha=0.3)
            a.tick_params(labelsize=7)
            if row == 0:
                a.set_title(cname, fontsize=9)
        ax[row, 0].set_ylabel(f"{n} / true [-]", fontsize=8)
        ax[row, -1].annotate(meanings[n], xy=(1.0, 0.5), xycoords="axes fraction",
                             xytext=(6, 0), textcoords="offset points", ha="left",
                             va="center", fontsize=8)  # fmt: skip
    for col in range(ncol):
        ax[-1, col].set_xlabel("time [s]", fontsize=8)
    handles = [Line2D([], [], color="k", lw=0.6, label="true value"),
               Patch(color="0.88", label="+-5 % of true")]  # fmt: skip
    fig.legend(handles=handles, loc="upper right", fontsize=7, ncol=2, frameon=False,
               bbox_to_anchor=(1 - 0.1 / width, 1 - 0.05 / height))  # fmt: skip
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.9 / width, right=1 - right / width, top=1 - 0.7 / height,
                        bottom=0.55 / height, hspace=0.15, wspace=0.08)  # fmt: skip
    return fig


def paper_figures(results, rig=None) -> dict:
    """Figs 3-9 as PNG bytes, by file name. ``rig`` = (test, model force) for Fig 3."""
    from semiactive.io.plotting import figure_png

    return {name: figure_png(fig) for name, fig in paper_figure_objects(results, rig).items()}


def paper_figure_objects(results, rig=None) -> dict:
    """Figs 3-9 as matplotlib figures, by file name (see :func:`paper_figures`)."""
    from semiactive.io.plotting import new_figure, plot_small_multiples

    runs = results.runs
    adapt_end = results.config.adapt_until
    figs = {}
    if rig is not None:
        test, model = rig
        fig, ax = new_figure(3, 1, (9, 8), sharex=True)
        ax[0].plot(test.t, 1e3 * test.x, lw=0.8)
        ax[0].set_ylabel("displacement x [mm]")
        ax[0].set_title("a  displacement input (random + bump)", fontsize=10, loc="left")
        ax[1].plot(test.t, test.voltage, lw=0.8, color="C2")
        ax[1].set_ylabel("voltage v [V]")
        ax[1].set_title("b  voltage to the MR damper", fontsize=10, loc="left")
        ax[2].plot(test.t, test.force, lw=0.6, color="0.6", label="measured (simulated rig)")
        ax[2].plot(test.t, model, lw=0.8, color="C3", label="identified model")
        ax[2].set_ylabel("force f [N]")
        ax[2].set_xlabel("time [s]")
        ax[2].legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2,
                     frameon=False)  # fmt: skip
        ax[2].set_title("c  force responses", fontsize=10, loc="right")
        for a in ax:
            a.grid(alpha=0.3)
        fig.suptitle("Fig 3: MR damper parameter identification (the paper's rig experiment)")
        fig.tight_layout()
        figs["fig3.png"] = fig
    adaptive = {n: r for n, r in runs.items() if n in results.estimates}
    if adaptive:
        figs["fig4.png"] = _estimate_figure(
            results, adaptive, ESTIMATE_NAMES[:5], "Fig 4: quarter-car parameter estimates / true"
        )
        damper = ("theta21", "theta22", "theta11", "theta12", "theta13")
        figs["fig5.png"] = _estimate_figure(
            results, adaptive, damper, "Fig 5: MR damper parameter estimates / true"
        )
    end_adapt = ("a  end of adaptation", max(0.0, adapt_end - 2.0), adapt_end)
    tests = ("b  test stages (bump, sine, C-grade)", adapt_end, PaperRoad.PAPER_DURATION)
    bump = ("b  bump and after", PaperRoad.T_ADAPT_END, PaperRoad.T_SINE)
    for fname, sig, ylab, axis, sc, title, win, ref in (
        ("fig6.png", "x2_ddot", "body acceleration x2'' [m/s$^2$]", "x2'' [m/s$^2$]", 1.0,
         "Fig 6", [end_adapt, tests], "passive"),
        ("fig7.png", "x2", "body displacement x2 [mm]", "x2 [mm]", 1e3, "Fig 7",
         [end_adapt, tests], "passive"),
        ("fig8.png", "v", "voltage v [V]", "v [V]", 1.0, "Fig 8", [end_adapt, bump], "hinf"),
        ("fig9.png", "f", "damper force f [N]", "f [N]", 1.0, "Fig 9", [end_adapt, bump],
         "hinf"),
    ):  # fmt: skip
        figs[fname] = plot_small_multiples(runs, sig, ylab, win, reference=ref, scale=sc,
                                           title=title, axis_label=axis)  # fmt: skip
    return dict(sorted(figs.items()))


def _parameter_markdown(values: dict, units: dict, meaning: dict | None = None) -> str:
    lines = ["| parameter | value | unit |", "|---|---|---|"]
    for k, v in values.items():
        name = f"{k} ({meaning[k]})" if meaning and k in meaning else k
        lines.append(f"| {name} | {_fmt(v)} | {units.get(k, '')} |")
    return "\n".join(lines)


def paper_markdown(results, tv: dict | None = None) -> str:
    """Everything ``table3.md`` and the report say in words and tables: Table 3 with its step
    uncertainty, the improvements, the claims, the targets, the settling gap, chattering
    (``tv``: :func:`chattering` of the runs, computed here if not given)."""
    cfg = results.config
    held = results.heldout
    better = improvement_markdown(results.table)
    parts = ["## Table 3: performance indices", "",
             table3_markdown(results.table, results.half_step, cfg.dt, results.step),
             *(["## Improvements over the references", "", better] if better else []),
             "## The paper's claims", "",
             "A claim holds when its direction is reproduced (a reduction is positive). ours = "
             "reduction against H-infinity designed on the true car; vs hinf-offset = against "
             "H-infinity designed on the same wrong models (car 15 %, damper 10 % off) the "
             "adaptive controllers start from.", "",
             claims_markdown(results.claims, held), ""]  # fmt: skip
    if results.targets:
        parts += ["## Targets of a chattering-free variant", "",
                  targets_markdown(results.targets, held, cfg.seed), ""]  # fmt: skip
    if held and held["failures"]:
        parts += [
            "Held-out runs that failed (counted as not met): "
            + "; ".join(f"{k}: {v}" for k, v in held["failures"].items()),
            "",
        ]
    if results.settled:
        parts += [
            "## The bump's left-over motion",
            "",
            settling_markdown(results.table, results.settled),
            "",
        ]
    parts += ["## Chattering: voltage total variation per second", "",
              "sum |v[k+1] - v[k]| over the stage, divided by its length: about 4 A f for a "
              "smooth command of amplitude A at frequency f, thousands of V/s when it switches "
              "between 0 and v_max every few steps.", "",
              _chattering_markdown(chattering(results.runs) if tv is None else tv),
              ""]  # fmt: skip
    return "\n".join(parts)


def report_html(results, md: str, figs: dict) -> str:
    """A self-contained HTML page (figures embedded, a caption each) with the set-up, the text
    and tables ``md`` of :func:`paper_markdown`, the estimates and the figures."""
    cfg = results.config
    car_units = dict(zip(ESTIMATE_NAMES[:5], ESTIMATE_UNITS[:5], strict=True))
    car_meaning = dict(zip(ESTIMATE_NAMES[:5], ESTIMATE_MEANINGS[:5], strict=True))
    estimates = table(([cn, *(f"{100 * (e[n]['final'] / e[n]['true'] - 1):+.2f}"
                             for n in ESTIMATE_NAMES)]
                       for cn, e in results.estimates.items()),
                      head=["controller", *ESTIMATE_NAMES])  # fmt: skip
    gamma = "not designed" if results.hinf_gamma is None else f"{results.hinf_gamma:.4g}"
    heldout = (f"held-out seeds {', '.join(map(str, cfg.heldout_seeds))}"
               if cfg.heldout_seeds else "no held-out seeds")  # fmt: skip
    intro = (
        "<p>Quarter car and modified LuGre MR damper (2)-(3) below; road seed "
        f"""{cfg.seed}, engine step
dt = {cfg.dt:g} s. Adaptation 0-{cfg.adapt_until:g} s on the random road, then the test profile
(27): bump 11-11.25 s, 2 Hz sine 14-16.5 s, C-grade random road 19-22 s. The adaptive
controllers start with the car's parameters {100 * cfg.car_offset:.0f} % and the damper's
{100 * cfg.damper_offset:.0f} % off. H-infinity: verified closed-loop gamma {gamma}.
Seeds {TUNING_SEEDS[0]}-{TUNING_SEEDS[-1]} were used for tuning; the claims and targets are
also checked on the {heldout}.</p>"""
    )
    setup = "\n".join([
        "<h2>Set-up</h2>", "<h3>Quarter car</h3>",
        markdown_html(_parameter_markdown(cfg.car.to_dict(), car_units, car_meaning)),
        "<h3>MR damper</h3>", markdown_html(_parameter_markdown(cfg.damper.to_dict(), LUGRE_UNITS)),
    ])  # fmt: skip
    return page("semiactive: the paper's experiment", "The paper's experiment", [
        intro, setup, markdown_html(md),
        "<h2>Estimates at the end of adaptation (% off the true value)</h2>", estimates,
        "<h2>Figures</h2>", figures(figs, lambda name: FIG_CAPTIONS.get(name, name)),
    ])  # fmt: skip
