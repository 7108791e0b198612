"""The one reader of every CSV file the tool takes (road profiles, rig tests).

A file is a header naming the columns, then rows of numbers:

* a column is ``name``, ``name[unit]``, ``name [unit]`` or ``name (unit)``; a unit is converted
  to SI and must belong to the column's quantity (``d[mm]`` is a length, ``d[N]`` an error); a
  column without a unit is in SI units;
* names are matched without regard to case, units exactly (``mm``, not ``MM``: ``M`` would be
  mega); each reader declares the columns it needs and their aliases (e.g. ``F`` or
  ``force``); other columns are ignored by a road file, so the tool's own ``timeseries.csv`` of
  a quarter car (``t[s],d[m],x1[m],...``) is a valid road file, and are an error in a rig test
  (a misspelt optional column would otherwise be dropped);
* a header cell may be quoted (``"t [s]"``, as spreadsheets write it);
* separators: comma, or semicolon or tab if the header uses one; a UTF-8 byte-order mark,
  blank lines and comment lines starting with ``#`` are skipped;
* every row has as many values as the header; values are finite numbers.

Every problem is an :class:`~semiactive.core.errors.InputError` with one line that starts with the
file's name (and ``line N`` where it applies).
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from semiactive.core.errors import InputError

__all__ = ["UNITS", "CsvTable", "Column", "read_csv_table"]

UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3},
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "\u00b5m": 1e-6, "\u03bcm": 1e-6},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3, "cm/s": 1e-2},
    "acceleration": {"m/s^2": 1.0, "m/s2": 1.0, "mm/s^2": 1e-3, "g": 9.80665},
    "force": {"N": 1.0, "kN": 1e3},
    "voltage": {"V": 1.0, "mV": 1e-3},
    "current": {"A": 1.0, "mA": 1e-3},
}
"""Accepted units per quantity (exactly as written) and their factor to SI: the one table of
unit conversions of the input files."""

_HEADER_RE = re.compile(
    r"^\s*([A-Za-z_][A-Za-z0-9_']*)\s*(?:\[\s*([^\]]*?)\s*\]|\(\s*([^)]*?)\s*\))?\s*$"
)


@dataclass(frozen=True)
class Column:
    """A column a reader wants.

    Attributes
    ----------
    name : str
        Its canonical name (the key of :attr:`CsvTable.columns`).
    quantity : str
        A key of :data:`UNITS`.
    aliases : tuple of str
        Other names accepted in a header (any case).
    required : bool
    """

    name: str
    quantity: str
    aliases: tuple[str, ...] = ()
    required: bool = True

    def label(self) -> str:
        return f"{self.name} [{next(iter(UNITS[self.quantity]))}]"


@dataclass(frozen=True)
class CsvTable:
    """What :func:`read_csv_table` returns.

    Attributes
    ----------
    path : str
        The file, as the user named it.
    columns : dict[str, ndarray]
        The wanted columns found, by canonical name, in SI units.
    units : dict[str, str]
        The unit each column had in the file (``""``: none, taken as SI).
    lines : ndarray of int
        The file's line number (1-based) of every data row, for messages.
    header_line : int
        The line number of the header.
    """

    path: str
    columns: dict[str, np.ndarray]
    units: dict[str, str]
    lines: np.ndarray
    header_line: int = 1

    def where(self, row: int) -> str:
        """``"FILE line N"`` of data row ``row``."""
        return f"{self.path} line {int(self.lines[row])}"


def _read_lines(path) -> list[str]:
    from semiactive.io.files import read_text

    text = read_text(path)
    return text[1:].splitlines() if text.startswith("\ufeff") else text.splitlines()


def _delimiter(header: str) -> str:
    if "," in header:
        return ","
    for d in (";", "\t"):
        if d in header:
            return d
    return ","


def read_csv_table(path: str | Path, wanted: tuple[Column, ...], what: str = "file",
                   min_rows: int = 1, extra: str = "ignore") -> CsvTable:  # fmt: skip
    """Read the columns ``wanted`` of the CSV file ``path`` (see the module docstring).

    Parameters
    ----------
    path : str or Path
    wanted : tuple of Column
    what : str
        What the file is ("road file", "rig test"), for the messages.
    min_rows : int
        Fewest data rows accepted.
    extra : {"ignore", "error"}
        What other columns are.

    Returns
    -------
    CsvTable

    Raises
    ------
    InputError
        Missing or unreadable file; no header; a wanted column missing, given twice or with a
        unit not of its quantity; a row with the wrong number of values; a value that is not a
        finite number; fewer than ``min_rows`` rows.
    """
    src = str(path)
    lines = _read_lines(path)
    body = [(i, ln) for i, ln in enumerate(lines, 1)
            if ln.strip() and not ln.lstrip().startswith("#")]  # fmt: skip
    need = ", ".join(c.label() for c in wanted if c.required)
    if not body:
        raise InputError(f"{src}: empty {what} (expected a header such as {need!r})")
    head_no, header = body[0]
    delim = _delimiter(header)
    names = [h.strip().strip('"').strip() for h in header.split(delim)]
    lookup = {}
    for c in wanted:
        for alias in (c.name, *c.aliases):
            lookup[alias.lower()] = c
    found: dict[str, tuple[int, str]] = {}
    for k, item in enumerate(names):
        m = _HEADER_RE.match(item)
        col = lookup.get(m.group(1).lower()) if m else None
        if m is None or col is None:
            if extra == "error":
                known = ", ".join(c.name for c in wanted)
                raise InputError(f"{src} line {head_no}: unknown column {item!r} (a {what} "
                                 f"has the columns {known})")  # fmt: skip
            continue  # not a column this reader wants (checked below if it was needed)
        if col.name in found:
            raise InputError(f"{src} line {head_no}: column {col.name!r} is given twice")
        unit = (m.group(2) or m.group(3) or "").strip()
        if unit and unit not in UNITS[col.quantity]:
            allowed = ", ".join(UNITS[col.quantity])
            raise InputError(f"{src} line {head_no}: column {item!r} is a {col.quantity}; "
                             f"{unit!r} is not a unit of it (use {allowed})")  # fmt: skip
        found[col.name] = (k, unit)
    missing = [c.label() for c in wanted if c.required and c.name not in found]
    if missing:
        raise InputError(f"{src} line {head_no}: no column {', '.join(missing)} in the header "
                         f"{header.strip()[:80]!r} (a {what} needs {need})")  # fmt: skip
    rows = body[1:]
    if len(rows) < min_rows:
        raise InputError(f"{src}: needs at least {min_rows} data rows, got {len(rows)}")
    ncol = len(names)
    line_no = np.array([i for i, _ in rows], dtype=np.int64)
    for i, ln in rows:  # the same number of values in every row
        if ln.count(delim) != ncol - 1:
            got = ln.count(delim) + 1
            raise InputError(f"{src} line {i}: expected {ncol} values like the header, got {got}")
    use = [k for k, _ in found.values()]
    texts = [ln for _, ln in rows]
    try:  # fast path (C parser); the loop below names the first bad value
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = np.loadtxt(texts, delimiter=delim, usecols=use, ndmin=2, comments=None)
    except ValueError:
        data = None
    if data is None or not np.all(np.isfinite(data)):
        for i, ln in rows:
            parts = ln.split(delim)
            for name, (k, _) in found.items():
                text = parts[k].strip()
                try:
                    x = float(text) if "_" not in text else float("nan")  # no 1_000
                except ValueError:
                    x = float("nan")
                if not np.isfinite(x):
                    raise InputError(f"{src} line {i}: {name} is not a finite number: {text!r}")
        raise InputError(f"{src}: cannot read its numbers (lines {head_no + 1}-{rows[-1][0]})")
    columns, units = {}, {}
    for j, (name, (_, unit)) in enumerate(found.items()):
        quantity = next(c.quantity for c in wanted if c.name == name)
        scale = UNITS[quantity][unit] if unit else 1.0
        columns[name] = data[:, j] * scale if scale != 1.0 else data[:, j].copy()
        units[name] = unit
    return CsvTable(src, columns, units, line_no, head_no)
