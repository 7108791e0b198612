"""``semiactive simulate``: one controller on one road, written into one result folder."""

from __future__ import annotations

from typing import Any

import click

from semiactive.cli.common import (
    DAMPER_HELP,
    LEGACY,
    ROAD_HELP,
    bound_progress,
    echo,
    minutes,
    step_progress,
)
from semiactive.control.registry import BOUND, CONTROLLERS, check_damper_for
from semiactive.core.errors import InputError

FORMATS = ("csv", "npz", "parquet")
"""Time-series formats of ``simulate --format``."""
DEFAULT_VOLTAGE = 2.5
"""[V] of ``--controller constant`` without ``--voltage``."""
DEFAULT_DURATION = 10.0
"""[s] of a run on a road other than the paper's or a file, without ``--duration``."""


def parse_params(items: tuple[str, ...], vehicle_name: str = "quarter",
                 damper_file: str | None = None) -> tuple[Any, Any]:  # fmt: skip
    """``NAME=VALUE`` overrides of vehicle and damper parameters -> (vehicle, damper); the damper
    is ``damper_file``'s (else the default) with its overrides on top."""
    from semiactive.models.dampers import damper_for
    from semiactive.models.parameters import with_plant_parameters
    from semiactive.models.vehicles import make_vehicle

    car = make_vehicle(vehicle_name)
    damper = damper_for(damper_file, prefix="--damper")
    given: dict[str, str] = {}
    values: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(f"--param expects NAME=VALUE, got {item!r}")
        if name in given:
            raise InputError(f"--param {name} is given twice ({given[name].strip()} and "
                             f"{value.strip()}); give it once")  # fmt: skip
        given[name] = value
        try:
            values[name] = float(value)
        except ValueError:
            raise InputError(f"--param {name}: {value!r} is not a number") from None
    return with_plant_parameters(car, damper, values, "--param")


def check_format(fmt: str) -> None:
    """``--format parquet`` needs pyarrow (found now, not after the run)."""
    if fmt == "parquet":
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise InputError("--format parquet needs pyarrow: pip install 'semiactive[parquet]'")


def timeseries_writer(res: Any, fmt: str) -> tuple[str, Any]:
    """(file name, function writing the time series to a path) for ``--format``."""
    name = f"timeseries.{fmt}"
    return name, {"csv": res.to_csv, "npz": res.to_npz, "parquet": res.to_parquet}[fmt]


def check_options(controller: str, voltage: float | None, vehicle_name: str, tracks: str | None,
                  duration: float | None, dt: float, record_dt: float | None) -> float:  # fmt: skip
    """The options that need nothing else checked: the step ``dt`` [s], checked."""
    from semiactive.core.errors import check_nonnegative, check_positive
    from semiactive.sim.timegrid import check_whole_steps

    dt = check_positive("--dt", dt)
    if duration is not None:
        check_positive("--duration", duration)
        check_whole_steps("--duration", duration, dt)
    if record_dt is not None:
        check_positive("--record-dt", record_dt)
    if voltage is not None:
        check_nonnegative("--voltage", voltage)
        if controller in CONTROLLERS and controller != "constant":
            raise InputError(f"--voltage is the voltage of --controller constant; {controller} "
                             "sets its own")  # fmt: skip
    if tracks is not None and vehicle_name != "full":
        raise InputError(f"--tracks is for the full car (left and right tracks); the "
                         f"{vehicle_name} car has one track")  # fmt: skip
    return dt


def run_duration(road: Any, duration: float | None, dt: float) -> tuple[float, str]:
    """(duration [s], where it comes from): ``--duration``, else the paper road's length, a road
    file's span (down to a whole step, with a note), else :data:`DEFAULT_DURATION`."""
    from semiactive.models.roads import CsvRoad, PaperRoad
    from semiactive.sim.timegrid import whole_steps

    if duration is not None:
        return duration, "--duration"
    if isinstance(road, PaperRoad):
        return PaperRoad.PAPER_DURATION, "the paper road's length"
    if isinstance(road, CsvRoad):
        duration = whole_steps(road.t_end, dt)
        if duration != road.t_end:
            echo(f"note: the run ends at {duration:.10g} s, the last whole step of dt = {dt:g} s "
                 f"within {road.name} (which ends at {road.t_end:.10g} s)")  # fmt: skip
        return duration, f"the span of {road.name}"
    return DEFAULT_DURATION, "the default"


