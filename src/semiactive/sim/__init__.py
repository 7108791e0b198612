"""Simulation: the compiled engine, the batch engine, failure classification and time grids.

Holds :mod:`.engine` (``simulate``: one run of any vehicle, damper and controller), built from
:mod:`.loop` (the compiled fixed-step loop and its named arguments), :mod:`.dispatch` (compiling
and caching one loop per combination of parts), :mod:`.stability` (the step's stability check)
and :mod:`.results` (``SimulationResult`` and its writers); :mod:`.batch` (many quarter-car runs
in one compiled call), :mod:`.vehicle_batch` (many half- or full-car runs in one call) and
:mod:`.lanes` (what the two share), :mod:`.failures` (what a failed step means) and
:mod:`.timegrid` (whole numbers of steps).

May import: :mod:`semiactive.control` and every layer below it.
"""
