"""`semiactive paper`: outputs, determinism, configuration, and the claimed targets."""

import json
import re
from dataclasses import replace

import numpy as np
import pytest

from semiactive.cli.main import main
from semiactive.core.errors import InputError
from semiactive.models.roads import PaperRoad
from semiactive.studies.paper import (
    DEFAULT_CONTROLLERS,
    HELDOUT_SEEDS,
    TARGETS,
    TUNING_SEEDS,
    PaperConfig,
    run_paper,
)

# the module fixture runs once: every test of this module on one xdist worker
pytestmark = pytest.mark.xdist_group("paper")

STAGES = ["adaptation", "bump", "sine", "cgrade"]
PARAMS = ["m1", "m2", "c", "k1", "k2", "theta11", "theta12", "theta13", "theta21", "theta22"]


@pytest.fixture(scope="module")
def paper_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out / "a")]) == 0
    assert main(["paper", "--out", str(out / "b")]) == 0
    return out


@pytest.mark.slow
def test_outputs_and_layout(paper_out, capsys):
    a = paper_out / "a"
    res = json.loads((a / "results.json").read_text())
    assert list(res["controllers"]) == list(DEFAULT_CONTROLLERS)
    for stages in res["controllers"].values():
        assert list(stages) == STAGES
        for js in stages.values():
            assert set(js) == {"J1", "J2", "J3", "J4", "J5", "J6"}
    for name in ("adaptive", "adaptive-body", "adaptive-composite", "adaptive-smooth"):
        assert list(res["estimates"][name]) == PARAMS
        assert [t["id"] for t in res["targets"][name]] == [t[0] for t in TARGETS]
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
    # a caption per figure (not its file name), no Python dicts, no document the reader lacks
    assert page.count("<figcaption>Fig ") == 7 and "fig4.png</figcaption>" not in page
    assert "{'" not in page and "system.md" not in page
    levels = [int(n) for n in re.findall(r"<h([1-6])[ >]", page)]  # never a skipped level
    assert levels[0] == 1 and all(y <= x + 1 for x, y in zip(levels, levels[1:], strict=False))
    assert "theta11 = sigma_a" in page and "+-5 %" in page
    table = (a / "table3.md").read_text()
    assert "in brackets: at dt/2" in table and "vs hinf-offset" in table
    assert set(res["half_step"]) == set(res["controllers"])
    step = res["step_error"]  # Table 3 against its dt/2 twin, by hand
    assert step["dt_repeat"] == 5e-5 and step["control_dt"] == 1e-4
    for name, stages in res["controllers"].items():
        for stage, js in stages.items():
            for j, v in js.items():
                h = res["half_step"][name][stage][j]
                want = 0.0 if h == v else abs(h - v) / abs(v)
                assert step["change"][name][stage][j] == pytest.approx(want, rel=1e-12), j
    flagged = {(f["controller"], f["group"], f["index"]) for f in step["flagged"]}
    assert flagged == {(n, g, j) for n, by in step["change"].items() for g, row in by.items()
                       for j, c in row.items() if c > 0.005}  # fmt: skip
    assert ("†" in table) == bool(flagged)
    assert set(res["settled"]["table"]) == set(res["controllers"])
    assert set(res["chattering"]) == set(res["controllers"])


@pytest.mark.slow
def test_bit_identical_for_the_same_seed(paper_out):
    a = (paper_out / "a" / "results.json").read_bytes()
    b = (paper_out / "b" / "results.json").read_bytes()
    assert a == b


@pytest.mark.slow
def test_a_different_seed_changes_the_random_stages():
    a = run_paper(PaperConfig(seed=0, controllers=("passive",)))
    b = run_paper(PaperConfig(seed=1, controllers=("passive",)))
    ta, tb = a.table["passive"], b.table["passive"]
    assert ta["cgrade"]["J1"] != tb["cgrade"]["J1"]
    assert ta["sine"]["J4"] == pytest.approx(tb["sine"]["J4"], rel=0.2)  # same deterministic road


@pytest.mark.slow
def test_best_variant_meets_the_targets(paper_out):
    """The earlier targets for adaptive-composite on the default seed (0: a tuning seed; the
    held-out seeds are checked below)."""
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


