import control
import numpy as np
import pytest

from semiactive import ConstantVoltage, InputError, LinearDamper, QuarterCar, simulate
from semiactive.models.dampers import PLACEHOLDER_LUGRE

from naive import quarter_car_lugre
from probes import SINE, Probe


class Fn:
    """A road given by a vectorised function (keeps these tests independent of roads.py)."""

    name = "fn"

    def __init__(self, fn):
        self.fn = fn

    def profile(self, t):
        return self.fn(np.asarray(t))


def smooth_random_road(seed=0, n=40, fmax=15.0):
    """Sum of random sines (0.3-15 Hz), smooth and band-limited, zero at t = 0."""
    rng = np.random.default_rng(seed)
    f = rng.uniform(0.3, fmax, n)
    a = 0.003 / np.sqrt(n) * rng.uniform(0.5, 1.5, n) / np.sqrt(f)
    return Fn(lambda t: np.sum(a[:, None] * np.sin(2 * np.pi * f[:, None] * t[None, :]), axis=0))


@pytest.mark.xdist_group("linear-quarter-car")  # its engine compiled once, not per worker
def test_linear_damper_matches_python_control():
    """With f = c_d x', the engine must match python-control's linear simulation of the plant."""
    car, c_d = QuarterCar(), 1500.0
    road = smooth_random_road()
    res = simulate(road, duration=5.0, dt=1e-4, vehicle=car, damper=LinearDamper(c_d))
    plant = car.state_space()
    # close the loop f = c_d (x2' - x1') around the plant's force input
    A = plant.A + plant.B[:, [1]] @ np.array([[0.0, 0.0, -c_d, c_d]])
    closed = control.ss(A, plant.B[:, [0]], np.eye(4)[:2], np.zeros((2, 1)))
    t_fine = res.t
    resp = control.forced_response(closed, T=t_fine, U=road.profile(t_fine))
    for i, x in enumerate((res.x1, res.x2)):
        ref = resp.outputs[i]
        rel = np.linalg.norm(x - ref) / np.linalg.norm(ref)
        assert rel < 3e-5, (i, rel)


def _transmissibility(car, c_d, freq):
    """|X2/D| from the 2x2 complex equations of motion written by hand (Cramer's rule)."""
    w = 2 * np.pi * freq
    c = car.c + c_d
    a11 = -car.m1 * w**2 + 1j * w * c + car.k1 + car.k2
    a12 = -(1j * w * c + car.k2)
    a22 = -car.m2 * w**2 + 1j * w * c + car.k2
    det = a11 * a22 - a12 * a12
    return abs((-a12 * car.k1) / det)  # X2 = (a11*0 - a12*k1 D)/det


@pytest.mark.xdist_group("linear-quarter-car")  # its engine compiled once, not per worker
@pytest.mark.parametrize("freq", [0.7, 1.2, 8.0])
def test_body_transmissibility_analytic(freq):
    car, c_d = QuarterCar(), 1200.0
    amp = 0.002
    periods = max(20, int(8 * freq))
    res = simulate(Fn(lambda t: amp * np.sin(2 * np.pi * freq * t)), duration=periods / freq,
                   dt=1e-4, vehicle=car, damper=LinearDamper(c_d))  # fmt: skip
    last = res.t >= (periods - 5) / freq  # five whole periods in steady state
    t = res.t[last]
    basis = np.column_stack([np.sin(2 * np.pi * freq * t), np.cos(2 * np.pi * freq * t)])
    coef, *_ = np.linalg.lstsq(basis, res.x2[last], rcond=None)
    assert np.hypot(*coef) / amp == pytest.approx(_transmissibility(car, c_d, freq), rel=1e-7)


def test_lugre_engine_matches_solve_ivp_twin():
    """Whole nonlinear plant vs an independent solve_ivp (DOP853) integration of (1)-(3)."""
    road = smooth_random_road(seed=2, fmax=8.0)
    res = simulate(road, ConstantVoltage(1.5), duration=2.0, dt=5e-5, damper=PLACEHOLDER_LUGRE)
    car = QuarterCar().as_array()
    y = quarter_car_lugre(car, PLACEHOLDER_LUGRE.as_array(), lambda t: road.profile(
        np.array([t]))[0], 1.5, 2.0, res.t[::20])  # fmt: skip
    for i, x in enumerate((res.x1, res.x2, res.x1_dot, res.x2_dot, res.z)):
        ref = y[i]
        err = np.max(np.abs(x[::20] - ref)) / np.max(np.abs(ref))
        assert err < 1e-4, (i, err)


