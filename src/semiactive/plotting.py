"""Figures (matplotlib, non-interactive Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_signals", "plot_compare", "save_figure"]


def save_figure(fig, path: str | Path) -> None:
    """Save a PNG atomically (temporary name, then rename) and close the figure."""
    from .io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def plot_signals(result, title: str = ""):
    """One simulation: road and displacements, suspension stroke, body acceleration, force,
    voltage. Returns the figure."""
    t = result.t
    fig, ax = plt.subplots(5, 1, figsize=(9, 10), sharex=True)
    ax[0].plot(t, 1e3 * result.d, label="road d", lw=0.8, color="0.5")
    ax[0].plot(t, 1e3 * result.x1, label="wheel x1", lw=0.8)
    ax[0].plot(t, 1e3 * result.x2, label="body x2", lw=1.0)
    ax[0].set_ylabel("displacement [mm]")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, 1e3 * (result.x2 - result.x1), lw=0.8)
    ax[1].set_ylabel("stroke x2-x1 [mm]")
    ax[2].plot(t, result.x2_ddot, lw=0.6)
    ax[2].set_ylabel("body accel. [m/s$^2$]")
    ax[3].plot(t, result.f, lw=0.6)
    ax[3].set_ylabel("damper force [N]")
    ax[4].plot(t, result.v, lw=0.8)
    ax[4].set_ylabel("voltage [V]")
    ax[4].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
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
    fig, ax = plt.subplots(len(windows), 1, figsize=(9, 3.2 * len(windows)), squeeze=False)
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
