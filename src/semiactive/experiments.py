"""Experiments: thin compositions of car, damper, road, controllers, engine and metrics."""

from __future__ import annotations

from .engine import SimulationResult
from .metrics import indices

__all__ = ["stage_indices", "rig_experiment"]


def stage_indices(result: SimulationResult, stages: dict[str, tuple[float, float]]) -> dict:
    """J1-J6 of ``result`` in each named window ``{stage: (t0, t1)}``."""
    return {name: indices(result, t0, t1) for name, (t0, t1) in stages.items()}


def rig_experiment(
    *,
    seed: int = 0,
    duration: float = 30.0,
    dt: float = 1e-3,
    noise: float = 0.0,
    damper=None,
    oversample: int = 10,
):
    """The paper's rig experiment (section 2.1, Fig 3), simulated.

    A random displacement (30 random-phase sines, 0.2-4 Hz, 5 mm RMS) plus a 20 mm, 0.5 s
    (1 - cos) bump at mid-run drives the damper while the voltage fluctuates (a new level,
    uniform in ``[0, v_max]``, every second). The force is computed ``oversample`` times finer
    than it is sampled (so an identification at ``dt`` does not share the generator's time
    grid) and Gaussian noise of standard deviation ``noise * RMS(F)`` is added.

    Parameters
    ----------
    seed : int
        Seed of the displacement, voltage and noise.
    duration, dt : float
        Length [s] and sample time [s] of the recorded test.
    noise : float
        Force noise as a fraction of the force's RMS (0.02 = 2 %).
    damper : ModifiedLuGre, optional
        The "true" damper; default :func:`~semiactive.dampers.default_damper`.

    Returns
    -------
    test : RigTest
    damper : ModifiedLuGre
        The true damper.
    """
    import numpy as np

    from .dampers import default_damper
    from .errors import check_nonnegative, check_positive
    from .rigdata import RigTest

    damper = default_damper() if damper is None else damper
    duration, dt = check_positive("duration", duration), check_positive("dt", dt)
    noise = check_nonnegative("noise", noise)
    rng = np.random.default_rng(seed)
    nf = int(round(duration / dt)) * oversample + 1
    tf = np.arange(nf) * (dt / oversample)
    freqs = rng.uniform(0.2, 4.0, 30)
    phases = rng.uniform(0, 2 * np.pi, 30)
    amps = 1.0 / freqs  # falling spectrum, like a road
    arg = 2 * np.pi * freqs[:, None] * tf[None, :] + phases[:, None]
    x = amps @ np.sin(arg)
    xd = (amps * 2 * np.pi * freqs) @ np.cos(arg)
    k = 0.005 / np.std(x)
    x, xd = k * x, k * xd
    tb, wb = duration / 2, 0.5
    in_bump = (tf > tb) & (tf <= tb + wb)
    x[in_bump] += 0.01 * (1 - np.cos(2 * np.pi * (tf[in_bump] - tb) / wb))
    xd[in_bump] += 0.01 * 2 * np.pi / wb * np.sin(2 * np.pi * (tf[in_bump] - tb) / wb)
    levels = rng.uniform(0.0, damper.v_max, int(np.ceil(duration)) + 1)
    v = levels[np.minimum((tf // 1.0).astype(int), levels.size - 1)]
    f, _ = damper.response(xd, v, dt / oversample)
    sl = slice(None, None, oversample)
    f = f[sl] + noise * np.sqrt(np.mean(f[sl] ** 2)) * rng.standard_normal(f[sl].size)
    t = np.arange(f.size) * dt
    return RigTest("rig-experiment", t, x[sl], xd[sl], f, v[sl]), damper
