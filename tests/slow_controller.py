"""A user's controller that takes 0.3 s to build (for the kill-and-resume test of the sweep:
each chunk then lasts long enough to be interrupted)."""

import time

from semiactive.control.controllers import Passive


class SlowPassive(Passive):
    name = "slow-passive"

    @classmethod
    def from_setup(cls, setup):
        time.sleep(0.3)
        return cls()


class BrokenPassive(Passive):
    """A user's controller whose builder fails (a bug of theirs): its chunks fail, not the
    sweep."""

    name = "broken-passive"

    @classmethod
    def from_setup(cls, setup):
        raise RuntimeError("a bug in the user's controller")


class BusyPassive(Passive):
    """Takes 3 s to build, holding the GIL (as a long compiled run does): a worker busy with
    it answers nothing meanwhile (for the Ctrl-C test of the sweep)."""

    name = "busy-passive"

    @classmethod
    def from_setup(cls, setup):
        import ctypes

        ctypes.PyDLL(None).usleep(3_000_000)  # PyDLL: the call keeps the GIL
        return cls()
