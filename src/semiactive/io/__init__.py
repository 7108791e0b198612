"""Files: result folders, atomic writes, strict JSON and TOML, CSV tables and figures.

Holds :mod:`.files` (result folders, atomic writers, TOML/JSON), :mod:`.csvtable` (typed CSV
reading with line numbers in errors) and :mod:`.plotting` (matplotlib figures to PNG).

May import: :mod:`semiactive.core`.
"""
