"""Your own controllers: the tutorial's example as written, from the command line, the library
and `paper`; the one registry; incomplete controllers refused naming what is missing."""

import json
import re
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from semiactive import InputError, QuarterCar, simulate
from semiactive.cli.main import main
from semiactive.control.registry import CONTROLLERS, ControllerSetup, Registry, make_controller
from semiactive.models.roads import BumpRoad
from semiactive.models.vehicles import HalfCar

README = Path(__file__).resolve().parents[1] / "docs" / "tutorials" / "own-controller.md"


def readme_example() -> str:
    """The README's complete controller file (the python block that starts with its name)."""
    m = re.search(r"```python\n(\"\"\"my_skyhook\.py.*?)```", README.read_text(), re.S)
    assert m, "the tutorial has no my_skyhook.py example"
    return m.group(1)


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """The README's example as an importable module ``my_skyhook``."""
    (tmp_path / "my_skyhook.py").write_text(readme_example())
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "my_skyhook", raising=False)
    return tmp_path


def run(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.xdist_group("users-skyhook")  # its engine compiled once, not per worker
def test_readme_example_runs_from_the_library_and_implements_its_law(user_module):
    from my_skyhook import Skyhook

    res = simulate(BumpRoad(), Skyhook(), duration=3.0)
    on = res.record["on"]
    assert res.units["on"] == "" and set(np.unique(on)) == {0.0, 1.0}
    np.testing.assert_array_equal(res.v, np.where(on == 1.0, 5.0, 0.0))
    # the law, from the recorded state at the same instants (x2' (x2' - x1') > 0)
    law = res.x2_dot * (res.x2_dot - res.x1_dot) > 0.0
    np.testing.assert_array_equal(on[1:] == 1.0, law[1:])
    assert res.controller.to_config() == {"controller": "my-skyhook", "v_on": 5.0}


@pytest.mark.xdist_group("users-skyhook")  # its engine compiled once, not per worker
def test_readme_example_runs_from_the_command_line(user_module, tmp_path, capsys):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "simulate", "--controller", "my_skyhook:Skyhook", "--road",
                            "bump", "--duration", "1", "--no-plot", "--out", str(out))  # fmt: skip
    assert code == 0, err
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[-1] == "on"
    config = json.loads((out / "config.json").read_text())
    assert config["controller"] == {"controller": "my-skyhook", "v_on": 5.0}
    # its own check_vehicle: one line, exit 2
    code, _, err = run(capsys, "simulate", "--controller", "my_skyhook:Skyhook", "--vehicle",
                       "half", "--duration", "0.1", "--out", str(tmp_path / "h"))  # fmt: skip
    assert code == 2 and err.strip() == "semiactive: error: my-skyhook is written for the " \
        "quarter car"  # fmt: skip