@pytest.mark.slow
def test_targets_on_held_out_seeds(paper_out):
    """adaptive-smooth on the seeds never used for tuning: what the README states holds on at
    least 6 of 8 held-out seeds (J1 10 % below H-inf on the bump and C-grade, below it on the
    sine, J6 below H-inf, every estimate within 5 %); its chattering is gone (voltage variation
    under a tenth of H-infinity's, under 1/100 of adaptive-composite's, on every test stage)."""
    res = json.loads((paper_out / "a" / "results.json").read_text())
    held = res["heldout"]
    assert held["seeds"] == list(HELDOUT_SEEDS) and not set(HELDOUT_SEEDS) & set(TUNING_SEEDS)
    assert res["config"]["tuning_seeds"] == list(TUNING_SEEDS)
    assert set(held["per_seed"]) == {str(s) for s in HELDOUT_SEEDS} and not held["failures"]
    smooth = held["targets"]["adaptive-smooth"]
    for tid in ("J1-bump", "J1-cgrade", "J1-sine", "J6-bump", "J6-cgrade", "estimates"):
        assert smooth[tid]["of"] == len(HELDOUT_SEEDS)
        assert smooth[tid]["fraction"] >= 0.75, (tid, smooth[tid])
    # the fractions are counts over the per-seed tables
    n = sum(t["adaptive-smooth"]["bump"]["J1"] < 0.9 * t["hinf"]["bump"]["J1"]
            for t in held["per_seed"].values())  # fmt: skip
    assert smooth["J1-bump"]["passes"] == n
    tv = res["chattering"]
    for stage in ("bump", "sine", "cgrade"):
        assert tv["adaptive-smooth"][stage] < 0.1 * tv["hinf"][stage]
        assert tv["adaptive-smooth"][stage] < 0.01 * tv["adaptive-composite"][stage]


@pytest.mark.slow
def test_settling_gap_removes_the_seed_dependence_of_the_bump():
    """Without a gap passive's bump J1 depends on the random road before it (the car meets the
    bump moving); with a 2 s gap the car is nearly at rest and the bump stage is the same test
    whatever the seed."""
    cfg = dict(controllers=("passive",), heldout_seeds=(), step_check=False, settle=2.0)
    a, b = (run_paper(PaperConfig(seed=s, **cfg)) for s in (0, 1))
    j = [r.table["passive"]["bump"]["J1"] for r in (a, b)]
    jq = [r.settled["table"]["passive"]["bump"]["J1"] for r in (a, b)]
    assert abs(j[0] / j[1] - 1) > 0.03  # 1.255 against 1.178
    assert abs(jq[0] / jq[1] - 1) < 0.3 * abs(j[0] / j[1] - 1)
    moving = a.settled["carried_over"]["passive"]
    assert abs(moving["x2_dot"]) > 1e-3  # [m/s] at 11 s, left over from the random road


def test_settle_road():
    road, quiet = PaperRoad(seed=4), PaperRoad(seed=4, settle=2.0)
    t = np.linspace(0.0, 22.0, 22001)
    d, dq = road.profile(t), quiet.profile(t)
    assert np.all(dq[(t > 9.0) & (t <= 11.0)] == 0.0) and np.any(d[(t > 9.0) & (t < 10.5)])
    assert np.array_equal(d[t <= 8.5], dq[t <= 8.5]) and np.array_equal(d[t > 11], dq[t > 11])
    for bad in (-1.0, 10.6, float("nan")):
        with pytest.raises(InputError, match="settle"):
            PaperRoad(settle=bad)


@pytest.mark.slow
def test_hinf_voltage_within_limits():
    r = run_paper(PaperConfig(controllers=("hinf",)))
    v = r.runs["hinf"].v
    assert np.all((v >= 0) & (v <= r.config.damper.v_max)) and v.max() > 0


