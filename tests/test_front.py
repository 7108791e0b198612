"""The bound's fronts (semiactive.studies.front): configuration, the paper's stage roads, the
weights' scale, the target regions and verdicts on hand-made fronts, the figure and report, the
command line; and one real front, checked point by point."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semiactive.core.errors import InputError
from semiactive.models.roads import PaperRoad
from semiactive.studies.front import FrontConfig, FrontResults, case_road

CTRLS = ("passive", "hinf", "skyhook")


@pytest.mark.parametrize("random", ["paper", "iso-C"])
def test_stage_roads_are_the_timeline_shifted_to_zero(random):
    """Each test stage on its own is the timeline's road from the stage's start (written out:
    the bump and sine of (27) by hand; C-grade the timeline itself, shifted)."""
    paper = PaperRoad(seed=3, random=random)
    t = np.linspace(0.0, 3.0, 3001)
    bump = np.where(t <= 0.25, 0.01 * (1 - np.cos(8 * np.pi * t)), 0.0)
    np.testing.assert_allclose(paper.stage_road("bump").profile(t), bump, atol=1e-15)
    t5 = np.linspace(0.0, 5.0, 5001)
    sine = np.where((t5 > 0) & (t5 <= 2.5), 0.006 * np.sin(4 * np.pi * t5), 0.0)
    np.testing.assert_allclose(paper.stage_road("sine").profile(t5), sine, atol=1e-15)
    np.testing.assert_allclose(paper.stage_road("cgrade").profile(t), paper.profile(19.0 + t),
                               rtol=0, atol=1e-14)  # fmt: skip
    assert np.std(paper.stage_road("cgrade").profile(t)) > 1e-4  # a random road, not zero
    with pytest.raises(InputError, match="test stages"):
        paper.stage_road("adaptation")


def test_the_damper_is_the_one_given_and_must_suit_the_bound():
    from dataclasses import replace

    from semiactive.models.dampers import default_damper

    soft = replace(default_damper(), sigma_2=100.0)
    cfg = FrontConfig(damper=soft, damper_file="soft.toml")
    assert cfg.paper_config().damper == soft and cfg.paper_config(settle=1.0).settle == 1.0
    assert cfg.to_dict()["damper"]["sigma_2"] == 100.0
    assert FrontConfig().paper_config().damper == default_damper()
    with pytest.raises(InputError, match="soft.toml: .* without coil lag"):
        FrontConfig(damper=replace(soft, coil_tau=0.01), damper_file="soft.toml")


def test_a_step_that_does_not_divide_the_bounds_interval_is_refused_before_any_work():
    pytest.importorskip("casadi")
    from semiactive.studies.front import run_fronts

    with pytest.raises(InputError, match="whole number of engine steps"):
        run_fronts(FrontConfig(dt=3e-4))


def test_case_roads_and_their_comfort_index():
    road, duration, wk, comfort = case_road("paper-sine", 0, 2.0)
    assert (duration, wk, comfort) == (5.0, False, "J4") and road.name == "sine"
    road, duration, wk, comfort = case_road("iso-C", 4, 1.5)
    assert (duration, wk, comfort) == (1.5, True, "a_w") and road.seed == 4


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"roads": ("paper-adaptation",)}, "paper's stages"),
        ({"roads": ("nowhere",)}, "road"),
        ({"roads": ()}, "at least one"),
        ({"fronts": ("comfort",)}, "fronts"),
        ({"factors": (1.0,)}, "at least two"),
        ({"factors": (1.0, 0.0)}, "increasing"),
        ({"factors": (0.0, math.nan)}, "increasing"),
        ({"factors": (0.0, -1.0)}, "increasing"),
        ({"controllers": ("passive", "skyhook")}, "passive and hinf"),
        ({"controllers": ("passive", "hinf", "nope")}, "nope"),
        ({"controllers": ("passive", "hinf", "hinf")}, "repeated"),
        ({"controllers": ("passive", "hinf", "optimal-preview")}, "the bound"),
        ({"roads": ("bump", "bump")}, "repeated"),
        ({"fronts": ("tyre", "tyre")}, "repeated"),
        ({"workers": 0}, "workers"),
        ({"seed": -1}, "seed"),
    ],
)
def test_bad_configurations(kw, needle):
    with pytest.raises(InputError, match=needle):
        FrontConfig(**kw)


def test_the_weights_scale_is_passives_comfort_over_its_displacement():
    """Factor 1 weighs both terms alike at passive: the weight is passive's J4^2 over its mean
    square x2 (J4 from the run's indices, x2 from its record), and the tyre weight passive's
    J4^2 over the mean square of g k1 (x1 - d) / W."""
    from semiactive import simulate
    from semiactive.control.registry import make_controller
    from semiactive.models.vehicles import GRAVITY
    from semiactive.studies.front import _other_term

    road, duration, wk, _ = case_road("paper-bump", 0, 2.0)
    res = simulate(road, make_controller("passive"), duration=duration)
    j4 = res.indices["all"]["J4"]
    assert _other_term(res, wk, "mu") == pytest.approx(np.mean(res.x2**2), rel=1e-9)
    car = res.vehicle
    tyre = np.mean((GRAVITY * car.k1 * (res.x1 - res.d) / car.weight) ** 2)
    assert _other_term(res, wk, "rho") == pytest.approx(tyre, rel=1e-9)
    from semiactive.control.optimal import bound_cost

    assert bound_cost(res, wk=False) == pytest.approx(j4, rel=1e-9)


def _point(factor, comfort, j1, tyre, ok=True, j6=1.0):
    return {"factor": factor, "weight": factor, "comfort": comfort, "J1": j1, "tyre_load": tyre,
            "J6": j6, "J4": comfort, "a_w": comfort, "ok": ok, "replay_error": 1e-4,
            "refine_error": 1e-5, "best_causal": "skyhook", "best_causal_cost": 1.0,
            "seconds": 1.0, "refine_seconds": 1.0}  # fmt: skip


def _row(comfort, j1, tyre, j6=0.5):
    return {"comfort": comfort, "J1": j1, "tyre_load": tyre, "J6": j6, "J4": comfort,
            "a_w": comfort}  # fmt: skip


def _fake(points, front="displacement", spec="paper-bump"):
    """A hand-made front: passive at (1.0, J1 1.2, tyre 0.05), hinf at (1.05, J1 1.0)."""
    cfg = FrontConfig(roads=(spec,), fronts=(front,), controllers=CTRLS, factors=(0.0, 1.0))
    ctrls = {
        "passive": _row(1.0, 1.2, 0.05, 0.0),
        "hinf": _row(1.05, 1.0, 0.052),
        "skyhook": _row(0.99, 1.1, 0.049),
        "constant 5 V": _row(3.0, 2.0, 0.3, 5.0),
    }
    index = "J1" if front == "displacement" else "tyre_load"
    key = "mu" if front == "displacement" else "rho"
    tr = {"road": spec, "front": front, "duration": 3.0, "wk": False, "comfort": "J4",
          "index": index, "weight": key, "reference_weight": 1.0, "points": points,
          "controllers": ctrls, "failures": {}, "seconds": 1.0}  # fmt: skip
    return FrontResults(cfg, {(spec, front): tr}, timeline={spec: {"passive": ctrls["passive"]}},
                        seconds=2.0)  # fmt: skip


def test_the_region_and_the_verdict_by_hand():
    """J4 <= passive's 1.0 and J1 < 0.9 x hinf's 1.0 on the bump: a checked point at (0.995,
    0.85) is inside; one at (0.995, 0.95) or (1.01, 0.5) is not; a point that failed a check
    never counts; a point exactly at the J1 limit is outside (strict) and at the J4 limit
    inside."""
    res = _fake([_point(0.0, 0.98, 1.3, 0.05), _point(1.0, 0.995, 0.85, 0.05),
                 _point(3.0, 1.01, 0.5, 0.06)])  # fmt: skip
    v = res.verdict("paper-bump", "displacement")
    assert v["comfort_limit"] == 1.0 and v["index_limit"] == pytest.approx(0.9)
    assert v["bound_reaches"] and v["bound_points_inside"] == [1.0]
    assert v["bound_least_index_at_comfort"] == 0.85
    assert v["controllers_inside"] == [] and v["timeline_inside"] == []
    res = _fake([_point(0.0, 0.98, 1.3, 0.05), _point(1.0, 0.995, 0.85, 0.05, ok=False),
                 _point(3.0, 1.01, 0.5, 0.06)])  # fmt: skip
    v = res.verdict("paper-bump", "displacement")
    assert not v["bound_reaches"] and v["bound_least_index_at_comfort"] == 1.3
    assert v["checked_points"] == 2 and v["points"] == 3
    assert not res.inside("paper-bump", "displacement", _row(1.0, 0.9, 0.0))
    assert res.inside("paper-bump", "displacement", _row(1.0, 0.8999, 0.0))
    assert not res.inside("paper-bump", "displacement", _row(1.0 + 1e-9, 0.5, 0.0))


def test_the_sine_target_is_hinf_itself_and_the_tyre_region_passive():
    res = _fake([_point(0.0, 0.98, 1.3, 0.05)], spec="paper-sine")
    assert res.region("paper-sine", "displacement")["index_limit"] == 1.0
    res = _fake([_point(0.0, 0.98, 1.3, 0.049), _point(1.0, 1.0, 1.2, 0.0495)], front="tyre")
    v = res.verdict("paper-bump", "tyre")
    assert v["index_limit"] == 0.05 and v["bound_reaches"]
    assert v["controllers_inside"] == ["passive", "skyhook"]  # at or below on both


def test_the_paper_targets_on_a_hand_made_front():
    """J4-bump is met alone by those at or below passive's J4 (passive, skyhook); J1-bump by
    none (hinf's 1.0 x 0.9); jointly by the bound's point inside; J6-bump below hinf's 0.5 by
    passive and a point inside with J6 0.4 (with J6 0.6 inside: not)."""
    res = _fake([_point(0.0, 0.98, 1.3, 0.05), _point(1.0, 0.995, 0.85, 0.05, j6=0.4)])
    t = {x["id"]: x for x in res.paper_targets()}
    assert set(t) == {"J4-bump", "J1-bump", "J6-bump"}
    assert t["J4-bump"]["met_alone_by"] == ["passive", "skyhook"]
    assert t["J1-bump"]["met_alone_by"] == [] and t["J1-bump"]["bound_meets_with_J4_and_J1"]
    assert t["J6-bump"]["bound_meets_with_J4_and_J1"]
    res = _fake([_point(0.0, 0.98, 1.3, 0.05), _point(1.0, 0.995, 0.85, 0.05, j6=0.6)])
    t = {x["id"]: x for x in res.paper_targets()}
    assert not t["J6-bump"]["bound_meets_with_J4_and_J1"]


def test_the_figure_and_the_report_of_a_hand_made_front():
    from semiactive.studies.front_report import front_figure, front_markdown

    res = _fake([_point(0.0, 0.98, 1.3, 0.05), _point(1.0, 0.995, 0.85, 0.05, ok=False)])
    fig = front_figure(res)
    (ax,) = fig.axes
    assert "[m/s^2]" in ax.get_xlabel() and "[-]" in ax.get_ylabel()
    assert "1 controllers off the view" in ax.get_title()  # constant 5 V, at 3 x passive
    assert fig.legends and ax.get_legend() is None  # one legend, outside the panels
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "a front point that failed a check" in labels and "passive" in labels
    (zoomed,) = front_figure(res, corner=True).axes
    assert zoomed.get_xlim()[1] == pytest.approx(1.06)  # CORNER_VIEW x passive's 1.0
    md = front_markdown(res)
    assert "| 1 | 1 | 0.9950 | 0.8500 |" in md and "| NO |" in md
    assert "| constant 5 V | 3.0000 | 2.0000 | 5.000 |" in md  # off the view, listed here
    assert "| passive (paper's timeline) | 1.0000 | 1.2000 | 0.000 |" in md
    assert "does not reach" in md  # the one point inside failed a check


def test_cli_bad_input_is_one_line(tmp_path, capsys):
    from semiactive.cli.main import main

    for args, needle in ((["--factors", "0,x"], "--factors"),
                         (["--roads", "paper-adaptation"], "paper's stages"),
                         (["--fronts", "speed"], "fronts"),
                         (["--controllers", "passive,skyhook"], "passive and hinf"),
                         (["--seed", "-2"], "seed"),
                         (["--damper", str(tmp_path / "none.toml")], "none.toml")):  # fmt: skip
        code = main(["front", *args, "--out", str(tmp_path / "o")])
        out, err = capsys.readouterr()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2 and len(lines) == 1 and needle in lines[0], err
        assert "Traceback" not in err and not (tmp_path / "o").exists()


@pytest.mark.slow  # about ten IPOPT solves and their replays
def test_a_real_front_is_checked_ordered_and_refined_at_passives_comfort():
    """0.8 s of the bump, three weights and one corner point: every point passes the three
    checks; along the front (by weight) J1 falls and a_w rises (weighted-sum optima, to IPOPT's
    acceptable stop); the comfort end is at or below every controller's a_w; the corner point
    lies between the two points that straddle passive's a_w; the JSON is whole."""
    pytest.importorskip("casadi")
    from semiactive.studies.front import run_fronts

    cfg = FrontConfig(roads=("bump",), fronts=("displacement",), duration=0.8,
                      factors=(0.0, 1.0, 10.0), controllers=CTRLS, workers=1,
                      corner_points=1)  # fmt: skip
    res = run_fronts(cfg)
    assert not res.failures
    tr = res.fronts[("bump", "displacement")]
    pts = tr["points"]
    assert all(p["ok"] and p["replay_ok"] and p["below_every_causal"] and p["refine_ok"]
               for p in pts), pts  # fmt: skip
    j1, aw = [p["J1"] for p in pts], [p["comfort"] for p in pts]
    assert all(a > b * (1 - 1e-3) for a, b in zip(j1, j1[1:], strict=False)), j1
    assert all(a < b * (1 + 1e-3) for a, b in zip(aw, aw[1:], strict=False)), aw
    assert j1[0] > j1[-1] and aw[0] < aw[-1]
    ctl = tr["controllers"]
    assert aw[0] <= min(r["a_w"] for r in ctl.values()) * (1 + 1e-3)
    limit = ctl["passive"]["comfort"]
    (corner,) = [p for p in pts if p.get("corner")]
    i = pts.index(corner)
    assert pts[i - 1]["comfort"] <= limit < pts[i + 1]["comfort"]
    assert corner["factor"] == pytest.approx(pts[i + 1]["factor"] / 4 if pts[i - 1]["factor"] == 0
                                             else math.sqrt(pts[i - 1]["factor"]
                                                            * pts[i + 1]["factor"]))  # fmt: skip
    doc = res.to_json()
    assert doc["fronts"][0]["verdict"]["points"] == 4 and doc["solve_seconds"] > 0
