"""The gain maps' figure and report (:mod:`semiactive.studies.gain_map`)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from semiactive.studies.gain_map import MAPS, GainMaps

__all__ = ["gain_map_figure", "gain_map_markdown"]


def gain_map_figure(results: GainMaps) -> Figure:
    """Per map (rows) and road: the bound's gain and the best causal law's gain over passive
    (``1 - J4 / J4_passive``, in %, each cell written), the identified car and damper (both
    scales 1) outlined, one colour scale (0 white) for every panel."""
    cfg = results.config
    keys = list(results.maps)
    names = [m for m in cfg.maps if any(k[0] == m for k in keys)]
    roads = [r for r in cfg.roads if any(k[1] == r for k in keys)]
    cols = 2 * len(roads)
    fig = Figure(figsize=(3.3 * cols + 1.2, 3.2 * len(names) + 1.4), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(names), cols, squeeze=False))
    grids = {k: results.gains(*k) for k in keys}
    vals = np.concatenate([100 * g[w].ravel() for g in grids.values() for w in g])
    vals = vals[np.isfinite(vals)]
    top = max(1.0, float(np.max(np.abs(vals)))) if vals.size else 1.0
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-top, vmax=top)
    mesh = None
    for i, name in enumerate(names):
        xs, ys = cfg.axes(name)
        for j, spec in enumerate(roads):
            for k, which in enumerate(("bound", "causal")):
                ax = axes[i, 2 * j + k]
                g = grids.get((name, spec))
                if g is None:
                    ax.set_axis_off()
                    continue
                z = 100 * g[which].T  # rows: y scales
                mesh = ax.pcolormesh(np.arange(len(xs) + 1), np.arange(len(ys) + 1),
                                     np.ma.masked_invalid(z), cmap="RdBu", norm=norm)  # fmt: skip
                for a in range(len(xs)):
                    for b in range(len(ys)):
                        txt = "n/a" if not math.isfinite(z[b, a]) else f"{z[b, a]:.1f}"
                        dark = math.isfinite(z[b, a]) and abs(z[b, a]) > 0.6 * top
                        ax.text(a + 0.5, b + 0.5, txt, ha="center", va="center", fontsize=7,
                                color="w" if dark else "k")  # fmt: skip
                if 1.0 in xs and 1.0 in ys:
                    a, b = xs.index(1.0), ys.index(1.0)
                    ax.plot([a, a + 1, a + 1, a, a], [b, b, b + 1, b + 1, b], "k-", lw=2.0)
                ax.set_xticks(np.arange(len(xs)) + 0.5, [f"{x:g}" for x in xs])
                ax.set_yticks(np.arange(len(ys)) + 0.5, [f"{y:g}" for y in ys])
                ax.set_xlabel(f"x {MAPS[name][0][0]}", fontsize=8)
                ax.set_ylabel(f"x {MAPS[name][1][0]}", fontsize=8)
                who = "the bound" if which == "bound" else "best causal law"
                ax.set_title(f"{spec}: {who}", fontsize=9)
    if mesh is not None:
        fig.colorbar(mesh, ax=axes, shrink=0.6,
                     label="comfort gain over passive, 1 - J4 / J4_passive [%]")  # fmt: skip
    fig.legend([Line2D([], [], color="k", lw=2.0)],
               ["the identified car and damper (both scales 1)"], loc="outside lower center",
               fontsize=8, frameon=False)  # fmt: skip
    fig.suptitle(f"J4 = rms x2'' gain over passive: the bound (knows the road) and the best\n"
                 f"of {len(cfg.controllers)} causal laws, per cell of scale factors on the "
                 f"identified damper\nand car ({cfg.duration:g} s; ISO roads seed {cfg.seed}; "
                 "n/a: a run or the bound's check failed)", fontsize=9)  # fmt: skip
    return fig


def gain_map_markdown(results: GainMaps) -> str:
    """The report: per map and road, the gains in % per cell, the best law of each cell, and
    the cells where the bound gains most."""
    cfg = results.config
    out = ["# When semi-active control pays", "",
           f"J4 = rms x2'' over {cfg.duration:g} s; gains `1 - J4 / J4_passive` in %; causal "
           f"laws {', '.join(cfg.controllers)} (designed for the identified car and damper, "
           f"run as sweeps); the bound from 0 V and v_max / 2, replayed and checked. Wall time "
           f"{results.seconds:.0f} s, the bound's solves {results.bound_seconds:.0f} s.",
           ""]  # fmt: skip
    for (name, spec), m in results.maps.items():
        xs, ys = cfg.axes(name)
        g = results.gains(name, spec)
        out += [f"## {name} on {spec}", "",
                f"Rows: x {MAPS[name][0][0]}; columns: x {MAPS[name][1][0]}. Each cell: the "
                "bound's gain / the best causal law's gain [%] (that law).", "",
                "| | " + " | ".join(f"{y:g}" for y in ys) + " |",
                "|---" * (len(ys) + 1) + "|"]  # fmt: skip
        for a, x in enumerate(xs):
            row = []
            for b in range(len(ys)):
                i = a * len(ys) + b
                bg, cg = 100 * g["bound"][a, b], 100 * g["causal"][a, b]
                bs = "n/a" if not math.isfinite(bg) else f"{bg:.1f}"
                cs = "n/a" if not math.isfinite(cg) else f"{cg:.1f}"
                row.append(f"{bs} / {cs} ({m['best_law'][i]})")
            out.append(f"| **{x:g}** | " + " | ".join(row) + " |")
        out.append("")
        if m["failures"]:
            out += ["Failures:", ""] + [f"- {f}" for f in m["failures"]] + [""]
    return "\n".join(out) + "\n"
