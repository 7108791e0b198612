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
    from semiactive.io.files import write_bytes_atomic

    write_bytes_atomic(path, figure_png(fig))


def signals_png(vehicle, t, signals: dict, title: str = "",
                seat: tuple[float, float] | None = None) -> bytes:  # fmt: skip
    """PNG bytes of :func:`plot_signals` from the parts of a result (what the command line
    sends to its plotting process)."""
    from types import SimpleNamespace

    result = SimpleNamespace(vehicle=vehicle, t=t, signals=signals)
    return figure_png(plot_signals(result, title, seat=seat))


def _merge_identical(series: list[tuple[str, np.ndarray]]) -> list[tuple[list[str], np.ndarray]]:
    """``(label, values)`` pairs with every series equal to an earlier one (to 1e-6 of the
    largest magnitude of them all: far below a pixel) merged into it: ``(labels, values)``,
    so a line drawn exactly behind another is still named in the legend."""
    tol = 1e-6 * max((float(np.max(np.abs(y))) for _, y in series if y.size), default=0.0)
    groups: list[tuple[list[str], np.ndarray]] = []
    for label, y in series:
        for labels, first in groups:
            if first.shape == y.shape and np.allclose(first, y, rtol=0.0, atol=tol):
                labels.append(label)
                break
        else:
            groups.append(([label], y))
    return groups


def _light(color: str, amount: float = 0.5) -> tuple[float, float, float]:
    """``color`` mixed with ``amount`` of white."""
    from matplotlib.colors import to_rgb

    r, g, b = (amount + (1.0 - amount) * c for c in to_rgb(color))
    return r, g, b


def _legend_outside(a, **kw) -> None:
    """The legend to the right of the panel, off the data."""
    a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0, **kw)


