"""The bound optimal-preview (CasADi, IPOPT): its three checks on a road it was not developed on,
the replay controller on a hand-checked sequence, and its bad input."""

import json
import math
import signal
import time

import numpy as np
import pytest

from semiactive import InputError, simulate
from semiactive.control.optimal import VoltageSchedule, bound_cost, optimal_preview, wk_state_space
from semiactive.control.registry import CONTROLLERS, make_controller
from semiactive.models.roads import make_road

from ctrl_c import Command

# the module fixture runs once: the tests that use it on one xdist worker
ONE_WORKER = pytest.mark.xdist_group("optimal")

pytest.importorskip("casadi")

ROAD, SEED, T = "iso-C", 7, 0.6  # a seed not used while the bound was developed (3)


@pytest.fixture(scope="module")
def bound():
    return optimal_preview(make_road(ROAD, seed=SEED), T)


def test_schedule_replays_by_hand():
    sched = VoltageSchedule((1.0, 2.0, 3.0), interval=2e-4)
    v, rec = np.zeros(1), np.zeros(1)
    got = []
    for k in range(8):  # dt = 1e-4: two steps per value, the last one held after the end
        sched.kernel(k, k * 1e-4, 1e-4, np.zeros(9), sched.params(), np.zeros(0), v, rec)
        got.append(v[0])
    assert got == [1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 3.0, 3.0]
    with pytest.raises(InputError, match="voltages >= 0"):
        VoltageSchedule((1.0, -0.5), 1e-3)


def test_wk_state_space_is_the_analog_weighting():
    from semiactive.analysis.metrics import iso2631_wk

    A, B, C, D = wk_state_space()
    f = np.array([0.5, 1.0, 5.0, 12.5, 40.0])
    h = [(C @ np.linalg.solve(2j * np.pi * fi * np.eye(8) - A, B) + D)[0, 0] for fi in f]
    np.testing.assert_allclose(h, iso2631_wk(f), rtol=1e-9)


@pytest.mark.slow
@ONE_WORKER
def test_bound_below_every_causal_controller(bound):
    road = make_road(ROAD, seed=SEED)
    names = ["passive", *CONTROLLERS.names(tag="benchmark"), "hinf"]
    costs = {n: bound_cost(simulate(road, make_controller(n), duration=T)) for n in names}
    for v in (1.0, 2.5, 5.0):
        costs[f"{v} V"] = bound_cost(simulate(road, make_controller("constant", voltage=v),
                                              duration=T))  # fmt: skip
    best = min(costs, key=costs.get)
    assert bound.cost < costs[best], (bound.cost, best, costs[best])
    assert np.all((bound.v >= 0) & (bound.v <= 5.0))


@pytest.mark.slow
@ONE_WORKER
def test_bound_replayed_in_the_engine_reproduces_its_cost(bound):
    res = simulate(make_road(ROAD, seed=SEED), bound.controller(), duration=T)
    assert bound_cost(res) == pytest.approx(bound.cost, rel=0.02)
    # the voltage of interval i at every one of its 20 steps: the first and the last
    v = res.signals["v"][:-1]  # (the last sample starts no step)
    n = v.size // 20
    np.testing.assert_array_equal(v[::20][:n], bound.v[:n])
    np.testing.assert_array_equal(v[19::20][:n], bound.v[:n])


@pytest.mark.slow
@ONE_WORKER
def test_refining_the_discretization_changes_the_cost_by_under_1_percent(bound):
    fine = optimal_preview(make_road(ROAD, seed=SEED), T, interval=1e-3, substeps=2)
    assert fine.cost == pytest.approx(bound.cost, rel=0.01)
    assert fine.cost <= bound.cost * (1 + 1e-3)  # more freedom can only help (to tolerance)