@pytest.mark.xdist_group("users-skyhook")  # its engine compiled once, not per worker
def test_a_registered_short_name_works_everywhere(user_module, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(CONTROLLERS, "_entries", dict(CONTROLLERS._entries))  # undone after
    CONTROLLERS.register("my-skyhook", "my_skyhook:Skyhook", "on-off skyhook")
    assert "my-skyhook" in CONTROLLERS.names()
    assert make_controller("my-skyhook").name == "my-skyhook"
    code, out, _ = run(capsys, "controllers")
    assert code == 0 and "my-skyhook" in out and "on-off skyhook" in out
    code, *_ = run(capsys, "simulate", "--controller", "my-skyhook", "--duration", "0.2",
                   "--no-plot", "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 0


@pytest.mark.slow
def test_paper_runs_a_users_controller(user_module, tmp_path, capsys):
    out = tmp_path / "p"
    code, stdout, err = run(capsys, "paper", "--controllers", "passive,hinf,my_skyhook:Skyhook",
                            "--dt", "5e-4", "--out", str(out))  # fmt: skip
    assert code == 0, err
    doc = json.loads((out / "results.json").read_text())
    assert list(doc["controllers"]) == ["passive", "hinf", "my-skyhook"]
    assert set(doc["controllers"]["my-skyhook"]) == {"adaptation", "bump", "sine", "cgrade"}
    assert "my-skyhook" in (out / "table3.md").read_text()
    assert doc["claims"] == []  # the claims are about the adaptive controllers


def test_every_part_reads_the_one_registry():
    from semiactive.control.adaptive import VARIANTS
    from semiactive.studies.paper import DEFAULT_CONTROLLERS, PaperConfig

    adaptive = [e.name for e in CONTROLLERS if e.target.endswith(":AdaptiveController")]
    assert adaptive == list(VARIANTS)
    assert DEFAULT_CONTROLLERS == ("passive", "hinf", "hinf-offset", *VARIANTS)
    assert PaperConfig().controllers == DEFAULT_CONTROLLERS
    with pytest.raises(InputError, match="unknown controller 'nope' .choose passive, constant"):
        PaperConfig(controllers=("passive", "nope"))
    from semiactive.models.roads import make_road

    # every registered controller builds for the quarter car, or the half car if it is built
    # for the half and full car only (the bound needs its road ahead; the others ignore those
    # options)
    opts = {"road": make_road("iso-C", seed=1), "duration": 0.1}
    import importlib.util

    have_casadi = importlib.util.find_spec("casadi") is not None
    for entry in CONTROLLERS:
        if "bound" in entry.tags and not have_casadi:  # an optional extra
            continue
        car = QuarterCar() if entry.vehicles is None or "quarter" in entry.vehicles else HalfCar()
        ctrl = CONTROLLERS.build(ControllerSetup(entry.name, car, _damper(), 1e-4, opts))
        assert ctrl.name == entry.name


def _damper():
    from semiactive.models.dampers import default_damper

    return default_damper()


def test_quarter_car_designs_refuse_other_vehicles():
    for name in ("hinf", "adaptive"):
        with pytest.raises(InputError, match=f"'{name}' is designed for the quarter car, not "
                           "the half car"):  # fmt: skip
            make_controller(name, vehicle=HalfCar())
    assert make_controller("constant", vehicle=HalfCar(), voltage=1.0).voltage == 1.0


BROKEN = {
    "NotAController": ("class NotAController:\n    pass\n", "is not a subclass of"),
    "NoKernel": (
        "from semiactive.control.controllers import Controller\n"
        "class NoKernel(Controller):\n    name = 'nk'\n",
        "lacks kernel",
    ),
    "PlainKernel": (
        "from numba import njit\nfrom semiactive.control.controllers import Controller\n"
        "class PlainKernel(Controller):\n"
        "    kernel = staticmethod(njit(lambda k, t, dt, meas, p, s, v, rec: None))\n",
        "its kernel is not decorated with @semiactive.control.controllers.controller_kernel",
    ),
    "Clash": (
        "from semiactive.control.controllers import Controller, controller_kernel\n"
        "@controller_kernel\ndef kern(k, t, dt, meas, p, s, v, rec):\n    v[0] = 0.0\n"
        "class Clash(Controller):\n    kernel = staticmethod(kern)\n"
        "    record_names = ('t',)\n    record_units = ('s',)\n",
        "record_names ['t'] are names of the run's own signals",
    ),
    "Twice": (
        "from semiactive.control.controllers import Controller, controller_kernel\n"
        "@controller_kernel\ndef kern(k, t, dt, meas, p, s, v, rec):\n    v[0] = 0.0\n"
        "class Twice(Controller):\n    kernel = staticmethod(kern)\n"
        "    record_names = ('a', 'a')\n    record_units = ('', '')\n",
        "record_names must be distinct",
    ),
    "NoUnits": (
        "from semiactive.control.controllers import Controller, controller_kernel\n"
        "@controller_kernel\ndef kern(k, t, dt, meas, p, s, v, rec):\n    v[0] = 0.0\n"
        "class NoUnits(Controller):\n    kernel = staticmethod(kern)\n"
        "    record_names = ('a', 'b')\n",
        "2 record_names but 0 record_units",
    ),
}


@pytest.mark.parametrize("cls", list(BROKEN))
def test_an_incomplete_controller_is_refused_naming_what_is_missing(tmp_path, capsys,
                                                                     monkeypatch, cls):  # fmt: skip
    source, needle = BROKEN[cls]
    mod = f"broken_{cls.lower()}"
    (tmp_path / f"{mod}.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    code, _, err = run(capsys, "simulate", "--controller", f"{mod}:{cls}", "--duration", "0.1",
                       "--out", str(tmp_path / "o"))  # fmt: skip
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("semiactive:")]
    assert code == 2 and len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err and not (tmp_path / "o").exists()


def test_unimportable_controllers_give_one_line(tmp_path, capsys, monkeypatch):
    (tmp_path / "bad_syntax.py").write_text("def f(:\n")
    (tmp_path / "fine.py").write_text("x = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    cases = {
        "no_such_module_xyz:C": "cannot import module 'no_such_module_xyz'",
        "fine:Missing": "module 'fine' has no 'Missing'",
        "bad_syntax:C": "module 'bad_syntax' has a syntax error",
        "fine:": "expected 'package.module:ClassName'",
    }
    for spec, needle in cases.items():
        code, _, err = run(capsys, "simulate", "--controller", spec, "--duration", "0.1",
                           "--out", str(tmp_path / "o"))  # fmt: skip
        assert code == 2 and err.count("\n") == 1 and needle in err, (spec, err)


def test_registry_rejects_bad_names():
    reg = Registry("controller")
    with pytest.raises(InputError, match="without ':'"):
        reg.register("a:b", "x:y", "")
    reg.register("ok", "semiactive.control.controllers:Passive", "passive again")
    assert (
        reg.names() == ("ok",)
        and reg.build(ControllerSetup("ok", QuarterCar(), _damper(), 1e-4)).name == "passive"
    )


def test_readme_table_lists_every_member_the_check_asks_for():
    """The how-to documents the interface the check enforces (a renamed member fails here)."""
    from semiactive.control.registry import CONTROLLER_INTERFACE

    text = README.read_text()
    for member in CONTROLLER_INTERFACE:
        assert f"`{member}" in text, member
    assert textwrap.dedent(readme_example()).startswith('"""my_skyhook.py')


def test_a_builder_function_returning_a_bare_object_is_refused(tmp_path, capsys, monkeypatch):
    (tmp_path / "bare.py").write_text(
        "from semiactive.control.controllers import Passive\n"
        "class Bare:\n    name = 'bare'\n    kernel = Passive.kernel\n"
        "    record_names = ()\n    def params(self): return []\n"
        "    def initial_state(self): return []\n    def to_config(self): return {}\n"
        "def build(setup):\n    return Bare()\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    code, _, err = run(capsys, "simulate", "--controller", "bare:build", "--duration", "0.1",
                       "--out", str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and "lacks check_vehicle" in err and err.count("\n") == 1


@pytest.mark.xdist_group("users-skyhook")  # its engine compiled once, not per worker
def test_the_console_script_finds_a_controller_in_the_current_folder(tmp_path):
    """As the tutorial says: run from the folder that holds my_skyhook.py (no PYTHONPATH)."""
    import shutil
    import subprocess

    exe = shutil.which("semiactive") or str(Path(sys.executable).parent / "semiactive")
    if not Path(exe).exists():
        pytest.skip("the semiactive console script is not installed")
    (tmp_path / "my_skyhook.py").write_text(readme_example())
    env = {k: v for k, v in __import__("os").environ.items() if k != "PYTHONPATH"}
    proc = subprocess.run([exe, "simulate", "--controller", "my_skyhook:Skyhook", "--road",
                           "bump", "--duration", "0.2", "--no-plot", "--out", "o"],
                          cwd=tmp_path, env=env, capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "o" / "timeseries.csv").read_text().splitlines()[0].endswith(",on")
