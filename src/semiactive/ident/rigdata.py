"""Damper test-rig data: loaders for the UTFSM format and a general CSV.

A test is a :class:`RigTest`: time [s], rod displacement [m] and velocity [m/s], measured force
[N] and the command voltage [V] (from the coil current through the coil resistance,
``v = R i``, default ``R = 5 ohm``: the RD-1005-3's coil, so 1 A is 5 V).

Formats
-------
UTFSM (``*.txt``)
    Whitespace-separated columns ``t [s], x [mm], x' [mm/s], F [N]``, no header. The coil
    current is in the file name, ``<amplitude>mm<freq>Hz<current>A.txt`` with ``x`` for the
    decimal point (``25mm0x5Hz0x75A.txt`` = 0.75 A), or given explicitly.
CSV (``*.csv``)
    A header naming the columns, with units in brackets, e.g. ``t[s],x[mm],F[N],i[A]``
    (:mod:`semiactive.io.csvtable`: the tool's one CSV reader; a column without a unit is SI).
    Columns: ``t`` (s, ms), ``x`` (m, mm, cm), optional ``x_dot`` (m/s, mm/s), ``F`` (N, kN)
    and optionally ``v`` (V) or ``i`` (A, mA); a constant voltage or current may be given
    instead.
    Without ``x_dot``, the velocity is the Savitzky-Golay derivative of ``x`` (cubic, window
    of about 21 samples; :func:`differentiate`).
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from semiactive.core.errors import InputError, check_nonnegative, check_positive
from semiactive.io.csvtable import Column, read_csv_table
from semiactive.models.dampers import DEFAULT_RESISTANCE

__all__ = [
    "RigTest",
    "load_test",
    "load_utfsm",
    "parse_utfsm",
    "load_csv",
    "current_from_name",
    "differentiate",
    "rig_experiment",
]


@dataclass(frozen=True, eq=False)
class RigTest:
    """One damper test (SI units).

    Attributes
    ----------
    name : str
        Short name (the file name).
    t : ndarray
        Time [s], uniformly sampled.
    x, x_dot : ndarray
        Rod displacement [m] and velocity [m/s].
    force : ndarray
        Measured force [N].
    voltage : ndarray
        Command voltage [V] at each sample.
    current : float or None
        Constant coil current [A] of the test, if it had one.
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    x_dot: np.ndarray
    force: np.ndarray
    voltage: np.ndarray
    current: float | None = None

    @property
    def dt(self) -> float:
        """Sample time [s]."""
        return float(self.t[1] - self.t[0])


_CURRENT_RE = re.compile(r"Hz(\d+(?:x\d+)?)A", re.IGNORECASE)


def current_from_name(path: str | Path) -> float | None:
    """Coil current [A] from a UTFSM file name (``...Hz0x75A.txt`` -> 0.75), or None."""
    m = _CURRENT_RE.search(Path(path).name)
    return float(m.group(1).replace("x", ".").replace("X", ".")) if m else None


def _read_lines(path: Path) -> list[str]:
    from semiactive.io.files import read_text

    return read_text(path).splitlines()


def _parse_rows(path: Path, lines, start: int, ncol: int, delimiter=None) -> np.ndarray:
    """Parse numeric rows (blank lines skipped), naming the file and line of any bad one."""
    try:  # fast path; the loop below finds and names the first bad line
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": reported below
            data = np.loadtxt(lines[start:], delimiter=delimiter, ndmin=2)
        if data.shape[0] >= 3 and data.shape[1] == ncol and np.all(np.isfinite(data)):
            return data
    except ValueError:
        pass
    rows = []
    for i, line in enumerate(lines[start:], start + 1):
        parts = line.replace(",", " ").split()
        if not parts:
            continue
        if len(parts) != ncol:
            raise InputError(f"{path} line {i}: expected {ncol} columns, got {len(parts)}")
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            raise InputError(f"{path} line {i}: not a number in {line.strip()[:60]!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"{path} line {i}: value is not finite in {line.strip()[:60]!r}")
        rows.append(vals)
    if len(rows) < 3:
        what = "no data rows" if not rows else f"only {len(rows)} data row(s)"
        raise InputError(f"{path}: {what} (need at least 3)")
    return np.array(rows)


def _check_time(path: Path, t: np.ndarray) -> None:
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0))
        raise InputError(f"{path}: time does not increase at data row {k + 2} ({t[k + 1]!r})")
    if np.max(np.abs(dt - dt.mean())) > 1e-3 * dt.mean():
        raise InputError(
            f"{path}: time is not uniformly sampled (steps {dt.min():g}-{dt.max():g} s)"
        )


