"""`semiactive paper`: outputs, determinism, configuration, and the claimed targets."""

import json

import numpy as np
import pytest

from semiactive.cli import main
from semiactive.paper import DEFAULT_CONTROLLERS, PaperConfig, run_paper

STAGES = ["adaptation", "bump", "sine", "cgrade"]
PARAMS = ["m1", "m2", "c", "k1", "k2", "theta11", "theta12", "theta13", "theta21", "theta22"]


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out / "a")]) == 0
    assert main(["paper", "--out", str(out / "b")]) == 0
    return out


def test_outputs_and_layout(paper_out, capsys):
    a = paper_out / "a"
    res = json.loads((a / "results.json").read_text())
    assert list(res["controllers"]) == list(DEFAULT_CONTROLLERS)
    for stages in res["controllers"].values():
        assert list(stages) == STAGES
        for js in stages.values():
            assert set(js) == {"J1", "J2", "J3", "J4", "J5", "J6"}
    for name in ("adaptive", "adaptive-body", "adaptive-composite"):
        assert list(res["estimates"][name]) == PARAMS
        for v in res["estimates"][name].values():
            assert set(v) == {"initial", "final", "true"}
    cfg = res["config"]
    assert set(cfg["car"]) == {"m1", "m2", "c", "k1", "k2"}
    assert {"sigma_a", "sigma_0", "sigma_1", "sigma_2", "sigma_b", "a0", "v_max"} <= set(
        cfg["damper"]
    )
    assert {"gains", "weights", "seed", "dt"} <= set(cfg)
    for n in range(3, 10):
        assert (a / f"fig{n}.png").stat().st_size > 10_000
    page = (a / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 7 and "does not hold" in page
    assert "vs hinf %" in (a / "table3.md").read_text()


def test_bit_identical_for_the_same_seed(paper_out):
    a = (paper_out / "a" / "results.json").read_bytes()
    b = (paper_out / "b" / "results.json").read_bytes()
    assert a == b


def test_a_different_seed_changes_the_random_stages():
    a = run_paper(PaperConfig(seed=0, controllers=("passive",)))
    b = run_paper(PaperConfig(seed=1, controllers=("passive",)))
    ta, tb = a.table["passive"], b.table["passive"]
    assert ta["cgrade"]["J1"] != tb["cgrade"]["J1"]
    assert ta["sine"]["J4"] == pytest.approx(tb["sine"]["J4"], rel=0.2)  # same deterministic road


def test_best_variant_meets_the_targets(paper_out):
    """The issue's targets for the best variant (adaptive-composite), default seed."""
    res = json.loads((paper_out / "a" / "results.json").read_text())
    T = res["controllers"]
    for stage in ("bump", "cgrade"):
        assert (
            T["adaptive-composite"][stage]["J1"]
            < T["hinf"][stage]["J1"]
            < T["passive"][stage]["J1"]
        )
        assert T["adaptive-composite"][stage]["J6"] < T["hinf"][stage]["J6"]
    for v in res["estimates"]["adaptive-composite"].values():
        assert abs(v["final"] / v["true"] - 1) < 0.05


def test_hinf_voltage_within_limits():
    r = run_paper(PaperConfig(controllers=("hinf",)))
    v = r.runs["hinf"].v
    assert np.all((v >= 0) & (v <= r.config.damper.v_max)) and v.max() > 0


def test_config_file(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('controllers = ["passive", "adaptive-body"]\nseed = 2\n[car]\nm2 = 350.0\n'
                   '[gains]\nK = [2000.0, 500.0]\n')  # fmt: skip
    out = tmp_path / "o"
    assert main(["paper", "--config", str(cfg), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert list(res["controllers"]) == ["passive", "adaptive-body"]
    assert res["config"]["car"]["m2"] == 350.0 and res["config"]["seed"] == 2
    assert res["config"]["gains"]["K"] == [2000.0, 500.0]


@pytest.mark.parametrize(
    "text, needle",
    [
        ("speed = 3\n", "unknown key 'speed'"),
        ("[car]\nmass = 3\n", "unknown key"),
        ('controllers = ["skyhoook"]\n', "unknown controller"),
        ("[car]\nm2 = -3.0\n", "m2 = -3.0 kg is outside"),
        ("[gains]\nK = [1.0]\n", "gains.K needs 2 values"),
        ("seed = = 3\n", "not valid TOML"),
    ],
)
def test_bad_config_exit_2(tmp_path, capsys, text, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    code = main(["paper", "--config", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "o").exists()


def test_bad_paper_options_exit_2(tmp_path, capsys):
    assert main(["paper", "--dt", "0", "--out", str(tmp_path / "o")]) == 2
    assert main(["paper", "--seed", "-1", "--out", str(tmp_path / "o")]) == 2
    assert main(["paper", "--config", str(tmp_path / "missing.toml")]) == 2
    assert not (tmp_path / "o").exists()


def test_a_failed_run_gives_no_claim(monkeypatch, tmp_path, capsys):
    """A controller whose run fails is reported as failed; no claim is evaluated from it, the
    others still are, and the command exits with status 3 after writing the report."""
    import semiactive.paper as paper
    from semiactive.engine import Outcome, SimulationError

    real = paper.simulate

    def failing(road, ctrl, **kw):
        if ctrl.name == "adaptive-body":
            raise SimulationError(Outcome.NONFINITE_STATE, "simulation failed at t = 3 s: test")
        return real(road, ctrl, **kw)

    monkeypatch.setattr(paper, "simulate", failing)
    cfg = tmp_path / "c.toml"
    cfg.write_text('controllers = ["passive", "hinf", "adaptive-body", "adaptive-composite"]\n')
    out = tmp_path / "o"
    code = main(["paper", "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and "adaptive-body: simulation failed at t = 3 s" in err
    res = json.loads((out / "results.json").read_text())
    assert "adaptive-body" in res["failures"] and "adaptive-body" not in res["controllers"]
    assert {c["controller"] for c in res["claims"]} == {"adaptive-composite"}
