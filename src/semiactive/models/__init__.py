"""Models of the field: vehicles, MR dampers (and their compiled kernels) and roads.

Holds :mod:`.vehicles` (quarter, half and full car), :mod:`.dampers` (the damper models and their
parameter files), :mod:`.damper_formulas` (the modified LuGre force (2), inverse model (34) and
relaxation (3), written once for NumPy, numba and CasADi), :mod:`.damper_kernels` (every model's
compiled force and state update), :mod:`.envelope` (the range a damper model was fitted on, and
the warning when a run leaves it), :mod:`.parameters` (a car's and damper's parameters by name)
and :mod:`.roads` (random, deterministic, the paper's and CSV roads).

May import: :mod:`semiactive.io` and :mod:`semiactive.core`.
"""
