"""Studies: compositions of vehicles, dampers, roads and controllers, each with its report.

Every study is built on :mod:`.scaffold` (one check of controllers, roads, seeds, dt and
duration, one record of the configuration, one loop over controllers, roads and seeds that
collects failures). Holds :mod:`.paper` (the paper's experiment and claims), :mod:`.benchmark`
(every law on the standard roads against the bound), :mod:`.frequency` (frequency responses, the
SH-ADD crossing, and building a controller with what it needs measured), :mod:`.mismatch` (model
mismatch and sensor noise), :mod:`.study` and :mod:`.sweep` (a Monte Carlo study file and its run
on Dask) and their reports (:mod:`.paper_report`, :mod:`.benchmark_report`,
:mod:`.sweep_report`).

May import: every layer below the command line.
"""
