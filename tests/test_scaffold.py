"""The studies' scaffold: a new study composed from it in about 20 lines gives what simulate
gives by hand; its checks refuse what every study refuses, in the study's words."""

from dataclasses import dataclass
from typing import ClassVar

import pytest

from semiactive import simulate
from semiactive.control.controllers import Passive
from semiactive.control.laws import SkyhookOnOff
from semiactive.core.errors import InputError, Outcome, SimulationError
from semiactive.models.dampers import default_damper
from semiactive.models.roads import make_road
from semiactive.studies.scaffold import (
    Failure,
    NameMessages,
    RunKey,
    StudyConfig,
    check_controllers,
    check_timeline,
    run_every,
)

NAMES = NameMessages(empty="tiny: give a controller", repeated="tiny: {names} repeats one")


@dataclass(frozen=True)
class TinyConfig(StudyConfig):  # the whole new study: its configuration ...
    controllers: tuple[str, ...] = ("passive", "skyhook-onoff")
    roads: tuple[str, ...] = ("iso-C",)
    duration: float = 0.5
    dt: float = 1e-4
    RECORDED: ClassVar[tuple[str, ...]] = ("controllers", "roads", "duration", "dt")

    def __post_init__(self) -> None:
        check_controllers(self.controllers, NAMES, default_damper())
        check_timeline(self.roads, self.duration, self.dt)


def run_tiny(cfg: TinyConfig, simulate=simulate):  # ... and its run: J1-J6 of every run
    from semiactive.control.registry import ControllerSetup
    from semiactive.models.vehicles import QuarterCar
    from semiactive.studies.frequency import build_controller

    car, damper = QuarterCar(), default_damper()
    ctrls = {n: build_controller(ControllerSetup(n, car, damper, cfg.dt)) for n in cfg.controllers}
    return run_every(ctrls, cfg.roads, lambda ctrl, road, key: simulate(
        road, ctrl, duration=cfg.duration, dt=cfg.dt, vehicle=car, damper=damper
    ).indices["all"])  # fmt: skip


def test_a_tiny_study_gives_what_simulate_gives_by_hand():
    cfg = TinyConfig()
    done = run_tiny(cfg)
    assert cfg.to_dict() == {"controllers": ["passive", "skyhook-onoff"], "roads": ["iso-C"],
                             "duration": 0.5, "dt": 1e-4}  # fmt: skip
    assert list(done.ok) == [RunKey("passive", "iso-C"), RunKey("skyhook-onoff", "iso-C")]
    assert not done.failed
    for key, ctrl in ((RunKey("passive", "iso-C"), Passive()),
                      (RunKey("skyhook-onoff", "iso-C"), SkyhookOnOff())):  # fmt: skip
        by_hand = simulate(make_road("iso-C"), ctrl, duration=0.5, dt=1e-4)
        assert done.ok[key] == by_hand.indices["all"]  # the same numbers, to the bit
    assert (
        done.ok[RunKey("passive", "iso-C")]["J4"] != done.ok[RunKey("skyhook-onoff", "iso-C")]["J4"]
    )


def test_a_failed_run_is_a_failure_with_its_status_and_the_others_go_on():
    def failing(road, ctrl, **kw):
        if ctrl.name == "passive":
            raise SimulationError(Outcome.NONFINITE_STATE, "simulation failed at t = 0.1 s:\ntest")
        return simulate(road, ctrl, **kw)

    done = run_tiny(TinyConfig(), simulate=failing)
    assert done.failed == {RunKey("passive", "iso-C"): Failure(
        "nonfinite_state", "simulation failed at t = 0.1 s: test")}  # fmt: skip
    assert list(done.ok) == [RunKey("skyhook-onoff", "iso-C")]
    assert [k for k, _ in done.each()] == [RunKey("passive", "iso-C"),
                                           RunKey("skyhook-onoff", "iso-C")]  # fmt: skip


@pytest.mark.parametrize(
    ("controllers", "needle"),
    [
        ((), "tiny: give a controller"),
        (("passive", "passive"), "tiny: ['passive', 'passive'] repeats one"),
        (("passive", "skyhoook"), "unknown controller 'skyhoook'"),
        (("passive", 3), "controllers: 3 is not a name"),
    ],
)
def test_the_checks_speak_the_study_s_words(controllers, needle):
    with pytest.raises(InputError) as e:
        TinyConfig(controllers=controllers)
    assert needle in str(e.value)


def test_the_timeline_is_checked():
    with pytest.raises(InputError, match="duration must be > 0"):
        TinyConfig(duration=-1.0)
    with pytest.raises(InputError, match="not a whole number of"):
        TinyConfig(duration=0.12345)
