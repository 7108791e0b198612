"""The engine reproduces the pinned trajectories of the engine before its redesign, and the
H-infinity synthesis reproduces the frozen design within its own tolerance.

``tests/data/engine_v1_regression.npz`` holds, for four controllers on the paper road (seed 0,
dt = 1e-4 s, default car and identified damper), every 100th sample of every signal and J1-J6
of every stage, computed by the engine of commit 776516c, and the parameters each controller's
kernel read (the H-infinity matrices among them; see ``tests/data/README.md``). The engine's pin
runs those frozen parameters, so no synthesis is in it: its 1e-9 holds on any machine. The
synthesis, an iterative SLICOT search whose result moves with library versions, is checked on
its own against the frozen design, with a tolerance derived from its ``gamma_tol``.
"""

import inspect
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from semiactive import QuarterCar, simulate
from semiactive.control.adaptive import AdaptiveController
from semiactive.control.controllers import (
    ConstantVoltage,
    Controller,
    ForceTrackingController,
    Passive,
)
from semiactive.control.hinf import design_quarter_car_hinf
from semiactive.control.robust import hinf_fixed_gamma, hinf_synthesis
from semiactive.models.dampers import default_damper
from semiactive.models.roads import PaperRoad

PINNED = np.load(Path(__file__).parent / "data" / "engine_v1_regression.npz")
SIGNALS = ("d", "x1", "x2", "x1_dot", "x2_dot", "x2_ddot", "z", "f", "v")
RTOL = 1e-9
DT = 1e-4


@dataclass(frozen=True, eq=False)
class Frozen(Controller):
    """A controller's kernel run with the parameters and initial state frozen in the file."""

    kernel: object
    p: np.ndarray
    s0: np.ndarray
    record_names: tuple = ()
    record_units: tuple = ()
    name: str = "frozen"

    def params(self):
        return self.p

    def initial_state(self):
        return self.s0.copy()


def _frozen(name):
    kind = {"passive": Passive, "constant": ConstantVoltage, "hinf": ForceTrackingController,
            "adaptive-composite": AdaptiveController}[name]  # fmt: skip
    return Frozen(kind.kernel, PINNED[f"{name}/params"], PINNED[f"{name}/initial_state"],
                  tuple(kind.record_names), tuple(kind.record_units))  # fmt: skip


def test_the_frozen_parameters_are_the_controllers_packing():
    """The frozen vectors are what the controllers pack from the frozen matrices and values
    (so the pin runs the kernels as the controllers drive them)."""
    hinf = ForceTrackingController(*(PINNED[f"hinf/{m}"] for m in ("Ad", "Bd", "Cd", "Dd")),
                                   default_damper())  # fmt: skip
    np.testing.assert_array_equal(hinf.params(), PINNED["hinf/params"])
    np.testing.assert_array_equal(hinf.initial_state(), PINNED["hinf/initial_state"])
    np.testing.assert_array_equal(ConstantVoltage(2.5).params(), PINNED["constant/params"])
    assert PINNED["passive/params"].size == 0


@pytest.mark.parametrize("name", ["passive", "constant", "hinf", "adaptive-composite"])
def test_pinned_trajectories_and_indices(name):
    res = simulate(PaperRoad(seed=0), _frozen(name), duration=22.0, dt=DT)
    np.testing.assert_array_equal(res.t[::100], PINNED[f"{name}/t"])
    for sig in SIGNALS:
        ref = PINNED[f"{name}/{sig}"]
        err = np.max(np.abs(res.signals[sig][::100] - ref)) / max(np.max(np.abs(ref)), 1e-300)
        assert err <= RTOL, (name, sig, err)
    for stage in PaperRoad(seed=0).stages():
        ref = PINNED[f"{name}/J/{stage}"]  # J1..J6 in order
        got = np.array([res.indices[stage][j] for j in sorted(res.indices[stage])])
        np.testing.assert_allclose(got, ref, rtol=RTOL, atol=1e-300, err_msg=f"{name} {stage}")


def _response(Ad, Bd, Cd, Dd, w):
    """Frequency response ``Cd (z I - Ad)^-1 Bd + Dd`` at ``z = exp(j w dt)``, plain NumPy:
    shape (len(w), 5)."""
    n = Ad.shape[0]
    z = np.exp(1j * w * DT)
    return np.array([Cd.reshape(1, n) @ np.linalg.solve(zk * np.eye(n) - Ad, Bd)
                     + Dd.reshape(1, 5) for zk in z])[:, 0, :]  # fmt: skip


def test_hinf_synthesis_reproduces_the_frozen_design_within_its_gamma_tolerance():
    """The synthesis with this machine's libraries against the frozen design.

    ``hinf_synthesis`` finds gamma_opt only to its relative ``gamma_tol`` (bisection), so its
    gamma_opt may differ from the frozen one by up to that; and the controller, the central one
    at ``1.5 gamma_opt``, by as much as a gamma_opt off by ``gamma_tol`` moves it: the tolerance
    of its frequency response is the larger deviation of the central controllers at the frozen
    gamma times ``1 +- gamma_tol`` from the frozen one."""
    gamma_tol = inspect.signature(hinf_synthesis).parameters["gamma_tol"].default
    frozen = {m: PINNED[f"hinf/{m}"] for m in ("Ad", "Bd", "Cd", "Dd")}
    g_opt = float(PINNED["hinf/gamma_opt"])
    design = design_quarter_car_hinf(QuarterCar())
    assert abs(design.optimal.gamma - g_opt) <= gamma_tol * g_opt
    assert design.backoff == 1.5

    w = 2 * np.pi * np.geomspace(0.1, 200.0, 60)
    ref = _response(*frozen.values(), w)
    scale = np.max(np.abs(ref), axis=0)  # per measurement channel

    def deviation(Ad, Bd, Cd, Dd):
        return float(np.max(np.abs(_response(Ad, Bd, Cd, Dd, w) - ref) / scale))

    spread = 0.0
    for sign in (-1.0, 1.0):
        res = hinf_fixed_gamma(design.plant, 5, 1, 1.5 * g_opt * (1.0 + sign * gamma_tol))
        moved = type(design)(res.controller, res.gamma, res, design.weights, design.plant,
                             design.optimal, design.backoff)  # fmt: skip
        spread = max(spread, deviation(*moved.discretize(DT)))
    assert 0.0 < spread < 0.05  # the tolerance means something: a small, non-zero spread
    assert deviation(*design.discretize(DT)) <= spread
    # the verified norm of the design moves with gamma_opt no more than gamma itself
    assert abs(design.gamma - float(PINNED["hinf/gamma"])) <= 1.5 * gamma_tol * g_opt
