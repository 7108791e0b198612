"""Outputs of the benchmark: the ranking tables (markdown), the comfort-versus-road-holding
plane, the frequency responses as small multiples, and an offline HTML report."""

from __future__ import annotations

import base64
import html
import math

import numpy as np
from matplotlib.figure import Figure

from .benchmark import BOUND, BenchmarkResults
from .frequency import ROAD_VELOCITY
from .plotting import figure_png
from .report import markdown_html
from .rigdata import DEFAULT_RESISTANCE

__all__ = ["benchmark_figures", "benchmark_html", "ranking_markdown"]

COLUMNS = (("a_w", "a_w [m/s^2]", 3), ("vdv", "VDV [m/s^1.75]", 3), ("J4", "rms x2'' [m/s^2]", 3),
           ("tyre_load", "tyre load / static", 3), ("susp_rms", "susp. rms [mm]", 2),
           ("susp_peak", "susp. peak [mm]", 2), ("power", "power [W]", 2))  # fmt: skip
_MM = {"susp_rms", "susp_peak"}


def _cell(c: dict, key: str, digits: int) -> str:
    scale = 1e3 if key in _MM else 1.0
    if c is None or math.isnan(c["mean"]):
        return "failed"
    txt = f"{scale * c['mean']:.{digits}f}"
    return txt + (f" ± {scale * c['std']:.{digits}f}" if c["n"] > 1 else "")


def road_names(results: BenchmarkResults) -> list[str]:
    """The reported roads, in the order of the configuration."""
    seen: list[str] = []
    for by_road in results.runs.values():
        for r in by_road:
            if r not in seen:
                seen.append(r)
    order = {n: i for i, n in enumerate(results.config.roads)}
    return sorted(seen, key=lambda r: order.get(r.split("-")[0] if r.startswith("paper")
                                                else r, 99))  # fmt: skip


def ranking_markdown(results: BenchmarkResults) -> str:
    """One ranking table per road (by mean ``a_w``, with the distance to the bound where it is
    computed), the bound's checks and the frequency-domain band indices."""
    summ = results.summary()
    cfg = results.config
    out = []
    for road in road_names(results):
        ranked = results.ranking(road, "a_w")
        bound = summ.get(BOUND, {}).get(road, {}).get("a_w")
        n = max((summ[c][road]["a_w"]["n"] for c, _, _ in ranked), default=0)
        head = f"### {road}" + (f" ({n} seeds, mean ± std)" if n > 1 else "")
        out.append(head + "\n")
        cols = [t for _, t, _ in COLUMNS]
        # "above the bound": the mean over the seeds of a_w / the bound's a_w - 1
        with_bound = bound is not None and not math.isnan(bound["mean"])
        if with_bound:
            cols.insert(1, "a_w above the bound")
        out.append("| rank | controller | " + " | ".join(cols) + " |")
        out.append("|---" * (len(cols) + 2) + "|")
        for i, (ctrl, _, _) in enumerate(ranked, 1):
            cells = [_cell(summ[ctrl][road].get(k), k, d) for k, _, d in COLUMNS]
            if with_bound:
                above = results.above_bound(ctrl, road)  # per seed, on common seeds
                gap = "the bound" if ctrl == BOUND else (
                    "failed" if math.isnan(above) else f"{100 * above:+.1f} %")  # fmt: skip
                cells.insert(1, gap)
            out.append(f"| {i} | {ctrl} | " + " | ".join(cells) + " |")
        out.append("")
    if results.bound:
        out.append("### The bound's checks (optimal-preview)\n")
        out.append("| road | seed | cost, optimiser [m/s^2] | cost, replayed in the engine | "
                   "replay error | best causal | its cost | bound below every causal | "
                   "IPOPT [s] |")  # fmt: skip
        out.append("|---" * 9 + "|")
        for (road, seed), b in sorted(results.bound.items()):
            out.append(f"| {road} | {seed} | {b['cost_model']:.4f} | {b['cost_replayed']:.4f} | "
                       f"{100 * b['replay_error']:+.3f} % | {b['best_causal']} | "
                       f"{b['best_causal_cost']:.4f} | {'yes' if b['below_every_causal'] else 'NO'}"
                       f" | {b['seconds']:.0f} |")  # fmt: skip
        missing = [r for r in road_names(results) if r not in cfg.bound_roads]
        if missing:
            out.append(f"\nThe bound is not computed on {', '.join(missing)} (its solves take "
                       "20-40 s per 2 s of road; add roads with --bound-roads).")  # fmt: skip
        out.append("")
    if results.band:
        out.append("### Frequency domain (0.5-25 Hz, over passive; below 1 = better)\n")
        out.append("| controller | comfort (Wk-weighted body acceleration) | road holding "
                   "(tyre load) |")  # fmt: skip
        out.append("|---|---|---|")
        for ctrl, b in sorted(results.band.items(), key=lambda kv: kv[1]["comfort"]):
            out.append(f"| {ctrl} | {b['comfort']:.3f} | {b['road_holding']:.3f} |")
        out.append("")
    return "\n".join(out)


