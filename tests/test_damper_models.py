"""The damper model zoo: kernels against their NumPy twins, dissipation,
recovery of known parameters, model files, model selection by cross-validation."""

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semiactive import simulate
from semiactive.control.controllers import ConstantVoltage
from semiactive.core.errors import InputError
from semiactive.ident.identification import DamperIdentifier, IdentificationError
from semiactive.ident.model_selection import folds, rig_groups, select_model
from semiactive.ident.rigdata import RigTest
from semiactive.models.dampers import (
    DAMPER_MODELS,
    BoucWen,
    Dahl,
    LuGreStiffness,
    TanhDamper,
    damper_toml,
    load_damper,
    model_name,
    with_parameters,
)
from semiactive.models.roads import PaperRoad

import naive
from probes import DAMPERS_OF_EVERY_MODEL

TRUE = DAMPERS_OF_EVERY_MODEL


def rig_tests(d, noise=0.0, seed=0, cycles=2.0):
    """Sinusoidal rig tests of the UTFSM kind (10 mm at 1 Hz, 25 mm at 0.25 Hz and 0.5 Hz; 0,
    2.5 and 5 V), their force from the model ``d`` plus Gaussian noise of ``noise`` times each
    test's force range."""
    rng = np.random.default_rng(seed)
    out = []
    for amp, freq in ((0.010, 1.0), (0.025, 0.25), (0.025, 0.5)):
        for volt in (0.0, 2.5, 5.0):
            dt = 0.002
            t = np.arange(int((0.5 + cycles / freq) / dt)) * dt
            w = 2 * np.pi * freq
            x, xd = amp * np.sin(w * t), amp * w * np.cos(w * t)
            v = np.full(t.size, volt)
            f = d.rig_force(x, xd, v, dt)
            f = f + noise * np.ptp(f) * rng.standard_normal(t.size)
            name = f"{1e3 * amp:g}mm{freq:g}Hz{volt:g}V".replace(".", "x")
            out.append(RigTest(name, t, x, xd, f, v))
    return out


@pytest.mark.parametrize("name", list(TRUE))
def test_kernels_match_their_numpy_twins(name):
    """The engine's kernel (force, then update over each interval with the mid velocity) and
    the identification's rig force both equal the equations written plainly in NumPy."""
    d = TRUE[name]
    test = rig_tests(d)[1]
    x, xd, v, dt = test.x[:1500], test.x_dot[:1500], test.voltage[:1500], test.dt
    twin = naive.zoo_rig_force(d, x, xd, v, dt)
    span = np.ptp(twin)
    # Bouc-Wen's kernel takes RK4 substeps with (fastest rate x substep) <= 1: 3e-5 of the
    # force range here against the twin's 64 substeps per sample (themselves converged to 1e-10)
    tol = (1e-4 if name == "bouc-wen" else 1e-7) * span
    np.testing.assert_allclose(d.rig_force(x, xd, v, dt), twin, rtol=0, atol=tol)
    k, p, s = d.kernel, d.kernel_params(), d.initial_state()
    if name == "bouc-wen":
        s[0], s[2] = x[0], v[0]
    f = np.empty(x.size)
    for i in range(x.size):
        f[i] = k.force(p, s, 0, x[i], xd[i], v[i]) + d.f_offset  # the offset is the rig's
        if i + 1 < x.size:
            k.update(p, s, 0, x[i], 0.5 * (xd[i] + xd[i + 1]), v[i], dt)
    np.testing.assert_allclose(f, twin, rtol=0, atol=tol)


