"""Files: result folders, atomic writes, strict JSON and TOML, CSV tables, figures and pages.

Holds :mod:`.files` (result folders, atomic writers, TOML/JSON), :mod:`.csvtable` (typed CSV
reading with line numbers in errors), :mod:`.plotting` (matplotlib figures to PNG) and
:mod:`.html` (the one page template of every report).

May import: :mod:`semiactive.core`.
"""
