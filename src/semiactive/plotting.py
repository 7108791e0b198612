"""Figures (matplotlib figures rendered by the Agg backend; pyplot is not imported, so this
module starts faster and never opens a window).

Lines with more than :data:`MAX_LINE_POINTS` samples are drawn as their min/max envelope over
that many buckets (:func:`envelope`): what the pixels of a 1000-pixel-wide panel show anyway,
at a fraction of the rendering time of a long run's million samples.
"""

from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

MAX_LINE_POINTS = 4000
"""Samples above which a time series is drawn as its min/max envelope."""

__all__ = [
    "MAX_LINE_POINTS",
    "envelope",
    "plot_signals",
    "plot_compare",
    "plot_small_multiples",
    "plot_identification",
    "plot_loops_by_current",
    "figure_png",
    "new_figure",
    "signals_png",
    "save_figure",
]


def figure_png(fig) -> bytes:
    """Render a figure to PNG bytes and close it (so outputs can be written all at the end)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    if "matplotlib.pyplot" in sys.modules:  # a figure made through pyplot: release it
        sys.modules["matplotlib.pyplot"].close(fig)
    return buf.getvalue()


def envelope(t: np.ndarray, y: np.ndarray, max_points: int = MAX_LINE_POINTS):
    """``(t, y)`` thinned for drawing: unchanged up to ``max_points`` samples, else the
    minimum and the maximum of ``y`` over ``max_points // 2`` consecutive buckets, both drawn at
    the bucket's first time (so every peak of the series is in the picture)."""
    t, y = np.asarray(t), np.asarray(y)
    if t.size <= max_points:
        return t, y
    starts = np.linspace(0, t.size, max_points // 2, endpoint=False).astype(np.int64)
    lo, hi = np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts)
    return np.repeat(t[starts], 2), np.column_stack([lo, hi]).ravel()


