"""Sensor noise in the engine, and controllers on a plant that is not their model."""

import numpy as np
import pytest

from semiactive import simulate
from semiactive.control.registry import make_controller
from semiactive.core.errors import InputError
from semiactive.models.dampers import default_damper, model_name
from semiactive.models.roads import PaperRoad
from semiactive.studies.mismatch import SENSOR_NOISE, MismatchConfig, identified_plant, run_mismatch

from probes import Probe


def EchoX2Dot():
    """Passive, recording the body velocity it is given."""
    from semiactive.control.controllers import M_X2D

    return Probe(read=M_X2D, record_name="x2_dot_read", record_unit="m/s", name="echo")


def test_sensor_noise_is_white_of_the_asked_size_and_only_in_what_the_controller_reads():
    sigma = 5e-3
    clean = simulate(PaperRoad(seed=1), EchoX2Dot(), duration=3.0)
    noisy = simulate(PaperRoad(seed=1), EchoX2Dot(), duration=3.0,
                     sensor_noise={"x2_dot": sigma}, noise_seed=4)  # fmt: skip
    np.testing.assert_array_equal(noisy.x2_dot, clean.x2_dot)  # the truth is untouched
    np.testing.assert_array_equal(clean.record["x2_dot_read"], clean.x2_dot)
    e = noisy.record["x2_dot_read"] - noisy.x2_dot
    assert np.std(e) == pytest.approx(sigma, rel=0.02) and abs(np.mean(e)) < 3 * sigma / 170
    assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 0.02  # white
    again = simulate(PaperRoad(seed=1), EchoX2Dot(), duration=3.0,
                     sensor_noise={"x2_dot": sigma}, noise_seed=4)  # fmt: skip
    other = simulate(PaperRoad(seed=1), EchoX2Dot(), duration=3.0,
                     sensor_noise={"x2_dot": sigma}, noise_seed=5)  # fmt: skip
    assert np.array_equal(again.record["x2_dot_read"], noisy.record["x2_dot_read"])
    assert not np.array_equal(other.record["x2_dot_read"], noisy.record["x2_dot_read"])


@pytest.mark.slow
def test_sensor_noise_changes_a_feedback_law_and_bad_names_are_refused():
    sky = make_controller("skyhook")
    a = simulate(PaperRoad(seed=0), sky, duration=14.0)
    b = simulate(PaperRoad(seed=0), sky, duration=14.0, sensor_noise=SENSOR_NOISE)
    assert a.indices["bump"]["J6"] != b.indices["bump"]["J6"]
    with pytest.raises(InputError, match="not a measurement"):
        simulate(PaperRoad(), sky, duration=0.1, sensor_noise={"x3": 1.0})
    with pytest.raises(InputError, match="sensor_noise"):
        simulate(PaperRoad(), sky, duration=0.1, sensor_noise={"x2": -1.0})


def test_the_identified_plant_is_the_selected_model_with_its_coil():
    plant = identified_plant()
    assert model_name(plant) == "bouc-wen" and plant.coil_tau == 0.005
    assert identified_plant(0.0).coil_tau == 0.0


@pytest.mark.slow
def test_mismatch_against_the_matched_case():
    """With the plant equal to the model and exact sensors nothing changes (every change is
    0); with the identified plant, a coil lag and noise the indices move."""
    names, roads = ("passive", "skyhook"), ("bump",)
    same = run_mismatch(MismatchConfig(controllers=names, roads=roads, duration=2.0,
                                       plant=default_damper(), sensor_noise={}))  # fmt: skip
    for by in same.table.values():
        for c in by["bump"].values():
            assert c["change"] == 0.0
    res = run_mismatch(MismatchConfig(controllers=names, roads=roads, duration=2.0))
    assert set(res.table) == set(names) and not res.failures
    for by in res.table.values():
        assert all(abs(c["change"]) > 0.1 for c in by["bump"].values())
    doc = res.to_json()
    assert doc["plant"]["model"] == "bouc-wen" and doc["sensor_noise"] == SENSOR_NOISE


@pytest.mark.slow
def test_mismatch_table_is_the_two_runs_it_describes():
    """The matched value is the run on the model with exact sensors, the mismatched one the run
    on the identified plant with the noise, each recomputed here by simulate on the bump
    (skyhook, 1 s: a_w and tyre load over the run), and change = 100 (mismatched / matched - 1)
    from those two numbers."""
    from semiactive.analysis.metrics import standard_indices
    from semiactive.models.roads import make_road

    cfg = MismatchConfig(controllers=("skyhook",), roads=("bump",), duration=1.0)
    res = run_mismatch(cfg)
    sky = make_controller("skyhook")
    road = make_road("bump", 0)
    a = standard_indices(simulate(road, sky, duration=1.0, damper=default_damper()))
    b = standard_indices(simulate(road, sky, duration=1.0, damper=identified_plant(),
                                  sensor_noise=SENSOR_NOISE, noise_seed=0))  # fmt: skip
    cells = res.table["skyhook"]["bump"]
    assert set(cells) == {"a_w", "tyre_load"}
    for k, cell in cells.items():
        assert cell["matched"] == pytest.approx(a[k], rel=1e-12)
        assert cell["mismatched"] == pytest.approx(b[k], rel=1e-12)
        assert cell["change"] == pytest.approx(100.0 * (b[k] / a[k] - 1.0), rel=1e-12)
        assert abs(cell["change"]) > 0.1


def test_the_controllers_model_is_the_damper_file(tmp_path, capsys):
    """mismatch --damper: the controllers' model and the matched plant is the file's damper
    (here the shipped Bouc-Wen one; the plant the default LuGre one): the matched run is a run
    made here with it, and mismatch.json records it; a controller built on the LuGre model
    refuses it."""
    import json
    from importlib.resources import files
    from pathlib import Path

    from semiactive.analysis.metrics import standard_indices_by_window
    from semiactive.cli.main import main
    from semiactive.models.dampers import load_damper
    from semiactive.models.roads import make_road

    best = Path(str(files("semiactive") / "data" / "utfsm_best.toml"))
    out = tmp_path / "out"
    assert main(["mismatch", "--controllers", "constant", "--roads", "bump", "--duration", "1.5",
                 "--damper", str(best), "--plant", str(best).replace("utfsm_best", "utfsm_lugre"),
                 "--no-noise", "--coil-lag", "0", "--out", str(out)]) == 0  # fmt: skip
    capsys.readouterr()
    doc = json.loads((out / "mismatch.json").read_text())
    assert doc["damper"]["file"] == str(best.resolve()) and doc["damper"]["model"] == "bouc-wen"
    assert doc["plant"]["model"] == "lugre"
    cells = doc["table"]["constant"]["bump"]
    for label, damper in (("matched", load_damper(best)), ("mismatched", default_damper())):
        res = simulate(make_road("bump", seed=0), make_controller("constant"), duration=1.5,
                       damper=damper)  # fmt: skip
        want = standard_indices_by_window(res, {"run": (0.0, float(res.t[-1]))})["run"]
        assert cells["a_w"][label] == pytest.approx(want["a_w"], rel=1e-12), label
    assert cells["a_w"]["change"] != pytest.approx(0.0, abs=1.0)  # another damper, another ride
    with pytest.raises(InputError, match="controller 'hinf' is built on the modified LuGre"):
        MismatchConfig(controllers=("passive", "hinf"), damper=load_damper(best))
