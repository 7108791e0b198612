"""Freeze the regression's controllers into ``tests/data/engine_v1_regression.npz`` (step 1 of 2).

Run with today's code (once, when the pinned file is made)::

    python tests/data/freeze_controllers.py

It adds to the file, for each controller of the pin, the parameter vector and initial state its
kernel reads (``<name>/params``, ``<name>/initial_state``) and, for ``hinf``, the discrete
matrices at dt = 1e-4 s (``hinf/Ad``, ``hinf/Bd``, ``hinf/Cd``, ``hinf/Dd``), the design's
verified gamma and the optimal gamma of its synthesis (``hinf/gamma``, ``hinf/gamma_opt``).
``tests/test_regression.py`` then runs the engine with these frozen parameters, so no synthesis
(whose iterative SLICOT search moves with library versions) is in the engine's pin. Step 2,
``pin_hinf_v1.py``, pins the hinf trajectories for the frozen matrices with the engine of commit
776516c.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from semiactive import ConstantVoltage, Passive, QuarterCar
from semiactive.control.hinf import design_quarter_car_hinf
from semiactive.studies.paper import PaperConfig, build_controllers

PATH = Path(__file__).with_name("engine_v1_regression.npz")


def main() -> None:
    out = dict(np.load(PATH))
    built, _ = build_controllers(PaperConfig(controllers=("hinf", "adaptive-composite")))
    ctrls = {"passive": Passive(), "constant": ConstantVoltage(2.5), **built}
    for name, ctrl in ctrls.items():
        out[f"{name}/params"] = np.asarray(ctrl.params(), dtype=float)
        out[f"{name}/initial_state"] = np.asarray(ctrl.initial_state(), dtype=float)
    hinf = ctrls["hinf"]
    design = design_quarter_car_hinf(QuarterCar())
    for m in ("Ad", "Bd", "Cd", "Dd"):
        out[f"hinf/{m}"] = np.asarray(getattr(hinf, m), dtype=float)
    out["hinf/gamma"] = np.array(design.gamma)
    out["hinf/gamma_opt"] = np.array(design.optimal.gamma)
    np.savez_compressed(PATH, **out)
    print(f"wrote {PATH} ({PATH.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