@pytest.mark.slow
def test_config_file(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('controllers = ["passive", "adaptive-body"]\nseed = 2\nheldout_seeds = []\n'
                   'step_check = false\nsettle = 0.0\n[car]\nm2 = 350.0\n'
                   '[gains]\nK = [2000.0, 500.0]\n')  # fmt: skip
    out = tmp_path / "o"
    assert main(["paper", "--config", str(cfg), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert list(res["controllers"]) == ["passive", "adaptive-body"]
    assert res["config"]["car"]["m2"] == 350.0 and res["config"]["seed"] == 2
    assert res["config"]["gains"]["K"] == [2000.0, 500.0]
    assert res["heldout"] is None and res["half_step"] is None and res["settled"] is None


@pytest.mark.parametrize(
    "text, needle",
    [
        ("speed = 3\n", "unknown key 'speed'"),
        ("[car]\nmass = 3\n", "unknown key"),
        ('controllers = ["skyhoook"]\n', "unknown controller"),
        ("[car]\nm2 = -3.0\n", "m2 = -3.0 kg is outside"),
        ("[gains]\nK = [1.0]\n", "gains.K needs 2 values"),
        ("seed = = 3\n", "not valid TOML"),
        ("heldout_seeds = [1, -2]\n", "heldout_seeds"),
        ("heldout_seeds = 3\n", "heldout_seeds must be a list"),
        ("step_check = 1\n", "step_check must be true or false"),
        ("settle = 20.0\n", "settle must be at most"),
    ],
)
def test_bad_config_exit_2(tmp_path, capsys, text, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    code = main(["paper", "--config", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "o").exists()


def test_damper_file_of_the_config_and_of_the_command_line(tmp_path, capsys):
    """[damper] file = ... (its keys on top of the file) and --damper give the true damper;
    results.json's config records the file's path, model and parameters; the two together, or
    a file of another model, are refused (exit 2, one line, nothing written)."""
    from semiactive.models.dampers import damper_toml, default_damper

    lugre = tmp_path / "mine.toml"
    lugre.write_text(damper_toml(replace(default_damper(), sigma_a=2.0e5)))
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'[damper]\nfile = "{lugre}"\nsigma_b = 10.0\n')
    got, want = PaperConfig.from_toml(cfg), replace(default_damper(), sigma_a=2.0e5, sigma_b=10.0)
    assert got.damper == want
    record = got.to_dict()["damper"]
    assert record == {"file": str(lugre.resolve()), "model": "lugre", **want.to_dict()}
    assert PaperConfig().to_dict()["damper"]["file"] is None
    assert "damper_file" not in PaperConfig().to_dict()
    tanh = tmp_path / "tanh.toml"
    tanh.write_text("[tanh]\nc_a = 850.0\nc_b = 1250.0\nk_a = 830.0\nk_b = 290.0\n"
                    "alpha_a = 123.0\nalpha_b = 174.0\nbeta = 134.0\ndelta = 0.14\n")  # fmt: skip
    bad = tmp_path / "bad.toml"
    bad.write_text('damper_file = "x.toml"\n')
    for args, needle in (
        (["--damper", str(lugre), "--config", str(cfg)], "[damper] and --damper both give"),
        (["--damper", str(tanh)], "needs the modified LuGre damper model (lugre), not tanh"),
        (["--config", str(bad)], "unknown key 'damper_file'"),
    ):
        code = main(["paper", *args, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "o").exists()


def test_bad_paper_options_exit_2(tmp_path, capsys):
    assert main(["paper", "--dt", "0", "--out", str(tmp_path / "o")]) == 2
    assert main(["paper", "--seed", "-1", "--out", str(tmp_path / "o")]) == 2
    assert main(["paper", "--config", str(tmp_path / "missing.toml")]) == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_failed_run_gives_no_claim(monkeypatch, tmp_path, capsys):
    """A controller whose run fails is reported as failed; no claim is evaluated from it, the
    others still are, and the command exits with status 3 after writing the report."""
    import semiactive.studies.paper as paper
    from semiactive.sim.engine import Outcome, SimulationError

    real = paper.simulate

    def failing(road, ctrl, **kw):
        if ctrl.name == "adaptive-body":
            raise SimulationError(Outcome.NONFINITE_STATE, "simulation failed at t = 3 s: test")
        return real(road, ctrl, **kw)

    monkeypatch.setattr(paper, "simulate", failing)
    cfg = tmp_path / "c.toml"
    cfg.write_text('controllers = ["passive", "hinf", "adaptive-body", "adaptive-composite"]\n'
                   "heldout_seeds = [8]\n")  # fmt: skip
    out = tmp_path / "o"
    code = main(["paper", "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and "adaptive-body: simulation failed at t = 3 s" in err
    res = json.loads((out / "results.json").read_text())
    assert "adaptive-body" in res["failures"] and "adaptive-body" not in res["controllers"]
    assert {c["controller"] for c in res["claims"]} == {"adaptive-composite"}


@pytest.mark.slow
def test_a_failed_held_out_run_counts_as_not_met(monkeypatch):
    """A held-out seed on which a reference run fails is a failure with its reason, and every
    target and claim counts it as not met (the fractions keep their denominator)."""
    import semiactive.studies.paper as paper
    from semiactive.sim.engine import Outcome, SimulationError

    real = paper.simulate

    def failing(road, ctrl, **kw):
        if ctrl.name == "hinf" and road.seed == 8:
            raise SimulationError(Outcome.NONFINITE_STATE, "simulation failed at t = 3 s: test")
        return real(road, ctrl, **kw)

    monkeypatch.setattr(paper, "simulate", failing)
    cfg = PaperConfig(controllers=("passive", "hinf", "adaptive-composite"),
                      heldout_seeds=(8, 9), step_check=False, settle=0.0)  # fmt: skip
    held = run_paper(cfg).heldout
    assert "hinf (seed 8)" in held["failures"]
    for by in (held["targets"]["adaptive-composite"], held["claims"]["adaptive-composite"]):
        for f in by.values():
            assert f["of"] == 2 and f["passes"] <= 1
    assert held["targets"]["adaptive-composite"]["estimates"]["passes"] == 1  # only seed 9


# -- the claims and targets by hand, on tables written here -------------------------------------
def _table(over):
    """J1-J6 of passive, hinf and one adaptive controller on the test stages; ``over`` sets
    ``(controller, stage, J)`` entries."""
    base = {"passive": 1.0, "hinf": 0.5, "ada": 0.4}
    t = {c: {s: {f"J{i}": v for i in range(1, 7)} for s in ("bump", "sine", "cgrade")}
         for c, v in base.items()}  # fmt: skip
    for (c, s, j), v in over.items():
        t[c][s][j] = v
    return t


def _estimates(worst, damper_worst=0.0):
    from semiactive.control.adaptive import ESTIMATE_NAMES

    est = {n: {"initial": 1.1, "final": 1.0, "true": 1.0} for n in ESTIMATE_NAMES}
    est["k2"]["final"] = 1.0 + worst
    est["theta12"]["final"] = 1.0 - damper_worst
    return {"ada": est}


def test_targets_by_hand_at_their_limits():
    """Each target against its documented limit: J4 at or below passive (J4 equal to passive's
    holds), J1 strictly below 0.9 x H-inf (exactly 0.9 x 0.5 = 0.45 does not hold, 0.449 does),
    J6 strictly below H-inf, every estimate within 5 % (4 % holds, 5.1 % does not)."""
    from semiactive.studies.paper import evaluate_targets

    table = _table({("ada", "bump", "J4"): 1.0, ("ada", "sine", "J4"): 1.01,
                      ("ada", "bump", "J1"): 0.45, ("ada", "cgrade", "J1"): 0.449,
                      ("ada", "sine", "J1"): 0.5, ("ada", "bump", "J6"): 0.5})  # fmt: skip
    got = {t["id"]: t for t in evaluate_targets(table, _estimates(0.04), "ada")}
    holds = {k: v["holds"] for k, v in got.items()}
    assert holds == {"J4-bump": True, "J4-sine": False, "J4-cgrade": True, "J1-bump": False,
                     "J1-cgrade": True, "J1-sine": False, "J6-bump": False, "J6-cgrade": True,
                     "estimates": True}  # fmt: skip
    assert got["J1-bump"]["limit"] == pytest.approx(0.45) and got["J4-sine"]["limit"] == 1.0
    assert got["estimates"]["ours"] == pytest.approx(4.0) and got["estimates"]["limit"] == 5.0
    assert not {t["id"]: t["holds"] for t in evaluate_targets(table, _estimates(0.051),
                                                              "ada")}["estimates"]  # fmt: skip


def test_claims_by_hand():
    """A claim's number is the reduction against H-inf in %, 100 (hinf - ours) / hinf: J1 0.4
    against 0.5 is 20 % (holds, a reduction), J6 0.6 against 0.5 is -20 % (does not); J4 is
    claimed to get worse, so 0.6 against 0.5 holds. The voltage is cut 0.1 s after the bump
    (1 V, more than 5 % of v_max = 0.25 V, then 0.01 V) against H-inf's 0.3 s: holds. The
    worst car estimate 4 % off: converged; the worst damper estimate 6 % off: not."""
    from types import SimpleNamespace

    from semiactive.studies.paper import evaluate_claims

    t = np.linspace(10.0, 15.0, 5001)

    def run(t_off):
        v = np.where((t > 11.25) & (t <= 11.25 + t_off), 1.0, 0.01)
        return SimpleNamespace(t=t, v=v, damper=SimpleNamespace(v_max=5.0))

    table = _table({("ada", "bump", "J6"): 0.6, ("ada", "sine", "J4"): 0.6})
    claims = evaluate_claims(table, {"ada": run(0.1), "hinf": run(0.3)}, _estimates(0.04, 0.06))
    by = {c["id"]: c for c in claims}
    assert by["J1-bump"]["ours"] == pytest.approx(20.0) and by["J1-bump"]["holds"]
    assert by["J6-bump"]["ours"] == pytest.approx(-20.0) and not by["J6-bump"]["holds"]
    assert by["J4-sine"]["holds"] and not by["J4-bump"]["holds"]
    cut = by["voltage-cut"]
    assert cut["ours"] == pytest.approx(0.1, abs=1.5e-3) and cut["reference"] == pytest.approx(
        0.3, abs=1.5e-3) and cut["holds"]  # fmt: skip
    assert by["converge-quarter-car"]["ours"] == pytest.approx(4.0)
    assert by["converge-quarter-car"]["worst"] == "k2" and by["converge-quarter-car"]["holds"]
    damper = by["converge-damper"]
    assert damper["ours"] == pytest.approx(6.0) and damper["worst"] == "theta12"
    assert not damper["holds"]
