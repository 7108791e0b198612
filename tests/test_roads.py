"""Tests of the road profiles (27)-(29), against closed forms and statistical theory."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import welch

from semiactive.core.errors import InputError
from semiactive.models.roads import (
    PAPER_DURATION,
    ROAD_NAMES,
    BumpRoad,
    CsvRoad,
    FilteredWhiteNoiseRoad,
    ISO8608Road,
    PaperRoad,
    Road,
    SineRoad,
    make_road,
    road_from_config,
)

ISO_GD0_C = 256e-6  # ISO 8608 class C geometric mean Gd(n0) [m^3]
N0 = 0.1  # ISO 8608 reference spatial frequency [cycle/m]


def third_octave_band_ratios(n, g_measured, g_model, n_lo, n_hi):
    """Ratios of band means, measured / model, over third-octave bands centred in [n_lo, n_hi].

    Band centres are ``0.1 * 2**(k/3)`` cycle/m (preferred-number style, through n0), edges at
    ``centre * 2**(+-1/6)``; the measured and the model PSD are averaged over the same Welch
    bins, so the comparison is free of any band-shape bias. Averaging over a band multiplies the
    number of degrees of freedom by the number of bins, which is what makes a +-15 % test sound.
    """
    k = np.arange(-60, 60)
    centres = 0.1 * 2.0 ** (k / 3.0)
    centres = centres[(centres >= n_lo * (1 - 1e-9)) & (centres <= n_hi * (1 + 1e-9))]
    out = []
    for c in centres:
        m = (n >= c * 2.0 ** (-1 / 6)) & (n < c * 2.0 ** (1 / 6))
        assert m.sum() >= 3, f"band at {c} cycle/m has too few Welch bins"
        out.append(g_measured[m].mean() / g_model[m].mean())
    return centres, np.array(out)


def bartlett_sd_ar1(phi: float, lag: int, n: int) -> float:
    """Bartlett's large-sample standard deviation of the lag-``lag`` autocorrelation of AR(1)."""
    p2 = phi**2
    var = ((1 + p2) * (1 - p2**lag) / (1 - p2) - 2 * lag * p2**lag) / n
    return math.sqrt(var)


# -- the ISO 8608 generator ----------------------------------------------------------------------
def test_iso8608_class_c_spatial_psd_and_variance():
    """2000 s of class C at 20 m/s: PSD within 15 % of Gd(n0)(n/n0)^-2, variance within 10 %."""
    u, fs, duration = 20.0, 1000.0, 2000.0
    road = ISO8608Road("C", u=u, seed=0)
    t = np.arange(int(duration * fs)) / fs
    d = road.profile(t)

    f, g_f = welch(d, fs=fs, nperseg=2**15)  # one-sided temporal PSD [m^2/Hz]
    n = f / u  # spatial frequency [cycle/m]
    g_n = u * g_f  # one-sided spatial PSD [m^3]
    iso_line = np.zeros_like(n)
    iso_line[1:] = ISO_GD0_C * (n[1:] / N0) ** -2
    centres, ratio = third_octave_band_ratios(n, g_n, iso_line, 0.05, 5.0)
    assert len(centres) == 20
    err = ratio - 1.0
    print("ISO C band errors [%]:", np.round(100 * err, 1).tolist())
    assert np.all(np.abs(err) < 0.15), dict(zip(centres.round(3), err.round(3), strict=True))

    # integral of the model PSD Gd(n0) n0^2 / (n^2 + n_cut^2) over 0 < n < inf
    var_model = ISO_GD0_C * N0**2 * math.pi / (2 * 0.01)
    var_err = d.var() / var_model - 1.0
    print(f"ISO C variance error: {100 * var_err:.2f} %")
    assert abs(var_err) < 0.10


def test_iso8608_classes_scale_by_four():
    t = np.linspace(0.0, 5.0, 501)
    base = ISO8608Road("A", seed=4).profile(t)
    for i, letter in enumerate("BCDEFGH", start=1):
        np.testing.assert_allclose(ISO8608Road(letter, seed=4).profile(t), 2.0**i * base)


