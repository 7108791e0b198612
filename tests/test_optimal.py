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
    assert bound_cost(res) == pytest.approx(bound.cost, rel=5e-3)  # the benchmark's check
    # the voltage of interval i at every one of its 20 steps: the first and the last
    v = res.signals["v"][:-1]  # (the last sample starts no step)
    n = v.size // 20
    np.testing.assert_array_equal(v[::20][:n], bound.v[:n, 0])
    np.testing.assert_array_equal(v[19::20][:n], bound.v[:n, 0])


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
@ONE_WORKER
def test_displacement_weighted_variant_trades_comfort_for_body_displacement(bound):
    """The comfort / body-displacement weighted variant (mu > 0): the replay's cost is the
    comfort cost plus mu times the mean square of x2 (written out), it reproduces the model's
    cost, and its body displacement is lower than the comfort bound's with a_w not lower."""
    road = make_road(ROAD, seed=SEED)
    mu = 400.0  # [1/s^4]: about the comfort bound's a_w^2 over its mean x2^2 here
    weighted = optimal_preview(road, T, mu=mu)
    assert weighted.mu == mu
    res_c = simulate(road, bound.controller(), duration=T)
    res_m = simulate(road, weighted.controller(), duration=T)
    by_hand = math.sqrt(bound_cost(res_m) ** 2 + mu * np.mean(res_m.x2**2))
    assert bound_cost(res_m, mu=mu) == pytest.approx(by_hand, rel=1e-12)
    assert bound_cost(res_m, mu=mu) == pytest.approx(weighted.cost, rel=5e-3)
    assert np.mean(res_m.x2**2) < np.mean(res_c.x2**2)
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
    with pytest.raises(InputError, match="mu"):
        optimal_preview(road, 1.0, mu=-1.0)
    from semiactive import simulate

    run = simulate(road, make_controller("passive"), duration=0.1)
    with pytest.raises(InputError, match="mu"):
        bound_cost(run, mu=-1.0)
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
        optimal_preview(make_road("iso-C"), 0.1)
    assert info.value.outcome == Outcome.SOLVER_FAILED and info.value.t == 0.0
    assert "Maximum_Iterations_Exceeded after 3 iterations" in str(info.value)
    out = tmp_path / "out"
    code, stdout, err = _cli(capsys, "simulate", "--controller", "optimal-preview", "--road",
                             "iso-C", "--duration", "0.1", "--no-plot", "--out",
                             str(out))  # fmt: skip
    lines = [ln for ln in err.splitlines() if ln.startswith("semiactive:")]
    assert code == 3 and len(lines) == 1 and "Traceback" not in err
    assert "IPOPT stopped with Maximum_Iterations_Exceeded" in lines[0]
    assert "window 0-0.1 s" in lines[0] and not out.exists()  # 0.1 s: no preview past the end
    assert "from every start (passive, half)" in lines[0]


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
    cfg = BenchmarkConfig(controllers=("passive", "optimal-preview"), roads=("iso-C",),
                          bound_roads=("iso-C",), seeds=1, duration=0.1, n_freqs=0)  # fmt: skip
    res = run_benchmark(cfg)
    (why,) = res.failures["optimal-preview"]["iso-C"]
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


class _Ahead:
    """A road equal to ``base`` up to ``t_end`` and far rougher after it."""

    def __init__(self, base, t_end):
        self.base, self.t_end, self.name = base, t_end, "ahead"

    def profile(self, t):
        t = np.asarray(t, dtype=float)
        return self.base.profile(t) + np.where(t > self.t_end + 1e-12, 0.05 * np.sin(90 * t), 0)


@pytest.mark.slow  # two IPOPT solves
def test_the_last_window_sees_no_road_past_the_end():
    """Road past the scored interval changes nothing: two roads equal on [0, T] and different
    after it give the same voltages, bit for bit (a preview past T would see the difference)."""
    road = make_road(ROAD, seed=SEED)
    starts = {"passive": 0.0}
    a = optimal_preview(road, 0.3, starts=starts)
    b = optimal_preview(_Ahead(road, 0.3), 0.3, starts=starts)
    np.testing.assert_array_equal(a.v, b.v)
    assert a.cost == b.cost and a.windows == 1


def test_bound_horizon_by_hand():
    from semiactive.control.optimal import bound_horizon

    assert bound_horizon(2.0) == pytest.approx(4.0)  # one window, two starts
    assert bound_horizon(4.0) == pytest.approx(2 * (4.0 + 0.5))  # the first window's preview
    assert bound_horizon(0.2, starts=1) == pytest.approx(0.2)
    assert bound_horizon(5.0, starts=1) == pytest.approx(5.0 + 2 * 0.5)