def build(controller: str, car: Any, damper: Any, dt: float, options: dict[str, Any],
          duration_from: str) -> Any:  # fmt: skip
    """The controller (the bound computed first, saying how long it takes, with progress)."""
    from semiactive.control.registry import ControllerSetup
    from semiactive.studies.frequency import build_controller

    bar = None
    if controller == BOUND:
        from semiactive.control.optimal import SECONDS_PER_ROAD_SECOND, bound_horizon

        road, duration = options["road"], options["duration"]
        guess = SECONDS_PER_ROAD_SECOND * bound_horizon(duration)
        echo(f"computing the bound optimal-preview on {road.name} for {duration:g} s "
             f"({duration_from}) by IPOPT: typically {minutes(guess)}, up to several times "
             "that on rough roads ...")  # fmt: skip
        options["progress"] = bar = bound_progress()
    try:
        return build_controller(ControllerSetup(controller, car, damper, dt, options))
    finally:
        if bar is not None:
            bar.close()


def write_result(out_dir: str, res: Any, config: dict[str, Any], fmt: str,
                 png: bytes | None) -> None:  # fmt: skip
    """The result folder (time series, metrics.json, config.json, the plot) and its summary."""
    from semiactive.analysis.metrics import undefined_reason, vehicle_indices
    from semiactive.io.files import ResultFolder

    metrics = dict(res.indices["all"])
    stages = {k: v for k, v in res.indices.items() if k != "all"}
    if stages:
        metrics["stages"] = stages
    comfort = None
    if res.t.size >= 2 and res.record_dt:  # ISO 2631-1 at the seat, in pitch and roll
        comfort = vehicle_indices(res)
        metrics["comfort"] = comfort
    name, write_series = timeseries_writer(res, fmt)
    with ResultFolder(out_dir, "simulate", legacy=LEGACY["simulate"]) as folder:
        with folder.file(name) as p:
            write_series(p)
        folder.write_json("metrics.json", metrics, undefined_reason)
        folder.write_json("config.json", config)
        if png is not None:
            folder.write_bytes("signals.png", png)
    j = "  ".join(f"{k}={v:.4g}" for k, v in metrics.items() if k.startswith("J"))
    if comfort is not None and res.vehicle.name != "quarter":
        axes = [a for a in ("seat", "pitch", "roll") if f"{a}_a_w" in comfort]
        per_axis = "  ".join(f"{a}={comfort[f'{a}_a_w']:.4g}" for a in axes)
        j += f"\nISO 2631-1 a_w [m/s^2]: {per_axis}  a_v={comfort['a_v']:.4g}"
    written = ", ".join(folder.files)
    click.echo(f"{j}\nwrote {folder.path}/: {written}, manifest.json")


@click.command()
@click.option("--controller", default="passive", show_default=True, metavar="NAME",
              help=f"{' | '.join(CONTROLLERS.names())}, or package.module:ClassName (a "
              "Controller subclass of yours).")  # fmt: skip
@click.option("--voltage", type=float, default=None,
              help=f"[V] of --controller constant, 0..v_max [default: "
              f"{DEFAULT_VOLTAGE:g}].")  # fmt: skip
@click.option("--vehicle", "vehicle_name", default="quarter", show_default=True,
              help="quarter | half | full.")  # fmt: skip
@click.option("--road", "road_spec", default="paper", show_default=True, help=ROAD_HELP)
@click.option("--tracks", default=None, type=click.Choice(["independent", "identical"]),
              help="Full car only: left and right tracks [default: independent].")  # fmt: skip
@click.option(
    "--duration",
    type=float,
    default=None,
    help="[s], a whole number of steps --dt; default 22 (paper), the file's span, else "
    f"{DEFAULT_DURATION:g}.",
)
@click.option("--dt", type=float, default=1e-4, show_default=True, help="Engine step [s].")
@click.option("--record-dt", type=float, default=None,
              help="Recording interval [s], a multiple of --dt [default: every step, thinned "
              "to 1e6 samples].")  # fmt: skip
@click.option("--control-dt", type=float, default=None,
              help="The controller's period [s], a whole multiple of --dt; it decides at "
              "t = 0, control-dt, ... and its command is held [default: --dt].")  # fmt: skip
