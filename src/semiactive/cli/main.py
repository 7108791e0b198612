"""Command-line interface: a thin layer over the library.

Every command validates its input before it computes or writes anything; a bad value, file or
option ends with exit status 2 and one line ``semiactive: error: ...`` on stderr (no
traceback). A simulation that fails (diverges, a step beyond the stable range, a NaN command)
ends with exit status 3 and one line ``semiactive: simulation failed: ...``; ``simulate`` then
writes nothing. A result folder is written whole or not at all
(:class:`semiactive.io.files.ResultFolder`).

Startup is kept short: this module imports only click and the light modules; numba, SciPy,
matplotlib and python-control are imported by the command that needs them.
"""

from __future__ import annotations

import sys
from dataclasses import fields
from pathlib import Path

import click

from semiactive.control.registry import BOUND, CONTROLLERS, check_damper_for
from semiactive.core.errors import InputError, SimulationError

EXIT_BAD_INPUT = 2
EXIT_SIMULATION_FAILED = 3
EXIT_INTERRUPTED = 130
NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())
"""What click raises for a group called without a command (click >= 8.2; 8.1 exits)."""
FORMATS = ("csv", "npz", "parquet")
"""Time-series formats of ``simulate --format``."""
LEGACY = {
    "simulate": frozenset({"timeseries.csv", "metrics.json", "config.json", "signals.png"}),
    "paper": frozenset({"results.json", "table3.md", "report.html",
                        *(f"fig{i}.png" for i in range(3, 10))}),
    "benchmark": frozenset(),
    "mismatch": frozenset(),
}  # fmt: skip
"""What each command wrote before result folders had a manifest (such a folder is replaced)."""
ROAD_HELP = ("paper, paper-random, bump, sine, iso-A..iso-H, or FILE.csv (columns t and d, "
             "units optional: t[s],d[mm]).")  # fmt: skip
DAMPER_HELP = ("damper parameter file, any model (semiactive identify --out) [default: the "
               "package's LuGre damper, identified from the UTFSM tests]; the controllers "
               "built on the LuGre model (inverse (34), adaptive, the bound) need a lugre "
               "one.")  # fmt: skip


def _echo(msg: str) -> None:
    click.echo(msg, err=True)


def _tqdm_bar(stream, **kw):
    """A tqdm bar on the terminal ``stream``, sized to it (80 x 24 when it reports no size, as
    some pseudo-terminals do)."""
    import os

    from tqdm import tqdm

    try:
        size = os.get_terminal_size(stream.fileno())
    except (OSError, AttributeError, ValueError):
        size = os.terminal_size((0, 0))
    size = {"dynamic_ncols": True} if min(size) > 0 else {"ncols": 80, "nrows": 24}
    return tqdm(file=stream, **kw, **size)


class _Progress:
    """A progress bar on stderr (tqdm) for runs that take longer than about two seconds, and
    only when stderr is a terminal; ``__call__(done, total)`` is the engine's callback."""

    def __init__(self, label: str, stream=None, min_seconds: float = 2.0) -> None:
        import time

        self.label, self.stream, self.min_seconds = label, stream or sys.stderr, min_seconds
        self.start = time.perf_counter()
        self.bar = None

    def __call__(self, done: int, total: int) -> None:
        import time

        if self.bar is None:
            elapsed = time.perf_counter() - self.start
            isatty = getattr(self.stream, "isatty", lambda: False)()
            if not isatty or done >= total or elapsed / done * total < self.min_seconds:
                return
            self.bar = _tqdm_bar(self.stream, total=total, desc=self.label, unit="step",
                                 unit_scale=True, leave=False)  # fmt: skip
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _minutes(seconds: float) -> str:
    """``"40 s"``, ``"3 min"`` or ``"2.5 h"``: a duration for a person."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class _BoundProgress:
    """The bound's progress, ``__call__(seconds_done, duration)`` after each window: a tqdm bar
    (in seconds of road) on a terminal, else one line per window; both with the time left."""

    def __init__(self, stream=None) -> None:
        import time

        self.stream, self.t0, self.bar = stream or sys.stderr, time.perf_counter(), None

    def __call__(self, done: float, total: float) -> None:
        import time

        elapsed = time.perf_counter() - self.t0
        if getattr(self.stream, "isatty", lambda: False)():
            if self.bar is None:
                self.bar = _tqdm_bar(self.stream, total=round(total, 6), desc="bound",
                                     unit="s of road", leave=False)  # fmt: skip
            self.bar.update(round(done, 6) - self.bar.n)
            return
        left = elapsed / done * (total - done) if done > 0 else float("nan")
        eta = f", about {_minutes(left)} left" if done < total else ""
        _echo(f"bound: {done:g} of {total:g} s of road solved in {_minutes(elapsed)}{eta}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _names(option: str, value: str | None) -> tuple[str, ...] | None:
    """A comma-separated option as a tuple (None if not given; at least one name)."""
    if value is None:
        return None
    names = tuple(n.strip() for n in value.split(",") if n.strip())
    if not names:
        raise InputError(f"{option}: give at least one name")
    return names


def _parse_params(items: tuple[str, ...], vehicle_name: str = "quarter",
                  damper_file: str | None = None):  # fmt: skip
    """``NAME=VALUE`` overrides of vehicle and damper parameters -> (vehicle, damper); the damper
    is ``damper_file``'s (else the default) with its overrides on top."""
    from semiactive.models.dampers import damper_for, with_parameters
    from semiactive.models.vehicles import VEHICLES, make_vehicle

    if vehicle_name not in VEHICLES:
        raise InputError(f"unknown vehicle {vehicle_name!r} (choose {', '.join(VEHICLES)})")
    car_names = {f.name for f in fields(VEHICLES[vehicle_name])}
    damper = damper_for(damper_file, prefix="--damper")
    damper_names = {f.name for f in fields(damper)}
    car_kw, damper_kw = {}, {}
    given: dict[str, str] = {}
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
            x = float(value)
        except ValueError:
            raise InputError(f"--param {name}: {value!r} is not a number") from None
        if name in car_names:
            car_kw[name] = x
        elif name in damper_names:
            damper_kw[name] = x
        else:
            known = ", ".join(sorted(car_names) + sorted(damper_names))
            raise InputError(f"--param: unknown parameter {name!r} (known: {known})")
    car = make_vehicle(vehicle_name, **car_kw)
    if damper_kw:
        damper = with_parameters(damper, damper_kw, "--param")
    return car, damper


