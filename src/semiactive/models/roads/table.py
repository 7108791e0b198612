"""Roads from tables: a measured or designed profile ``d(t)``, read from a CSV file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from semiactive.core.errors import InputError
from semiactive.models.roads.base import Road, road_times

NEGATIVE_TIMES = "a run starts at t = 0 s: shift the times so that the file starts at 0 s or later"
"""Why a road table with negative times is refused (they would never be driven)."""


@dataclass(frozen=True, eq=False)
class CsvRoad(Road):
    """A tabulated road ``d(t)``, usually read from a CSV file by :meth:`from_file`.

    The file has the columns ``t`` (time) and ``d`` (road displacement), with or without units
    (:meth:`from_file`), and at least two rows of finite numbers with strictly increasing
    ``t``, none negative (a run starts at 0 s). :meth:`profile` interpolates linearly and holds
    the first/last value outside the file's time span.

    Parameters
    ----------
    t : array_like
        Times [s], 1-D, finite, strictly increasing, at least 2 values.
    d : array_like
        Road displacement [m] at ``t``, finite, same length.
    source : str
        Where the data came from (the file path); names the road and its error messages.

    Examples
    --------
    >>> road = CsvRoad([0.0, 1.0], [0.0, 0.01], source="ramp.csv")
    >>> road.name, road.profile([0.5, 2.0]).tolist()
    ('ramp.csv', [0.005, 0.01])
    """

    t: np.ndarray
    d: np.ndarray
    source: str = "<array>"

    def __post_init__(self) -> None:
        src = str(self.source)
        try:
            t = np.array(self.t, dtype=float)
            d = np.array(self.d, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{src}: t and d must be arrays of numbers") from None
        if t.ndim != 1 or d.shape != t.shape:
            raise InputError(
                f"{src}: t and d must be 1-D of equal length, got {t.shape}, {d.shape}"
            )
        if t.size < 2:
            raise InputError(f"{src}: needs at least 2 data rows, got {t.size}")
        for label, arr in (("t", t), ("d", d)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise InputError(f"{src}: {label}[{bad[0]}] is not finite: {arr[bad[0]]!r}")
        steps = np.flatnonzero(np.diff(t) <= 0.0)
        if steps.size:
            i = steps[0] + 1
            raise InputError(f"{src}: time does not increase ({t[i]!r} after {t[i - 1]!r})")
        if t[0] < 0.0:
            raise InputError(f"{src}: t[0] = {t[0]!r} s is negative; {NEGATIVE_TIMES}")
        t.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "source", src)

    @classmethod
    def from_file(cls, path: str | Path) -> CsvRoad:
        """Read a road file: columns ``t`` (time) and ``d`` (road displacement), with or
        without units (``t[s],d[mm]``: converted to SI; no unit: SI), other columns ignored
        (the tool's own ``timeseries.csv`` is a road file). The format is that of
        :mod:`semiactive.io.csvtable`, the reader of every CSV file the tool takes.

        Parameters
        ----------
        path : str or Path
            The CSV file.

        Raises
        ------
        InputError
            Missing or unreadable file, no ``t`` or ``d`` column, a unit that is not a time
            or a length, a row with the wrong number of values, a value that is not a finite
            number, time not strictly increasing or negative, fewer than 2 data rows. The
            message is one line and starts with the file name (and ``line N`` where it
            applies).
        """
        from semiactive.io.csvtable import Column, read_csv_table

        table = read_csv_table(path, (Column("t", "time", ("time",)),
                                      Column("d", "length", ("zr", "road"))),
                               what="road file", min_rows=2)  # fmt: skip
        t, d = table.columns["t"], table.columns["d"]
        steps = np.flatnonzero(np.diff(t) <= 0.0)
        if steps.size:
            i = steps[0] + 1
            raise InputError(f"{table.where(i)}: time does not increase ({t[i]:g} s after "
                             f"{t[i - 1]:g} s)")  # fmt: skip
        if t[0] < 0.0:
            n = int(np.count_nonzero(t < 0.0))
            raise InputError(f"{table.where(0)}: {n} row(s) at negative times (from t = "
                             f"{t[0]:g} s); {NEGATIVE_TIMES}")  # fmt: skip
        return cls(t, d, source=str(path))

    @property
    def name(self) -> str:  # type: ignore[override]
        """The file name (without directories)."""
        return Path(self.source).name

    @property
    def t_end(self) -> float:
        """Last time of the table [s]."""
        return float(self.t[-1])

    def profile(self, t: ArrayLike) -> np.ndarray:
        """Linear interpolation of the table [m]; first/last value held outside its span."""
        t = road_times(t)
        return np.interp(t, self.t, self.d)

    def to_config(self) -> dict[str, Any]:
        """``{"road": "file", "path": source}`` (rebuilt by reading the file again)."""
        return {"road": "file", "path": self.source}


def check_road_covers(road: Road, duration: float, name: str = "--duration") -> None:
    """:class:`InputError` if a run of ``duration`` [s] would go past the end of a road file
    (:class:`CsvRoad`), whose last value would then be held without a word."""
    if isinstance(road, CsvRoad) and duration > road.t_end + 1e-12:
        raise InputError(f"{name} {duration:g} s exceeds the road file {road.name}, which ends "
                         f"at {road.t_end} s")  # fmt: skip