@pytest.mark.parametrize("n", [2.0, 1.5, 1.0])
def test_bouc_wen_sensitivities_are_the_derivatives_of_its_force(n):
    """The identification's Jacobian: its force is the rig force bit for bit, and each column
    equals the central difference of the rig force by that parameter (the substeps' number
    does not change over these steps), across a voltage step and for other exponents."""
    from semiactive.models.damper_kernels import (
        BOUC_WEN_SENSITIVITIES,
        bouc_wen_response,
        bouc_wen_sensitivity,
    )

    base = {**TRUE["bouc-wen"].to_dict(), "n": n, "k0": 300.0, "beta": 2.0e4}
    dt = 1e-3
    t = np.arange(0.0, 1.0, dt)
    x, xd = 0.01 * np.sin(4 * np.pi * t), 0.04 * np.pi * np.cos(4 * np.pi * t)
    v = np.where(t < 0.5, 1.0, 3.0)

    def force(**change):
        d = BoucWen(**{**base, **change})
        return bouc_wen_response(x, xd, v, dt, d.kernel_params(), d.f_offset)

    d = BoucWen(**base)
    f, J = bouc_wen_sensitivity(x, xd, v, dt, d.kernel_params(), d.f_offset)
    assert np.array_equal(f, force())
    assert J.shape == (t.size, len(BOUC_WEN_SENSITIVITIES))
    for i, k in enumerate(BOUC_WEN_SENSITIVITIES):
        h = 1e-6 * max(abs(base[k]), 1.0)
        fd = (force(**{k: base[k] + h}) - force(**{k: base[k] - h})) / (2 * h)
        assert np.max(np.abs(fd)) > 0.0, k
        np.testing.assert_allclose(J[:, i], fd, rtol=0, atol=1e-6 * np.max(np.abs(fd)),
                                   err_msg=k)  # fmt: skip


@pytest.mark.parametrize("name", list(TRUE))
@settings(max_examples=15, deadline=None)
@given(amp=st.floats(1e-4, 0.03), freq=st.floats(0.1, 10.0), volt=st.floats(0.0, 5.0))
def test_every_model_dissipates_over_a_closed_cycle(name, amp, freq, volt):
    """A passive damper takes energy out over every closed stroke cycle (after the first,
    which starts the internal states): the loop integral of f dx is positive."""
    d = TRUE[name]
    n = 2000
    t = np.linspace(0.0, 2.0 / freq, 2 * n + 1)
    w = 2 * np.pi * freq
    x, xd = amp * np.sin(w * t), amp * w * np.cos(w * t)
    f = d.rig_force(x, xd, np.full(t.size, volt), t[1] - t[0]) - d.f_offset
    second = slice(n, 2 * n + 1)
    work = np.trapezoid(f[second] * xd[second], t[second])
    assert work > 0.0, work


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n == "bouc-wen" else n for n in TRUE]
)  # Bouc-Wen's fit takes about 10 s
def test_recovery_without_noise_within_1_percent(name):
    """And the prediction interval's Jacobian is the derivative of the model force: each column
    against the central difference of the rig force with that one parameter moved."""
    d = TRUE[name]
    fit = DamperIdentifier(name).fit(rig_tests(d))
    for k in fit.ci_:
        true, got = getattr(d, k), getattr(fit.params_, k)
        assert got == pytest.approx(true, rel=0.01), (k, got, true)
    assert fit.mean_nrmse_ < 1e-3
    test = rig_tests(d, cycles=1.0)[4]
    J = fit.force_jacobian(test)
    assert J.shape == (test.t.size, len(fit.ci_))
    for i, k in enumerate(fit.ci_):
        value = getattr(fit.params_, k)
        h = 1e-6 * abs(value) if value else 1e-6
        fp, fm = (with_parameters(fit.params_, {k: value + s}).rig_force(
            test.x, test.x_dot, test.voltage, test.dt) for s in (h, -h))  # fmt: skip
        fd = (fp - fm) / (2 * h)
        np.testing.assert_allclose(J[:, i], fd, rtol=0, atol=1e-4 * np.max(np.abs(fd)) + 1e-12,
                                   err_msg=k)  # fmt: skip


