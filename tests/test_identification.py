"""Rig-data loaders and the identification of the modified LuGre model."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from semiactive import InputError, ModifiedLuGre
from semiactive.cli.main import main
from semiactive.ident.identification import IdentificationError, LuGreIdentifier, evaluate, nrmse
from semiactive.ident.rigdata import (
    RigTest,
    current_from_name,
    differentiate,
    load_csv,
    load_test,
    rig_experiment,
)
from semiactive.models.dampers import PLACEHOLDER_LUGRE, default_damper, load_damper

DATA = Path(__file__).parent / "data"
KEYS = ("sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0")
TRUE = ModifiedLuGre(4.0e5, 5.5e5, 7.0e3, 1.4e3, 2.1e3, 4.0e3)  # of the identified size


# -- loaders ------------------------------------------------------------------------------------
def test_current_from_name():
    assert current_from_name("25mm0x5Hz0x75A.txt") == 0.75
    assert current_from_name("dir/10mm1Hz1A.txt") == 1.0
    assert current_from_name("mytest.txt") is None


def test_utfsm_loader_units_and_voltage():
    test = load_test(DATA / "25mm0x25Hz0x5A.txt")
    raw = np.loadtxt(DATA / "25mm0x25Hz0x5A.txt")
    np.testing.assert_allclose(test.x, raw[:, 1] / 1e3)
    np.testing.assert_allclose(test.x_dot, raw[:, 2] / 1e3)
    assert test.current == 0.5 and np.all(test.voltage == 2.5) and test.dt == pytest.approx(5e-3)
    assert np.all(load_test(DATA / "25mm0x25Hz0x5A.txt", resistance=4.0).voltage == 2.0)


def test_csv_loader_units_constant_current_and_differentiator(tmp_path):
    t = np.arange(0, 4, 1e-3)
    x = 0.01 * np.sin(2 * np.pi * t)
    f = 300 * np.tanh(100 * np.cos(2 * np.pi * t))
    lines = ["t[ms], x[mm], F[kN]"] + [f"{a},{b},{c}" for a, b, c in zip(1e3 * t, 1e3 * x, f / 1e3,
                                                                          strict=True)]  # fmt: skip
    (tmp_path / "a.csv").write_text("\n".join(lines) + "\n")
    test = load_csv(tmp_path / "a.csv", current=0.4)
    np.testing.assert_allclose(test.t, t, atol=1e-12)
    np.testing.assert_allclose(test.force, f, rtol=1e-9, atol=1e-9)
    assert np.all(test.voltage == pytest.approx(2.0))
    exact = 0.01 * 2 * np.pi * np.cos(2 * np.pi * t)
    assert np.max(np.abs(test.x_dot - exact)) < 1e-4 * np.max(np.abs(exact))


def test_differentiator_is_exact_on_cubics_and_quiet_on_noise():
    t = np.arange(200) * 0.01
    np.testing.assert_allclose(differentiate(t**3 - t, 0.01), 3 * t**2 - 1, atol=1e-12)
    noise = np.random.default_rng(0).normal(size=5000)
    assert np.std(differentiate(noise, 1.0)) < 0.2 * np.std(np.gradient(noise, 1.0))


def test_csv_loader_voltage_column(tmp_path):
    (tmp_path / "v.csv").write_text("t[s],x[m],x_dot[m/s],F[N],v[V]\n" + "\n".join(
        f"{k * 0.01},{0.0},{0.1},{10.0},{k % 5}" for k in range(50)))  # fmt: skip
    test = load_csv(tmp_path / "v.csv")
    assert test.current is None and test.voltage[:5].tolist() == [0, 1, 2, 3, 4]


BAD_FILES = {
    "malformed25mm0x5Hz1A.txt": ("0 1 2 3\n0.005 1 2 x3\n0.01 1 2 3\n", "line 2"),
    "nan25mm0x5Hz1A.txt": ("0 1 2 3\n0.005 1 nan 3\n0.01 1 2 3\n", "line 2"),
    "cols25mm0x5Hz1A.txt": ("0 1 2 3\n0.005 1 2\n0.01 1 2 3\n", "line 2: expected 4 columns"),
    "empty25mm0x5Hz1A.txt": ("", "no data rows"),
    "nocurrent.txt": ("0 1 2 3\n0.005 1 2 3\n0.01 1 2 3\n", "no coil current"),
    "header.csv": ("tt,x[mm],F[N]\n0,0,0\n1,0,0\n2,0,0\n", "line 1: unknown column 'tt'"),
    "units.csv": (
        "t[s],x[inch],F[N]\n0,0,0\n1,0,0\n2,0,0\n",
        "line 1: column 'x[inch]' is a length; 'inch' is not a unit of it",
    ),
    "force.csv": ("t[s],x[mm],F[m]\n0,0,0\n1,0,0\n2,0,0\n", "column 'F[m]' is a force"),
    "rows.csv": ("t[s],x[mm],F[N]\n0,0,0\n1,0,0\n", "needs at least 3 data rows, got 2"),
    "empty.csv": ("", "empty rig test"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_files_exit_2_naming_file_and_line(tmp_path, capsys, name):
    text, needle = BAD_FILES[name]
    (tmp_path / name).write_text(text)
    out = tmp_path / "p.toml"
    out.write_text("previous")
    code = main(["identify", str(tmp_path / name), str(DATA / "25mm0x25Hz0A.txt"), "--out",
                 str(out)])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert name in err[0] and needle in err[0]
    assert out.read_text() == "previous"


def test_params_file_with_missing_key_exit_2(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[lugre]\nsigma_a = 1.0\nsigma_0 = 1.0\n")
    code = main(["evaluate", str(p), str(DATA / "25mm0x25Hz0A.txt")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "p.toml" in err and "sigma_1" in err and "a0" in err
    (tmp_path / "q.toml").write_text("[other]\n")
    assert main(["evaluate", str(tmp_path / "q.toml"), str(DATA / "25mm0x25Hz0A.txt")]) == 2


# -- identification --------------------------------------------------------------------------
def _rel_errors(est: ModifiedLuGre, true: ModifiedLuGre):
    return {k: getattr(est, k) / getattr(true, k) - 1 for k in KEYS}


def test_rig_experiment_noise_free_recovers_parameters():
    """Paper section 2.1: random displacement + bump, fluctuating voltage; exact model."""
    test, true = rig_experiment(seed=1, damper=TRUE)
    ident = LuGreIdentifier().fit([test])
    errs = _rel_errors(ident.params_, true)
    assert max(abs(e) for e in errs.values()) < 5e-3, errs
    assert ident.nrmse_["rig-experiment"] < 1e-3


@pytest.mark.parametrize("seed", [2, 3])
def test_rig_experiment_with_2_percent_noise_within_5_percent(seed):
    test, true = rig_experiment(seed=seed, noise=0.02, damper=TRUE)
    ident = LuGreIdentifier().fit([test])
    errs = _rel_errors(ident.params_, true)
    assert max(abs(e) for e in errs.values()) < 0.05, errs
    # the intervals are honest enough to contain the truth (3 standard errors)
    for k in KEYS:
        assert abs(getattr(ident.params_, k) - getattr(true, k)) < 3 * ident.stderr_[k], k


def test_single_voltage_is_refused_as_ill_posed():
    with pytest.raises(IdentificationError, match="one voltage"):
        LuGreIdentifier().fit([load_test(DATA / "25mm0x25Hz1A.txt")])


def test_unexcited_term_is_reported_ill_conditioned():
    """Constant velocity never leaves sliding: z, v z and x', v x' are collinear."""
    t = np.arange(0, 5, 1e-3)
    xd = np.full(t.size, 0.05)
    v = np.where(t < 2.5, 1.0, 3.0)
    f, _ = TRUE.response(xd, v, 1e-3)
    test = RigTest("flat", t, 0.05 * t, xd, f, v)
    with pytest.raises(IdentificationError, match="ill-conditioned"):
        LuGreIdentifier().fit([test])


def test_offset_is_found():
    test, true = rig_experiment(seed=4, damper=TRUE)
    shifted = RigTest(test.name, test.t, test.x, test.x_dot, test.force + 37.0, test.voltage)
    ident = LuGreIdentifier(offset=True).fit([shifted])
    assert ident.offsets_["rig-experiment"] == pytest.approx(37.0, abs=0.5)
    assert max(abs(e) for e in _rel_errors(ident.params_, true).values()) < 5e-3


def test_nrmse_definition():
    assert nrmse(np.array([1.0, 1.0]), np.array([0.0, 2.0])) == pytest.approx(0.5)


def test_identify_and_evaluate_cli(tmp_path, capsys):
    files = [str(DATA / n) for n in ("25mm0x25Hz0A.txt", "25mm0x25Hz0x5A.txt", "25mm0x25Hz1A.txt")]
    out = tmp_path / "params.toml"
    code = main(["identify", *files, "--out", str(out), "--plots", str(tmp_path / "plots")])
    stdout = capsys.readouterr().out
    assert code == 0 and "sigma_0" in stdout and "mean" in stdout
    data = tomllib.loads(out.read_text())
    assert set(KEYS) <= set(data["lugre"]) and len(data["provenance"]["files"]) == 3
    assert (tmp_path / "plots" / "loops.png").stat().st_size > 0
    assert (tmp_path / "plots" / "25mm0x25Hz1A.png").stat().st_size > 0
    code = main(["evaluate", str(out), *files, "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and set(report["files"]) == {Path(f).name for f in files}
    assert report["mean"] == pytest.approx(np.mean(list(report["files"].values())))
    for name, e in report["files"].items():  # evaluate agrees with the fit's own NRMSE
        assert e == pytest.approx(data["provenance"]["nrmse"][name], rel=1e-9)
    assert report["mean"] < 0.08


def _unwritable_outs(tmp_path, monkeypatch) -> list[tuple[Path, str]]:
    """``--out`` paths that cannot be written, and what the refusal says. Root writes any
    folder but those under /sys and any file, so for root the folder is /sys and the read-only
    file is one that ``os.access`` reports so."""
    import os

    readonly = tmp_path / "readonly.toml"
    readonly.write_text("keep")
    if os.geteuid() == 0:
        folder, real = Path("/sys"), os.access
        monkeypatch.setattr(os, "access", lambda p, mode, **kw: (
            False if Path(p) == readonly and mode == os.W_OK else real(p, mode, **kw)))  # fmt: skip
    else:
        folder = tmp_path / "ro"
        folder.mkdir()
        folder.chmod(0o555)
        readonly.chmod(0o444)
    (tmp_path / "adir").mkdir()
    return [
        (folder / "p.toml", f"cannot write in the folder {folder} ("),
        (readonly, "the file is not writable"),
        (tmp_path / "adir", "is a directory; a file is expected"),
        (tmp_path / "nowhere" / "p.toml", f"the folder {tmp_path / 'nowhere'} does not exist"),
    ]


@pytest.mark.parametrize("model", ["lugre", "tanh"])
def test_an_out_that_cannot_be_written_is_refused_before_the_fit(tmp_path, capsys, monkeypatch,
                                                                 model):  # fmt: skip
    """Exit 2 and one line at once (the fit, 13 s on the dataset, is never started: it is
    replaced by one that fails the test); the read-only file is left as it was."""
    import time

    import semiactive.ident.identification as identification

    def fitted(*args, **kwargs):
        raise AssertionError("fitted before --out was checked")

    for cls in (identification.LuGreIdentifier, identification.DamperIdentifier):
        monkeypatch.setattr(cls, "fit", fitted)
    for out, needle in _unwritable_outs(tmp_path, monkeypatch):
        t0 = time.perf_counter()
        code = main(["identify", "--dataset", "utfsm", "--model", model, "--out", str(out)])
        seconds = time.perf_counter() - t0
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1, err
        assert err[0].startswith(f"semiactive: error: --out {out}: {needle}"), err
        assert seconds < 5.0, seconds  # not after loading the data
    assert (tmp_path / "readonly.toml").read_text() == "keep"


def test_default_damper_is_the_identified_one():
    d = default_damper()
    assert d != PLACEHOLDER_LUGRE
    assert d == load_damper(Path(__import__("semiactive").__file__).parent / "data" /
                            "utfsm_lugre.toml")  # fmt: skip
    # yield force at 1 A (5 V) of the order of the measured +-1.5 kN
    assert 500 < (d.sigma_a + 5 * d.sigma_0) / d.a0 < 1500


def test_shipped_dataset_reproduces_table_1(tmp_path, capsys):
    """`identify --dataset utfsm` on a fresh install: the 20 measured tests ship with the
    package, and re-identifying from them gives the package's damper file (Table 1) and the
    target mean NRMSE <= 0.075."""
    from semiactive.ident.datasets import utfsm, utfsm_licence

    tests = utfsm()
    assert len(tests) == 20 and {t.current for t in tests} == {0.0, 0.25, 0.5, 0.75, 1.0}
    assert "MIT License" in utfsm_licence() and "DanielMaurelE" in utfsm_licence()
    out = tmp_path / "p.toml"
    assert main(["identify", "--dataset", "utfsm", "--out", str(out)]) == 0
    capsys.readouterr()
    ident, packaged = load_damper(out), default_damper()
    for k in KEYS:
        assert getattr(ident, k) == pytest.approx(getattr(packaged, k), rel=1e-6), k
    scores = evaluate(packaged, tests)
    assert np.mean(list(scores.values())) <= 0.075


MEASURED_SHA256 = {
    "10mm1Hz0A.txt": "6395aa08a04e2eca5e5d9408be8a80db34abb807c702d85e6e17d7983af8966e",
    "10mm1Hz0x25A.txt": "98bba6112668995e7d3dd863fcecd09af0179f11ddc8b89c2a77825e6ddaea1b",
    "10mm1Hz0x5A.txt": "97499bb9fe73fbcbb835e35301c68f9b2d8774a170f22d891a455832f862f633",
    "10mm1Hz0x75A.txt": "8cc34302062e09b6dfc29e1bb1dbf7143d86e5604159c9baa01357f3a728a7c6",
    "10mm1Hz1A.txt": "ad95cce92764b7868499393d4fc5a9df1b088c468aa5be3e05603b6e79c1f2fa",
    "25mm0x1Hz0A.txt": "ef9e04068efb1ccf09e3bcaa431d9da09adbbb7c46e49840611e7ea4b5f102aa",
    "25mm0x1Hz0x25A.txt": "7d47a644d2a5119d140a21118c182501f9c3cd6b8093be6ef377883c9493b087",
    "25mm0x1Hz0x5A.txt": "eeecdc7ad4e02c509adca6dab27bfb461464f495512e0adfa6eba5b362c09549",
    "25mm0x1Hz0x75A.txt": "d806ee93bb32adbb054d6a1145c730057aafb58aab41558e4023ebbce8b0e401",
    "25mm0x1Hz1A.txt": "8292998386f973f7e8670c5968b5941e7529b6b505bbad3630e35d0ceac25d8a",
    "25mm0x25Hz0A.txt": "e0c31192d979f7081b5e33d59b73354aae62ae7ebcc24c937fc4399df275eb7e",
    "25mm0x25Hz0x25A.txt": "0b4645666adab4e15079a49539034462a0e72b7a5d7bee686ad5a37dd69651d4",
    "25mm0x25Hz0x5A.txt": "67930e76bc1cf4077bd6bdb81a27ec85c8006db3a5512cb39aa6e17890ee50be",
    "25mm0x25Hz0x75A.txt": "2594af3e98f120a0718bfe86729d05a89f101a44215d8bcbb9398045277688b0",
    "25mm0x25Hz1A.txt": "087924d11d249eb1e78b3aaa9d164194b226673cfa72345def927efb2def363f",
    "25mm0x5Hz0A.txt": "cb51ba6b70a3cf561a957419cbe9f3d99f26e03c44fec5309578d67678a6d20c",
    "25mm0x5Hz0x25A.txt": "620633f2695c867160a0993f34770367aa27752045b5cc49ec6e88683b0785fd",
    "25mm0x5Hz0x5A.txt": "a9fadb9ea709996785258f5788c53ff66a0c57840d9af0743b16222aafe38e27",
    "25mm0x5Hz0x75A.txt": "99d102830a6ace8aeb28dc2fa3b5e192ae8de1a898e00978ef81ee1ac0522256",
    "25mm0x5Hz1A.txt": "fe6fd7e8f87435aca9bc23e932e14d7bfbd82a3bee58ea51237eb070408d0c68",
}
"""SHA-256 of the 20 measured files of the source repository (DanielMaurelE/vRTHS_AMBC_MRdamper,
commit 08753ffd7abd5b19053f7e79149c3a68f49bf73c), computed from the files themselves."""


def test_shipped_dataset_is_the_measured_files_byte_for_byte():
    import hashlib

    from semiactive.ident.datasets import utfsm_files

    shipped = utfsm_files()
    assert sorted(shipped) == sorted(MEASURED_SHA256)
    for name, text in shipped.items():
        assert hashlib.sha256(text.encode("utf-8")).hexdigest() == MEASURED_SHA256[name], name


def test_bad_identifier_options():
    test, _ = rig_experiment(seed=0, duration=5.0)
    with pytest.raises(InputError, match="weighting"):
        LuGreIdentifier(weighting="l1").fit([test])
    with pytest.raises(InputError, match="at least one test"):
        LuGreIdentifier().fit([])


def test_bounded_least_squares_is_scipys_on_the_whole_problem():
    """The reduced problem (the QR triangle) has the tall problem's bounded minimiser: SciPy's
    BVLS on the whole matrix gives the same, with some bounds active and a free column."""
    from scipy.optimize import lsq_linear

    from semiactive.ident.identification import bounded_lstsq

    rng = np.random.default_rng(3)
    A = rng.standard_normal((5000, 6)) * np.array([1.0, 1e3, 1e-3, 10.0, 1.0, 1.0])
    c_true = np.array([1.0, -2e-3, 500.0, -0.3, 0.7, -4.0])
    y = A @ c_true + 0.1 * rng.standard_normal(5000)
    lower = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -np.inf])
    got = bounded_lstsq(A, y, lower)
    ref = lsq_linear(A, y, bounds=(lower, np.inf), method="bvls", tol=1e-14).x
    assert got[1] == 0.0 and got[3] == 0.0  # the true values are below their bound 0
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=1e-12)