@pytest.mark.slow
@ONE_WORKER
def test_weighted_variant_trades_comfort_for_road_holding(bound):
    """The comfort / road-holding weighted variant (rho > 0): its own cost is reproduced by the
    replay, its tyre load is lower than the comfort bound's and its a_w not lower."""
    road = make_road(ROAD, seed=SEED)
    mixed = optimal_preview(road, T, rho=2.0)
    res_c = simulate(road, bound.controller(), duration=T)
    res_m = simulate(road, mixed.controller(), duration=T)
    assert bound_cost(res_m, rho=2.0) == pytest.approx(mixed.cost, rel=0.02)

    def tyre(res):
        car = res.vehicle
        return math.sqrt(np.mean((car.k1 * (res.x1 - res.d)) ** 2))

    assert tyre(res_m) < tyre(res_c)
    assert bound_cost(res_m) >= bound_cost(res_c) * (1 - 1e-3)


@pytest.mark.slow
def test_literal_objective_integral_of_body_acceleration_squared():
    """wk=False minimises the integral of x2''^2 itself (J4^2): below every causal law's J4."""
    road = make_road(ROAD, seed=SEED)
    b = optimal_preview(road, 0.3, wk=False)
    res = simulate(road, b.controller(), duration=0.3)
    assert bound_cost(res, wk=False) == pytest.approx(b.cost, rel=0.02)
    for name in ("passive", "skyhook", "add", "lqr-clipped"):
        other = simulate(road, make_controller(name), duration=0.3)
        assert b.cost < bound_cost(other, wk=False), name


def test_bad_input():
    road = make_road("bump")
    with pytest.raises(InputError, match="duration"):
        optimal_preview(road, -1.0)
    with pytest.raises(InputError, match="substeps"):
        optimal_preview(road, 1.0, substeps=0)
    with pytest.raises(InputError, match="offline bound"):
        make_controller("optimal-preview")


def test_simulation_error_survives_a_worker_process():
    """A worker's failure reaches its parent whole (outcome, message, time), not as a
    TypeError of the unpickling."""
    import pickle

    from semiactive.core.errors import Outcome, SimulationError

    err = SimulationError(Outcome.SOLVER_FAILED, "IPOPT stopped", t=2.0, result=object())
    back = pickle.loads(pickle.dumps(err))
    assert (back.outcome, str(back), back.t, back.result) == (
        Outcome.SOLVER_FAILED,
        "IPOPT stopped",
        2.0,
        None,
    )


def _cli(capsys, *args):
    from semiactive.cli.main import main

    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_a_solve_that_stops_short_is_exit_3_one_line(tmp_path, capsys, monkeypatch):
    """Any IPOPT status other than a solution (here the iteration limit) is a SimulationError
    with outcome SOLVER_FAILED: exit 3, one line naming IPOPT's status and the window."""
    import semiactive.control.optimal as opt
    from semiactive.core.errors import Outcome, SimulationError

    monkeypatch.setattr(opt, "MAX_ITERATIONS", 3)
    with pytest.raises(SimulationError) as info:
        optimal_preview(make_road("bump"), 0.1)
    assert info.value.outcome == Outcome.SOLVER_FAILED and info.value.t == 0.0
    assert "Maximum_Iterations_Exceeded after 3 iterations" in str(info.value)
    out = tmp_path / "out"
    code, stdout, err = _cli(capsys, "simulate", "--controller", "optimal-preview", "--road",
                             "bump", "--duration", "0.1", "--no-plot", "--out",
                             str(out))  # fmt: skip
    lines = [ln for ln in err.splitlines() if ln.startswith("semiactive:")]
    assert code == 3 and len(lines) == 1 and "Traceback" not in err
    assert "IPOPT stopped with Maximum_Iterations_Exceeded" in lines[0]
    assert "window 0-0.6 s" in lines[0] and not out.exists()  # 0.1 s and the 0.5 s preview


