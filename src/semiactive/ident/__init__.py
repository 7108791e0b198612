"""Identification: rig data, bundled datasets, damper model fitting and model selection.

Holds :mod:`.rigdata` (rig test files), :mod:`.datasets` (the bundled UTFSM data),
:mod:`.identification` (fitting each damper model) and :mod:`.model_selection` (choosing a model
on held-out tests).

May import: :mod:`semiactive.models`, :mod:`semiactive.io` and :mod:`semiactive.core` (not the
simulation or control layers: identification needs no vehicle).
"""