# -- the literal road (29) -----------------------------------------------------------------------
def test_literal_road_variance_autocorrelation_and_psd():
    gq, u, n0, dt, duration = 16e-6, 20.0, 0.1, 1e-3, 1000.0
    road = FilteredWhiteNoiseRoad(Gq=gq, u=u, n0=n0, seed=11, dt_road=dt)
    t = np.arange(int(duration / dt) + 1) * dt
    z = road.profile(t)
    a = 2 * math.pi * u * n0
    var_theory = gq * u / (2 * a)

    # sample variance of an OU process: relative sd ~ sqrt(2 / (a T)); allow 4 sd
    rel_sd = math.sqrt(2.0 / (a * duration))
    assert abs(z.var() / var_theory - 1.0) < 4 * rel_sd

    zc = z - z.mean()
    c0 = np.dot(zc, zc) / zc.size
    phi = math.exp(-a * dt)
    for lag in (1, 20, 50, 100, 200):
        r = np.dot(zc[:-lag], zc[lag:]) / zc.size / c0
        sd = bartlett_sd_ar1(phi, lag, zc.size)
        assert abs(r - math.exp(-a * lag * dt)) < 5 * sd + 1e-4, (lag, r)

    # one-sided spatial PSD of (29) with unit two-sided white noise: Gq / (2 pi^2 (n^2 + n0^2))
    f, g_f = welch(z, fs=1 / dt, nperseg=2**14)
    n = f / u
    model = gq / (2 * math.pi**2 * (n**2 + n0**2))
    _, ratio = third_octave_band_ratios(n, u * g_f, model, 0.05, 2.5)
    assert np.all(np.abs(ratio - 1.0) < 0.15)


def test_exact_discretisation_matches_recursion():
    """Grid values are the exact OU recursion driven by default_rng(seed).standard_normal."""
    gq, u, n0, dt, seed = 16e-6, 20.0, 0.1, 2e-3, 8
    road = FilteredWhiteNoiseRoad(Gq=gq, u=u, n0=n0, seed=seed, dt_road=dt)
    a = 2 * math.pi * u * n0
    var = gq * u / (2 * a)
    e = np.random.default_rng(seed).standard_normal(999)
    z = [0.0]
    for ek in e:
        z.append(math.exp(-a * dt) * z[-1] + math.sqrt(var * (1 - math.exp(-2 * a * dt))) * ek)
    np.testing.assert_allclose(road.profile(np.arange(1000) * dt), z, rtol=1e-12, atol=1e-15)


# -- reproducibility -----------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32), st.integers(0, 3000), st.integers(0, 3000))
def test_numpy_standard_normal_prefix_property(seed, n1, n2):
    short, long = sorted((n1, n2))
    a = np.random.default_rng(seed).standard_normal(short)
    b = np.random.default_rng(seed).standard_normal(long)
    np.testing.assert_array_equal(a, b[:short])


RANDOM_ROADS = [
    FilteredWhiteNoiseRoad(seed=3),
    ISO8608Road("C", seed=3),
    FilteredWhiteNoiseRoad(seed=3, t_start=0.7),
]


@pytest.mark.parametrize(
    "make",
    [lambda r=r: type(r)(**_params(r)) for r in RANDOM_ROADS],
    ids=["paper-random", "iso-C", "paper-random-delayed"],
)
def test_same_realisation_on_any_grid(make):
    fine = np.arange(30001) * 1e-4  # 0 .. 3 s
    coarse = np.arange(10001) * 3e-4
    d_fine = make().profile(fine)
    d_coarse = make().profile(coarse)
    np.testing.assert_allclose(d_fine[::3], d_coarse, rtol=0, atol=1e-12)
    assert np.max(np.abs(d_fine)) > 0

    # prefix: a shorter request equals the start of a longer one, in either call order
    road = make()
    short = road.profile(fine[:1234])
    long = road.profile(fine)
    np.testing.assert_array_equal(short, long[:1234])
    road = make()
    long2 = road.profile(fine)
    short2 = road.profile(fine[:1234])
    np.testing.assert_array_equal(long2, long)
    np.testing.assert_array_equal(short2, short)


def _params(road: Road) -> dict:
    cfg = road.to_config()
    cfg.pop("road")
    return cfg


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.0, 40.0, allow_nan=False), min_size=1, max_size=20),
    st.floats(0.0, 60.0, allow_nan=False),
)
def test_result_does_not_depend_on_call_order(times, earlier):
    t = np.array(times)
    fresh = ISO8608Road("B", seed=9).profile(t)
    road = ISO8608Road("B", seed=9)
    road.profile([earlier])  # some unrelated earlier call that sizes the cache
    together = road.profile(t)
    one_by_one = np.array([road.profile(x) for x in t])
    np.testing.assert_array_equal(together, fresh)
    np.testing.assert_array_equal(one_by_one, fresh)


