"""The gain maps (semiactive.studies.gain_map): the cells' plants by hand, the sweep's J4 against
simulate on the same plant, the gains and the bound's checks, the figure, the command line; and
a real map with the bound, slow."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semiactive.core.errors import InputError
from semiactive.models.dampers import default_damper
from semiactive.models.vehicles import QuarterCar
from semiactive.studies.gain_map import (
    GainMapConfig,
    GainMaps,
    _bound_check,
    cell_plant,
    run_gain_maps,
)


def test_a_cell_scales_its_axes_parameters_and_nothing_else():
    d0, c0 = default_damper(), QuarterCar()
    car, d, values = cell_plant("friction-viscous", 0.3, 2.0)
    assert d.sigma_a == pytest.approx(0.3 * d0.sigma_a) and d.sigma_1 == pytest.approx(
        0.3 * d0.sigma_1)  # fmt: skip
    assert d.sigma_2 == pytest.approx(2.0 * d0.sigma_2)
    assert (d.sigma_0, d.sigma_b, d.a0, d.v_max) == (d0.sigma_0, d0.sigma_b, d0.a0, d0.v_max)
    assert car == c0 and set(values) == {"sigma_a", "sigma_1", "sigma_2"}
    _, d, _ = cell_plant("authority", 0.5, 0.1)
    assert d.sigma_0 == pytest.approx(0.5 * d0.sigma_0) and d.sigma_b == pytest.approx(
        0.5 * d0.sigma_b)  # fmt: skip
    assert d.sigma_2 == pytest.approx(0.1 * d0.sigma_2) and d.a0 == d0.a0
    car, d, _ = cell_plant("mass-spring", 1.3, 0.7)
    assert car.m2 == pytest.approx(1.3 * c0.m2) and car.k2 == pytest.approx(0.7 * c0.k2)
    assert (car.m1, car.c, car.k1) == (c0.m1, c0.c, c0.k1) and d == d0


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"maps": ("speed",)}, "maps"),
        ({"maps": ()}, "maps"),
        ({"roads": ()}, "roads"),
        ({"roads": ("moon",)}, "road"),
        ({"damper_scales": (1.0,)}, "damper_scales"),
        ({"car_scales": (0.0, 1.0)}, "car_scales"),
        ({"damper_scales": (math.inf, 1.0)}, "damper_scales"),
        ({"damper_scales": (1.0, 1.0)}, "distinct"),
        ({"roads": ("bump", "bump")}, "each once"),
        ({"maps": ("authority", "authority")}, "each once"),
        ({"controllers": ("adaptive",)}, "batch engine"),
        ({"controllers": ("passive", "skyhook")}, "batch engine"),
        ({"scheduler": "nowhere"}, "scheduler"),
        ({"workers": 0}, "workers"),
    ],
)
def test_bad_configurations(kw, needle):
    with pytest.raises(InputError, match=needle):
        GainMapConfig(**kw)


def test_the_sweep_gives_each_cell_what_simulate_gives_its_plant():
    """The causal laws' J4 of each cell, from the sweep (the batch engine, values run by run),
    against simulate on cell_plant's car and damper; the best law is the lowest; the gain is 1
    - J4 / passive's, written out."""
    from semiactive import simulate
    from semiactive.control.registry import make_controller
    from semiactive.models.roads import make_road

    cfg = GainMapConfig(maps=("friction-viscous",), roads=("bump",), damper_scales=(0.3, 1.0),
                        duration=0.6, controllers=("skyhook", "hybrid"), scheduler="inline",
                        bound=False)  # fmt: skip
    res = run_gain_maps(cfg)
    m = res.maps[("friction-viscous", "bump")]
    assert m["cells"] == [(0.3, 0.3), (0.3, 1.0), (1.0, 0.3), (1.0, 1.0)] and not m["failures"]
    for i, (sx, sy) in enumerate(m["cells"]):
        car, damper, _ = cell_plant("friction-viscous", sx, sy)
        for name in ("passive", "skyhook", "hybrid"):
            run = simulate(make_road("bump"), make_controller(name), duration=0.6, vehicle=car,
                           damper=damper)  # fmt: skip
            got = m["passive"][i] if name == "passive" else m["laws"][name][i]
            assert got == pytest.approx(run.indices["all"]["J4"], rel=1e-9), (name, sx, sy)
        best = min(("skyhook", "hybrid"), key=lambda n: m["laws"][n][i])
        assert m["best_law"][i] == best and m["best_causal"][i] == m["laws"][best][i]
    g = res.gains("friction-viscous", "bump")
    assert g["causal"].shape == (2, 2) and np.all(np.isnan(g["bound"]))
    assert g["causal"][0, 1] == pytest.approx(1 - m["best_causal"][1] / m["passive"][1])


