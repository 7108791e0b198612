"""Every standard law on every car: which sensor each corner reads (against the cars' geometry
written out by hand), each law's decision per corner on scripted measurements, the LQR of the
whole vehicle against the quarter cars it decouples into, and whole runs: a half car whose
pitch inertia is ``m a b`` is two quarter cars, a symmetric full car on identical tracks does
not roll, modal skyhook on the quarter car is skyhook."""

import math

import numpy as np
import pytest

from semiactive import simulate
from semiactive.control.corners import CORNER_MEAS, corner_signal, corner_wiring
from semiactive.control.laws import lqr_gain, modal_gains
from semiactive.control.registry import CONTROLLERS, make_controller
from semiactive.core.errors import InputError
from semiactive.models.roads import ISO8608Road
from semiactive.models.roads.base import Road
from semiactive.models.vehicles import FullCar, HalfCar, QuarterCar

PER_CORNER = ("skyhook-onoff", "skyhook", "groundhook", "hybrid", "add", "sh-add")
EVERY_CAR = (*PER_CORNER, "lqr-clipped", "modal-skyhook")
SH_ADD_ALPHA = 2.0 * math.pi * 2.6  # [rad/s]: the option sh-add needs off the default car


def _build(name, car):
    opts = {"alpha": SH_ADD_ALPHA} if name == "sh-add" else {}
    return make_controller(name, vehicle=car, **opts)


def _corner_points(car):
    """Per damper, by hand from the car's geometry: ``{channel: {measurement name: coef}}``."""
    if isinstance(car, QuarterCar):
        corners = [("", "x1", "d", {"x2": 1.0})]
    elif isinstance(car, HalfCar):
        corners = [("_front", "x_front", "d_front", {"heave": 1.0, "pitch": car.a}),
                   ("_rear", "x_rear", "d_rear", {"heave": 1.0, "pitch": -car.b})]  # fmt: skip
    else:
        tf, tr = car.track_front / 2, car.track_rear / 2
        corners = [(f"_{n}", f"x_{n}", f"d_{n}", {"heave": 1.0, "pitch": s, "roll": y})
                   for n, s, y in (("fl", car.a, tf), ("fr", car.a, -tf), ("rl", -car.b, tr),
                                   ("rr", -car.b, -tr))]  # fmt: skip
    out = []
    for suffix, wheel, road, body in corners:
        out.append({
            "x1": {wheel: 1.0}, "x1_dot": {f"{wheel}_dot": 1.0}, "d": {road: 1.0},
            "x2": body, "x2_dot": {f"{b}_dot": c for b, c in body.items()},
            "x2_ddot": {f"{b}_ddot": c for b, c in body.items()},
            "stroke": {f"stroke{suffix}": 1.0}, "stroke_dot": {f"stroke_dot{suffix}": 1.0},
            "f_meas": {f"f_meas{suffix}": 1.0}, "x1_ddot": {f"{wheel}_ddot": 1.0},
        })  # fmt: skip
    return out


@pytest.mark.parametrize("car", [QuarterCar(), HalfCar(), FullCar()], ids=lambda c: c.name)
def test_each_corner_reads_its_own_sensors(car):
    """Each channel of each corner against the measurement names and the geometry by hand:
    a swapped corner, a wrong sign of ``a``, ``b`` or the track, or the wrong road fails."""
    names = car.measurement_names()
    rng = np.random.default_rng(7)
    meas = rng.uniform(1.0, 2.0, len(names)) * rng.choice([-1.0, 1.0], len(names))
    value = dict(zip(names, meas, strict=True))
    wiring = corner_wiring(car)
    p = wiring.as_array()
    for j, expected in enumerate(_corner_points(car)):
        for c, channel in enumerate(CORNER_MEAS.sizes):
            want = sum(coef * value[n] for n, coef in expected[channel].items())
            assert corner_signal(meas, p, 0, j, c) == pytest.approx(want, rel=1e-14), channel


def test_a_one_term_channel_is_the_measurement_bit_for_bit():
    car = FullCar()
    meas = np.random.default_rng(3).normal(size=car.measurement_layout().size) * 1e-7
    p = corner_wiring(car).as_array()
    lay = car.measurement_layout()
    for j in range(4):
        assert corner_signal(meas, p, 0, j, 6) == meas[lay.offset("stroke_dot") + j]