@pytest.mark.slow
def test_recovery_with_noise_within_the_95_percent_intervals():
    """With 2 % white force noise the intervals cover the true values: over every model and
    two noise seeds, at least 85 % of the (parameter, seed) pairs (95 % expected)."""
    inside, total, misses, covered = 0, 0, [], []
    for name, d in TRUE.items():
        for seed in (1, 2):
            fit = DamperIdentifier(name).fit(rig_tests(d, noise=0.02, seed=seed))
            for k, (lo, hi) in fit.ci_.items():
                ok = lo <= getattr(d, k) <= hi
                inside += ok
                total += 1
                if not ok:
                    misses.append((name, seed, k))
            # the interval of the model force covers the noise-free force of a new test
            test = rig_tests(d, seed=seed + 10, cycles=1.0)[7]
            f, lo, hi = fit.predict_interval(test)
            every = slice(0, None, max(1, test.t.size // 40))
            covered.append(np.mean((lo <= test.force)[every] & (test.force <= hi)[every]))
    assert inside / total >= 0.85, (inside, total, misses)
    assert np.mean(covered) >= 0.8, covered


def test_model_files_round_trip(tmp_path):
    for name, d in TRUE.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(damper_toml(d, provenance={"note": "test"}))
        back = load_damper(path)
        assert model_name(back) == name and back == d
    path = tmp_path / "bad.toml"
    path.write_text("[tanh]\nc_a = 1.0\nwhat = 2.0\n")
    with pytest.raises(InputError, match="unknown key"):
        load_damper(path)
    path.write_text("[tanh]\nc_a = 1.0\n")
    with pytest.raises(InputError, match=r"\[tanh\]"):
        load_damper(path)
    path.write_text("[other]\na = 1\n")
    with pytest.raises(InputError, match="no model table"):
        load_damper(path)


def test_bad_parameters_refused():
    with pytest.raises(InputError, match="rho"):
        Dahl(1, 1, 1, 1, 1, 1, rho=0.0)
    with pytest.raises(InputError, match="beta"):
        TanhDamper(1, 1, 1, 1, 1, 1, beta=-1.0, delta=0.0)
    with pytest.raises(InputError, match="c0_a"):
        BoucWen(1, 1, 0.0, 1, 0.0, 1, 1, 1, 1, 1)
    with pytest.raises(InputError, match="k_acc"):
        LuGreStiffness(1, 1, 1, 1, 1, 1, k_acc=-1.0)


@pytest.mark.parametrize(
    "name", [n if n == "bouc-wen" else pytest.param(n, marks=pytest.mark.slow) for n in TRUE]
)  # each model is a compilation of the engine: the selected model's in the quick subset
def test_each_model_drives_the_engine_and_converges_with_the_step(name):
    d = TRUE[name]
    runs = [simulate(PaperRoad(seed=2), ConstantVoltage(2.0), duration=14.0, dt=dt, damper=d)
            for dt in (1e-4, 5e-5)]  # fmt: skip
    for stage in ("adaptation", "bump"):
        for j in ("J1", "J4"):
            a, b = (r.indices[stage][j] for r in runs)
            assert math.isfinite(a) and a == pytest.approx(b, rel=0.01), (stage, j, a, b)


def test_groups_and_folds():
    tests = rig_tests(TRUE["tanh"])
    assert rig_groups(tests[0]) == (10.0, 1.0) and rig_groups(tests[4]) == (25.0, 0.25)
    unnamed = RigTest("run7", tests[4].t, tests[4].x, tests[4].x_dot, tests[4].force,
                      tests[4].voltage)  # fmt: skip
    assert rig_groups(unnamed) == (25.0, 0.25)  # from the stroke and its spectrum
    fs = folds(tests)
    # leaving 1 Hz out is the 10 mm fold again: not repeated
    assert [f.kind for f in fs] == ["amplitude"] * 2 + ["frequency"] * 2
    for f in fs:
        assert set(f.train).isdisjoint(f.test) and len(f.train) + len(f.test) == len(tests)
    assert fs[0].name == "25 mm -> 10 mm" and len(fs[0].test) == 3


@pytest.mark.slow
def test_selection_picks_the_model_that_made_the_data():
    """Data made by the tanh model (1 % noise): cross-validation ranks tanh above LuGre and
    Dahl, on every fold."""
    tests = rig_tests(TRUE["tanh"], noise=0.01, seed=3)
    scores, fs = select_model(tests, ["lugre", "dahl", "tanh"])
    assert scores[0].model == "tanh" and not scores[0].failures
    for f in fs:
        assert scores[0].folds[f.name]["test"] < min(s.folds[f.name]["test"] for s in scores[1:])


def test_selection_in_worker_processes_is_the_one_in_this_process():
    """The fits in two worker processes give the scores of the fits one after the other here,
    and the per-amplitude errors are the means of the per-test ones (written out)."""
    tests = rig_tests(TRUE["tanh"], noise=0.01, seed=4, cycles=1.0)
    here, fs = select_model(tests, ["lugre", "tanh"], workers=1)
    there, _ = select_model(tests, ["lugre", "tanh"], workers=2)
    assert [s.model for s in here] == [s.model for s in there]
    for a, b in zip(here, there, strict=True):
        assert a.fit.params_.to_dict() == pytest.approx(b.fit.params_.to_dict(), rel=1e-9)
        for name, fold in a.folds.items():
            assert fold["tests"] == pytest.approx(b.folds[name]["tests"], rel=1e-9)
        small = [t.name for t in tests if t.name.startswith("10mm")]
        fold = next(f for f in fs if set(f.test) == set(small))
        assert a.amplitudes[10.0]["fit"] == pytest.approx(np.mean([a.fit.nrmse_[n] for n in small]))
        assert a.amplitudes[10.0]["heldout"] == pytest.approx(
            np.mean([a.folds[fold.name]["tests"][n] for n in small]))  # fmt: skip


def test_the_extrapolation_rule_penalises_growth_to_smaller_strokes():
    """Two made-up scores: the model that is better on average but whose error grows 1.5x
    when extrapolating to the small strokes loses under the ``extrapolation`` rule."""
    from semiactive.ident.model_selection import ModelScore, ranked

    def score(model, heldout, fit_small, out_small):
        sc = ModelScore(model, None, folds={"a": {"test": heldout}, "b": {"test": heldout}})
        sc.amplitudes = {10.0: {"fit": fit_small, "heldout": out_small},
                         25.0: {"fit": 0.05, "heldout": 0.06}}  # fmt: skip
        return sc

    grows = score("grows", 0.060, 0.040, 0.060)  # 1.5x: penalised 0.090
    steady = score("steady", 0.070, 0.050, 0.045)  # 0.9x: not rewarded, 0.070
    assert grows.growth_to_smaller == pytest.approx(1.5)
    assert grows.extrapolation_score == pytest.approx(0.090)
    assert steady.extrapolation_score == pytest.approx(0.070)
    assert [s.model for s in ranked([steady, grows])] == ["grows", "steady"]
    assert [s.model for s in ranked([grows, steady], "extrapolation")] == ["steady", "grows"]
    one = ModelScore("one", None, folds={"a": {"test": 0.1}})
    assert math.isnan(one.growth_to_smaller) and math.isnan(one.extrapolation_score)
    assert [s.model for s in ranked([one, steady], "extrapolation")] == ["steady", "one"]
    with pytest.raises(InputError, match="unknown selection rule"):
        ranked([one], "aic")


def test_the_lugre_entry_is_table_1s_identifier_with_every_attribute():
    """``DamperIdentifier("lugre")`` is :class:`LuGreIdentifier` (the same parameters) and has
    what the command line and the selection read of any model."""
    from semiactive.ident.datasets import utfsm
    from semiactive.ident.identification import LuGreIdentifier

    tests = [t for t in utfsm() if t.name.startswith("10mm")]
    a, b = DamperIdentifier("lugre").fit(tests), LuGreIdentifier().fit(tests)
    assert a.params_ == b.params_ and a.ci_ == b.ci_
    for attr in ("at_bound_", "stderr_", "nrmse_", "aic_", "bic_", "n_params_", "condition_"):
        assert hasattr(a, attr), attr


def test_single_voltage_refused():
    tests = [t for t in rig_tests(TRUE["dahl"]) if t.voltage[0] == 0.0]
    for name in DAMPER_MODELS:
        with pytest.raises(IdentificationError, match="one voltage"):
            DamperIdentifier(name).fit(tests)
    with pytest.raises(InputError, match="unknown damper model"):
        DamperIdentifier("spring").fit(tests)


@pytest.mark.slow
def test_identify_cli_models(tmp_path, capsys):
    """`identify --model tanh` prints intervals and writes a damper file that `evaluate` and
    `load_damper` read; `--model all` prints the selection table and keeps the best; a bad
    model name or --offset with another model is exit 2 and nothing written."""
    from semiactive.cli.main import main
    from semiactive.ident.datasets import utfsm

    keep = ("10mm1Hz0A.txt", "10mm1Hz1A.txt", "25mm0x25Hz0A.txt", "25mm0x25Hz1A.txt")
    tests = [t for t in utfsm() if t.name in keep]
    files = []
    for t in tests:  # the first 5 s, as CSV files with units, the way a user's rig gives them
        path = tmp_path / f"{t.name[:-4]}.csv"
        rows = np.column_stack([t.t, 1e3 * t.x, 1e3 * t.x_dot, t.force, t.voltage / 5.0])
        rows = rows[t.t - t.t[0] <= 5.0]
        np.savetxt(path, rows, delimiter=",", header="t[s],x[mm],x_dot[mm/s],F[N],i[A]",
                   comments="")  # fmt: skip
        files.append(str(path))
    out = tmp_path / "tanh.toml"
    assert main(["identify", *files, "--model", "tanh", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "alpha_b" in text and "N/V" in text and "mean" in text
    assert model_name(load_damper(out)) == "tanh"
    assert main(["evaluate", str(out), *files]) == 0
    best = tmp_path / "best.toml"
    plots = tmp_path / "plots"
    code = main(["identify", *files, "--model", "all", "--out", str(best), "--plots", str(plots)])
    text = capsys.readouterr().out
    assert code == 0 and "mean held-out" in text and "growth to smaller strokes" in text
    chosen = text.split("best by lowest mean held-out NRMSE: ")[1].split()[0]
    assert f"kept (--select heldout): {chosen}" in text
    assert model_name(load_damper(best)) == chosen
    written = tomllib.loads(best.read_text())
    assert written["selection"]["rule"] == "heldout"
    assert all(written["selection"][m]["growth_to_smaller"] > 0 for m in DAMPER_MODELS)
    # the envelope of the files, written out: half the stroke's range, the largest |velocity|
    env = written["envelope"]
    amps = [np.ptp(t.x[t.t - t.t[0] <= 5.0]) / 2 for t in tests]
    vels = [np.max(np.abs(t.x_dot[t.t - t.t[0] <= 5.0])) for t in tests]
    assert env["amplitude_m"] == pytest.approx([min(amps), max(amps)], rel=1e-6)
    assert env["velocity_m_s"] == pytest.approx([min(vels), max(vels)], rel=1e-6)
    assert env["voltage_v"] == [0.0, 5.0] and env["tests"] == 4
    assert sorted(p.name for p in plots.glob("loops_*.png")) == sorted(
        f"loops_{m}.png" for m in DAMPER_MODELS
    )
    assert (plots / "selection.md").read_text().startswith("| model |")
    for bad in (["--model", "spring"], ["--model", "tanh", "--offset"],
                ["--model", "tanh", "--select", "extrapolation"]):  # fmt: skip
        assert main(["identify", *files, *bad, "--out", str(tmp_path / "x.toml")]) == 2
        assert not (tmp_path / "x.toml").exists()