def test_the_bounds_checks():
    from semiactive.control.optimal import replay_error

    ok = {"bound": 0.99, "replay_error": 1e-3}
    assert _bound_check(ok, 1.0, 1.0) is None and _bound_check(ok, 0.99, 0.99) is None
    assert "replay" in _bound_check({**ok, "replay_error": 6e-3}, 1.0, 1.0)
    assert "replay" in _bound_check({**ok, "replay_error": math.nan}, 1.0, 1.0)
    assert "above passive" in _bound_check({**ok, "bound": 1.0001}, 1.0, 1.2)
    assert "above passive" in _bound_check({**ok, "bound": math.nan}, 1.0, 1.2)
    assert "best causal" in _bound_check(ok, 1.2, 0.9899)
    assert _bound_check({"failure": "IPOPT stopped"}, 1.0, 1.0) == "IPOPT stopped"
    assert "passive has no J4" in _bound_check(ok, math.nan, 1.0)
    assert _bound_check(ok, 1.0, math.nan) is None  # no causal law ran: passive only
    assert replay_error(1.01, 1.0) == pytest.approx(0.01) and replay_error(0.0, 0.0) == 0.0
    assert replay_error(0.1, 0.0) == math.inf and math.isnan(replay_error(1.0, math.nan))


def _fake() -> GainMaps:
    cfg = GainMapConfig(maps=("mass-spring",), roads=("bump",), car_scales=(0.85, 1.0),
                        bound=False)  # fmt: skip
    cells = [(0.85, 0.85), (0.85, 1.0), (1.0, 0.85), (1.0, 1.0)]
    m = {
        "cells": cells,
        "passive": [1.0, 1.0, 2.0, 2.0],
        "best_causal": [0.9, 1.1, 1.0, math.nan],
        "best_law": ["skyhook", "hinf", "skyhook", None],
        "laws": {},
        "bound": [0.8, 0.9, 1.0, 1.9],
        "bound_cells": [{}] * 4,
        "failures": ["hinf in cell (1.0, 1.0): diverged"],
    }
    return GainMaps(cfg, {("mass-spring", "bump"): m}, seconds=1.0)  # fmt: skip


def test_gains_by_hand_and_the_figure_and_report():
    from semiactive.studies.gain_map_report import gain_map_figure, gain_map_markdown

    res = _fake()
    g = res.gains("mass-spring", "bump")
    np.testing.assert_allclose(g["bound"], [[0.2, 0.1], [0.5, 0.05]])
    np.testing.assert_allclose(g["causal"], [[0.1, -0.1], [0.5, math.nan]])
    fig = gain_map_figure(res)
    panels = [a for a in fig.axes if a.get_title()]
    assert [a.get_title() for a in panels] == ["bump: the bound", "bump: best causal law"]
    assert "x body mass m2" in panels[0].get_xlabel() and fig.legends
    texts = [t.get_text() for t in panels[1].texts]
    assert texts == ["10.0", "-10.0", "50.0", "n/a"]  # x outer, y inner; n/a: no law ran
    md = gain_map_markdown(res)
    assert "| **0.85** | 20.0 / 10.0 (skyhook) | 10.0 / -10.0 (hinf) |" in md
    assert "- hinf in cell (1.0, 1.0): diverged" in md


def test_cli_bad_input_is_one_line(tmp_path, capsys):
    from semiactive.cli.main import main

    for args, needle in ((["--damper-scales", "1,x"], "--damper-scales"),
                         (["--maps", "speed"], "maps"), (["--car-scales", "1"], "car_scales"),
                         (["--controllers", "adaptive"], "batch engine"),
                         (["--car-scales", " , "], "at least one number")):  # fmt: skip
        code = main(["maps", *args, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2 and len(lines) == 1 and needle in lines[0], err
        assert not (tmp_path / "o").exists()


@pytest.mark.slow  # four IPOPT solves in a worker process
def test_a_real_map_with_the_bound():
    """Every cell's bound passes its checks (its replay in the engine within 0.5 % of its
    cost, at or below passive and the best causal law); a softer damper gains more than the
    identified one (the bound and the laws, on the bump)."""
    pytest.importorskip("casadi")
    cfg = GainMapConfig(maps=("friction-viscous",), roads=("bump",), damper_scales=(0.3, 1.0),
                        duration=0.8, controllers=("skyhook", "hinf"), scheduler="inline",
                        workers=1)  # fmt: skip
    res = run_gain_maps(cfg)
    m = res.maps[("friction-viscous", "bump")]
    assert not m["failures"], m["failures"]
    g = res.gains("friction-viscous", "bump")
    assert np.all(np.isfinite(g["bound"])) and np.all(g["bound"] >= g["causal"] - 5e-3)
    assert g["bound"][0, 0] > g["bound"][1, 1] and g["causal"][0, 0] > g["causal"][1, 1]
    assert all(abs(c["replay_error"]) < 5e-3 for c in m["bound_cells"])
    assert (
        res.bound_seconds > 0 and res.to_json()["maps"][0]["bound_gain"][0][0] == g["bound"][0, 0]
    )