def test_seeds():
    t = np.linspace(0.0, 5.0, 2001)
    for cls in (FilteredWhiteNoiseRoad, ISO8608Road, PaperRoad):
        np.testing.assert_array_equal(cls(seed=5).profile(t), cls(seed=5).profile(t))
        a, b = cls(seed=5).profile(t), cls(seed=6).profile(t)
        assert np.max(np.abs(a - b)) > 0.1 * np.std(a)


def test_random_road_starts_at_t_start_from_zero():
    road = ISO8608Road("D", t_start=2.0, seed=1)
    t = np.linspace(0.0, 2.0, 101)
    np.testing.assert_array_equal(road.profile(t), 0.0)
    # continuous start: the first grid step is one N(0, var (1 - exp(-2 a dt))) increment
    sd_step = math.sqrt(road.variance * (1 - math.exp(-2 * road.rate * road.dt_road)))
    assert abs(road.profile(2.0 + road.dt_road)) < 6 * sd_step
    assert road.profile(2.0 + road.dt_road) != 0.0


def test_scalar_and_shape():
    road = FilteredWhiteNoiseRoad()
    assert road.profile(1.0).shape == ()
    assert road.profile(np.zeros((3, 4))).shape == (3, 4)
    assert road.profile(np.array([])).shape == (0,)


# -- deterministic roads -------------------------------------------------------------------------
@settings(max_examples=50, deadline=None)
@given(
    st.floats(1e-4, 0.2),
    st.floats(0.01, 2.0),
    st.floats(0.0, 20.0),
    st.lists(st.floats(0.0, 30.0, allow_nan=False), min_size=1, max_size=30),
)
def test_bump_closed_form(height, duration, t_start, times):
    road = BumpRoad(height=height, duration=duration, t_start=t_start)
    for t, d in zip(times, road.profile(times), strict=True):
        if t_start < t <= t_start + duration:
            expected = height * math.sin(math.pi * (t - t_start) / duration) ** 2
        else:
            expected = 0.0
        assert d == pytest.approx(expected, abs=1e-12 * height)


def test_bump_defaults_are_paper_shape():
    road = BumpRoad()
    t = np.linspace(0.5, 0.75, 1001)[1:]
    # 0.01 (1 - cos 8 pi t) of (27) shifted to start at 0.5 s (0.5 s is two periods of 4 Hz)
    np.testing.assert_allclose(road.profile(t), 0.01 * (1 - np.cos(8 * np.pi * t)), atol=1e-14)
    assert road.profile(0.625) == pytest.approx(0.02, abs=1e-15)
    assert road.profile(0.5) == 0.0 and road.profile(0.7501) == 0.0


@settings(max_examples=50, deadline=None)
@given(
    st.floats(1e-4, 0.1),
    st.floats(0.1, 20.0),
    st.floats(0.0, 10.0),
    st.floats(0.01, 10.0),
    st.lists(st.floats(0.0, 30.0, allow_nan=False), min_size=1, max_size=30),
)
def test_sine_closed_form(amplitude, frequency, t_start, length, times):
    road = SineRoad(amplitude, frequency, t_start, t_start + length)
    for t, d in zip(times, road.profile(times), strict=True):
        inside = t_start < t <= t_start + length
        expected = amplitude * math.sin(2 * math.pi * frequency * (t - t_start)) if inside else 0.0
        assert d == pytest.approx(expected, abs=1e-9 * amplitude)


def test_sine_defaults_are_paper_shape():
    t = np.linspace(0.0, 3.0, 3001)[1:]
    np.testing.assert_allclose(SineRoad().profile(t), 0.006 * np.sin(4 * np.pi * t), atol=1e-15)
    assert SineRoad().profile(0.0) == 0.0
    assert SineRoad(t_end=1.0).profile(1.2) == 0.0


