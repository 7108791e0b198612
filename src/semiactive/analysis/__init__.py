"""Analysis: the metrics of a run (ISO 2631-1 weighting, the paper's indices J1-J6).

May import: :mod:`semiactive.models`, :mod:`semiactive.io` and :mod:`semiactive.core`.
"""
