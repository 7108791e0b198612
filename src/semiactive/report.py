"""Outputs of the paper's experiment: Table 3, the claims, Figs 3-9 and an offline HTML report."""

from __future__ import annotations

import base64
import html

import numpy as np

from .adaptive import ESTIMATE_NAMES
from .metrics import INDEX_NAMES, improvement
from .paper import claim_value_text
from .roads import PaperRoad

__all__ = ["table3_markdown", "claims_markdown", "markdown_html", "paper_figures", "report_html"]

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


def _fmt(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.4g}"


def table3_markdown(table: dict) -> str:
    """Table 3's layout: per stage, J1-J6 of every controller, then the improvement % of every
    adaptive controller against H-infinity and against passive (negative = worse)."""
    names = list(table)
    adaptive = [n for n in names if n not in ("passive", "hinf")]  # compared with both
    lines = []
    for stage, title in STAGE_TITLES.items():
        if not all(stage in table[n] for n in names):
            continue
        cols = names[:]
        for a in adaptive:
            if "hinf" in table:
                cols.append(f"{a} vs hinf %")
            if "passive" in table:
                cols.append(f"{a} vs passive %")
        lines += [f"### {title}", "", "| index | " + " | ".join(cols) + " |",
                  "|---" * (len(cols) + 1) + "|"]  # fmt: skip
        for j in INDEX_NAMES:
            cells = [_fmt(table[n][stage][j]) for n in names]
            for a in adaptive:
                for ref in ("hinf", "passive"):
                    if ref in table:
                        imp = improvement(table[ref][stage][j], table[a][stage][j])
                        cells.append("n/a" if not np.isfinite(imp) else f"{imp:+.1f}")
            lines.append(f"| {INDEX_TITLES[j]} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def claims_markdown(claims: list[dict]) -> str:
    """The claims of the paper (system.md section 7) with our numbers and verdicts."""
    lines = ["| controller | claim | paper | ours | verdict |", "|---|---|---|---|---|"]
    for c in claims:
        verdict = "holds" if c["holds"] else "does not hold"
        lines.append(f"| {c['controller']} | {c['text']} | {c['claimed_text']} | "
                     f"{claim_value_text(c)} | "
                     f"{verdict} |")  # fmt: skip
    return "\n".join(lines)


def claims_text(claims: list[dict]) -> str:
    """Plain-text claims section for the terminal."""
    out = []
    for c in claims:
        verdict = "holds" if c["holds"] else "does not hold"
        out.append(f"  {c['controller']:20s} {c['id']:22s} paper {c['claimed_text']:>18s}   "
                   f"ours {claim_value_text(c):>26s}   {verdict}")  # fmt: skip
    return "\n".join(out)


def paper_figures(results, rig=None) -> dict:
    """Figs 3-9 as PNG bytes, by file name. ``rig`` = (test, model force) for Fig 3."""
    import matplotlib.pyplot as plt

    from .plotting import figure_png, plot_compare

    runs = results.runs
    adapt_end = results.config.adapt_until
    figs = {}
    if rig is not None:
        test, model = rig
        fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
        ax[0].plot(test.t, 1e3 * test.x, lw=0.8)
        ax[0].set_ylabel("displacement [mm]")
        ax[0].set_title("a  displacement input (random + bump)", fontsize=10, loc="left")
        ax[1].plot(test.t, test.voltage, lw=0.8, color="C2")
        ax[1].set_ylabel("voltage [V]")
        ax[1].set_title("b  voltage to the MR damper", fontsize=10, loc="left")
        ax[2].plot(
            test.t, test.force, lw=0.6, color="0.4", label="measured (simulated rig, 2 % noise)"
        )
        ax[2].plot(test.t, model, lw=0.8, color="C3", label="identified model")
        ax[2].set_ylabel("force [N]")
        ax[2].set_xlabel("time [s]")
        ax[2].legend(fontsize=8, loc="upper right")
        ax[2].set_title("c  force responses", fontsize=10, loc="left")
        for a in ax:
            a.grid(alpha=0.3)
        fig.suptitle("Fig 3: MR damper parameter identification (the paper's rig experiment)")
        fig.tight_layout()
        figs["fig3.png"] = figure_png(fig)
    adaptive = {n: r for n, r in runs.items() if n in results.estimates}
    if adaptive:
        groups4 = (("a  masses", ("m1", "m2")), ("b  suspension damping", ("c",)),
                   ("c  stiffnesses", ("k1", "k2")))  # fmt: skip
        groups5 = (("a  damping coefficients", ("theta21", "theta22")),
                   ("b  stiffness coefficients of z", ("theta11", "theta12")),
                   ("c  sigma_1 a0", ("theta13",)))  # fmt: skip
        for fname, title, groups in (
            ("fig4.png", "Fig 4: quarter-car parameter estimates / true value", groups4),
            ("fig5.png", "Fig 5: MR damper parameter estimates / true value", groups5),
        ):
            fig, ax = plt.subplots(len(groups), 1, figsize=(9, 8), sharex=True)
            for a, (label, names) in zip(ax, groups, strict=True):
                for i, (cname, res) in enumerate(adaptive.items()):
                    m = res.t <= adapt_end
                    for ls, n in zip(("-", "--"), names, strict=False):
                        true = results.estimates[cname][n]["true"]
                        a.plot(res.t[m], res.record[n][m] / true, ls, color=f"C{i}", lw=1.0,
                               label=f"{cname}: {n}")  # fmt: skip
                a.axhline(1.0, color="k", lw=0.8)
                a.axhspan(0.95, 1.05, color="0.85", zorder=0)
                a.set_title(label, fontsize=10, loc="left")
                a.set_ylabel("estimate / true")
                a.legend(fontsize=7, loc="upper right", ncol=2)
                a.grid(alpha=0.3)
            ax[-1].set_xlabel("time [s] (adaptation stage; grey band: +-5 %)")
            fig.suptitle(title)
            fig.tight_layout()
            figs[fname] = figure_png(fig)
    bump = ("b  bump test", PaperRoad.T_ADAPT_END, PaperRoad.T_SINE)
    windows = [("a  adaptation stage", 0.0, adapt_end),
               ("b  test stages", adapt_end, PaperRoad.PAPER_DURATION)]  # fmt: skip
    shown = {n: r for n, r in runs.items()}
    for fname, sig, ylab, sc, title, win in (
        ("fig6.png", "x2_ddot", "body accel. [m/s$^2$]", 1.0, "Fig 6: sprung-mass acceleration",
         windows),
        ("fig7.png", "x2", "body displacement [mm]", 1e3, "Fig 7: sprung-mass displacement",
         windows),
        ("fig8.png", "v", "voltage [V]", 1.0, "Fig 8: voltage to the MR damper",
         [("a  adaptation stage", 0.0, adapt_end), bump]),
        ("fig9.png", "f", "damper force [N]", 1.0, "Fig 9: damping force of the MR damper",
         [("a  adaptation stage", 0.0, adapt_end), bump]),
    ):  # fmt: skip
        figs[fname] = figure_png(plot_compare(shown, sig, ylab, win, scale=sc, title=title))
    return dict(sorted(figs.items()))


def markdown_html(md: str) -> str:
    """The ``###`` headings, ``|`` tables and other lines (as paragraphs) of a markdown text as
    HTML (the subset the reports write)."""
    out, in_table = [], False
    for line in md.splitlines():
        if line.startswith("### "):
            out.append(f"<h3>{html.escape(line[4:])}</h3>")
        elif line.startswith("|---"):
            continue
        elif line.startswith("|"):
            cells = [html.escape(c.strip()) for c in line.strip("|").split("|")]
            tag = "th" if not in_table else "td"
            if not in_table:
                out.append("<table>")
                in_table = True
            out.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
        else:
            if in_table:
                out.append("</table>")
                in_table = False
            if line.strip():
                out.append(f"<p>{html.escape(line)}</p>")
    if in_table:
        out.append("</table>")
    return "\n".join(out)


def report_html(results, table_md: str, figs: dict) -> str:
    """A self-contained HTML page (figures embedded) with Table 3 and the claims."""

    claims_rows = "".join(
        f"<tr class='{'ok' if c['holds'] else 'no'}'><td>{html.escape(c['controller'])}</td>"
        f"<td>{html.escape(c['text'])}</td><td>{html.escape(c['claimed_text'])}</td>"
        f"<td>{html.escape(claim_value_text(c))}</td>"
        f"<td>{'holds' if c['holds'] else 'does not hold'}</td></tr>"
        for c in results.claims
    )
    est_rows = "".join(
        f"<tr><td>{html.escape(cn)}</td>"
        + "".join(
            f"<td>{100 * (e[n]['final'] / e[n]['true'] - 1):+.1f}</td>" for n in ESTIMATE_NAMES
        )
        + "</tr>"
        for cn, e in results.estimates.items()
    )
    images = "".join(
        f"<figure><img alt='{name}' src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
        f"<figcaption>{name}</figcaption></figure>"
        for name, png in figs.items()
    )
    cfg = results.config
    est_head = "".join(f"<th>{n}</th>" for n in ESTIMATE_NAMES)
    car_txt = html.escape(str(cfg.car.to_dict()))
    damper_txt = html.escape(str(cfg.damper.to_dict()))
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>semiactive: the paper's experiment</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }}
td, th {{ border: 1px solid #bbb; padding: 3px 6px; text-align: right; }}
td:first-child, th:first-child {{ text-align: left; }}
tr.ok td:last-child {{ color: #070; font-weight: bold; }}
tr.no td:last-child {{ color: #a00; font-weight: bold; }}
img {{ max-width: 100%; }} figure {{ margin: 1em 0; }}
</style></head><body>
<h1>The paper's experiment</h1>
<p>Quarter car {car_txt}; damper {damper_txt}; seed {cfg.seed}, dt = {cfg.dt} s;
adaptation 0-{cfg.adapt_until} s on the random road, then the test profile (27). Initial
estimates: car parameters {100 * cfg.car_offset:.0f} % and damper parameters
{100 * cfg.damper_offset:.0f} % off. H-infinity verified gamma: {results.hinf_gamma}.</p>
<h2>Claims</h2>
<p>A claim "holds" when its direction is reproduced (e.g. a reduction is positive); the
paper's and our magnitudes are side by side.</p>
<table><tr><th>controller</th><th>claim</th><th>paper</th><th>ours</th><th>verdict</th></tr>
{claims_rows}</table>
<h2>Estimates at the end of adaptation (% off the true value)</h2>
<table><tr><th>controller</th>{est_head}</tr>{est_rows}</table>
<h2>Table 3: performance indices</h2>
{markdown_html(table_md)}
<h2>Figures</h2>
{images}
</body></html>
"""