def test_engine_second_order_convergence():
    road = smooth_random_road(seed=4)
    ref = simulate(road, ConstantVoltage(3.0), duration=1.0, dt=1e-5)
    errs = []
    for dt in (4e-4, 2e-4, 1e-4):
        res = simulate(road, ConstantVoltage(3.0), duration=1.0, dt=dt)
        step = int(round(dt / 1e-5))
        errs.append(np.max(np.abs(res.x2 - ref.x2[::step])))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(order > 1.7), (errs, order)


def test_z_stays_bounded_in_closed_loop():
    res = simulate(smooth_random_road(seed=9), ConstantVoltage(5.0), duration=2.0, dt=1e-3)
    assert np.all(np.abs(res.z) <= 1 / res.damper.a0 * (1 + 1e-12))


def Wild():
    """Records x2 as it reads it; a voltage that swings far outside [0, v_max]."""
    from semiactive.control.controllers import M_X2

    return Probe(read=M_X2, program=SINE, b=100.0, c=50.0, record_name="x2_seen",
                 record_unit="m")  # fmt: skip


def test_engine_clips_voltage_and_records_controller_signals():
    res = simulate(smooth_random_road(), Wild(), duration=0.5, dt=1e-3)
    assert res.v.min() == 0.0 and res.v.max() == res.damper.v_max
    np.testing.assert_array_equal(res.record["x2_seen"], res.x2)


def test_engine_rejects_bad_steps():
    road = smooth_random_road()
    for kw, msg in [({"dt": 0.0}, "dt must be > 0"), ({"duration": -1.0}, "duration must be > 0"),
                    ({"dt": float("nan")}, "dt must be finite")]:  # fmt: skip
        with pytest.raises(InputError, match=msg):
            simulate(road, **{"duration": 1.0, **kw})


def test_result_saves_csv_and_npz(tmp_path):
    res = simulate(smooth_random_road(), duration=0.1, dt=1e-3)
    res.to_csv(tmp_path / "r.csv")
    res.to_npz(tmp_path / "r.npz")
    header = (tmp_path / "r.csv").read_text().splitlines()[0]
    assert header.startswith("t[s],d[m],x1[m],x2[m]")
    data = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 3], res.x2, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(np.load(tmp_path / "r.npz")["f"], res.f)


@pytest.mark.parametrize("controller", [None, ConstantVoltage(2.5)], ids=["passive", "constant"])
def test_indices_converge_on_paper_road(controller):
    """J1-J5 at dt and dt/4 differ by < 0.2 % in every stage of the paper road."""
    from semiactive.analysis.metrics import stage_indices
    from semiactive.models.roads import PaperRoad

    road = PaperRoad(seed=1)
    runs = [simulate(road, controller, duration=22.0, dt=dt) for dt in (1e-4, 2.5e-5)]
    coarse, fine = (stage_indices(r, road.stages()) for r in runs)
    for stage in coarse:
        for j in ("J1", "J2", "J3", "J4", "J5"):
            assert coarse[stage][j] == pytest.approx(fine[stage][j], rel=2e-3), (stage, j)


def test_kernel_without_the_decorator_is_refused():
    from numba import njit

    class Lazy(Probe):
        kernel = staticmethod(njit(lambda k, t, dt, meas, p, s, v, rec: None))

    with pytest.raises(InputError, match="its kernel is not decorated with .*controller_kernel"):
        simulate(smooth_random_road(), Lazy(), duration=0.1, dt=1e-3)