def _damper_option(damper_file: str | None) -> dict:
    """A study configuration's ``damper`` and ``damper_file`` from ``--damper FILE`` (nothing
    if not given: the configuration's default)."""
    if damper_file is None:
        return {}
    from semiactive.models.dampers import damper_for

    return {"damper": damper_for(damper_file, prefix="--damper"), "damper_file": damper_file}


def _version() -> str:
    from semiactive.core.version import __version__

    return __version__


def _show_version(ctx, _param, value) -> None:
    if value and not ctx.resilient_parsing:
        click.echo(f"semiactive {_version()}")
        ctx.exit()


class _Commands(click.Group):
    """The commands: Ctrl-C in one becomes click's ``Abort`` here, so that click's main
    passes it on to :func:`main` (one line) without its blank line first."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:
            raise click.exceptions.Abort() from None


@click.group(cls=_Commands, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("--version", is_flag=True, expose_value=False, is_eager=True,
              callback=_show_version, help="Show the version and exit.")  # fmt: skip
def cli() -> None:
    """Semi-active MR-damper vehicle suspensions: simulate, identify, control."""


@cli.command("controllers")
def list_controllers() -> None:
    """List the registered controllers (any other: --controller package.module:ClassName)."""
    for e in CONTROLLERS:
        cars = "any car" if e.vehicles is None else " / ".join(e.vehicles) + " car"
        click.echo(f"{e.name:20s} {cars:14s} {e.summary}")


def _check_format(fmt: str) -> None:
    if fmt == "parquet":
        import importlib.util

        if importlib.util.find_spec("pyarrow") is None:
            raise InputError("--format parquet needs pyarrow: pip install 'semiactive[parquet]'")


def _timeseries_writer(res, fmt: str):
    """(file name, function writing the time series to a path) for ``--format``."""
    name = f"timeseries.{fmt}"
    return name, {"csv": res.to_csv, "npz": res.to_npz, "parquet": res.to_parquet}[fmt]


@cli.command()
@click.option("--controller", default="passive", show_default=True, metavar="NAME",
              help=f"{' | '.join(CONTROLLERS.names())}, or package.module:ClassName (a "
              "Controller subclass of yours).")  # fmt: skip
@click.option("--voltage", type=float, default=None,
              help="[V] of --controller constant, 0..v_max [default: 2.5].")  # fmt: skip
@click.option("--vehicle", "vehicle_name", default="quarter", show_default=True,
              help="quarter | half | full.")  # fmt: skip
@click.option("--road", "road_spec", default="paper", show_default=True, help=ROAD_HELP)
@click.option("--tracks", default=None, type=click.Choice(["independent", "identical"]),
              help="Full car only: left and right tracks [default: independent].")  # fmt: skip
@click.option(
    "--duration",
    type=float,
    default=None,
    help="[s], a whole number of steps --dt; default 22 (paper), the file's span, else 10.",
)
@click.option("--dt", type=float, default=1e-4, show_default=True, help="Engine step [s].")
@click.option("--record-dt", type=float, default=None,
              help="Recording interval [s], a multiple of --dt [default: every step, thinned "
              "to 1e6 samples].")  # fmt: skip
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
def simulate(controller, voltage, vehicle_name, road_spec, tracks, duration, dt, record_dt, seed,
             params, damper_file, fmt, plot, out_dir) -> None:  # fmt: skip
    """Simulate one controller on one road; write the time series, J1-J6, the configuration,
    a plot and a manifest into one folder."""
    from semiactive.core.errors import check_nonnegative, check_positive
    from semiactive.io.files import check_output_dir
    from semiactive.models.roads import CsvRoad, PaperRoad, check_road_covers, make_road
    from semiactive.sim.timegrid import check_whole_steps, whole_steps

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
    voltage_given = voltage is not None
    voltage = 2.5 if voltage is None else voltage
    tracks = "independent" if tracks is None else tracks
    _check_format(fmt)
    check_output_dir(out_dir, legacy=LEGACY["simulate"])
    CONTROLLERS.validate(controller)
    road = make_road(road_spec, seed=seed)
    duration_from = "--duration"
    if duration is None:
        if isinstance(road, PaperRoad):
            duration, duration_from = PaperRoad.PAPER_DURATION, "the paper road's length"
        elif isinstance(road, CsvRoad):
            duration, duration_from = whole_steps(road.t_end, dt), f"the span of {road.name}"
            if duration != road.t_end:
                _echo(f"note: the run ends at {duration:.10g} s, the last whole step of dt = "
                      f"{dt:g} s within {road.name} (which ends at "
                      f"{road.t_end:.10g} s)")  # fmt: skip
        else:
            duration, duration_from = 10.0, "the default"
    check_road_covers(road, duration)
    from semiactive.sim.timegrid import time_grid

    time_grid(duration, dt, record_dt)  # a bad grid is found before anything is compiled
    car, damper = _parse_params(params, vehicle_name, damper_file)
    from semiactive.models.dampers import damper_record

    check_damper_for(damper, (controller,), f"--damper {damper_file}" if damper_file else "damper")
    if voltage > damper.v_max:
        given = "--voltage" if voltage_given else "the default --voltage"
        raise InputError(f"{given} {voltage:g} V exceeds the damper's v_max = "
                         f"{damper.v_max:g} V")  # fmt: skip
    CONTROLLERS.check_vehicle(controller, car)  # (before the bound says how long it takes)
    from semiactive.control.registry import ControllerSetup
    from semiactive.io.files import ResultFolder

    options = {"voltage": voltage, "road": road, "duration": duration}
    bound_bar = None
    if controller == BOUND:
        from semiactive.control.optimal import SECONDS_PER_ROAD_SECOND, bound_horizon

        guess = SECONDS_PER_ROAD_SECOND * bound_horizon(duration)
        _echo(f"computing the bound optimal-preview on {road.name} for {duration:g} s "
              f"({duration_from}) by IPOPT: typically {_minutes(guess)}, up to several times "
              "that on rough roads ...")  # fmt: skip
        options["progress"] = bound_bar = _BoundProgress()
    try:
        from semiactive.studies.frequency import build_controller

        ctrl = build_controller(ControllerSetup(controller, car, damper, dt, options))
    finally:
        if bound_bar is not None:
            bound_bar.close()
    from semiactive.sim.engine import simulate as run

    _echo(f"simulating {ctrl.name} on the {car.name} car, road {road.name}, for {duration} s "
          f"at dt = {dt} s ...")  # fmt: skip
    bar = _Progress(ctrl.name)
    try:
        res = run(road, ctrl, duration=duration, dt=dt, vehicle=car, damper=damper,
                  record_dt=record_dt, tracks=tracks, progress=bar)  # fmt: skip
    finally:
        bar.close()
    for note in res.notes:
        _echo(f"note: {note}")
    metrics = dict(res.indices["all"])
    stages = {k: v for k, v in res.indices.items() if k != "all"}
    if stages:
        metrics["stages"] = stages
    config = res.config()
    config["seed"] = seed
    if vehicle_name == "full":
        config["tracks"] = tracks
    if voltage_given and ":" in controller:  # a class of the user's: what it was given
        config["options"] = {"voltage": voltage}
    config["damper"] = damper_record(damper, damper_file)
    png = None
    if plot:  # everything is computed before anything is written
        from semiactive.io.plotting import signals_png

        png = signals_png(car, res.t, res.signals, f"{ctrl.name} on {road.name}, {car.name} car")
    from semiactive.analysis.metrics import undefined_reason

    name, write_series = _timeseries_writer(res, fmt)
    with ResultFolder(out_dir, "simulate", legacy=LEGACY["simulate"]) as folder:
        with folder.file(name) as p:
            write_series(p)
        folder.write_json("metrics.json", metrics, undefined_reason)
        folder.write_json("config.json", config)
        if png is not None:
            folder.write_bytes("signals.png", png)
    j = "  ".join(f"{k}={v:.4g}" for k, v in metrics.items() if k.startswith("J"))
    written = ", ".join(folder.files)
    click.echo(f"{j}\nwrote {folder.path}/: {written}, manifest.json")


@cli.command()
@click.option("--out", "out_dir", default="semiactive-paper", show_default=True, type=click.Path(),
              help="Result folder (replaced whole).")  # fmt: skip
@click.option("--config", "config_file", default=None, type=click.Path(),
              help="TOML file overriding the experiment's configuration.")  # fmt: skip
@click.option("--seed", type=int, default=None, help="Seed of the random roads [default: 0].")
@click.option("--dt", type=float, default=None, help="Engine step [s] [default: 1e-4].")
@click.option("--controllers", "names", default=None, metavar="A,B,...",
              help="Comma-separated controllers to run (registry names or "
              "package.module:ClassName) [default: passive, hinf, the adaptive ones].")  # fmt: skip
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="The true damper's parameter file, of the lugre model (the experiment is "
              "built on it) [default: the package's identified damper]; not with a --config "
              "that has a [damper] table.")  # fmt: skip
def paper(out_dir, config_file, seed, dt, names, damper_file) -> None:
    """Run the paper's experiment: adaptation on a random road (0-11 s), then bump, sine and
    C-grade tests, for passive, H-infinity and the adaptive controllers; Table 3, claims,
    Figs 3-9 and report.html."""
    import time

    from semiactive.core.errors import check_positive, check_seed
    from semiactive.io.files import ResultFolder, check_output_dir

    t_start = time.perf_counter()
    if dt is not None:
        check_positive("--dt", dt)
    if seed is not None:
        check_seed("--seed", seed)
    check_output_dir(out_dir, legacy=LEGACY["paper"])
    over = {k: v for k, v in (("seed", seed), ("dt", dt)) if v is not None}
    if names is not None:
        over["controllers"] = _names("--controllers", names)
        for name in over["controllers"]:
            CONTROLLERS.validate(name)
    over.update(_damper_option(damper_file))
    if config_file:  # readable and valid TOML, found before the experiment's modules load
        from semiactive.io.files import read_toml

        read_toml(config_file)
    from semiactive.studies.paper import PaperConfig, run_paper

    cfg = PaperConfig.from_toml(config_file, **over) if config_file else PaperConfig(**over)
    results = run_paper(cfg, progress=_echo)
    if not results.runs:  # nothing to report: say why, write nothing
        for name, reason in results.failures.items():
            _echo(f"semiactive: {name}: {reason}")
        return EXIT_SIMULATION_FAILED
    from semiactive.analysis.metrics import undefined_reason
    from semiactive.ident.identification import LuGreIdentifier
    from semiactive.ident.rigdata import rig_experiment
    from semiactive.studies.paper_report import (
        chattering,
        claims_text,
        paper_figures,
        paper_markdown,
        report_html,
        table3_markdown,
        targets_markdown,
    )

    _echo("Fig 3: simulating the rig experiment and identifying the damper ...")
    test, _ = rig_experiment(seed=cfg.seed, noise=0.02, damper=cfg.damper)
    ident = LuGreIdentifier().fit([test])
    _echo("rendering figures ...")
    figs = paper_figures(results, rig=(test, ident.predict(test)))
    tv = chattering(results.runs)
    md = paper_markdown(results, tv)
    doc = results.to_json()
    doc["chattering"] = tv
    doc["rig_identification"] = {
        "true": cfg.damper.to_dict(),
        "identified": ident.params_.to_dict(),
        "nrmse": ident.mean_nrmse_,
    }
    page = report_html(results, md, figs)
    table_doc = "# The paper's experiment: Table 3, claims, targets\n\n" + md
    with ResultFolder(out_dir, "paper", legacy=LEGACY["paper"]) as folder:
        folder.write_json("results.json", doc, undefined_reason)
        folder.write_text("table3.md", table_doc)
        folder.write_text("report.html", page)
        for name, png in figs.items():
            folder.write_bytes(name, png)
    click.echo(table3_markdown(results.table, results.half_step, cfg.dt))
    click.echo("The paper's claims ('holds' = the claim's direction is reproduced):")
    click.echo(claims_text(results.claims))
    if results.targets:
        click.echo("\nTargets of a chattering-free variant:")
        click.echo(targets_markdown(results.targets, results.heldout, cfg.seed))
    click.echo(f"\nwrote {folder.path}/: results.json, table3.md, report.html, " + ", ".join(figs)
               + f", manifest.json in {time.perf_counter() - t_start:.1f} s")  # fmt: skip
    for name, reason in results.failures.items():
        _echo(f"semiactive: simulation failed: {name}: {reason} (no claim uses this run)")
    if results.failures:
        return EXIT_SIMULATION_FAILED


@cli.command()
@click.option("--controllers", "names", default=None, metavar="A,B,...",
              help="Comma-separated controllers (registry names or package.module:ClassName) "
              "[default: passive, the standard laws, the paper's, optimal-preview].")  # fmt: skip
@click.option("--roads", default=None, metavar="A,B,...",
              help="Comma-separated roads: paper (its four stages), iso-A..iso-H (20 m/s), bump "
              "[default: paper,iso-B,iso-C,bump].")  # fmt: skip
@click.option(
    "--bound-roads",
    default=None,
    metavar="A,B,...",
    help="Roads the bound optimal-preview is computed on [default: iso-C,bump].",
)
@click.option("--seeds", type=int, default=3, show_default=True,
              help="Seeds 0..N-1 of the random roads (mean and std over them).")  # fmt: skip
@click.option("--duration", type=float, default=2.0, show_default=True,
              help="[s] of the ISO roads and the bump (the paper road runs 22 s).")  # fmt: skip
@click.option("--freqs", "n_freqs", type=int, default=16, show_default=True,
              help="Frequencies of the frequency responses over 0.5-25 Hz (0: none).")  # fmt: skip
@click.option("--dt", type=float, default=1e-4, show_default=True, help="Engine step [s].")
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="The " + DAMPER_HELP)  # fmt: skip
@click.option("--out", "out_dir", default="semiactive-benchmark", show_default=True,
              type=click.Path(), help="Result folder (replaced whole).")  # fmt: skip
def benchmark(names, roads, bound_roads, seeds, duration, n_freqs, dt, damper_file,
              out_dir) -> None:  # fmt: skip
    """Every controller on every road against the bound no semi-active damper can beat:
    ISO 2631-1 a_w and VDV, tyre load, suspension deflection, coil power (mean and std over
    seeds); the comfort / road-holding plane; frequency responses; benchmark.json, ranking.md,
    report.html."""
    import time

    from semiactive.io.files import ResultFolder, check_output_dir

    t_start = time.perf_counter()
    over = {}
    for key, option, value in (("controllers", "--controllers", names), ("roads", "--roads", roads),
                               ("bound_roads", "--bound-roads", bound_roads)):  # fmt: skip
        got = _names(option, value)
        if got is not None:
            over[key] = got
    check_output_dir(out_dir, legacy=LEGACY["benchmark"])
    over.update(_damper_option(damper_file))
    from semiactive.studies.benchmark import BenchmarkConfig, run_benchmark, undefined_reason

    cfg = BenchmarkConfig(seeds=seeds, duration=duration, dt=dt, n_freqs=n_freqs, **over)
    if BOUND in cfg.controllers and cfg.bound_roads:
        from semiactive.control.optimal import require_casadi

        require_casadi()
    results = run_benchmark(cfg, progress=_echo)
    from semiactive.studies.benchmark_report import (
        benchmark_figures,
        benchmark_html,
        ranking_markdown,
    )

    _echo("rendering figures ...")
    md = ranking_markdown(results)
    figs = benchmark_figures(results)
    page = benchmark_html(results, md, figs)
    with ResultFolder(out_dir, "benchmark", legacy=LEGACY["benchmark"]) as folder:
        folder.write_json("benchmark.json", results.to_json(), undefined_reason)
        folder.write_text("ranking.md", "# Benchmark: ranking by ISO 2631-1 a_w\n\n" + md + "\n")
        folder.write_text("report.html", page)
        for name, png in figs.items():
            folder.write_bytes(name, png)
    click.echo(md)
    took = time.perf_counter() - t_start
    click.echo(f"wrote {folder.path}/: benchmark.json, ranking.md, report.html, "
               + ", ".join(figs) + f", manifest.json in {took:.0f} s")  # fmt: skip
    failed = [f"{c} on {r} ({len(why)}x, e.g. {why[0]})" for c, by in results.failures.items()
              for r, why in by.items() if why]  # fmt: skip
    if failed:
        _echo("semiactive: simulation failed: " + "; ".join(failed) + " (see benchmark.json)")
        return EXIT_SIMULATION_FAILED


@cli.command()
@click.option(
    "--controllers",
    "names",
    default=None,
    metavar="A,B,...",
    help="Comma-separated controllers [default: the paper's and the benchmark's].",
)
@click.option(
    "--roads",
    default=None,
    metavar="A,B,...",
    help="paper (its test stages) and any road of simulate [default: paper,iso-C,bump].",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Road and noise seed.")
@click.option("--duration", type=float, default=4.0, show_default=True,
              help="[s] of the roads other than paper.")  # fmt: skip
@click.option(
    "--plant",
    "plant_file",
    default=None,
    type=click.Path(),
    help="Damper file of the plant [default: the shipped best model, Bouc-Wen].",
)
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="The controllers' model (they are built for it; the matched plant), a "
              + DAMPER_HELP)  # fmt: skip
@click.option("--coil-lag", type=float, default=0.005, show_default=True,
              help="Coil time constant of the plant [s].")  # fmt: skip
@click.option("--noise/--no-noise", default=True, show_default=True,
              help="Noisy sensors (the documented SENSOR_NOISE) or exact ones.")  # fmt: skip
@click.option("--out", "out_dir", default="semiactive-mismatch", show_default=True,
              type=click.Path(), help="Result folder (replaced whole).")  # fmt: skip
def mismatch(names, roads, seed, duration, plant_file, damper_file, coil_lag, noise,
             out_dir) -> None:  # fmt: skip
    """Every controller, designed on the identified LuGre model, on a plant that is not its
    model (the best identified damper model, a coil lag, noisy sensors), against the matched
    case: mismatch.json and mismatch.md."""
    from dataclasses import replace

    from semiactive.core.errors import check_nonnegative, check_positive, check_seed
    from semiactive.io.files import ResultFolder, check_output_dir

    check_seed("--seed", seed)
    check_positive("--duration", duration)
    check_nonnegative("--coil-lag", coil_lag)
    check_output_dir(out_dir, legacy=LEGACY["mismatch"])
    over = {}
    for key, option, value in (("controllers", "--controllers", names),
                               ("roads", "--roads", roads)):  # fmt: skip
        got = _names(option, value)
        if got is not None:
            over[key] = got
    for name in over.get("controllers", ()):  # before the engine loads
        CONTROLLERS.validate(name)
    over.update(_damper_option(damper_file))
    from semiactive.models.dampers import load_damper
    from semiactive.studies.mismatch import (
        SENSOR_NOISE,
        MismatchConfig,
        identified_plant,
        mismatch_markdown,
        run_mismatch,
    )

    if plant_file:
        plant = replace(load_damper(plant_file), coil_tau=coil_lag)
    else:
        plant = identified_plant(coil_lag)
    cfg = MismatchConfig(seed=seed, duration=duration, plant=plant,
                         sensor_noise=dict(SENSOR_NOISE) if noise else {}, **over)  # fmt: skip
    res = run_mismatch(cfg, progress=_echo)
    md = mismatch_markdown(res)
    with ResultFolder(out_dir, "mismatch", legacy=LEGACY["mismatch"]) as folder:
        folder.write_json("mismatch.json", res.to_json(), _mismatch_reason)
        folder.write_text("mismatch.md", "# Controllers on a plant that is not their model\n\n"
                          + md + "\n")  # fmt: skip
    click.echo(md)
    click.echo(f"wrote {folder.path}/: mismatch.json, mismatch.md, manifest.json in "
               f"{res.seconds:.0f} s")  # fmt: skip
    if res.failures:
        return EXIT_SIMULATION_FAILED


def _mismatch_reason(place: str) -> str | None:
    """Why a value of mismatch.json is undefined."""
    if place.endswith(".change"):
        return "the matched value is zero (no change in % of it), e.g. J6 of passive"
    return None


def _load_tests(files, dataset, current, resistance):
    """The rig tests of FILES and/or --dataset, with their names."""
    from semiactive.core.errors import check_positive
    from semiactive.ident.rigdata import load_test

    check_positive("--resistance", resistance)
    if not files and not dataset:
        raise InputError("give test files or --dataset utfsm")
    tests = [load_test(f, current=current, resistance=resistance) for f in files]
    if dataset:
        from semiactive.ident.datasets import load_dataset

        tests += load_dataset(dataset, resistance)
    seen: dict[str, str] = {}
    sources = [str(f) for f in files] + [f"--dataset {dataset}"] * (len(tests) - len(files))
    for f, t in zip(sources, tests, strict=True):
        if t.name in seen:  # results are reported by test name
            raise InputError(f"two tests are named {t.name!r} ({seen[t.name]} and {f}); "
                             "give each test once, with distinct file names")  # fmt: skip
        seen[t.name] = f
    return tests


def _check_out_file(path: str, option: str) -> None:
    """Before any work: ``path`` can be written (not a folder, not a read-only file, in an
    existing folder where a file can be created: a probe file is made and removed)."""
    import os
    import tempfile

    from semiactive.io.files import check_not_inside_result

    p = Path(path)
    if p.is_dir():
        raise InputError(f"{option} {p}: is a directory; a file is expected")
    check_not_inside_result(p, option)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option} {p}: the folder {parent} does not exist")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"{option} {p}: the file is not writable")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.probe-", dir=parent)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option} {p}: cannot write in the folder {parent} "
                         f"({exc.strerror or exc})") from None  # fmt: skip


@cli.command()
@click.argument("files", nargs=-1, type=click.Path())
@click.option("--dataset", default=None, metavar="NAME",
              help="A dataset shipped with the package: utfsm (20 UTFSM rig tests).")  # fmt: skip
@click.option("--current", type=float, default=None, help="Coil current [A] (else from names).")
@click.option("--resistance", type=float, default=5.0, show_default=True, help="Coil [ohm].")
@click.option("--offset/--no-offset", default=False, show_default=True,
              help="Fit a constant force offset per test.")  # fmt: skip
@click.option("--out", "out_file", required=True, type=click.Path(), help="params.toml to write.")
@click.option("--plots", "plot_dir", default=None, type=click.Path(),
              help="Folder for the plots (replaced whole).")  # fmt: skip
@click.option("--source", default="", help="Free text on where the data come from (provenance).")
@click.option("--model", default="lugre", show_default=True, metavar="NAME",
              help="Damper model: lugre, lugre-stiffness, dahl, tanh, bouc-wen, or all (fit "
              "every model, cross-validate, keep the best by held-out NRMSE).")  # fmt: skip
def identify(files, dataset, current, resistance, offset, out_file, plot_dir, source,
             model) -> None:  # fmt: skip
    """Identify a damper model (default: the modified LuGre model (2)-(3)) from rig tests FILES
    (UTFSM .txt or .csv) and/or a shipped --dataset."""
    from semiactive.io.files import ResultFolder, check_output_dir, write_text_atomic
    from semiactive.models.dampers import DAMPER_MODELS

    if model != "all" and model not in DAMPER_MODELS:
        raise InputError(f"--model {model!r}: choose one of {', '.join(DAMPER_MODELS)} or all")
    if offset and model != "lugre":
        raise InputError("--offset is for --model lugre; the other models fit their own "
                         "f_offset")  # fmt: skip

    _check_out_file(out_file, "--out")
    if plot_dir:
        check_output_dir(plot_dir, "--plots")
        plots, out = Path(plot_dir).resolve(), Path(out_file).resolve()
        if out.parent == plots or plots in out.parents:
            raise InputError(f"--out {out_file} is inside --plots {plot_dir}, which is replaced "
                             "whole; write it elsewhere")  # fmt: skip
    tests = _load_tests(files, dataset, current, resistance)
    if model != "lugre":
        return _identify_zoo(tests, model, dataset, resistance, source, out_file, plot_dir)
    from semiactive.ident.identification import LuGreIdentifier, provenance_tables
    from semiactive.models.dampers import LUGRE_UNITS, lugre_toml

    _echo(f"identifying from {len(tests)} test(s), {sum(t.t.size for t in tests)} samples ...")
    ident = LuGreIdentifier(offset=offset).fit(tests)
    tables = provenance_tables(ident, files=[t.name for t in tests], resistance=resistance)
    if dataset:
        tables["provenance"]["dataset"] = dataset
    if source:
        tables["provenance"]["data_source"] = source
    text = lugre_toml(ident.params_, **tables)
    figs = {}
    if plot_dir:
        from semiactive.io.plotting import (
            figure_png,
            plot_identification,
            plot_loops_by_current,
        )

        forces = [ident.predict(t) + ident.offsets_[t.name] for t in tests]
        figs = {f"{Path(t.name).stem}.png": figure_png(plot_identification(t, f)) for t, f in
                zip(tests, forces, strict=True)}  # fmt: skip
        figs["loops.png"] = figure_png(plot_loops_by_current(tests, forces))
    _echo_fit(ident, LUGRE_UNITS, "interval not meaningful")
    # everything is computed: write the plots' folder (whole) and then the parameter file
    if plot_dir:
        with ResultFolder(plot_dir, "identify", "--plots") as folder:
            for name, png in figs.items():
                folder.write_bytes(name, png)
            write_text_atomic(out_file, text)
    else:
        write_text_atomic(out_file, text)
    click.echo(f"wrote {out_file}" + (f" and {len(figs)} plots in {plot_dir}" if plot_dir else ""))


def _echo_fit(ident, units: dict, bound_note: str) -> None:
    """Print a fit's parameters with their 95 % intervals and units, the ones at their bound 0
    (with ``bound_note``), and the NRMSE of every training file and their mean."""
    click.echo(f"{'parameter':10s} {'value':>12s}   {'95 % interval':>27s}  unit")
    for k, (lo, hi) in ident.ci_.items():
        v = getattr(ident.params_, k)
        click.echo(f"{k:10s} {v:12.5g}   [{lo:12.5g}, {hi:12.5g}]  {units.get(k, '')}")
    if ident.at_bound_:
        click.echo(f"at the bound 0 ({bound_note}): {', '.join(ident.at_bound_)}")
    click.echo(f"\n{'file':28s} NRMSE")
    for name, e in ident.nrmse_.items():
        click.echo(f"{name:28s} {e:.4f}")
    click.echo(f"{'mean':28s} {ident.mean_nrmse_:.4f}")


def _identify_zoo(tests, model, dataset, resistance, source, out_file, plot_dir) -> None:
    """``identify --model NAME`` for the models other than lugre, and ``--model all``."""
    import json

    import numpy as np

    from semiactive.ident.identification import DamperIdentifier
    from semiactive.ident.model_selection import select_model, selection_markdown
    from semiactive.io.files import ResultFolder, strict_json, write_text_atomic
    from semiactive.models.dampers import DAMPER_MODELS, damper_toml

    n = sum(t.t.size for t in tests)
    selection = None
    if model == "all":
        _echo(f"fitting {len(DAMPER_MODELS)} models on {len(tests)} test(s), {n} samples, and "
              "cross-validating (this takes minutes) ...")  # fmt: skip
        scores, fs = select_model(tests, list(DAMPER_MODELS), progress=_echo)
        table = selection_markdown(scores, fs)
        click.echo(table)
        best = scores[0]
        if best.fit is None or not np.isfinite(best.heldout):
            raise InputError(
                "no model could be fitted and cross-validated: "
                + "; ".join(f"{s.model}: {s.failures}" for s in scores)
            )
        click.echo(f"\nbest by mean held-out NRMSE: {best.model} ({best.heldout:.4f})")
        ident, model = best.fit, best.model
        selection = {
            "table": table,
            "folds": [f.__dict__ for f in fs],
            "scores": {s.model: {"heldout": s.heldout, "folds": s.folds, "failures": s.failures,
                                 "train": None if s.fit is None else s.fit.mean_nrmse_,
                                 "aic": None if s.fit is None else s.fit.aic_,
                                 "bic": None if s.fit is None else s.fit.bic_}
                       for s in scores},
        }  # fmt: skip
        selection = json.loads(strict_json(selection))
    else:
        _echo(f"identifying {model} from {len(tests)} test(s), {n} samples ...")
        ident = DamperIdentifier(model).fit(tests)
    _echo_fit(ident, getattr(type(ident.params_), "units", {}), "no interval")
    provenance = {
        "method": f"{model}: DamperIdentifier (variable projection where linear, bounded "
        "least squares from several starts)",
        "files": [t.name for t in tests], "resistance_ohm": float(resistance),
        "burn_in_s": float(ident.burn_in), "mean_nrmse": ident.mean_nrmse_,
        "nrmse": dict(ident.nrmse_), "condition_number": ident.condition_,
        "aic": ident.aic_, "bic": ident.bic_,
    }  # fmt: skip
    if dataset:
        provenance["dataset"] = dataset
    if source:
        provenance["data_source"] = source
    tables = {"ci95": {k: list(v) for k, v in ident.ci_.items()},
              "stderr": dict(ident.stderr_), "provenance": provenance}  # fmt: skip
    if selection is not None:
        tables["selection"] = {m: {"mean_heldout_nrmse": v["heldout"]}
                               for m, v in selection["scores"].items()}  # fmt: skip
    text = damper_toml(ident.params_, **tables)
    figs = {}
    if plot_dir:
        from semiactive.io.plotting import figure_png, plot_loops_by_current

        fits = [ident] if selection is None else [s.fit for s in scores if s.fit is not None]
        for f in fits:
            name = type(f.params_).__name__
            figs[f"loops_{f.model}.png"] = figure_png(
                plot_loops_by_current(
                    tests,
                    [f.predict(t) for t in tests],
                    title=f"{name} ({f.model}): measured (grey) and model (colour)",
                )
            )
    if plot_dir:
        with ResultFolder(plot_dir, "identify", "--plots") as folder:
            for name, png in figs.items():
                folder.write_bytes(name, png)
            if selection is not None:
                folder.write_text("selection.md", selection["table"] + "\n")
            write_text_atomic(out_file, text)
    else:
        write_text_atomic(out_file, text)
    click.echo(f"wrote {out_file}" + (f" and {len(figs)} plots in {plot_dir}" if plot_dir else ""))


@cli.command()
@click.argument("params", type=click.Path())
@click.argument("files", nargs=-1, type=click.Path())
@click.option("--dataset", default=None, metavar="NAME", help="A shipped dataset: utfsm.")
@click.option("--current", type=float, default=None, help="Coil current [A] (else from names).")
@click.option("--resistance", type=float, default=5.0, show_default=True, help="Coil [ohm].")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of a table.")
def evaluate(params, files, dataset, current, resistance, as_json) -> None:
    """NRMSE of the damper in PARAMS (a params.toml) on rig tests FILES and/or a --dataset."""
    from semiactive.models.dampers import load_damper

    damper = load_damper(params)
    tests = _load_tests(files, dataset, current, resistance)
    import numpy as np

    from semiactive.ident.identification import evaluate as nrmse_of
    from semiactive.io.files import strict_json

    scores = nrmse_of(damper, tests)
    mean = float(np.mean(list(scores.values())))
    if as_json:
        click.echo(strict_json({"files": scores, "mean": mean}), nl=False)
        return
    click.echo(f"{'file':28s} NRMSE")
    for name, e in scores.items():
        click.echo(f"{name:28s} {e:.4f}")
    click.echo(f"{'mean':28s} {mean:.4f}")


class _SweepProgress:
    """Runs done and the time left: a tqdm bar on a terminal, else one line every 15 s."""

    def __init__(self, every: float = 15.0) -> None:
        import time

        self.every, self.t0, self.last, self.bar = every, time.perf_counter(), 0.0, None

    def __call__(self, done: int, total: int, resumed: int) -> None:
        import time

        now = time.perf_counter() - self.t0
        if getattr(sys.stderr, "isatty", lambda: False)():
            if self.bar is None:
                self.bar = _tqdm_bar(sys.stderr, total=total, initial=done, desc="sweep",
                                     unit="run")  # fmt: skip
            self.bar.update(done - self.bar.n)
            return
        new = done - resumed
        if done < total and (now - self.last < self.every or new == 0):
            return
        self.last = now
        left = now / new * (total - done) if new else float("nan")
        eta = f", about {left:.0f} s left" if done < total and new else ""
        _echo(f"sweep: {done}/{total} runs ({resumed} from before), {now:.0f} s{eta}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@cli.command()
@click.argument("study_file", type=click.Path())
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(),
    help="The study's folder: chunks/, results.parquet, summary, plots, report.html.",
)
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="tcp://HOST:PORT of a running Dask scheduler; 'inline' runs in this process "
              "[default: an embedded Dask LocalCluster].")  # fmt: skip
@click.option(
    "--workers",
    type=int,
    default=None,
    help="Worker processes of the embedded cluster [default: the cores].",
)
@click.option("--resume", is_flag=True, help="Finish a sweep that was stopped (keeps its chunks).")
def sweep(study_file, out_dir, scheduler, workers, resume) -> int:
    """Monte Carlo study: every controller of STUDY_FILE (TOML: [sweep], [vary]) on many drawn
    vehicles; one row per run in results.parquet, the summary, box plots and report.html."""
    import os

    from semiactive.studies.sweep import (
        Study,
        check_scheduler,
        check_sweep_folder,
        interrupted_sweep,
        run_sweep,
    )

    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    if scheduler == "local":
        scheduler = None
    check_scheduler(scheduler)
    study = Study.from_toml(study_file)
    check_sweep_folder(study, out_dir, resume)  # before the plan is printed
    where = "in this process" if scheduler == "inline" else (
        f"on {scheduler}" if scheduler else
        f"on a local Dask cluster of {workers or os.cpu_count()} workers")  # fmt: skip
    _echo(f"sweep: {study.runs} vehicles x {len(study.controllers)} controllers in "
          f"{len(study.chunks())} chunks, {where} ...")  # fmt: skip
    bar = _SweepProgress()
    try:
        rep = run_sweep(study, out_dir, scheduler=scheduler, workers=workers, resume=resume,
                        progress=bar)  # fmt: skip
    except KeyboardInterrupt:
        raise click.exceptions.Abort(interrupted_sweep(study, out_dir)) from None
    finally:
        bar.close()
    if rep.failed:
        for i, why in sorted(rep.failed.items()):
            _echo(f"semiactive: chunk {i} failed: {why}")
        _echo(f"semiactive: {len(rep.failed)} of {rep.chunks} chunks failed; the others are in "
              f"{out_dir}/chunks; run again with --resume to retry them")  # fmt: skip
        return EXIT_SIMULATION_FAILED
    if rep.runs_ok == 0:
        _echo(f"semiactive: simulation failed: no run succeeded ({rep.failures_line()}); the "
              f"table and the reasons are in {out_dir}/")  # fmt: skip
        return EXIT_SIMULATION_FAILED
    if rep.failed_runs:
        _echo(f"semiactive: {rep.failures_line()}")
    click.echo(f"{rep.chunks - rep.resumed} chunks in {rep.seconds:.1f} s"
               + (f" ({rep.resumed} from before)" if rep.resumed else "")
               + f"; wrote {out_dir}/: {', '.join(rep.files)}")  # fmt: skip
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console entry point: returns the exit status (2 for any bad input, one line)."""
    try:
        rv = cli.main(args=argv, prog_name="semiactive", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except NO_ARGS_IS_HELP as exc:  # `semiactive` alone: its help, as --help prints it
        click.echo(exc.ctx.get_help() if exc.ctx is not None else exc.format_message())
        return 0
    except click.exceptions.Abort as exc:  # a new line first ends a terminal's "^C"
        lead = "\n" if getattr(sys.stderr, "isatty", lambda: False)() else ""
        _echo(f"{lead}semiactive: interrupted" + (f"; {exc}" if str(exc) else
                                                   " (no result folder was replaced)"))  # fmt: skip
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        _echo("semiactive: interrupted (no result folder was replaced)")
        return EXIT_INTERRUPTED
    except click.ClickException as exc:
        _echo(f"semiactive: error: {exc.format_message()}".replace("\n", " "))
        return EXIT_BAD_INPUT
    except InputError as exc:
        _echo(f"semiactive: error: {exc}".replace("\n", " "))
        return EXIT_BAD_INPUT
    except OSError as exc:
        _echo(f"semiactive: error: {exc.filename or ''}: {exc.strerror or exc}")
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        msg = str(exc) if str(exc).startswith("simulation failed") else f"simulation failed: {exc}"
        _echo(f"semiactive: {msg}".replace("\n", " "))
        return EXIT_SIMULATION_FAILED
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
