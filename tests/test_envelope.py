"""Fit envelopes: what a parameter file records of the tests it was fitted on, and the warning
when a run or a test leaves that range."""

import math
import tomllib
import warnings
from dataclasses import replace

import numpy as np
import pytest

from semiactive import simulate
from semiactive.cli.main import main
from semiactive.core.errors import EnvelopeWarning, InputError
from semiactive.ident.identification import evaluate, rig_envelope
from semiactive.ident.rigdata import RigTest
from semiactive.models.dampers import PLACEHOLDER_LUGRE, damper_toml, load_damper
from semiactive.models.envelope import (
    ENVELOPE_MARGIN,
    FitEnvelope,
    Motion,
    envelope_of,
    forget_envelope_warnings,
    motion_of,
    outside_envelope,
    stroke_frequency,
    warn_outside_envelope,
)
from semiactive.models.roads import BumpRoad


@pytest.fixture(autouse=True)
def _fresh_warnings():
    forget_envelope_warnings()


def sine_test(amp, freq, volt, name=None, dt=0.002, cycles=3.0):
    """A rig test of a sine stroke ``amp`` [m] at ``freq`` [Hz] and ``volt`` [V], its force
    from the placeholder damper."""
    t = np.arange(int(cycles / freq / dt) + 1) * dt
    w = 2 * np.pi * freq
    x, xd = amp * np.sin(w * t), amp * w * np.cos(w * t)
    v = np.full(t.size, volt)
    f = PLACEHOLDER_LUGRE.rig_force(x, xd, v, dt)
    return RigTest(name or f"{amp * 1e3:g}mm{freq:g}Hz{volt:g}V", t, x, xd, f, v)


def envelope(**change):
    base = dict(amplitude_m=(0.010, 0.025), velocity_m_s=(0.02, 0.08),
                frequency_hz=(0.1, 1.0), voltage_v=(0.0, 5.0), tests=4)  # fmt: skip
    return FitEnvelope(**{**base, **change})


def test_motion_of_a_sine_is_its_amplitude_peak_velocity_and_frequency():
    amp, freq = 0.012, 1.5
    test = sine_test(amp, freq, 2.5, dt=1e-4)
    m = motion_of(test.x, test.x_dot, test.t, test.voltage)
    assert m.amplitude == pytest.approx(amp, rel=1e-6)
    assert m.velocity == pytest.approx(amp * 2 * np.pi * freq, rel=1e-6)
    assert m.frequency == pytest.approx(freq, rel=1e-3)
    assert m.voltage == (2.5, 2.5)
    # noise near mid-stroke adds no cycles
    noisy = test.x + 0.02 * amp * np.random.default_rng(0).standard_normal(test.t.size)
    assert stroke_frequency(noisy, test.t) == pytest.approx(freq, rel=1e-2)
    # a single bump crosses mid-stroke once upwards: no frequency
    t = np.linspace(0.0, 1.0, 1001)
    assert math.isnan(stroke_frequency(np.exp(-(((t - 0.5) / 0.1) ** 2)), t))


def test_envelope_of_tests_is_the_range_of_their_motions():
    tests = [sine_test(0.010, 1.0, 0.0), sine_test(0.025, 0.25, 5.0), sine_test(0.025, 0.5, 2.5)]
    env = rig_envelope(tests, "three sines")
    w = 2 * np.pi
    assert env.amplitude_m == pytest.approx((0.010, 0.025), rel=1e-3)
    assert env.velocity_m_s == pytest.approx((0.025 * w * 0.25, 0.025 * w * 0.5), rel=1e-3)
    assert env.frequency_hz == pytest.approx((0.25, 1.0), rel=1e-2)
    assert env.voltage_v == (0.0, 5.0) and env.tests == 3 and env.source == "three sines"
    # a test without a frequency makes the envelope's unknown: never checked
    m = Motion(0.01, 0.05, math.nan, (0.0, 1.0))
    env = envelope_of([m, Motion(0.02, 0.06, 1.0, (0.0, 2.0))])
    assert all(math.isnan(b) for b in env.frequency_hz)
    assert "frequency" not in outside_envelope(env, Motion(0.015, 0.05, 100.0, (0.0, 1.0)))


