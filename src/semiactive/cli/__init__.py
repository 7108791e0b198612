"""The command line: a thin layer over the library (``semiactive --help``).

:mod:`.main` holds the command group and ``main()``; each command has its module
(:mod:`.simulate`, :mod:`.paper`, :mod:`.benchmark`, :mod:`.mismatch`, :mod:`.identify` with
``evaluate``, :mod:`.sweep`, :mod:`.controllers`) over :mod:`.common` (names, output folders,
exit codes, progress).

May import: every layer. Imports inside commands are deferred, so that ``--help`` and bad input
answer at once without loading numba.
"""