def plot_signals(result, title: str = "", seat: tuple[float, float] | None = None):
    """One simulation of any vehicle: road inputs, wheels and body heave; on a half or full car
    the body's pitch and roll; the vertical acceleration at the seat point ``seat`` = ``(x,
    y)`` [m] ahead of and left of the centre of gravity (default: the centre of gravity; the
    quarter car's body); the damper strokes, forces and voltages, one line per corner. Legends
    sit to the right of the panels. Returns the figure.

    Each wheel and its damper have one colour in every panel (with several wheels, the road
    input under a wheel has its colour, lighter; with one, grey); series equal to another are
    drawn once and named together (``fl = fr``)."""
    veh = result.vehicle
    t = result.t
    sig = result.signals
    _, _, _, H, _ = veh.matrices()
    q = np.vstack([sig[c] for c in veh.coordinates])
    strokes = H.T @ q
    body = veh.coordinates[veh.body_coordinates[0]]
    angles = [veh.coordinates[b] for b in veh.body_coordinates[1:]]
    names = [veh.damper_names[j] or "damper" for j in range(veh.n_dampers)]
    rows = 6 if angles else 5
    fig, ax = new_figure(rows, 1, (10, 11.5 if angles else 10), sharex=True)
    panel = dict(zip(["wheels", *(["angles"] if angles else []), "accel", "stroke", "force",
                      "voltage"], ax, strict=True))  # fmt: skip

    def lines(a, series, colors, prefix="", **kw):
        """Draw ``series`` (label, values), identical ones once; ``colors`` by label."""
        for labels, y in _merge_identical(series):
            a.plot(*envelope(t, y), color=colors[labels[0]], label=prefix + " = ".join(labels),
                   **kw)  # fmt: skip

    wheels = [veh.coordinates[i] for i in veh.wheel_coordinates]
    wheel_color = {w: f"C{k % 10}" for k, w in enumerate(wheels)}
    roads = veh.road_inputs()
    road_color = {}
    for k, ri in enumerate(roads):  # one wheel: grey; else its first wheel's colour, lighter
        on = [w for w, i in zip(wheels, veh.wheel_inputs, strict=True) if i == k]
        road_color[ri.name] = _light(wheel_color[on[0]]) if on and len(wheels) > 1 else "0.6"
    a = panel["wheels"]
    lines(a, [(ri.name, 1e3 * sig[ri.name]) for ri in roads], road_color, "road ", lw=0.8)
    lines(a, [(w, 1e3 * sig[w]) for w in wheels], wheel_color, "wheel ", lw=0.8)
    lines(a, [(body, 1e3 * sig[body])], {body: "k"}, "body ", lw=1.0)
    a.set_ylabel("displacement [mm]")
    _legend_outside(a, ncol=2 if len(wheels) > 2 else 1, columnspacing=0.8, handlelength=1.2)
    if angles:
        a = panel["angles"]
        for k, name in enumerate(angles):
            a.plot(*envelope(t, 1e3 * sig[name]), lw=0.8, color=("k", "0.5")[k % 2], label=name)
        a.set_ylabel("body angle [mrad]")
        _legend_outside(a)
    a = panel["accel"]
    x, y = (0.0, 0.0) if seat is None else seat
    row = veh.body_point(x, y)
    acc = sum(row[b] * sig[f"{veh.coordinates[b]}_ddot"] for b in veh.body_coordinates)
    where = (f"seat at\nx = {x:+.2f} m" + (f"\ny = {y:+.2f} m" if "roll" in angles else "")
             if angles else f"body {body}")  # fmt: skip
    a.plot(*envelope(t, acc), lw=0.6, color="k", label=where)
    a.set_ylabel("vertical accel. [m/s$^2$]")
    _legend_outside(a)
    damper_color = {n: f"C{j % 10}" for j, n in enumerate(names)}
    lines(panel["stroke"], [(n, 1e3 * strokes[j]) for j, n in enumerate(names)], damper_color,
          lw=0.8)  # fmt: skip
    lines(panel["force"], [(n, sig[veh.damper_signal("f", j)]) for j, n in enumerate(names)],
          damper_color, lw=0.6)  # fmt: skip
    lines(panel["voltage"], [(n, sig[veh.damper_signal("v", j)]) for j, n in enumerate(names)],
          damper_color, lw=0.8)  # fmt: skip
    panel["stroke"].set_ylabel("damper stroke [mm]")
    panel["force"].set_ylabel("damper force [N]")
    panel["voltage"].set_ylabel("voltage [V]")
    panel["voltage"].set_xlabel("time [s]")
    if len(names) > 1:
        for key in ("stroke", "force", "voltage"):
            _legend_outside(panel[key])
    for a in ax:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.subplots_adjust(
        left=0.08, right=0.78, bottom=0.05, top=0.95 if title else 0.98, hspace=0.12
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
                         scale: float = 1.0, title: str = "",
                         axis_label: str | None = None):  # fmt: skip
    """One signal of several controllers, one row per controller (named at its right) and
    one column per time window (small multiples, shared axes), so no trace hides another.
    Every panel has its y axis labelled with the unit.

    Parameters
    ----------
    results : dict[str, SimulationResult]
    signal : str
        Attribute name, e.g. ``"v"``.
    ylabel : str
        With its unit, e.g. ``"voltage v [V]"`` (in the title).
    windows : list of (label, t0, t1)
    reference : str, optional
        A controller of ``results`` drawn in light grey behind every other row, for comparison.
    axis_label : str, optional
        The label of every panel's y axis, with its unit, e.g. ``"v [V]"`` (default
        ``ylabel``).
    """
    names = list(results)
    nrow, ncol = len(names), len(windows)
    # inches: the panels; left of each, its y ticks and label; right of the last, the names
    panel_w, gap, left = 4.4, 0.8, 0.8
    right = 0.25 + 0.075 * max(len(n) for n in names)
    width = left + ncol * panel_w + (ncol - 1) * gap + right
    height = 1.25 * nrow + 1.1
    fig, ax = new_figure(nrow, ncol, (width, height), squeeze=False, sharex="col",
                         sharey=True)  # fmt: skip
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
            a.tick_params(labelsize=7, labelleft=True)  # sharey hides them right of column 1
            a.set_ylabel(axis_label or ylabel, fontsize=7, labelpad=2)
            if row == 0:
                a.set_title(label, fontsize=9, loc="left")
        ax[row, -1].annotate(name, xy=(1.0, 0.5), xycoords="axes fraction", xytext=(6, 0),
                             textcoords="offset points", ha="left", va="center",
                             fontsize=8)  # fmt: skip
    for col in range(ncol):
        ax[-1, col].set_xlabel("time [s]", fontsize=8)
    head = f"{title}: {ylabel}" if title else ylabel
    if reference in results:
        head += f"  (grey: {reference})"
    fig.suptitle(head, fontsize=10, y=1 - 0.12 / height)
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=0.6 / height,
                        top=1 - 0.75 / height, hspace=0.15, wspace=gap / panel_w)  # fmt: skip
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
    fig.suptitle(title or f"{test.name}: measured force (grey) and model (red)")
    fig.tight_layout()
    return fig


def plot_loops_by_current(tests, forces, title: str = ""):
    """Force-displacement and force-velocity loops, one row per coil current (or voltage);
    measured in grey, model in colour."""
    from matplotlib.lines import Line2D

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
        handles, labels = ax[row, 1].get_legend_handles_labels()
        grey = Line2D([], [], lw=0.5, color="0.6")
        ax[row, 1].legend([grey, *handles], ["measured", *labels], fontsize=6,
                          loc="lower right")  # fmt: skip
    ax[-1, 0].set_xlabel("displacement [mm]")
    ax[-1, 1].set_xlabel("velocity [mm/s]")
    for a in ax.ravel():
        a.grid(alpha=0.3)
    fig.suptitle(title or "measured (grey) and model (colour) loops by current")
    fig.tight_layout()
    return fig
