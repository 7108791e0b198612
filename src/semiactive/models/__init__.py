"""Models of the field: vehicles, MR dampers (and their compiled kernels) and roads.

Holds :mod:`.vehicles` (quarter, half and full car), :mod:`.dampers` (the damper models and their
parameter files), :mod:`.damper_kernels` (their compiled force and state update) and
:mod:`.roads` (random, deterministic, the paper's and CSV roads).

May import: :mod:`semiactive.io` and :mod:`semiactive.core`.
"""