@click.option("--delay", type=float, default=0.0, show_default=True,
              help="From a decision to its command at the damper [s], a whole multiple of "
              "--dt (0 V until the first arrives).")  # fmt: skip
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of random roads.")
@click.option(
    "--param",
    "params",
    multiple=True,
    metavar="NAME=VALUE",
    help="Override a vehicle (e.g. m1, m2, c, k1, k2) or damper parameter (SI; on top of "
    "--damper's file); repeatable.",
)
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="The " + DAMPER_HELP + " --param's damper values apply on top of "
              "it.")  # fmt: skip
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="csv", show_default=True,
              help="Time-series format (parquet needs pyarrow).")  # fmt: skip
@click.option("--plot/--no-plot", default=True, show_default=True, help="Write signals.png.")
@click.option("--out", "out_dir", default="semiactive-out", show_default=True, type=click.Path(),
              help="Result folder (replaced whole).")  # fmt: skip
def simulate(controller, voltage, vehicle_name, road_spec, tracks, duration, dt, record_dt,
             control_dt, delay, seed, params, damper_file, fmt, plot,
             out_dir) -> None:  # fmt: skip
    """Simulate one controller on one road; write the time series, J1-J6, the configuration,
    a plot and a manifest into one folder."""
    from semiactive.io.files import check_output_dir
    from semiactive.models.dampers import damper_record
    from semiactive.models.roads import check_road_covers, make_road
    from semiactive.sim.timegrid import control_steps, time_grid

    dt = check_options(controller, voltage, vehicle_name, tracks, duration, dt, record_dt)
    voltage_given = voltage is not None
    voltage = DEFAULT_VOLTAGE if voltage is None else voltage
    tracks = "independent" if tracks is None else tracks
    check_format(fmt)
    check_output_dir(out_dir, legacy=LEGACY["simulate"])
    CONTROLLERS.validate(controller)
    road = make_road(road_spec, seed=seed)
    duration, duration_from = run_duration(road, duration, dt)
    check_road_covers(road, duration)
    time_grid(duration, dt, record_dt)  # a bad grid is found before anything is compiled
    n_ctrl, _ = control_steps(dt, control_dt, delay, duration)
    car, damper = parse_params(params, vehicle_name, damper_file)
    check_damper_for(damper, (controller,), f"--damper {damper_file}" if damper_file else "damper")
    if voltage > damper.v_max:
        given = "--voltage" if voltage_given else "the default --voltage"
        raise InputError(f"{given} {voltage:g} V exceeds the damper's v_max = "
                         f"{damper.v_max:g} V")  # fmt: skip
    CONTROLLERS.check_vehicle(controller, car)  # (before the bound says how long it takes)
    options = {"voltage": voltage, "road": road, "duration": duration, "tracks": tracks}
    ctrl = build(controller, car, damper, n_ctrl * dt, options, duration_from)
    from semiactive.sim.engine import simulate as run

    loop = "" if n_ctrl == 1 and not delay else \
        f", deciding every {n_ctrl * dt:g} s with a {delay:g} s delay"  # fmt: skip
    echo(f"simulating {ctrl.name} on the {car.name} car, road {road.name}, for {duration} s "
         f"at dt = {dt} s{loop} ...")  # fmt: skip
    bar = step_progress(ctrl.name)
    try:
        res = run(road, ctrl, duration=duration, dt=dt, vehicle=car, damper=damper,
                  record_dt=record_dt, tracks=tracks, progress=bar, control_dt=control_dt,
                  delay=delay)  # fmt: skip
    finally:
        bar.close()
    for note in res.notes:
        echo(f"note: {note}")
    config = res.config()
    config["seed"] = seed
    if vehicle_name == "full":
        config["tracks"] = tracks
    if voltage_given and ":" in controller:  # a class of the user's: what it was given
        config["options"] = {"voltage": voltage}
    config["damper"] = damper_record(damper, damper_file)
    png = None
    if plot:  # everything is computed before anything is written
        from semiactive.analysis.metrics import DRIVER_SEAT
        from semiactive.io.plotting import signals_png

        png = signals_png(car, res.t, res.signals, f"{ctrl.name} on {road.name}, {car.name} car",
                          seat=(DRIVER_SEAT.x, DRIVER_SEAT.y))  # fmt: skip
    write_result(out_dir, res, config, fmt, png)