# -- the paper's timeline ------------------------------------------------------------------------
def test_paper_road_deterministic_stages():
    road = PaperRoad(seed=2)
    assert road.name == "paper"
    assert PaperRoad.PAPER_DURATION == PAPER_DURATION == 22.0
    assert road.stages() == {
        "adaptation": (0.0, 11.0),
        "bump": (11.0, 14.0),
        "sine": (14.0, 19.0),
        "cgrade": (19.0, 22.0),
    }
    assert road.profile(11.125) == pytest.approx(0.02, abs=1e-12)
    tb = np.linspace(11.0, 11.25, 501)[1:]
    np.testing.assert_allclose(road.profile(tb), 0.01 * (1 - np.cos(8 * np.pi * tb)), atol=1e-15)
    t0 = np.linspace(11.25, 14.0, 1001)[1:]
    np.testing.assert_array_equal(road.profile(t0), 0.0)
    ts = np.linspace(14.0, 16.5, 1001)[1:]
    np.testing.assert_allclose(road.profile(ts), 0.006 * np.sin(4 * np.pi * ts), atol=1e-15)
    assert road.profile(14.125) == pytest.approx(0.006, abs=1e-12)
    t0 = np.linspace(16.5, 19.0, 1001)[1:]
    np.testing.assert_array_equal(road.profile(t0), 0.0)


def test_paper_road_random_stages():
    road = PaperRoad(seed=2)
    c0, c1 = (int(c.generate_state(1, np.uint64)[0]) for c in np.random.SeedSequence(2).spawn(2))
    var = 16e-6 / (4 * math.pi * 0.1)  # stationary variance of (29)

    ta = np.linspace(0.0, 10.5, 10501)
    np.testing.assert_array_equal(road.profile(ta), FilteredWhiteNoiseRoad(seed=c0).profile(ta))
    tf = np.linspace(10.5, 11.0, 501)
    window = 0.5 * (1 + np.cos(np.pi * (tf - 10.5) / 0.5))
    np.testing.assert_allclose(
        road.profile(tf), FilteredWhiteNoiseRoad(seed=c0).profile(tf) * window, atol=1e-15
    )
    # continuity at the start of the bump: |d| <= 6 sd * fade window near 11 s
    assert road.profile(11.0) == 0.0
    tn = np.linspace(10.99, 11.0, 11)
    bound = 6 * math.sqrt(var) * 0.5 * (1 + np.cos(np.pi * (tn - 10.5) / 0.5))
    assert np.all(np.abs(road.profile(tn)) <= bound + 1e-15)
    assert abs(road.profile(11.0 + 1e-4)) < 1e-6  # the bump starts with zero slope

    tc = np.linspace(19.0, 25.0, 6001)
    np.testing.assert_array_equal(
        road.profile(tc), FilteredWhiteNoiseRoad(seed=c1, t_start=19.0).profile(tc)
    )
    assert road.profile(19.0) == 0.0
    # the two random stages are different realisations
    a = road.profile(np.linspace(0.0, 3.0, 3001))
    b = road.profile(19.0 + np.linspace(0.0, 3.0, 3001))
    assert np.max(np.abs(a - b)) > 0.5 * math.sqrt(var)


def test_paper_road_iso_variant():
    road = PaperRoad(seed=1, random="ISO-c")
    assert road.random == "iso-C"
    c0, _ = (int(c.generate_state(1, np.uint64)[0]) for c in np.random.SeedSequence(1).spawn(2))
    t = np.linspace(0.0, 10.0, 1001)
    np.testing.assert_array_equal(road.profile(t), ISO8608Road("C", seed=c0).profile(t))
    assert road.profile(11.125) == pytest.approx(0.02, abs=1e-12)
    with pytest.raises(InputError, match="random"):
        PaperRoad(random="iso-Z")


