"""Suite-wide settings: hypothesis profiles.

Hypothesis is derandomized by default (profile ``ci``: every run draws the same examples, so a
failure reproduces and the suite's time is stable); ``pytest --hypothesis-profile explore``
draws new examples each run, for hunting."""

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile("ci")