@pytest.mark.slow  # four IPOPT solves
def test_every_start_is_solved_and_the_best_kept(monkeypatch):
    """Two starts: the window keeps the lowest of IPOPT's solutions and the starts themselves,
    and an IPOPT solution kept equals a solve from that start alone; a start that IPOPT does
    not solve (here made to fail) is logged and not used."""
    import semiactive.control.optimal as opt
    from semiactive.core.errors import Outcome, SimulationError

    road, T = make_road(ROAD, seed=SEED), 0.3
    starts = {"passive": 0.0, "half": 2.5}
    both = optimal_preview(road, T, starts=starts)
    (log,) = both.window_log
    assert set(log["objective"]) == set(starts) and both.starts == ("passive", "half")
    cands = {n: f for n, f in log["objective"].items() if f is not None}
    cands |= {f"{n} (as given)": f for n, f in log["start_objective"].items()}
    assert log["best"] == min(cands, key=cands.get)
    assert log["start_objective"]["passive"] > 0 and min(cands.values()) > 0
    if log["best"] in starts:  # an IPOPT solution: the same as that start alone
        alone = optimal_preview(road, T, starts={log["best"]: starts[log["best"]]})
        np.testing.assert_array_equal(both.v, alone.v)

    real = opt._solve_window

    def fail_from_half(ca, F, x0, d_half, box, v_guess, *args):
        if np.all(v_guess == 2.5):
            raise SimulationError(Outcome.SOLVER_FAILED, "IPOPT stopped with Test_Failure")
        return real(ca, F, x0, d_half, box, v_guess, *args)

    monkeypatch.setattr(opt, "_solve_window", fail_from_half)
    one = optimal_preview(road, T, starts=starts)
    (log,) = one.window_log
    assert log["objective"]["half"] is None and "Test_Failure" in log["status"]["half"]
    assert log["best"] in ("passive", "passive (as given)", "half (as given)")
    np.testing.assert_array_equal(one.v, optimal_preview(road, T, starts=starts).v
                                  if log["best"] != "passive" else
                                  optimal_preview(road, T, starts={"passive": 0.0}).v)  # fmt: skip


@pytest.mark.parametrize(
    "starts, needle",
    [({}, "at least one start"), ({"x": "all"}, "must be a voltage, 'half'"),
     ({"x": np.zeros(3)}, "must be a voltage, 50 finite voltages"),
     ({"x": np.full(50, np.nan)}, "must be a voltage, 50 finite voltages")],
)  # fmt: skip
def test_bad_starts(starts, needle):
    with pytest.raises(InputError, match=needle):  # 0.1 s: 50 intervals of 2 ms
        optimal_preview(make_road("bump"), 0.1, starts=starts)


def test_a_window_without_road_input_keeps_its_start():
    """0.1 s of the bump (it starts at 0.5 s): the car stays at rest whatever the voltages, so
    the objective is 0 (no road input over the window and the car at rest) and the start is
    kept without IPOPT."""
    from semiactive.control.optimal import ZERO_OBJECTIVE

    b = optimal_preview(make_road("bump"), 0.1, starts={"passive": 0.0})
    (log,) = b.window_log
    assert b.cost == 0.0 and log["status"]["passive"] == ZERO_OBJECTIVE and np.all(b.v == 0.0)
    assert b.iterations == 0 and log["best"] == "passive (as given)"


@pytest.mark.slow
def test_the_compiled_model_gives_the_bound_of_casadis_virtual_machine(monkeypatch, tmp_path):
    """The cost and gradient compiled to C (the default, with a C compiler) against CasADi's
    virtual machine (``compile=False``), over several windows (each from the state the last
    left): the same bound; each window length's solver built once and reused by a later bound
    of the same model, nothing written where the user works; without a compiler, or with one
    that fails, a warning says the bound runs the virtual machine."""
    import semiactive.control.optimal as opt

    if opt.c_compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.chdir(tmp_path)
    builds = []
    real_build = opt.WindowSolver._build

    def counted(self, N):
        builds.append((self.compiler is not None, N))
        return real_build(self, N)

    monkeypatch.setattr(opt.WindowSolver, "_build", counted)
    road, T = make_road("bump"), 0.8
    kw = {"starts": {"passive": 0.0}, "rho": 0.5, "window": 0.3, "preview": 0.1}  # 3 windows
    fast = optimal_preview(road, T, **kw)
    assert list(tmp_path.iterdir()) == [] and fast.windows == 3
    assert sorted(builds) == [(True, 100), (True, 200)]  # 0.3 + 0.1 s twice, then 0.2 s
    slow = optimal_preview(road, T, compile=False, **kw)
    assert fast.cost == pytest.approx(slow.cost, rel=1e-9)
    np.testing.assert_allclose(fast.v, slow.v, atol=1e-6)
    builds.clear()
    again = optimal_preview(road, T, **kw)
    assert builds == [] and again.cost == fast.cost
    for compiler, message in ((None, "no C compiler"), ("/bin/false", "failed")):
        monkeypatch.setattr(opt, "c_compiler", lambda compiler=compiler: compiler)
        with pytest.warns(RuntimeWarning, match=message):
            plain = optimal_preview(road, T, **{**kw, "rho": 0.25})  # a model not yet built
        assert plain.cost == pytest.approx(
            optimal_preview(road, T, compile=False, **{**kw, "rho": 0.25}).cost, rel=1e-9
        )


def test_voltage_per_interval_by_hand():
    """A schedule held over 1 ms, recorded every 0.25 ms, averaged over the bound's 2 ms: the
    mean of each pair; the last interval cut at the 5 ms end holds one value."""
    from semiactive.control.optimal import voltage_per_interval

    t = np.arange(20) * 2.5e-4
    v = np.repeat([1.0, 3.0, 0.0, 5.0, 2.0], 4)
    np.testing.assert_allclose(voltage_per_interval(t, v, 5e-3), [2.0, 2.5, 2.0], rtol=1e-15)
    with pytest.raises(InputError, match="holds no sample"):
        voltage_per_interval(np.array([0.0, 4.5e-3]), np.array([1.0, 2.0]), 5e-3)