# -- CSV roads -----------------------------------------------------------------------------------
def _write(tmp_path, text, name="road.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_round_trip(tmp_path):
    t = np.array([0.0, 0.5, 1.25, 3.0])
    d = np.array([0.0, 0.01, -0.004, 0.002])
    body = "".join(f"{a!r},{b!r}\n" for a, b in zip(t.tolist(), d.tolist(), strict=True))
    path = _write(tmp_path, " t , d \n" + body + "\n")
    road = CsvRoad.from_file(path)
    assert road.name == "road.csv"
    assert road.t_end == 3.0
    np.testing.assert_array_equal(road.profile(t), d)
    mid = (t[:-1] + t[1:]) / 2
    np.testing.assert_allclose(road.profile(mid), (d[:-1] + d[1:]) / 2, atol=1e-17)
    np.testing.assert_array_equal(road.profile([-1.0, 10.0]), [d[0], d[-1]])
    cfg = road.to_config()
    assert cfg == {"road": "file", "path": str(path)}
    again = road_from_config(json.loads(json.dumps(cfg)))
    np.testing.assert_array_equal(again.profile(mid), road.profile(mid))
    assert make_road(str(path)).t_end == 3.0


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("tt,disp\n0,0\n1,0\n", r"road\.csv line 1: no column t \[s\], d \[m\] in the header"),
        ("time,disp\n0,0\n1,0\n", r"road\.csv line 1: no column d \[m\] in the header 'time,disp'"),
        ("", r"road\.csv: empty road file \(expected a header such as 't \[s\], d \[m\]'\)"),
        ("# only a comment\n\n", r"road\.csv: empty road file"),
        (
            "t[s],d[N]\n0,0\n1,0\n",
            r"road\.csv line 1: column 'd\[N\]' is a length; 'N' is not a unit",
        ),
        ("t[m],d[m]\n0,0\n1,0\n", r"road\.csv line 1: column 't\[m\]' is a time"),
        ("t,d,t\n0,0,0\n1,0,1\n", r"road\.csv line 1: column 't' is given twice"),
        ("t,d\n0,0\n1,0\n2,0\n3,nan\n", r"road\.csv line 5: d is not a finite number: 'nan'"),
        ("t,d\n0,0\nabc,0\n", r"road\.csv line 3: t is not a finite number: 'abc'"),
        ("t,d\n0,0\n1,inf\n", r"road\.csv line 3: d is not a finite number: 'inf'"),
        (
            "t,d\n0,0\n1,0\n2,0\n3,0\n3.1,0\n3.2,0\n3.2,0\n",
            r"road\.csv line 8: time does not increase \(3\.2 s after 3\.2 s\)",
        ),
        ("t,d\n0,0\n2,0\n1,0\n", r"road\.csv line 4: time does not increase \(1 s after 2 s\)"),
        ("t,d\n0,0\n# a comment\n\n2,0\n1,0\n", r"road\.csv line 6: time does not increase"),
        ("t,d\n0,0\n", r"road\.csv: needs at least 2 data rows, got 1"),
        ("t,d\n", r"road\.csv: needs at least 2 data rows, got 0"),
        ("t,d\n0,0\n1,0,5\n", r"road\.csv line 3: expected 2 values like the header, got 3"),
        ("t,d\n0,0\n1\n", r"road\.csv line 3: expected 2 values like the header, got 1"),
    ],
)
def test_csv_bad_inputs(tmp_path, text, pattern):
    path = _write(tmp_path, text)
    with pytest.raises(InputError, match=pattern) as info:
        CsvRoad.from_file(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))


def test_csv_missing_file(tmp_path):
    path = tmp_path / "road.csv"
    with pytest.raises(InputError) as info:
        make_road(str(path))
    assert str(info.value) == f"{path}: no such file"


def test_csv_from_arrays_validates():
    with pytest.raises(InputError, match="x.csv: time does not increase"):
        CsvRoad([0.0, 0.0], [0.0, 1.0], source="x.csv")
    with pytest.raises(InputError, match="x.csv: needs at least 2"):
        CsvRoad([0.0], [0.0], source="x.csv")


# -- names, configuration, validation ------------------------------------------------------------
def test_make_road_names():
    expected = {
        "paper": PaperRoad,
        "paper-random": FilteredWhiteNoiseRoad,
        "bump": BumpRoad,
        "sine": SineRoad,
    }
    assert set(ROAD_NAMES) == set(expected) | {f"iso-{c}" for c in "ABCDEFGH"}
    for name in ROAD_NAMES:
        road = make_road(name, seed=4)
        assert road.name == name
        assert isinstance(road, expected.get(name, ISO8608Road))
        assert isinstance(road, Road)
        if hasattr(road, "seed"):
            assert road.seed == 4
    assert make_road("iso-e").road_class == "E"
    assert make_road("ISO-e").name == "iso-E"


def test_make_road_unknown():
    with pytest.raises(InputError) as info:
        make_road("xyz")
    assert str(info.value) == (
        "unknown road 'xyz' (choose paper, paper-random, bump, sine, iso-A..iso-H or a FILE.csv)"
    )
    with pytest.raises(InputError, match="unknown road 'iso-Z'"):
        make_road("iso-Z")


@pytest.mark.parametrize("name", ROAD_NAMES)
def test_config_round_trip(name):
    road = make_road(name, seed=7)
    cfg = road.to_config()
    assert cfg["road"] == name
    restored = road_from_config(json.loads(json.dumps(cfg, allow_nan=False)))
    assert restored == road
    t = np.linspace(0.0, 23.0, 2301)
    np.testing.assert_array_equal(restored.profile(t), road.profile(t))