def _plane(results: BenchmarkResults) -> Figure:
    summ = results.summary()
    roads = road_names(results)
    cols = min(3, len(roads))
    rows = math.ceil(len(roads) / cols)
    fig = Figure(figsize=(5.0 * cols + 2.4, 4.2 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    ctrls = [c for c in summ if c != BOUND]
    markers = "osD^v<>pPhX*"
    style = {c: (f"C{i % 10}", markers[i % len(markers)]) for i, c in enumerate(ctrls)}
    handles = {}
    for ax, road in zip(axes, roads, strict=False):
        xs, ys = [], []
        for ctrl, by_road in summ.items():
            c = by_road.get(road)
            if not c or math.isnan(c["a_w"]["mean"]):
                continue
            xv, yv = c["tyre_load"]["mean"], c["a_w"]["mean"]
            xs.append(xv)
            ys.append(yv)
            if ctrl == BOUND:
                h = ax.plot(xv, yv, "*", color="crimson", ms=16, zorder=5)[0]
                handles["the bound (optimal-preview)"] = h
            else:
                color, marker = style[ctrl]
                handles[ctrl] = ax.plot(xv, yv, marker, color=color, ms=6, mec="k", mew=0.4)[0]
        curve = results.curve.get(road, {})
        if curve:
            vs = sorted(curve)
            x = [float(np.mean([p[1] for p in curve[v]])) for v in vs]
            y = [float(np.mean([p[0] for p in curve[v]])) for v in vs]
            h = ax.plot(x, y, "-", color="0.55", lw=1.2, marker=".", zorder=1)[0]
            handles[f"constant voltage {vs[0]:g}..{vs[-1]:g} V (step {vs[1] - vs[0]:g} V)"] = h
            ax.annotate(f"{vs[0]:g} V", (x[0], y[0]), fontsize=7, color="0.35",
                        xytext=(4, -10), textcoords="offset points")  # fmt: skip
            for xv, yv, v in zip(x[1:], y[1:], vs[1:], strict=True):
                ax.annotate(f"{v:g} V", (xv, yv), fontsize=7, color="0.35", xytext=(4, -4),
                            textcoords="offset points", annotation_clip=True)  # fmt: skip
            xs.append(x[0])
            ys.append(y[0])
        if xs:  # zoom on the controllers (the constant-voltage curve runs off to the top right)
            dx = max(xs) - min(xs) or 0.05 * max(xs)
            dy = max(ys) - min(ys) or 0.05 * max(ys)
            ax.set_xlim(min(xs) - 0.12 * dx, max(xs) + 0.12 * dx)
            ax.set_ylim(min(ys) - 0.12 * dy, max(ys) + 0.12 * dy)
        ax.set_title(road)
        ax.set_xlabel("RMS dynamic tyre load / static load [-]")
        ax.set_ylabel("a_w (ISO 2631-1) [m/s^2]")
        ax.grid(alpha=0.3)
    for ax in axes[len(roads) :]:
        ax.set_visible(False)
    fig.legend(list(handles.values()), list(handles), loc="outside right center", fontsize=8)
    fig.suptitle("Comfort versus road holding: lower left is better (means over seeds)")
    return fig


def _frequency(results: BenchmarkResults, key: str, label: str) -> Figure:
    names = [n for n in results.frequency if n != "passive"]
    cols = min(4, max(1, len(names)))
    rows = max(1, math.ceil(len(names) / cols))
    fig = Figure(figsize=(3.6 * cols, 2.9 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True,
                                      sharey=True)).ravel()  # fmt: skip
    ref = results.frequency.get("passive")
    for ax, name in zip(axes, names, strict=False):
        fr = results.frequency[name]
        if ref is not None:
            ax.loglog(ref.f, getattr(ref, key), color="0.6", lw=1.5, label="passive")
        ax.loglog(fr.f, getattr(fr, key), color="C0", lw=1.5, label=name)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    for ax in axes[len(names) :]:
        ax.set_visible(False)
    for ax in axes[::cols]:
        ax.set_ylabel(label, fontsize=8)
    for ax in axes[-cols:]:
        ax.set_xlabel("road frequency [Hz]", fontsize=8)
    what = "body acceleration" if key == "acc" else "dynamic tyre load"
    fig.suptitle(f"Steady-state gain of {what} on sinusoidal roads (road velocity amplitude "
                 f"{ROAD_VELOCITY:g} m/s), each controller against passive")  # fmt: skip
    return fig


def benchmark_figures(results: BenchmarkResults) -> dict[str, bytes]:
    """``{file name: PNG bytes}``: the plane and, if measured, the frequency responses."""
    figs = {"plane.png": figure_png(_plane(results))}
    if results.frequency:
        figs["frequency_acc.png"] = figure_png(
            _frequency(results, "acc", "RMS x2'' / RMS d [1/s^2]")
        )
        figs["frequency_tyre.png"] = figure_png(
            _frequency(results, "tyre", "tyre load / static, per m of road [1/m]")
        )
    return figs


def benchmark_html(results: BenchmarkResults, md: str, figs: dict[str, bytes]) -> str:
    """A self-contained page (figures embedded): the configuration, the tables, the figures."""
    images = "".join(
        f"<figure><img alt='{name}' src='data:image/png;base64,{base64.b64encode(png).decode()}'>"
        f"<figcaption>{name}</figcaption></figure>"
        for name, png in figs.items()
    )
    cfg = html.escape(str(results.config.to_dict()))
    fails = "".join(f"<li>{html.escape(c)} on {html.escape(r)}: {html.escape('; '.join(v))}</li>"
                    for c, by in results.failures.items() for r, v in by.items())  # fmt: skip
    fails = f"<h2>Failed runs</h2><ul>{fails}</ul>" if fails else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>semiactive: benchmark</title>
<style>
body {{ font-family: sans-serif; max-width: 1200px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }}
td, th {{ border: 1px solid #bbb; padding: 3px 6px; text-align: right; }}
td:nth-child(2), th:nth-child(2) {{ text-align: left; }}
img {{ max-width: 100%; }} figure {{ margin: 1em 0; }}
</style></head><body>
<h1>Semi-active control laws against the optimal bound</h1>
<p>Configuration: {cfg}. Quarter car and identified MR damper (the defaults); ISO 2631-1
a_w and VDV of the body acceleration, RMS dynamic tyre load over the static load, suspension
deflection, coil power v^2/R ({DEFAULT_RESISTANCE:g} ohm). {results.seconds:.0f} s.</p>
{fails}
{markdown_html(md)}
<h2>Figures</h2>
{images}
</body></html>
"""