def test_numba_cache_works_across_processes():
    """A new process loads the compiled engine from the on-disk cache this one wrote (or
    loaded): nothing is compiled again (``tests/test_jit.py`` checks what makes the cache
    trustworthy)."""
    import subprocess
    import sys

    from semiactive.models.roads import BumpRoad

    simulate(BumpRoad(), duration=0.01, dt=1e-4)
    code = (
        "from semiactive import simulate, roads\nfrom semiactive.core import jit\n"
        "simulate(roads.BumpRoad(), duration=0.1, dt=1e-4)\n"
        "(name,) = [k for k in jit.cache_stats() if '_run_chunk_' in k]\n"
        "print(*jit.cache_stats()[name])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=600).stdout.split()  # fmt: skip
    assert out == ["1", "0"], out


# -- v2: the engine's NumPy twin, indices from every step, several dampers, coil lag ---------
from semiactive import FullCar, HalfCar  # noqa: E402
from semiactive.analysis.metrics import indices as numpy_indices  # noqa: E402
from semiactive.models.damper_kernels import LuGreParams  # noqa: E402
from semiactive.models.dampers import MAX_DAMPER_STATE  # noqa: E402
from semiactive.models.roads import ISO8608Road, PaperRoad  # noqa: E402

from naive import lugre_force, split_scheme  # noqa: E402
from naive import lugre_update as naive_lugre_update  # noqa: E402


@pytest.mark.parametrize("vehicle", [QuarterCar(), HalfCar()], ids=["quarter", "half"])
def test_engine_matches_its_numpy_twin(vehicle):
    """The compiled loop against the obvious NumPy implementation of the same split scheme
    (tests/naive.py), LuGre dampers at a held voltage: equal to round-off."""
    p = PLACEHOLDER_LUGRE.as_array()
    road = smooth_random_road(seed=3, fmax=8.0)
    dt, n, volts = 2e-4, 1500, [1.7] * vehicle.n_dampers
    res = simulate(road, ConstantVoltage(1.7), duration=n * dt, dt=dt, vehicle=vehicle,
                   damper=PLACEHOLDER_LUGRE)  # fmt: skip
    inputs = vehicle.road_inputs()
    twin = split_scheme(
        vehicle.matrices(),
        [lambda s, x, xd, v: lugre_force(p, s[0], xd, v)] * vehicle.n_dampers,
        [lambda s, x, xd, v, h: naive_lugre_update(p, s, x, xd, v, h)] * vehicle.n_dampers,
        [[0.0]] * vehicle.n_dampers,
        lambda t: np.array([road.profile(np.array([t - ri.delay]))[0] for ri in inputs]),
        volts, dt, n,
    )  # fmt: skip
    for i, name in enumerate(vehicle.coordinates):
        err = np.max(np.abs(res.signals[name] - twin[:, i])) / np.max(np.abs(twin[:, i]))
        assert err < 1e-10, (name, err)


@pytest.mark.parametrize(
    "vehicle, damper",
    [(QuarterCar(), None), (HalfCar(), None), (FullCar(k_arb_rear=5e3), None)],
    ids=["quarter", "half", "full"],
)
def test_indices_from_every_step_match_the_numpy_twin(vehicle, damper):
    """J1-J6 accumulated inside the loop (every window, stage boundaries shared by two windows)
    equal metrics.indices on the full recorded series."""
    road = PaperRoad(seed=2)
    extra = {"odd": (3.33, 12.07), "tail": (20.5, 22.0)}
    res = simulate(road, ConstantVoltage(1.2), duration=22.0, dt=2e-4, vehicle=vehicle,
                   damper=damper, windows=extra)  # fmt: skip
    assert set(res.indices) == {"all", "adaptation", "bump", "sine", "cgrade", "odd", "tail"}
    for name, (t0, t1) in res.windows.items():
        twin = numpy_indices(res, t0, t1)
        for j, value in res.indices[name].items():
            assert value == pytest.approx(twin[j], rel=1e-12, abs=1e-15), (name, j)


def test_indices_survive_thinning_and_chunks():
    """The same run recorded every 25 steps gives the same indices (they use every step)."""
    road = PaperRoad(seed=4)
    full = simulate(road, ConstantVoltage(0.8), duration=22.0, dt=1e-4)
    thin = simulate(road, ConstantVoltage(0.8), duration=22.0, dt=1e-4, record_dt=2.5e-3)
    assert thin.t.size == 22.0 / 2.5e-3 + 1 and thin.record_dt == pytest.approx(2.5e-3)
    np.testing.assert_array_equal(thin.x2, full.x2[::25])
    for name in full.indices:
        assert thin.indices[name] == full.indices[name]
    with pytest.raises(InputError, match="not accumulated"):
        thin.metrics(1.0, 2.0)


def test_long_run_is_thinned_with_a_note():
    res = simulate(ISO8608Road("C", seed=1), duration=3.0, dt=1e-4, max_samples=10_000)
    assert res.t.size <= 10_000 and len(res.notes) == 1 and "thinned" in res.notes[0]
    with pytest.raises(InputError, match="record_dt"):
        simulate(ISO8608Road("C"), duration=3.0, dt=1e-4, record_dt=1e-4, max_samples=10_000)
    with pytest.raises(InputError, match="multiple of dt"):
        simulate(ISO8608Road("C"), duration=1.0, dt=1e-4, record_dt=1.5e-4)


@pytest.mark.slow
def test_each_damper_has_its_own_model():
    """Front LuGre, rear linear: each damper's recorded force is its own model's."""
    d_front, d_rear = PLACEHOLDER_LUGRE, LinearDamper(2500.0)
    res = simulate(smooth_random_road(seed=6), ConstantVoltage(2.0), duration=1.0, dt=1e-4,
                   vehicle=HalfCar(), damper=(d_front, d_rear))  # fmt: skip
    _, _, _, H, _ = HalfCar().matrices()
    qd = np.vstack([res.signals[f"{c}_dot"] for c in HalfCar().coordinates])
    xd = H.T @ qd
    np.testing.assert_allclose(res.f_rear, 2500.0 * xd[1], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(res.f_front, d_front.force(res.z_front, xd[0], res.v_front),
                               rtol=1e-9, atol=1e-6)  # fmt: skip
    assert "z_rear" not in res.signals and np.max(np.abs(res.z_front)) > 0


def test_coil_lag_follows_a_first_order_response():
    """A 2 V step command through a 5 ms coil: the effective voltage is 2 (1 - exp(-t / tau))
    at every sample (the exact response to a held command), and tau = 0 is no lag at all."""
    tau = 5e-3
    lagged = replace_coil(PLACEHOLDER_LUGRE, tau)
    res = simulate(smooth_random_road(seed=1), ConstantVoltage(2.0), duration=0.05, dt=1e-4,
                   damper=lagged)  # fmt: skip
    np.testing.assert_allclose(res.v_eff, 2.0 * -np.expm1(-res.t / tau), rtol=1e-12, atol=1e-15)
    assert res.v[0] == 2.0 and res.units["v_eff"] == "V"
    plain = simulate(smooth_random_road(seed=1), ConstantVoltage(2.0), duration=0.05, dt=1e-4,
                     damper=replace_coil(PLACEHOLDER_LUGRE, 0.0))  # fmt: skip
    ref = simulate(smooth_random_road(seed=1), ConstantVoltage(2.0), duration=0.05, dt=1e-4,
                   damper=PLACEHOLDER_LUGRE)  # fmt: skip
    np.testing.assert_array_equal(plain.x2, ref.x2)
    assert "v_eff" not in plain.signals
    # the lag changes the force while the coil charges
    assert np.max(np.abs(res.f - ref.f)) > 1.0


def replace_coil(damper, tau):
    from dataclasses import replace

    return replace(damper, coil_tau=tau)


def test_lugre_kernel_matches_its_twin_at_random_states():
    """The engine's LuGre kernel (force and exact update) against the NumPy twin."""
    rng = np.random.default_rng(8)
    kernel = PLACEHOLDER_LUGRE.kernel
    pt = PLACEHOLDER_LUGRE.kernel_params()
    assert isinstance(pt, LuGreParams) and kernel.n_state <= MAX_DAMPER_STATE
    p = PLACEHOLDER_LUGRE.as_array()
    for _ in range(200):
        z = rng.uniform(-1, 1) / p[5]
        xd, v, h = rng.normal(scale=0.5), rng.uniform(0, 5), 10 ** rng.uniform(-6, -2)
        s = PLACEHOLDER_LUGRE.initial_state()
        s[0] = z
        want = lugre_force(p, z, xd, v)
        assert kernel.force(pt, s, 0, 0.0, xd, v) == pytest.approx(want, rel=1e-12, abs=1e-9)
        kernel.update(pt, s, 0, 0.0, xd, v, h)
        assert s[0] == pytest.approx(naive_lugre_update(p, [z], 0.0, xd, v, h)[0], rel=1e-12,
                                     abs=1e-18)  # fmt: skip
        assert abs(s[0]) <= 1 / p[5] * (1 + 1e-12)


def test_progress_is_called_per_chunk():
    calls = []
    simulate(ISO8608Road("B"), duration=14.0, dt=1e-4, progress=lambda d, n: calls.append((d, n)))
    assert calls[-1] == (140_000, 140_000) and len(calls) == 3
    assert all(a[0] < b[0] for a, b in zip(calls, calls[1:], strict=False))