def new_figure(rows: int, cols: int, figsize, **kw):
    """A figure (no pyplot) and its ``rows x cols`` axes (``Figure.subplots`` keywords)."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(rows, cols, **kw)


def save_figure(fig, path: str | Path) -> None:
    """Save a figure as PNG atomically (temporary name, then rename) and close it."""
    from .io import write_bytes_atomic

    write_bytes_atomic(path, figure_png(fig))


def signals_png(vehicle, t, signals: dict, title: str = "") -> bytes:
    """PNG bytes of :func:`plot_signals` from the parts of a result (what the command line
    sends to its plotting process)."""
    from types import SimpleNamespace

    return figure_png(plot_signals(SimpleNamespace(vehicle=vehicle, t=t, signals=signals), title))


def plot_signals(result, title: str = ""):
    """One simulation of any vehicle: road inputs, wheel and body heave, damper strokes, body
    acceleration, damper forces and voltages (one line per damper). Returns the figure."""
    veh = result.vehicle
    t = result.t
    sig = result.signals
    _, _, _, H, _ = veh.matrices()
    q = np.vstack([sig[c] for c in veh.coordinates])
    strokes = H.T @ q
    body = veh.coordinates[veh.body_coordinates[0]]
    dampers = [(j, veh.damper_names[j] or "damper") for j in range(veh.n_dampers)]
    fig, ax = new_figure(5, 1, (9, 10), sharex=True)

    def line(a, x, *args, **kw):
        a.plot(*envelope(t, x), *args, **kw)

    for ri in veh.road_inputs():
        line(ax[0], 1e3 * sig[ri.name], lw=0.8, color="0.6", label=f"road {ri.name}")
    for i in veh.wheel_coordinates:
        line(ax[0], 1e3 * sig[veh.coordinates[i]], lw=0.8, label=f"wheel {veh.coordinates[i]}")
    line(ax[0], 1e3 * sig[body], lw=1.0, color="k", label=f"body {body}")
    ax[0].set_ylabel("displacement [mm]")
    ax[0].legend(loc="upper right", fontsize=7, ncol=2)
    for j, name in dampers:
        line(ax[1], 1e3 * strokes[j], lw=0.8, label=name)
        line(ax[3], sig[veh.damper_signal("f", j)], lw=0.6, label=name)
        line(ax[4], sig[veh.damper_signal("v", j)], lw=0.8, label=name)
    ax[1].set_ylabel("damper stroke [mm]")
    line(ax[2], sig[f"{body}_ddot"], lw=0.6, color="k")
    ax[2].set_ylabel(f"body {body} accel. [m/s$^2$]")
    ax[3].set_ylabel("damper force [N]")
    ax[4].set_ylabel("voltage [V]")
    ax[4].set_xlabel("time [s]")
    if len(dampers) > 1:
        for a in (ax[1], ax[3], ax[4]):
            a.legend(loc="upper right", fontsize=7, ncol=len(dampers))
    for a in ax:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(
        left=0.09, right=0.98, bottom=0.05, top=0.95 if title else 0.98, hspace=0.12
    )  # fixed margins: tight_layout would draw it all twice
    return fig


def plot_compare(results: dict, signal: str, ylabel: str, windows, scale: float = 1.0, title=""):
    """Compare one signal of several controllers, one panel per time window.

    Parameters
    ----------
    results : dict[str, SimulationResult]
    signal : str
        Attribute name, e.g. ``"x2"``.
    windows : list of (label, t0, t1)
    """
    fig, ax = new_figure(len(windows), 1, (9, 3.2 * len(windows)), squeeze=False)
    for a, (label, t0, t1) in zip(ax[:, 0], windows, strict=True):
        for name, res in results.items():
            m = (res.t >= t0) & (res.t <= t1)
            a.plot(res.t[m], scale * getattr(res, signal)[m], lw=0.8, label=name)
        a.set_title(label, fontsize=10)
        a.set_ylabel(ylabel)
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    ax[-1, 0].set_xlabel("time [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_small_multiples(results: dict, signal: str, ylabel: str, windows, reference=None,
                         scale: float = 1.0, title: str = ""):  # fmt: skip
    """One signal of several controllers, one row per controller and one column per time
    window (small multiples, shared axes), so no trace hides another.

    Parameters
    ----------
    results : dict[str, SimulationResult]
    signal : str
        Attribute name, e.g. ``"v"``.
    ylabel : str
        With its unit, e.g. ``"voltage [V]"``.
    windows : list of (label, t0, t1)
    reference : str, optional
        A controller of ``results`` drawn in light grey behind every other row, for comparison.
    """
    names = list(results)
    nrow, ncol = len(names), len(windows)
    fig, ax = new_figure(nrow, ncol, (4.6 * ncol + 1.2, 1.25 * nrow + 1.1), squeeze=False,
                      sharex="col", sharey=True)  # fmt: skip
    for row, name in enumerate(names):
        for col, (label, t0, t1) in enumerate(windows):
            a = ax[row, col]
            if reference in results and name != reference:
                ref = results[reference]
                m = (ref.t >= t0) & (ref.t <= t1)
                a.plot(*envelope(ref.t[m], scale * getattr(ref, signal)[m]), lw=0.7,
                       color="0.7")  # fmt: skip
            res = results[name]
            m = (res.t >= t0) & (res.t <= t1)
            a.plot(*envelope(res.t[m], scale * getattr(res, signal)[m]), lw=0.7,
                   color=f"C{row % 10}")  # fmt: skip
            a.grid(alpha=0.3)
            a.tick_params(labelsize=7)
            if row == 0:
                a.set_title(label, fontsize=9, loc="left")
        ax[row, 0].set_ylabel(name, fontsize=8, rotation=0, ha="right", va="center")
    for col in range(ncol):
        ax[-1, col].set_xlabel("time [s]", fontsize=8)
    head = f"{title}: {ylabel}" if title else ylabel
    if reference in results:
        head += f"  (grey: {reference})"
    height = 1.25 * nrow + 1.1
    fig.suptitle(head, fontsize=10, y=1 - 0.12 / height)
    fig.subplots_adjust(left=0.17, right=0.98, bottom=0.6 / height, top=1 - 0.75 / height,
                        hspace=0.15, wspace=0.06)  # fmt: skip
    return fig


def plot_identification(test, model_force, title: str = ""):
    """Fig 3 style for one rig test: force over time, force-displacement and force-velocity
    loops, measured against model."""
    fig = Figure(figsize=(11, 6.5))
    gs = fig.add_gridspec(2, 2)
    a0 = fig.add_subplot(gs[0, :])
    a0.plot(test.t, test.force, lw=0.8, color="0.3", label="measured")
    a0.plot(test.t, model_force, lw=0.8, color="C3", label="model")
    a0.set_xlabel("time [s]")
    a0.set_ylabel("force [N]")
    a0.legend(fontsize=8, loc="upper right")
    a1 = fig.add_subplot(gs[1, 0])
    a2 = fig.add_subplot(gs[1, 1], sharey=a1)
    for ax, sig, lab in ((a1, 1e3 * test.x, "displacement [mm]"),
                         (a2, 1e3 * test.x_dot, "velocity [mm/s]")):  # fmt: skip
        ax.plot(sig, test.force, lw=0.6, color="0.3")
        ax.plot(sig, model_force, lw=0.6, color="C3")
        ax.set_xlabel(lab)
        ax.set_ylabel("force [N]")
    for ax in (a0, a1, a2):
        ax.grid(alpha=0.3)
    fig.suptitle(title or test.name)
    fig.tight_layout()
    return fig


def plot_loops_by_current(tests, forces, title: str = ""):
    """Force-displacement and force-velocity loops, one row per coil current (or voltage);
    measured in grey, model in colour."""
    groups: dict = {}
    for test, f in zip(tests, forces, strict=True):
        key = test.current if test.current is not None else float(test.voltage.mean())
        groups.setdefault(key, []).append((test, f))
    keys = sorted(groups)
    fig, ax = new_figure(len(keys), 2, (10, 2.6 * len(keys)), squeeze=False)
    for row, key in enumerate(keys):
        for i, (test, f) in enumerate(groups[key]):
            for col, sig in enumerate((1e3 * test.x, 1e3 * test.x_dot)):
                ax[row, col].plot(sig, test.force, lw=0.5, color="0.6")
                ax[row, col].plot(sig, f, lw=0.7, color=f"C{i}", label=test.name)
        unit = "A" if groups[key][0][0].current is not None else "V"
        ax[row, 0].set_ylabel(f"{key:g} {unit}\nforce [N]")
        ax[row, 1].legend(fontsize=6, loc="lower right")
    ax[-1, 0].set_xlabel("displacement [mm]")
    ax[-1, 1].set_xlabel("velocity [mm/s]")
    for a in ax.ravel():
        a.grid(alpha=0.3)
    fig.suptitle(title or "measured (grey) and model (colour) loops by current")
    fig.tight_layout()
    return fig