def _step(ctrl, meas, dt=1e-4):
    m = ctrl.n_corners
    v, rec = np.zeros(m), np.zeros(len(ctrl.record_names))
    ctrl.kernel(0, 0.0, dt, meas, ctrl.params(), ctrl.initial_state(), v, rec)
    return v, rec


def _full_car_meas(car, **signals):
    names = car.measurement_names()
    meas = np.zeros(len(names))
    for n, x in signals.items():
        meas[names.index(n)] = x
    return meas


def test_two_state_laws_decide_per_corner_from_that_corners_signals():
    """Full car: a pitch rate (nose up) moves the front body points up and the rear down, a
    roll rate the left up; each damper's rod velocity is set apart, so each corner's decision
    is the quarter car's rule on its own body-point velocity and acceleration."""
    car = FullCar()
    tf = car.track_front / 2
    # body-point velocities: fl = h + a p + tf r, fr = h + a p - tf r, rl = h - b p + tr r, ...
    h, pr, rr = 0.01, 0.05, 0.2
    vel = [h + car.a * pr + tf * rr, h + car.a * pr - tf * rr, h - car.b * pr + tf * rr,
           h - car.b * pr - tf * rr]  # fmt: skip
    strokes = [0.3, 0.3, -0.3, 0.3]
    acc = {"heave_ddot": -1.0, "pitch_ddot": 2.0, "roll_ddot": -3.0}
    a = [-1.0 + car.a * 2.0 - tf * 3.0, -1.0 + car.a * 2.0 + tf * 3.0,
         -1.0 - car.b * 2.0 - tf * 3.0, -1.0 - car.b * 2.0 + tf * 3.0]  # fmt: skip
    meas = _full_car_meas(car, heave_dot=h, pitch_dot=pr, roll_dot=rr, **acc,
                          **{f"stroke_dot_{n}": s for n, s in zip(car.damper_names, strokes,
                                                                   strict=True)})  # fmt: skip
    sky = [5.0 if vj * sj > 0 else 0.0 for vj, sj in zip(vel, strokes, strict=True)]
    add = [5.0 if aj * sj > 0 else 0.0 for aj, sj in zip(a, strokes, strict=True)]
    assert sky != add and len(set(sky)) == 2 and len(set(add)) == 2
    assert _step(_build("skyhook-onoff", car), meas)[0].tolist() == sky
    assert _step(_build("add", car), meas)[0].tolist() == add
    # sh-add: per-corner alpha; a huge alpha is the skyhook rule, a tiny one the ADD rule
    from semiactive.control.laws import SHADD

    mixed = SHADD(v_on=5.0, alpha=(1e6, 1e-6, 1e6, 1e-6), wiring=corner_wiring(car))
    v, rec = _step(mixed, meas)
    assert v.tolist() == [sky[0], add[1], sky[2], add[3]]
    assert rec[4:].tolist() == [0.0, 1.0, 0.0, 1.0]  # the "add" records, per corner


def test_hook_laws_use_each_corners_gains_and_wheel():
    """Half car: the wanted forces are ``c_sky_j x2_j'`` at the body point and ``-c_gnd_j
    x1_j'`` at the wheel of each axle, with the gains of each axle's own quarter car."""
    from semiactive.control.laws import critical_gains

    car = HalfCar()
    fc, rc = car.corner_cars()
    assert fc.m2 == pytest.approx(car.m_body * car.b / (car.a + car.b))
    assert fc.m2 + rc.m2 == pytest.approx(car.m_body) and fc.k2 == car.k_front
    v1, xd = (-0.3, -0.4), (0.5, 0.6)
    meas = _full_car_meas(car, heave_dot=0.1, pitch_dot=-0.2, x_front_dot=v1[0], x_rear_dot=v1[1],
                          stroke_dot_front=xd[0], stroke_dot_rear=xd[1])  # fmt: skip
    v2 = (0.1 - 0.2 * car.a, 0.1 + 0.2 * car.b)  # body points: front down, rear up
    sky = make_controller("skyhook", vehicle=car)
    gnd = make_controller("groundhook", vehicle=car)
    f_sky = _step(sky, meas)[1][:2]
    f_gnd = _step(gnd, meas)[1][:2]
    gains = [critical_gains(fc), critical_gains(rc)]
    want_sky = [g[0] * v if v * x > 0 else 0.0 for g, v, x in zip(gains, v2, xd, strict=True)]
    want_gnd = [-g[1] * v if -v * x > 0 else 0.0 for g, v, x in zip(gains, v1, xd, strict=True)]
    assert f_sky.tolist() == pytest.approx(want_sky, rel=1e-14)
    assert f_gnd.tolist() == pytest.approx(want_gnd, rel=1e-14)
    assert want_sky[0] == 0.0 and want_sky[1] != 0.0 and all(g != 0.0 for g in want_gnd)
    assert sky.record_names == ("f_c_front", "f_c_rear", "z_hat_front", "z_hat_rear")


