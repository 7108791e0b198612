"""The control loop: the controller decides every ``control_dt`` (a whole number of steps), its
command is held (zero-order hold) and reaches the damper ``delay`` later.

Expected values come from the recorded states and plain arithmetic on step numbers, and from
the NumPy twin of the scheme (tests/naive.py) driven by the voltage schedule the hold and the
delay imply.
"""

from __future__ import annotations

import numpy as np
import pytest

from semiactive import QuarterCar, default_damper, simulate
from semiactive.control import laws
from semiactive.control.controllers import QUARTER_MEAS, ConstantVoltage, Passive
from semiactive.control.laws import SkyhookOnOff
from semiactive.control.registry import make_controller
from semiactive.core.errors import InputError
from semiactive.models.roads import BumpRoad, PaperRoad
from semiactive.sim.batch import run_batch, run_row
from semiactive.sim.timegrid import control_steps

from naive import lugre_force, lugre_update, split_scheme
from probes import SINE, Probe

DT = 1e-4
LOOPS = [(1, 0), (3, 0), (10, 3), (4, 10), (1, 7)]
"""(control period, delay) in steps: every step at once (the default), a hold, a hold with a
short delay, a delay of several periods (commands queue up), a delay alone."""


def _applied_step(k: np.ndarray, n_ctrl: int, n_delay: int) -> np.ndarray:
    """The decision step whose command the damper holds at step ``k`` (-1: none yet)."""
    return np.where(k >= n_delay, (k - n_delay) // n_ctrl * n_ctrl, -1)


@pytest.mark.parametrize("n_ctrl, n_delay", LOOPS)
def test_a_feedback_law_holds_what_it_decided_and_the_damper_gets_it_late(n_ctrl, n_delay):
    """Two-state skyhook: the voltage at every step is the law (v_on when x2' (x2' - x1') > 0)
    evaluated on the recorded state of the decision it holds, 0 V before the first arrives."""
    res = simulate(BumpRoad(), SkyhookOnOff(), duration=0.8, dt=DT, control_dt=n_ctrl * DT,
                   delay=n_delay * DT)  # fmt: skip
    v, u1, u2 = res.signals["v"], res.signals["x1_dot"], res.signals["x2_dot"]
    law = np.where(u2 * (u2 - u1) > 0.0, default_damper().v_max, 0.0)
    src = _applied_step(np.arange(v.size), n_ctrl, n_delay)
    want = np.where(src >= 0, law[np.maximum(src, 0)], 0.0)
    assert np.array_equal(v, want)
    assert (np.diff(v) != 0).any()  # it switched: the check saw decisions
    assert res.control_dt == pytest.approx(n_ctrl * DT, rel=1e-12)
    assert res.delay == pytest.approx(n_delay * DT, rel=1e-12, abs=0.0)
    assert res.config()["control_dt"] == res.control_dt


def test_the_kernel_is_called_at_each_decision_with_its_index_and_period():
    """Probe records the x2 it reads; with a period of 5 steps its record holds the x2 of the
    last decision, and its sine program is evaluated at the decision's time."""
    n_ctrl, n_delay = 5, 2
    probe = Probe(read=QUARTER_MEAS.offset("x2"), program=SINE, a=2.0, b=1.5, c=40.0)
    res = simulate(BumpRoad(), probe, duration=0.6, dt=DT, control_dt=n_ctrl * DT,
                   delay=n_delay * DT)  # fmt: skip
    k = np.arange(res.t.size)
    decision = k // n_ctrl * n_ctrl
    np.testing.assert_array_equal(res.record["probe"], res.signals["x2"][decision])
    src = _applied_step(k, n_ctrl, n_delay)
    want = np.where(src >= 0, 2.0 + 1.5 * np.sin(40.0 * np.maximum(src, 0) * DT), 0.0)
    np.testing.assert_allclose(res.signals["v"], want, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("n_ctrl, n_delay", [(10, 3), (4, 10)])
def test_the_engine_matches_its_numpy_twin_driven_by_the_held_schedule(n_ctrl, n_delay):
    """The whole loop against the NumPy twin of the scheme, with the voltage the hold and the
    delay imply at every step: equal to round-off (a command applied a step early or late
    fails this)."""
    d = default_damper()
    p = d.as_array()
    car = QuarterCar()
    road = PaperRoad(seed=1)  # its first stage moves the car from the first step
    n = 3000
    probe = Probe(program=SINE, a=2.5, b=2.4, c=90.0)
    res = simulate(road, probe, duration=n * DT, dt=DT, vehicle=car, damper=d,
                   control_dt=n_ctrl * DT, delay=n_delay * DT)  # fmt: skip

    def volts(k):
        src = _applied_step(np.array(k), n_ctrl, n_delay)
        return [2.5 + 2.4 * np.sin(90.0 * src * DT) if src >= 0 else 0.0]

    twin = split_scheme(car.matrices(), [lambda s, x, xd, v: lugre_force(p, s[0], xd, v)],
                        [lambda s, x, xd, v, h: lugre_update(p, s, x, xd, v, h)], [[0.0]],
                        lambda t: np.array([road.profile(np.array([t]))[0]]), volts, DT,
                        n)  # fmt: skip
    held = split_scheme(car.matrices(), [lambda s, x, xd, v: lugre_force(p, s[0], xd, v)],
                        [lambda s, x, xd, v, h: lugre_update(p, s, x, xd, v, h)], [[0.0]],
                        lambda t: np.array([road.profile(np.array([t]))[0]]),
                        lambda k: volts(max(k - 1, 0)), DT, n)  # fmt: skip
    for i, name in enumerate(car.coordinates):
        scale = np.max(np.abs(twin[:, i]))
        err = np.max(np.abs(res.signals[name] - twin[:, i])) / scale
        late = np.max(np.abs(res.signals[name] - held[:, i])) / scale
        assert err < 1e-10, (name, err)
        assert late > 1e3 * max(err, 1e-15), (name, late)  # one step late is seen


def test_the_batch_engine_runs_the_same_loop():
    """Passive, a constant voltage (0 V until the delay is over), two-state skyhook, ADD and
    SH-ADD (their accelerometer read with the voltage then at the damper), and the force laws
    (their observer and H-infinity's controller advancing over the period) through the batch
    engine, against simulate with the same period and delay."""
    d = default_damper()
    n_ctrl, n_delay, n = 10, 3, 140000
    road = PaperRoad(seed=5)
    samples = road.profile(np.arange(2 * n + 1) * DT / 2)
    stages = {s: road.stages()[s] for s in ("adaptation", "bump")}
    windows = {"all": (0, n), **{s: tuple(round(t / DT) for t in w) for s, w in stages.items()}}
    hc = n_ctrl * DT  # the force laws' observers and H-infinity run at the control period
    cases = [(QuarterCar(), Passive()),
             (QuarterCar(m2=300.0), ConstantVoltage(3.0)),
             (QuarterCar(m2=420.0, k2=2.0e4), SkyhookOnOff()),
             (QuarterCar(m2=360.0), laws.ADD()),
             (QuarterCar(m1=40.0), laws.SHADD(alpha=30.0)),
             (QuarterCar(m2=330.0), make_controller("skyhook", dt=hc)),
             (QuarterCar(k2=1.8e4), make_controller("lqr-clipped", dt=hc)),
             (QuarterCar(m2=380.0), make_controller("hinf", dt=hc)),
             (QuarterCar(m1=45.0), make_controller("groundhook", dt=hc)),
             (QuarterCar(m2=270.0), make_controller("hybrid", dt=hc)),
             (QuarterCar(), make_controller("hinf-offset", dt=hc))]  # fmt: skip
    rows = np.array([run_row(car, d, ctrl) for car, ctrl in cases])
    res = run_batch(rows, samples, DT, windows, n_ctrl=n_ctrl, n_delay=n_delay)
    every = run_batch(rows, samples, DT, windows)
    assert (res.outcome == 0).all()
    for i, (car, ctrl) in enumerate(cases):
        ref = simulate(road, ctrl, duration=n * DT, dt=DT, vehicle=car, control_dt=n_ctrl * DT,
                       delay=n_delay * DT)  # fmt: skip
        for w, name in enumerate(windows):
            for j, key in enumerate(ref.indices[name]):
                assert res.indices[i, w, j] == pytest.approx(ref.indices[name][key], rel=1e-10,
                                                             abs=1e-14), (i, name, key)  # fmt: skip
    # the loop changed the runs that have something to hold or delay
    assert not np.allclose(res.indices[1:], every.indices[1:], rtol=1e-6)
    assert np.allclose(res.indices[0], every.indices[0], rtol=1e-13)


@pytest.mark.parametrize(
    "control_dt, delay, words",
    [(1.5e-4, 0.0, "whole multiple of dt"), (0.0, 0.0, "control_dt must be > 0"),
     (None, -1e-4, ">= 0"), (None, 2.5e-4, "whole multiple of dt"),
     (None, 1.0, "not shorter than the run"), (None, float("nan"), ">= 0")],
)  # fmt: skip
def test_a_bad_period_or_delay_is_one_line(control_dt, delay, words):
    with pytest.raises(InputError, match=words) as info:
        control_steps(DT, control_dt, delay, 1.0)
    assert "\n" not in str(info.value)
    with pytest.raises(InputError, match=words):
        simulate(BumpRoad(), duration=1.0, dt=DT, control_dt=control_dt, delay=delay)


def test_the_default_decides_at_every_step_at_once():
    assert control_steps(DT, None, 0.0) == (1, 0)
    assert control_steps(DT, DT, 0.0) == (1, 0)
    assert control_steps(2e-4, 1e-3, 6e-4, 1.0) == (5, 3)


def test_cli_options_and_bad_values(tmp_path, capsys):
    from semiactive.cli.main import main

    out = tmp_path / "run"
    code = main(["simulate", "--controller", "skyhook-onoff", "--road", "bump", "--duration",
                 "0.3", "--control-dt", "1e-3", "--delay", "2e-4", "--no-plot", "--out",
                 str(out)])  # fmt: skip
    assert code == 0
    import json

    config = json.loads((out / "config.json").read_text())
    assert (config["control_dt"], config["delay"]) == (1e-3, 2e-4)
    for bad in (["--control-dt", "1.5e-4"], ["--delay", "-1e-4"], ["--delay", "1"]):
        capsys.readouterr()
        code = main(["simulate", "--road", "bump", "--duration", "0.3", *bad, "--no-plot",
                     "--out", str(tmp_path / "bad")])  # fmt: skip
        err = capsys.readouterr().err
        assert code == 2 and err.startswith("semiactive: error:") and err.count("\n") == 1, err
        assert not (tmp_path / "bad").exists()


STUDY = """
[sweep]
controllers = ["passive", "skyhook-onoff", "skyhook"]
road = "bump"
duration = 1.2
runs = 2
chunk = 2
control_dt = 1e-3
delay = 3e-4

[vary]
m2 = { uniform = [250.0, 450.0] }
"""


@pytest.mark.xdist_group("sweep")
def test_a_study_file_sets_the_loop_for_the_batch_and_the_engine_runs(tmp_path):
    """A sweep with control_dt and delay: the batch engine's rows (passive, skyhook-onoff) and
    the engine's (skyhook, built for the control period) equal simulate with the same loop."""
    import tomllib

    import pyarrow.parquet as pq

    from semiactive.analysis.metrics import INDEX_NAMES
    from semiactive.control.registry import make_controller
    from semiactive.studies.study import Study
    from semiactive.studies.sweep import run_sweep

    study = Study.from_dict(tomllib.loads(STUDY))
    assert (study.control_dt, study.delay, study.control_period) == (1e-3, 3e-4, 1e-3)
    run_sweep(study, tmp_path / "out", scheduler="inline")
    cols = pq.read_table(tmp_path / "out" / "results.parquet").to_pydict()
    for row, name in enumerate(cols["controller"]):
        assert cols["status"][row] == "ok", cols["reason"][row]
        car = QuarterCar(m2=cols["m2"][row])
        ctrl = make_controller(name, dt=study.control_period)
        ref = simulate(study.make_road(), ctrl, duration=study.duration, dt=study.dt, vehicle=car,
                       control_dt=study.control_dt, delay=study.delay)  # fmt: skip
        for j in INDEX_NAMES:
            assert cols[f"all.{j}"][row] == pytest.approx(ref.indices["all"][j], rel=1e-10,
                                                          abs=1e-14), (name, j)  # fmt: skip
    # a study that leaves them out is recorded (and fingerprinted) as before
    plain = Study.from_dict(tomllib.loads(STUDY.replace("control_dt = 1e-3\ndelay = 3e-4\n", "")))
    assert "control_dt" not in plain.to_dict() and "delay" not in plain.to_dict()
    assert plain.fingerprint() != study.fingerprint()


@pytest.mark.parametrize(
    "line, words",
    [("control_dt = 1.5e-4", "[sweep] control_dt = 0.00015 s must be a whole multiple"),
     ("control_dt = 0", "[sweep] control_dt: control_dt must be > 0"),
     ("delay = -1e-4", "[sweep] delay: must be >= 0 s"),
     ("delay = 2.0", "[sweep] delay = 2 s is not shorter than the run"),
     ('delay = "1"', "[sweep] delay: a number")],
)  # fmt: skip
def test_a_study_file_with_a_bad_loop_is_refused_in_one_line(line, words):
    import tomllib

    from semiactive.studies.study import Study

    text = STUDY.replace("control_dt = 1e-3\ndelay = 3e-4\n", line + "\n")
    with pytest.raises(InputError) as info:
        Study.from_dict(tomllib.loads(text))
    assert words in str(info.value) and "\n" not in str(info.value), str(info.value)
