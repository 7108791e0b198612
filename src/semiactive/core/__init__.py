"""Core: what every layer uses and that knows nothing of vehicles.

Holds the errors and outcome codes (:mod:`.errors`), named layouts of packed vectors
(:mod:`.layout`), the content-keyed numba cache (:mod:`.jit`), Ctrl-C handling
(:mod:`.interrupts`) and the package version (:mod:`.version`).

May import: the standard library, NumPy and numba only (no other ``semiactive`` layer).
"""