def test_modal_skyhook_shares_the_body_forces_by_least_squares():
    """Full car: ``P C q_body'`` from NumPy's least squares on the dampers' action on the body
    (from the geometry by hand), each share kept where its damper can produce it."""
    car = FullCar()
    tf, tr = car.track_front / 2, car.track_rear / 2
    hb = np.array([[1, 1, 1, 1], [car.a, car.a, -car.b, -car.b], [tf, -tf, tr, -tr]])
    ctrl = make_controller("modal-skyhook", vehicle=car)
    c = np.array(ctrl.gains)
    assert c[0] == pytest.approx(2 / math.sqrt(2) * math.sqrt(2 * (car.k_front + car.k_rear)
                                                               * car.m_body))  # fmt: skip
    qd = np.array([0.1, -0.05, 0.08])
    strokes = np.array([0.2, -0.2, 0.2, 0.2])
    meas = _full_car_meas(car, heave_dot=qd[0], pitch_dot=qd[1], roll_dot=qd[2],
                          **{f"stroke_dot_{n}": s for n, s in zip(car.damper_names, strokes,
                                                                   strict=True)})  # fmt: skip
    f = np.linalg.lstsq(hb, c * qd, rcond=None)[0]
    want = np.where(f * strokes > 0, f, 0.0)
    assert np.count_nonzero(want) in (1, 2, 3)
    np.testing.assert_allclose(_step(ctrl, meas)[1][:4], want, rtol=1e-12, atol=1e-9)
    heave_only = make_controller("modal-skyhook", vehicle=car, c_pitch=0.0, c_roll=0.0)
    f0 = np.linalg.lstsq(hb, np.array([c[0] * qd[0], 0.0, 0.0]), rcond=None)[0]
    np.testing.assert_allclose(
        _step(heave_only, meas)[1][:4], np.where(f0 * strokes > 0, f0, 0.0), rtol=1e-12, atol=1e-9
    )
    # heave alone, no pitch or roll moment: the axles share it as b : a, the sides equally
    assert f0.sum() == pytest.approx(c[0] * qd[0], rel=1e-12)
    assert f0[0] / f0[2] == pytest.approx(car.b / car.a, rel=1e-12)
    assert f0[0] == pytest.approx(f0[1], rel=1e-14)


def test_modal_gains_are_the_quarter_cars_skyhook_gain_on_the_quarter_car():
    from semiactive.control.laws import critical_gains

    assert modal_gains(QuarterCar()) == (critical_gains(QuarterCar())[0],)


def _axle_gain(K_half, car):
    """The half car's gain (``2 x 8`` on ``[heave, pitch, xf, xr]`` and rates) on each axle's
    ``[x_wheel, x_body point]`` and rates."""
    # q_body = T^-1 [y_f, y_r] with y_f = heave + a pitch, y_r = heave - b pitch
    T = np.array([[1.0, car.a], [1.0, -car.b]])
    Ti = np.linalg.inv(T)
    out = []
    for j, (wheel, point) in enumerate(((2, 0), (3, 1))):
        row = []
        for part in (0, 4):
            body = K_half[j, part : part + 2] @ Ti  # gains on [y_f, y_r]
            row += [K_half[j, part + wheel], body[point]]
        out.append(row)
    return np.array(out)  # [x1, x2, x1', x2'] per axle


def test_the_whole_vehicle_lqr_of_a_decoupled_half_car_is_its_quarter_cars_lqr():
    """With pitch inertia ``m a b`` each axle's body point moves on its own: the LQR of the
    whole car must be block-diagonal and each block the LQR of that axle's quarter car."""
    car = HalfCar(i_pitch=HalfCar().m_body * HalfCar().a * HalfCar().b)
    axle = _axle_gain(lqr_gain(car), car)
    for j, quarter in enumerate(car.corner_cars()):
        k_q = lqr_gain(quarter)
        scale = np.max(np.abs(k_q))
        np.testing.assert_allclose(axle[j], k_q, rtol=0, atol=1e-7 * scale)
    lqr = make_controller("lqr-clipped", vehicle=car)
    assert np.asarray(lqr.K).shape == (2, 8) and lqr.record_names[0] == "f_lqr_front"


