"""Simulation: the compiled engine, the batch engine, failure classification and time grids.

Holds :mod:`.engine` (one run of any vehicle, damper and controller), :mod:`.batch` (many
quarter-car runs in one compiled call), :mod:`.failures` (what a failed step means) and
:mod:`.timegrid` (whole numbers of steps).

May import: :mod:`semiactive.control` and every layer below it.
"""