LOW, HIGH = 1 / 0.99, 1.01  # how far beyond the threshold: below it by 1 %, above it by 1 %


@pytest.mark.parametrize(
    ("quantity", "inside", "outside", "ratio", "phrase"),
    [
        ("amplitude", 0.010 / ENVELOPE_MARGIN * 1.01, 0.010 / ENVELOPE_MARGIN * 0.99, LOW,
         "stroke amplitude 7.92 mm (fitted 10-25 mm)"),
        ("amplitude", 0.025 * ENVELOPE_MARGIN * 0.99, 0.025 * ENVELOPE_MARGIN * 1.01, HIGH,
         "stroke amplitude 31.6 mm (fitted 10-25 mm)"),
        ("velocity", 0.08 * ENVELOPE_MARGIN * 0.99, 0.08 * ENVELOPE_MARGIN * 1.01, HIGH,
         "peak rod velocity 0.101 m/s (fitted 0.02-0.08 m/s)"),
        ("frequency", 0.1 / ENVELOPE_MARGIN * 1.01, 0.1 / ENVELOPE_MARGIN * 0.99, LOW,
         "stroke frequency 0.0792 Hz (fitted 0.1-1 Hz)"),
    ],
)  # fmt: skip
def test_a_quantity_is_outside_beyond_the_margin_on_either_side(quantity, inside, outside,
                                                                ratio, phrase):  # fmt: skip
    env = envelope()
    nominal = dict(amplitude=0.015, velocity=0.05, frequency=0.5, voltage=(0.0, 5.0))
    assert outside_envelope(env, Motion(**nominal)) == {}
    assert outside_envelope(env, Motion(**{**nominal, quantity: inside})) == {}
    found = outside_envelope(env, Motion(**{**nominal, quantity: outside}))
    assert list(found) == [quantity]
    assert found[quantity][0] == pytest.approx(ratio, rel=1e-9)
    assert found[quantity][1] == phrase


def test_voltage_beyond_the_fitted_range():
    env = envelope(voltage_v=(0.0, 2.0))
    nominal = dict(amplitude=0.015, velocity=0.05, frequency=0.5)
    assert outside_envelope(env, Motion(**nominal, voltage=(0.0, 2.4))) == {}
    assert outside_envelope(env, Motion(**nominal, voltage=(0.0, 5.0)))["voltage"][1] == \
        "voltage 5 V (fitted 0-2 V)"  # fmt: skip