class Delayed(Road):
    """``road`` ``delay`` seconds later: what a half car's rear wheel meets."""

    name = "delayed"

    def __init__(self, road, delay):
        self.road, self.delay = road, delay

    def profile(self, t):
        return self.road.profile(np.asarray(t, dtype=float) - self.delay)

    def to_config(self):
        return {"road": self.name}


def _decoupled_half_car_against_its_quarter_cars(name, duration):
    """Per axle, how far the decoupled half car is from that axle's quarter car: the largest
    difference of the body point, the wheel and the damper force, each over its size, and of
    the voltage [V] once the road has reached the axle (before, the rear moves at the rounding
    level, 1e-21 m/s, and that sign decides a two-state law); and whether the damper worked."""
    half = HalfCar()
    car = HalfCar(i_pitch=half.m_body * half.a * half.b)
    road = ISO8608Road(road_class="C", seed=11)
    res = simulate(road, _build(name, car), duration=duration, vehicle=car, record_dt=1e-3)
    s = res.all_signals()
    roads = (road, Delayed(road, car.road_inputs()[1].delay))
    moving = s["t"] > car.road_inputs()[1].delay + 0.01
    out = {}
    for axle, quarter, r in zip(("front", "rear"), car.corner_cars(), roads, strict=True):
        q = simulate(r, _build(name, quarter), duration=duration, vehicle=quarter,
                     record_dt=1e-3).all_signals()  # fmt: skip
        y = s["heave"] + (car.a if axle == "front" else -car.b) * s["pitch"]  # the body point
        pairs = {"x2": (y, q["x2"]), "x1": (s[f"x_{axle}"], q["x1"]), "f": (s[f"f_{axle}"], q["f"])}
        out[axle] = {
            k: float(np.max(np.abs(a - b)) / np.max(np.abs(b))) for k, (a, b) in pairs.items()
        }
        out[axle]["v"] = float(np.max(np.abs(s[f"v_{axle}"][moving] - q["v"][moving])))
        out[axle]["v_max"] = float(np.max(q["v"]))
    return out


def _assert_two_quarter_cars(gaps) -> None:
    for axle, gap in gaps.items():
        assert gap["v_max"] > 0.0, axle  # the law commanded something
        assert max(gap["x2"], gap["x1"], gap["f"]) <= 1e-6, (axle, gap)
        assert gap["v"] <= 1e-9, (axle, gap)


def test_a_decoupled_half_car_is_two_quarter_cars_under_two_state_skyhook():
    gaps = _decoupled_half_car_against_its_quarter_cars("skyhook-onoff", 1.0)
    _assert_two_quarter_cars(gaps)
    assert set(gaps) == {"front", "rear"}


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in PER_CORNER if n != "skyhook-onoff"])
def test_a_decoupled_half_car_is_two_quarter_cars(name):
    gaps = _decoupled_half_car_against_its_quarter_cars(name, 1.0)
    _assert_two_quarter_cars(gaps)
    assert set(gaps) == {"front", "rear"}


def _roll_and_pitch(name) -> tuple[float, float]:
    """The largest |roll| and |pitch| [rad] of a symmetric full car on identical tracks."""
    car = FullCar()
    road = ISO8608Road(road_class="C", seed=5)
    s = simulate([road, road], _build(name, car), duration=1.0, vehicle=car,
                 record_dt=1e-3).all_signals()  # fmt: skip
    return float(np.max(np.abs(s["roll"]))), float(np.max(np.abs(s["pitch"])))


def test_a_symmetric_full_car_on_identical_tracks_does_not_roll_under_modal_skyhook():
    roll, pitch = _roll_and_pitch("modal-skyhook")
    assert pitch > 1e-3  # it moves
    assert roll < 1e-7 * pitch


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in EVERY_CAR if n != "modal-skyhook"])
def test_a_symmetric_full_car_on_identical_tracks_does_not_roll(name):
    roll, pitch = _roll_and_pitch(name)
    assert pitch > 1e-3  # it moves
    assert roll < 1e-7 * pitch


