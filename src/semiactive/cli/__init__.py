"""The command line: a thin layer over the library (``semiactive --help``).

May import: every layer. Imports inside commands are deferred, so that ``--help`` and bad input
answer at once without loading numba.
"""
