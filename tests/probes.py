"""One scripted test controller for the tests that need a controller doing something particular,
and one damper of every model for the tests of the models.

Every controller kernel is a new compilation of the engine (about 6 s on the quarter car), so the
tests share this one instead of writing their own: it records one element of the measurement
vector it is given and commands a scripted voltage on every damper.
"""

from dataclasses import dataclass

import numpy as np

from semiactive.control.controllers import Controller, controller_kernel
from semiactive.models.dampers import BoucWen, Dahl, LuGreStiffness, TanhDamper

SINE, SQUARE, NAN_AFTER = 0.0, 1.0, 2.0
"""Voltage programs: ``a + b sin(c t)``; ``a`` on odd blocks of ``c`` steps, ``b`` on even ones
(``(k // c) % 2``); NaN from ``t >= a`` on, ``b`` before."""


@controller_kernel
def _probe_kernel(k, t, dt, meas, p, s, v, rec):
    """p = [read, program, a, b, c]; s[0] counts the calls."""
    s[0] += 1.0
    rec[0] = meas[int(p[0])]
    if p[1] == SINE:
        volt = p[2] + p[3] * np.sin(p[4] * t)
    elif p[1] == SQUARE:
        volt = p[2] if (k // int(p[4])) % 2 else p[3]
    else:
        volt = np.nan if t >= p[2] else p[3]
    for j in range(v.shape[0]):
        v[j] = volt


@dataclass(frozen=True)
class Probe(Controller):
    """Records ``meas[read]`` as ``record_name`` and commands the voltage ``program``
    (:data:`SINE`, :data:`SQUARE`, :data:`NAN_AFTER`) with ``a, b, c``."""

    read: int = 0
    program: float = SINE
    a: float = 0.0
    b: float = 0.0
    c: float = 0.0
    record_name: str = "probe"
    record_unit: str = ""
    name: str = "probe"
    kernel = staticmethod(_probe_kernel)

    @property
    def record_names(self):
        return (self.record_name,)

    @property
    def record_units(self):
        return (self.record_unit,)

    def params(self):
        return np.array([self.read, self.program, self.a, self.b, self.c], dtype=float)

    def initial_state(self):
        return np.zeros(1)


DAMPERS_OF_EVERY_MODEL = {
    "lugre-stiffness": LuGreStiffness(4.2e5, 6.0e5, 7700.0, 1400.0, 2070.0, 4400.0,
                                      k_acc=800.0, f_offset=5.0),
    "dahl": Dahl(400.0, 150.0, 1460.0, 2070.0, 95.0, 136.0, 5800.0, f_offset=-4.0),
    "tanh": TanhDamper(850.0, 1250.0, 830.0, 290.0, 123.0, 174.0, 134.0, 0.14, f_offset=2.0),
    "bouc-wen": BoucWen(1720.0, 2490.0, 1100.0, 1500.0, 1.57e4, 2.25e4, 2000.0, 810.0,
                        5.9e4, 2.0e4, f_offset=3.0),
}  # fmt: skip
"""One damper of every model besides the modified LuGre, with parameters of the order the UTFSM
data give (inputs of the checks, not outputs)."""