@pytest.mark.slow  # a compilation of its own (the quick suite runs modal-skyhook on the full car)
def test_modal_skyhook_on_the_quarter_car_is_skyhook():
    """The same forces to the rounding of the engine's fast-math (skyhook's ``alpha sky + (1 -
    alpha) gnd`` may be reassociated: 1e-15 of f_c, 3e-13 of v measured over 2 s)."""
    road = ISO8608Road(road_class="C", seed=2)
    a = simulate(road, make_controller("skyhook"), duration=0.5).all_signals()
    b = simulate(road, make_controller("modal-skyhook"), duration=0.5).all_signals()
    assert np.count_nonzero(a["f_c"]) > 1000
    for k in ("x1", "x2", "v", "f", "f_c", "z_hat"):
        np.testing.assert_allclose(b[k], a[k], rtol=0, atol=1e-11 * np.max(np.abs(a[k])))


def test_every_car_law_is_listed_for_any_car_and_others_refuse_with_one_line():
    for name in EVERY_CAR:
        assert CONTROLLERS.get(name).vehicles is None
    for name in ("hinf", "adaptive"):
        with pytest.raises(InputError, match="designed for the quarter car"):
            make_controller(name, vehicle=FullCar())
    sky = make_controller("skyhook", vehicle=HalfCar())
    with pytest.raises(InputError, match="built for the half car's corners, not this full"):
        sky.check_vehicle(FullCar())
    with pytest.raises(InputError, match="built for the half car's corners"):
        simulate(ISO8608Road(), sky, duration=0.1, vehicle=FullCar())
    # another half car: its sensors are where the design put them (a mismatch study's case)
    sky.check_vehicle(HalfCar(m_body=700.0, a=1.2))


def test_the_full_car_lqr_force_is_minus_k_xi_at_each_damper():
    """The kernel's LQR force per damper against NumPy's ``-K [q - S d, q']`` on random
    measurements (S = -K^-1 L solved here), and the dissipative clip per damper."""
    car = FullCar()
    ctrl = make_controller("lqr-clipped", vehicle=car)
    lay = car.measurement_layout()
    meas = np.random.default_rng(9).normal(size=lay.size) * 1e-2
    _, _, K, _, L = car.matrices()
    S = np.linalg.solve(K, -L)
    q, qd, d = meas[lay.slice("q")], meas[lay.slice("q_dot")], meas[lay.slice("d")]
    f = -np.asarray(ctrl.K) @ np.concatenate([q - S @ d, qd])
    _, rec = _step(ctrl, meas)
    np.testing.assert_allclose(rec[:4], f, rtol=1e-12)
    xd = meas[lay.slice("stroke_dot")]
    np.testing.assert_allclose(rec[4:8], np.where(f * xd > 0, f, 0.0), rtol=1e-12)
    assert 0 < np.count_nonzero(rec[4:8]) < 4


@pytest.mark.parametrize(
    ("build", "message"),
    [(lambda: make_controller("modal-skyhook", vehicle=HalfCar(), c_roll=1.0),
      "the half car has no roll"),
     (lambda: make_controller("hybrid", vehicle=HalfCar(), c_sky=np.ones((2, 2))),
      r"c_sky: one value or one per corner \(2\), got shape \(2, 2\)"),
     (lambda: make_controller("hybrid", vehicle=HalfCar(), alpha=(0.1, 0.2)),
      r"alpha must be a number in \[0, 1\]"),
     (lambda: make_controller("skyhook", vehicle=FullCar(), c_gnd=(1.0, 2.0, 3.0)),
      r"c_gnd: one value or one per corner \(4\)")],
)  # fmt: skip
def test_bad_per_corner_options_are_one_line(build, message):
    with pytest.raises(InputError, match=message) as exc:
        build()
    assert "\n" not in str(exc.value)


def test_an_lqr_built_by_hand_must_fit_its_car():
    from semiactive.control.laws import LQRClipped, static_shift
    from semiactive.models.dampers import default_damper

    car, damper = HalfCar(), default_damper()
    wiring = corner_wiring(car)
    with pytest.raises(InputError, match="needs its static shift"):
        LQRClipped(lqr_gain(car), damper, wiring=wiring).params()
    with pytest.raises(InputError, match=r"needs K of 2 x 8"):
        LQRClipped(lqr_gain(QuarterCar()), damper, shift=static_shift(car), wiring=wiring).params()
    with pytest.raises(InputError, match=r"static shift of the half car is 4 x 2"):
        LQRClipped(lqr_gain(car), damper, shift=np.ones((4, 1)), wiring=wiring).params()