def test_stages_empty_for_other_roads():
    for road in (BumpRoad(), SineRoad(), ISO8608Road(), FilteredWhiteNoiseRoad()):
        assert road.stages() == {}


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: FilteredWhiteNoiseRoad(Gq=-1.0), "Gq"),
        (lambda: FilteredWhiteNoiseRoad(u=0.0), "u"),
        (lambda: FilteredWhiteNoiseRoad(n0=float("nan")), "n0"),
        (lambda: FilteredWhiteNoiseRoad(dt_road=0.0), "dt_road"),
        (lambda: FilteredWhiteNoiseRoad(t_start=-1.0), "t_start"),
        (lambda: FilteredWhiteNoiseRoad(seed=-1), "seed"),
        (lambda: FilteredWhiteNoiseRoad(seed=1.5), "seed"),
        (lambda: ISO8608Road(seed=True), "seed"),
        (lambda: ISO8608Road("Q"), "road_class"),
        (lambda: ISO8608Road(n_cut=0.1), "n_cut"),
        (lambda: ISO8608Road(u=-3.0), "u"),
        (lambda: BumpRoad(height=0.0), "height"),
        (lambda: BumpRoad(duration=-1.0), "duration"),
        (lambda: SineRoad(frequency=0.0), "frequency"),
        (lambda: SineRoad(amplitude=float("inf")), "amplitude"),
        (lambda: SineRoad(t_start=2.0, t_end=1.0), "t_end"),
        (lambda: PaperRoad(seed="x"), "seed"),
        (lambda: road_from_config({"road": "bump", "hieght": 1.0}), "bump"),
    ],
)
def test_validation(factory, field):
    with pytest.raises(InputError, match=field) as info:
        factory()
    assert "\n" not in str(info.value)


def test_iso_unknown_class_message_lists_classes():
    with pytest.raises(InputError) as info:
        ISO8608Road("Q")
    assert "'Q'" in str(info.value) and "A-H" in str(info.value)


def test_non_finite_times_rejected():
    for road in (FilteredWhiteNoiseRoad(), BumpRoad(), PaperRoad()):
        with pytest.raises(InputError, match="finite"):
            road.profile([0.0, float("nan")])


def test_streamed_road_is_the_one_piece_grid_bit_for_bit():
    """A random road is generated in blocks (bounded memory); at its grid points it equals the
    grid of one filter over the whole normal stream (tests/naive.py), across block boundaries,
    also when read out of order (a jump back regenerates from the start)."""
    from naive import ou_grid

    road = FilteredWhiteNoiseRoad(seed=21)
    n = 600_000  # 600 s at dt_road = 1 ms: three blocks of 262 144 values
    ref = ou_grid(road.seed, road.rate, road.variance, road.dt_road, n)
    grid = road._grid()  # the stream the profile interpolates
    np.testing.assert_array_equal(grid.span(500_000, n - 1), ref[500_000:])
    np.testing.assert_array_equal(grid.span(0, 999), ref[:1000])
    np.testing.assert_array_equal(grid.span(0, n - 1), ref)
    # and the profile interpolates it (halfway between grid points: the mean of two values)
    t = road.t_start + (np.arange(1000, 1010) + 0.5) * road.dt_road
    np.testing.assert_allclose(road.profile(t), 0.5 * (ref[1000:1010] + ref[1001:1011]),
                               rtol=1e-9, atol=1e-15)  # fmt: skip


def test_track_realizations_are_the_documented_independent_seeds():
    """Track 0 is the road itself; track 1 of a seeded road is the same road with the seed
    SeedSequence([seed, 1]) (the docstring's definition, recomputed here), so it is neither
    track 0 nor the neighbouring seed's track 0; a deterministic road is the same on every
    track."""
    from dataclasses import replace

    from semiactive.models.roads import track_realization

    road = ISO8608Road("C", seed=4)
    assert track_realization(road, 0) is road
    child = int(np.random.SeedSequence([4, 1]).generate_state(1, dtype=np.uint64)[0])
    assert track_realization(road, 1) == replace(road, seed=child)
    t = np.linspace(0.0, 2.0, 2001)
    right = track_realization(road, 1).profile(t)
    for other in (road, ISO8608Road("C", seed=5), ISO8608Road("C", seed=3)):
        assert not np.array_equal(right, other.profile(t))
    bump = BumpRoad()
    assert track_realization(bump, 1) is bump