def _voltage(path, current, voltage, resistance, n):
    resistance = check_positive("resistance", resistance)
    if voltage is not None and current is not None:
        raise InputError(f"{path}: give a current or a voltage, not both")
    if voltage is not None:
        return np.full(n, float(voltage)), None
    if current is None:
        raise InputError(
            f"{path}: no coil current in the file name (e.g. '...Hz0x5A.txt'); give --current"
        )
    if current < 0:
        raise InputError(f"{path}: current must be >= 0 A, got {current}")
    return np.full(n, resistance * float(current)), float(current)


def load_utfsm(
    path: str | Path, current: float | None = None, resistance: float = DEFAULT_RESISTANCE
) -> RigTest:
    """Read a UTFSM test file (``t [s], x [mm], x' [mm/s], F [N]``, whitespace separated).

    Parameters
    ----------
    path : str or Path
    current : float, optional
        Coil current [A]; default: from the file name.
    resistance : float
        Coil resistance [ohm] for ``v = R i``.
    """
    path = Path(path)
    return parse_utfsm(_read_lines(path), path, current, resistance)


def parse_utfsm(lines: list[str], path: str | Path, current: float | None = None,
                resistance: float = DEFAULT_RESISTANCE) -> RigTest:  # fmt: skip
    """A UTFSM test from the lines of its file (``path`` names it and gives the current).

    Parameters
    ----------
    lines : list of str
    path : str or Path
        The file's name (for messages, the test's name and the current in the name).
    current : float, optional
    resistance : float
    """
    path = Path(path)
    data = _parse_rows(path, lines, 0, 4)
    t = data[:, 0]
    _check_time(path, t)
    current = current_from_name(path) if current is None else current
    v, i = _voltage(path, current, None, resistance, t.size)
    return RigTest(path.name, t, data[:, 1] * 1e-3, data[:, 2] * 1e-3, data[:, 3], v, i)


RIG_COLUMNS = (
    Column("t", "time", ("time",)),
    Column("x", "length", ("displacement",)),
    Column("x_dot", "velocity", ("xd", "xdot", "x'", "v_x", "velocity"), required=False),
    Column("f", "force", ("force",)),
    Column("v", "voltage", ("voltage",), required=False),
    Column("i", "current", ("current",), required=False),
)
"""The columns of a rig test CSV (read by :func:`semiactive.io.csvtable.read_csv_table`)."""


def load_csv(
    path: str | Path,
    current: float | None = None,
    voltage: float | None = None,
    resistance: float = DEFAULT_RESISTANCE,
) -> RigTest:
    """Read a CSV test with a header of named columns, e.g. ``t[s],x[mm],F[N],i[A]``.

    The format is that of :mod:`semiactive.io.csvtable` (units converted to SI, a column without a
    unit taken as SI, other columns ignored). A constant ``current`` [A] or ``voltage`` [V] is
    used when the file has no ``i``/``v`` column. See the module docstring for the columns.
    """
    table = read_csv_table(path, RIG_COLUMNS, what="rig test", min_rows=3, extra="error")
    col = table.columns
    path = Path(path)
    if "v" in col and "i" in col:
        raise InputError(f"{path} line {table.header_line}: give a v or an i column, not both")
    t = col["t"]
    _check_time(path, t)
    resistance = check_positive("resistance", resistance)
    if "v" in col or "i" in col:
        if current is not None or voltage is not None:
            raise InputError(f"{path}: has a v/i column; do not also give a constant")
        v = col["v"] if "v" in col else resistance * col["i"]
        i = None
        if np.any(v < 0):
            raise InputError(f"{path}: negative voltage/current in the data")
    else:
        v, i = _voltage(path, current, voltage, resistance, t.size)
    xd = col["x_dot"] if "x_dot" in col else differentiate(col["x"], float(t[1] - t[0]))
    return RigTest(path.name, t, col["x"], xd, col["f"], v, i)