@pytest.mark.slow  # a benchmark's runs and a worker process
def test_the_bound_in_a_benchmark_worker_fails_with_its_reason(tmp_path, monkeypatch):
    """The same failure in the benchmark's worker process is recorded with its reason (the
    worker is forked: it inherits the lowered limit)."""
    import multiprocessing

    import semiactive.control.optimal as opt
    from semiactive.studies.benchmark import BenchmarkConfig, run_benchmark

    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("the lowered limit reaches a worker only by fork")
    monkeypatch.setattr(opt, "MAX_ITERATIONS", 3)
    cfg = BenchmarkConfig(controllers=("passive", "optimal-preview"), roads=("bump",),
                          bound_roads=("bump",), seeds=1, duration=0.1, n_freqs=0)  # fmt: skip
    res = run_benchmark(cfg)
    (why,) = res.failures["optimal-preview"]["bump"]
    assert "Maximum_Iterations_Exceeded" in why and "passive" not in res.failures


def test_progress_of_the_bound_says_the_time_left(monkeypatch):
    """One line per window off a terminal, with the time left from the rate so far: 1 s of
    road of 4 in 30 s leaves 3 x 30 s = 90 s (2 min); nothing left at the end."""
    import io

    from semiactive.cli import common as cli

    clock = iter([100.0, 130.0, 220.0])
    monkeypatch.setattr("time.perf_counter", lambda: next(clock))
    err = io.StringIO()
    monkeypatch.setattr(cli.sys, "stderr", err)
    bar = cli.bound_progress()
    bar(1.0, 4.0)
    bar(4.0, 4.0)
    lines = err.getvalue().splitlines()
    assert lines == ["bound: 1 of 4 s of road solved in 30 s, about 2 min left",
                     "bound: 4 of 4 s of road solved in 2 min"]  # fmt: skip


@pytest.mark.slow  # an IPOPT solve and the replay's engine compiled
def test_the_bound_from_simulate_states_its_duration_and_reports_progress(tmp_path, capsys):
    """simulate computes the bound for the duration asked for, says so with an expected time,
    reports each window, and replays it."""
    out = tmp_path / "out"
    code, stdout, err = _cli(capsys, "simulate", "--controller", "optimal-preview", "--road",
                             ROAD, "--seed", str(SEED), "--duration", "0.2", "--no-plot",
                             "--out", str(out))  # fmt: skip
    assert code == 0, err
    lines = err.splitlines()
    assert lines[0].startswith(f"computing the bound optimal-preview on {ROAD} for 0.2 s")
    assert "typically" in lines[0]
    assert any(ln.startswith("bound: 0.2 of 0.2 s of road solved in") for ln in lines)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["duration"] == pytest.approx(0.2) and cfg["controller"]["n_values"] == 100


@pytest.mark.skipif(not hasattr(signal, "SIGINT"), reason="needs SIGINT")
def test_ctrl_c_inside_ipopt_is_exit_130_one_line(tmp_path):
    """CasADi catches a Ctrl-C inside IPOPT (and prints a warning); the command still ends with
    exit 130 and one line, and the previous result folder is untouched."""
    from semiactive.io.files import ResultFolder, verify_result_folder

    out = tmp_path / "out"
    with ResultFolder(out, "simulate") as folder:
        folder.write_text("timeseries.csv", "t[s],d[m]\n0,0\n")
    # as a terminal's Ctrl-C (tests/ctrl_c.py: SIGINT at Python's handler even where the test
    # runner's worker process passes it on ignored, and to the whole process group)
    cmd = Command(["simulate", "--controller", "optimal-preview", "--road", "paper",
                   "--duration", "4", "--no-plot", "--out", out])  # fmt: skip
    try:
        started = cmd.wait_until(lambda: any(ln.startswith("computing the bound")
                                             for ln in cmd.lines))  # fmt: skip
        assert started, cmd.lines  # said before the solve starts
        time.sleep(4.0)  # inside IPOPT: the first window of this road takes far longer
        code, lines = cmd.ctrl_c()
    finally:
        cmd.kill()
    err = "\n".join(lines)
    assert code == 130, err
    assert "Traceback" not in err and "CasADi" not in err
    assert [ln for ln in lines if ln.startswith("semiactive:")] == [
        "semiactive: interrupted (no result folder was replaced)"
    ]
    assert verify_result_folder(out) == []
