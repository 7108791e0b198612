"""Control: the controller interface and its registry, the standard laws, H-infinity, the
adaptive law and the optimal (preview) bound.

Holds :mod:`.controllers` (the interface every controller implements), :mod:`.registry` (one
registry of controllers by name), :mod:`.corners` (which sensors each corner of a car reads),
:mod:`.laws` (sky-hook, ground-hook, hybrid, ADD, SH-ADD, clipped LQR, modal skyhook),
:mod:`.preview` (wheelbase preview), :mod:`.robust` and :mod:`.hinf` (H-infinity synthesis and
the paper's H-infinity controller), :mod:`.adaptive` (the paper's adaptive law) and
:mod:`.optimal` (the bound).

May import: :mod:`semiactive.analysis`, :mod:`semiactive.models`, :mod:`semiactive.io` and
:mod:`semiactive.core`. A law never runs a simulation: what it needs measured (the SH-ADD
crossing frequency) is passed in by the study that measures it.
"""