def load_test(
    path: str | Path, current: float | None = None, resistance: float = DEFAULT_RESISTANCE
) -> RigTest:
    """Read a test by its extension: ``.csv`` -> :func:`load_csv`, else :func:`load_utfsm`."""
    if Path(path).suffix.lower() == ".csv":
        return load_csv(path, current=current, resistance=resistance)
    return load_utfsm(path, current=current, resistance=resistance)


def differentiate(x: np.ndarray, dt: float, window: int = 21) -> np.ndarray:
    """Velocity from sampled displacement: Savitzky-Golay derivative (cubic fit).

    A cubic is least-squares fitted over a sliding window of ``window`` samples (odd; reduced
    for short records) and differentiated at its centre; the ends use the fit of the first and
    last window. Exact for cubic signals, and it attenuates noise far less than a central
    difference amplifies it.
    """
    from scipy.signal import savgol_filter

    n = x.size
    w = min(window, n if n % 2 else n - 1)
    if w < 5:
        return np.gradient(x, dt)
    return savgol_filter(x, w, 3, deriv=1, delta=dt, mode="interp")


def rig_experiment(
    *,
    seed: int = 0,
    duration: float = 30.0,
    dt: float = 1e-3,
    noise: float = 0.0,
    damper=None,
    oversample: int = 10,
):
    """The paper's rig experiment (section 2.1, Fig 3), simulated.

    A random displacement (30 random-phase sines, 0.2-4 Hz, 5 mm RMS) plus a 20 mm, 0.5 s
    (1 - cos) bump at mid-run drives the damper while the voltage fluctuates (a new level,
    uniform in ``[0, v_max]``, every second). The force is computed ``oversample`` times finer
    than it is sampled (so an identification at ``dt`` does not share the generator's time
    grid) and Gaussian noise of standard deviation ``noise * RMS(F)`` is added.

    Parameters
    ----------
    seed : int
        Seed of the displacement, voltage and noise.
    duration, dt : float
        Length [s] and sample time [s] of the recorded test.
    noise : float
        Force noise as a fraction of the force's RMS (0.02 = 2 %).
    damper : ModifiedLuGre, optional
        The "true" damper; default :func:`~semiactive.models.dampers.default_damper`.

    Returns
    -------
    test : RigTest
    damper : ModifiedLuGre
        The true damper.
    """
    from semiactive.models.dampers import default_damper

    damper = default_damper() if damper is None else damper
    duration, dt = check_positive("duration", duration), check_positive("dt", dt)
    noise = check_nonnegative("noise", noise)
    rng = np.random.default_rng(seed)
    nf = int(round(duration / dt)) * oversample + 1
    tf = np.arange(nf) * (dt / oversample)
    freqs = rng.uniform(0.2, 4.0, 30)
    phases = rng.uniform(0, 2 * np.pi, 30)
    amps = 1.0 / freqs  # falling spectrum, like a road
    arg = 2 * np.pi * freqs[:, None] * tf[None, :] + phases[:, None]
    x = amps @ np.sin(arg)
    xd = (amps * 2 * np.pi * freqs) @ np.cos(arg)
    k = 0.005 / np.std(x)
    x, xd = k * x, k * xd
    tb, wb = duration / 2, 0.5
    in_bump = (tf > tb) & (tf <= tb + wb)
    x[in_bump] += 0.01 * (1 - np.cos(2 * np.pi * (tf[in_bump] - tb) / wb))
    xd[in_bump] += 0.01 * 2 * np.pi / wb * np.sin(2 * np.pi * (tf[in_bump] - tb) / wb)
    levels = rng.uniform(0.0, damper.v_max, int(np.ceil(duration)) + 1)
    v = levels[np.minimum((tf // 1.0).astype(int), levels.size - 1)]
    f, _ = damper.response(xd, v, dt / oversample)
    sl = slice(None, None, oversample)
    f = f[sl] + noise * np.sqrt(np.mean(f[sl] ** 2)) * rng.standard_normal(f[sl].size)
    t = np.arange(f.size) * dt
    return RigTest("rig-experiment", t, x[sl], xd[sl], f, v[sl]), damper