def test_warns_once_per_envelope_and_quantity():
    env = envelope(source="the test's rig")
    fast = Motion(0.015, 1.0, 0.5, (0.0, 1.0))
    faster = Motion(0.015, 2.0, 0.5, (0.0, 1.0))
    with pytest.warns(EnvelopeWarning) as rec:
        found = warn_outside_envelope(env, [fast, faster], "a study")
    assert len(rec) == 1
    msg = str(rec[0].message)
    assert msg.startswith(
        "a study: the damper is driven outside the range it was fitted on "
        "(the test's rig): peak rod velocity 2 m/s (fitted 0.02-0.08 m/s)"
    )
    assert found == {"velocity": "peak rod velocity 2 m/s (fitted 0.02-0.08 m/s)"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the same quantity again: no warning
        assert warn_outside_envelope(env, [fast], "a study") == {
            "velocity": "peak rod velocity 1 m/s (fitted 0.02-0.08 m/s)"
        }
        assert warn_outside_envelope(None, [fast], "a study") == {}
    with pytest.warns(EnvelopeWarning, match="stroke amplitude 2 mm") as rec:
        warn_outside_envelope(env, [Motion(0.002, 1.0, 0.5, (0.0, 1.0))], "a study")
    assert "velocity" not in str(rec[0].message)  # warned before
    forget_envelope_warnings()
    with pytest.warns(EnvelopeWarning, match="peak rod velocity"):
        warn_outside_envelope(env, [fast], "a study")


def test_refuses_a_bad_envelope():
    with pytest.raises(InputError, match="amplitude_m must be 0 <= smallest <= largest"):
        envelope(amplitude_m=(0.03, 0.01))
    with pytest.raises(InputError, match="velocity_m_s must be"):
        envelope(velocity_m_s=0.1)
    with pytest.raises(InputError, match="tests must be an int >= 1"):
        envelope(tests=0)
    with pytest.raises(InputError, match="x.toml: missing key.s. voltage_v"):
        FitEnvelope.from_dict({k: v for k, v in envelope().to_dict().items() if k != "voltage_v"},
                              "x.toml")  # fmt: skip


def test_a_parameter_file_keeps_its_envelope(tmp_path):
    """Written and read back, the damper has its envelope; the envelope is not a parameter
    (dampers that differ only in it are equal; to_dict leaves it out)."""
    env = envelope(source="four tests")
    d = replace(PLACEHOLDER_LUGRE, envelope=env)
    assert d == PLACEHOLDER_LUGRE and "envelope" not in d.to_dict()
    path = tmp_path / "d.toml"
    path.write_text(damper_toml(d))
    table = tomllib.loads(path.read_text())["envelope"]
    assert table["amplitude_m"] == [0.010, 0.025] and table["margin"] == ENVELOPE_MARGIN
    back = load_damper(path)
    assert back.envelope == env and back == PLACEHOLDER_LUGRE
    bad = path.read_text().replace("tests = 4", "tests = 0")
    path.write_text(bad)
    with pytest.raises(InputError, match=r"d.toml \[envelope\]: envelope tests must be"):
        load_damper(path)


def test_simulate_warns_when_the_run_leaves_the_envelope():
    """The bump drives the rod at about 0.35 m/s, beyond a rig's 0.08 m/s; a damper without an
    envelope, or with one that covers the run, does not warn."""
    env = envelope(source="slow tests")
    with pytest.warns(EnvelopeWarning, match=r"simulate: .*peak rod velocity 0\.\d+ m/s "
                      r"\(fitted 0\.02-0\.08 m/s\)"):  # fmt: skip
        res = simulate(BumpRoad(), duration=1.5, damper=replace(PLACEHOLDER_LUGRE, envelope=env))
    m = res.damper_motions()[0]
    x = res.x2 - res.x1  # the quarter car's stroke, written out
    assert m.amplitude == pytest.approx(np.ptp(x) / 2, rel=1e-12)
    assert m.velocity == pytest.approx(np.max(np.abs(res.x2_dot - res.x1_dot)), rel=1e-12)
    wide = envelope(amplitude_m=(1e-4, 1.0), velocity_m_s=(1e-4, 10.0), frequency_hz=(0.01, 100.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(BumpRoad(), duration=1.5, damper=replace(PLACEHOLDER_LUGRE, envelope=wide))
        simulate(BumpRoad(), duration=1.5, damper=PLACEHOLDER_LUGRE)


def test_evaluate_warns_for_a_test_outside_and_the_cli_says_it_in_one_line(tmp_path, capsys):
    fitted = [sine_test(0.010, 1.0, 0.0), sine_test(0.025, 0.25, 5.0)]
    d = replace(PLACEHOLDER_LUGRE, envelope=rig_envelope(fitted, "two sines"))
    small = sine_test(0.002, 1.0, 2.5, name="2mm1Hz.txt")
    with pytest.warns(EnvelopeWarning, match=r"evaluate: .*\(two sines\): stroke amplitude 2 mm"):
        evaluate(d, [small])
    path = tmp_path / "d.toml"
    path.write_text(damper_toml(d))
    data = np.column_stack([small.t, 1e3 * small.x, 1e3 * small.x_dot, small.force])
    np.savetxt(tmp_path / "2mm1Hz0x5A.txt", data)
    for _ in range(2):  # each command warns again
        code = main(["evaluate", str(path), str(tmp_path / "2mm1Hz0x5A.txt")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 0 and len(err) == 1, err
        assert err[0].startswith(
            "semiactive: warning: evaluate: the damper is driven outside "
            "the range it was fitted on (two sines): stroke amplitude 2 mm"
        )
