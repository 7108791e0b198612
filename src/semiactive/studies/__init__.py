"""Studies: compositions of vehicles, dampers, roads and controllers, each with its report.

Holds :mod:`.paper` (the paper's experiment and claims), :mod:`.benchmark` (every law on the
standard roads against the bound), :mod:`.frequency` (frequency responses and the SH-ADD
crossing), :mod:`.mismatch` (model mismatch and sensor noise), :mod:`.sweep` (Monte Carlo on
Dask) and their reports.

May import: every layer below the command line.
"""
