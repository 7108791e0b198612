"""What a run records: :class:`SimulationResult` (its signals, indices and writers) and the
indices J1-J6 of every window from the compiled loop's segment sums."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from semiactive.analysis.metrics import INDEX_NAMES
from semiactive.control.controllers import Controller
from semiactive.core.errors import InputError
from semiactive.io.files import strict_json, write_json_atomic
from semiactive.models.dampers import DamperModel
from semiactive.models.vehicles import Vehicle
from semiactive.sim.loop import ACC, TRAPEZOID

__all__ = ["SimulationResult", "segments", "window_indices"]

_FMAX = ACC.offset("force_ratio_max")
_N_SUMMED = _FMAX


@dataclass
class SimulationResult:
    """What one simulation recorded (SI units; :attr:`units` gives each signal's unit).

    Signals are attributes too: ``res.x2`` is ``res.signals["x2"]``.

    Attributes
    ----------
    t : ndarray
        Recorded times [s] (every ``record_dt``).
    signals : dict[str, ndarray]
        Recorded signals by name: the road inputs, coordinates, their velocities
        (``_dot``), body accelerations (``_ddot``), damper states, forces ``f`` [N], commanded
        voltages ``v`` [V] (and the coils' effective voltages ``v_eff`` when a coil lag is on).
    units : dict[str, str]
    indices : dict[str, dict[str, float]]
        J1-J6 of every window (accumulated from every step), by window name.
    windows : dict[str, tuple[float, float]]
    record : dict[str, ndarray]
        The controller's recorded internal signals, by name.
    vehicle, dampers, controller, roads
        The parts of the run.
    dt, record_dt : float
        Engine step and recording interval [s].
    control_dt, delay : float
        The controller's period and the delay of its command at the damper [s] (``dt`` and 0
        unless asked for).
    notes : list of str
        One-line remarks on the run (e.g. that the record was thinned).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    indices: dict[str, dict[str, float]]
    windows: dict[str, tuple[float, float]]
    record: dict[str, np.ndarray] = field(default_factory=dict)
    vehicle: Vehicle | None = None
    dampers: tuple = ()
    controller: Controller | None = None
    roads: tuple = ()
    dt: float = 0.0
    record_dt: float = 0.0
    control_dt: float = 0.0
    delay: float = 0.0
    notes: list[str] = field(default_factory=list)

    def __getattr__(self, name: str):
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(f"{type(self).__name__} has no signal or attribute {name!r}")

    @property
    def damper(self) -> DamperModel:
        """The damper of a single-damper vehicle."""
        if len(self.dampers) != 1:
            raise AttributeError("this vehicle has several dampers: use .dampers")
        return self.dampers[0]

    @property
    def road(self):
        """The road (of the first track)."""
        return self.roads[0]

    @property
    def voltages(self) -> np.ndarray:
        """The commanded voltages [V], shape (samples, dampers) (the signals ``v`` or
        ``v_<damper>``, in the order of the vehicle's dampers)."""
        car = self.vehicle
        if car is None:
            raise AttributeError("this result has no vehicle: its voltages are not named")
        return np.stack([self.signals[car.damper_signal("v", j)]
                         for j in range(car.n_dampers)], axis=1)  # fmt: skip

    def damper_motions(self) -> list:
        """The :class:`~semiactive.models.envelope.Motion` of each damper over the recorded
        samples (its stroke ``H[:, j]^T q``, rod velocity and voltage at the coil), in the
        order of the vehicle's dampers. A thinned record (``record_dt > dt``) sees the peaks
        of its samples only."""
        from semiactive.models.envelope import motion_of

        car = self.vehicle
        if car is None:
            raise AttributeError("this result has no vehicle: its dampers are not named")
        H = car.matrices()[3]
        q = np.stack([self.signals[c] for c in car.coordinates], axis=1)
        q_dot = np.stack([self.signals[f"{c}_dot"] for c in car.coordinates], axis=1)
        coil = car.damper_signal("v_eff", 0) in self.signals
        return [motion_of(q @ H[:, j], q_dot @ H[:, j], self.t,
                          self.signals[car.damper_signal("v_eff" if coil else "v", j)])
                for j in range(car.n_dampers)]  # fmt: skip

    def all_signals(self) -> dict[str, np.ndarray]:
        """``t``, the recorded signals and the controller's records, by name."""
        return {"t": self.t, **self.signals, **self.record}

    def metrics(self, t0: float = -np.inf, t1: float = np.inf) -> dict[str, float]:
        """J1-J6 (30)-(33) over ``t0 <= t <= t1``.

        The window of the whole run and those passed to :func:`simulate` were accumulated
        from every step; any other window is computed from the recorded series, which must
        then hold every step (:func:`semiactive.analysis.metrics.indices`).
        """
        for name, (a, b) in self.windows.items():
            if (a, b) == (t0, t1) or (name == "all" and (t0, t1) == (-np.inf, np.inf)):
                return dict(self.indices[name])
        if not math.isclose(self.record_dt, self.dt):
            raise InputError(
                f"window [{t0}, {t1}] s was not accumulated and the record is thinned to "
                f"{self.record_dt:g} s: pass it to simulate(windows=...)"
            )
        from semiactive.analysis.metrics import indices

        return indices(self, t0, t1)

    def column_units(self) -> dict[str, str]:
        """The unit of every column of the time series (``t``, the signals, the controller's
        records; ``""`` for a dimensionless one)."""
        return {n: self.units.get(n, "") for n in self.all_signals()} | {"t": "s"}

    def to_npz(self, path: str | Path) -> None:
        """Save all series (plus controller records) to a compressed ``.npz`` file; the entry
        ``units`` holds a JSON object of every series' unit."""
        units = json.dumps(self.column_units())
        # typed Any: numpy's stub lets a ``**`` mapping fill its ``allow_pickle: bool`` too
        series: dict[str, Any] = self.all_signals()
        with open(path, "wb") as fh:  # a file object: NumPy adds no ".npz" to the name
            np.savez_compressed(fh, **series, units=np.array(units))

    def to_parquet(self, path: str | Path) -> None:
        """Save all series to Parquet (needs pyarrow: ``pip install 'semiactive[parquet]'``):
        one float64 column per series, its unit in the column's metadata (``unit``) and the
        run's :meth:`config` as JSON in the file's metadata (``semiactive.config``)."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise InputError(
                "Parquet output needs pyarrow: pip install 'semiactive[parquet]'"
            ) from None
        units = self.column_units()
        cols = self.all_signals()
        schema = pa.schema(
            [pa.field(n, pa.float64(), metadata={"unit": units[n]}) for n in cols],
            metadata={"semiactive.config": strict_json(self.config())},
        )
        table = pa.Table.from_arrays([pa.array(np.asarray(v)) for v in cols.values()],
                                     schema=schema)  # fmt: skip
        pq.write_table(table, path, compression="zstd")

    def csv_header(self) -> str:
        """``name[unit]`` of every column of :meth:`to_csv` (``name`` alone if
        dimensionless)."""
        units = self.column_units()
        return ",".join(f"{n}[{units[n]}]" if units[n] else n for n in self.all_signals())

    def to_csv(self, path: str | Path, rows_per_block: int = 20_000) -> None:
        """Save all series to CSV (header: each column's name with its unit, e.g. ``x2[m]``;
        values with 10 significant digits), written a block of rows at a time so a long
        record needs little extra memory."""
        sig = list(self.all_signals().values())
        row = ",".join(["%.10g"] * len(sig)) + "\n"
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(self.csv_header() + "\n")
            for i in range(0, self.t.size, rows_per_block):
                block = np.column_stack([s[i : i + rows_per_block] for s in sig])
                fh.write((row * block.shape[0]) % tuple(block.ravel().tolist()))

    def config(self) -> dict:
        """Everything needed to repeat the run (vehicle, dampers, controller, roads, dt)."""
        from semiactive.core.version import __version__

        if self.vehicle is None:
            raise InputError("this result has no vehicle: its configuration cannot be written")
        pairs = zip(self.vehicle.damper_names, self.dampers, strict=True)
        dampers = [{"at": at, "model": d.kernel.name, **d.to_dict(), "v_max": d.v_max}
                   for at, d in pairs]  # fmt: skip
        return {
            "vehicle": {"vehicle": self.vehicle.name, **self.vehicle.to_dict()},
            "dampers": dampers,
            "controller": self.controller.to_config() if self.controller else None,
            "road": [r.to_config() if hasattr(r, "to_config") else None for r in self.roads],
            "dt": self.dt,
            "record_dt": self.record_dt,
            "control_dt": self.control_dt,
            "delay": self.delay,
            "duration": float(self.windows["all"][1]),
            "version": __version__,
        }

    def to_json_config(self, path: str | Path) -> None:
        """Write :meth:`config` as strict JSON, atomically."""
        write_json_atomic(path, self.config())


def segments(win: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment boundaries (steps where the set of open windows changes) and the windows' end
    steps, for the compiled loop's index accumulation."""
    bounds = np.unique(np.concatenate([win[:, 0], win[:, 1] + 1]))
    specials = np.unique(win.ravel())
    return bounds.astype(np.int64), specials.astype(np.int64)


def window_indices(win, bounds, seg, specials, spec, h: float) -> list[dict[str, float]]:
    """J1-J6 of every window from the loop's segment sums: L2 norms by the trapezoidal rule
    (``h`` times the sum minus half of the two end values), RMS values over the samples, J5
    the largest ``|f_j| / w_j``."""
    out = []
    for k0, k1 in win:
        inside = (bounds >= k0) & (bounds <= k1)
        sums = seg[inside, :_N_SUMMED].sum(axis=0)
        ends = spec[np.searchsorted(specials, k0)] + spec[np.searchsorted(specials, k1)]
        d2, b2, s2, w2 = (h * (sums[:TRAPEZOID] - 0.5 * ends)).tolist()
        a2, v2, count = sums[TRAPEZOID:_N_SUMMED].tolist()
        nd = math.sqrt(d2)

        def ratio(y2, nd=nd):
            return math.sqrt(y2) / nd if nd > 0 else math.nan

        values = (ratio(b2), ratio(s2), ratio(w2), math.sqrt(a2 / count),
                  float(seg[inside, _FMAX].max()), math.sqrt(v2 / count))  # fmt: skip
        out.append(dict(zip(INDEX_NAMES, values, strict=True)))
    return out
