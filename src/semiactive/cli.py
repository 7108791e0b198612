"""Command-line interface: a thin layer over the library.

Every command validates its input before it writes anything; a bad value, file or option ends
with exit status 2 and one line ``semiactive: error: ...`` on stderr (no traceback). Output
files are written under a temporary name and renamed, so an existing file is never replaced by
a partial one.
"""

from __future__ import annotations

import sys
from dataclasses import fields
from pathlib import Path

import click

from . import __version__
from .errors import InputError

ROAD_HELP = "paper, paper-random, bump, sine, iso-A..iso-H or FILE.csv (header t,d in s,m)"


def _echo(msg: str) -> None:
    click.echo(msg, err=True)


def _parse_params(items: tuple[str, ...]):
    """``NAME=VALUE`` overrides of car and damper parameters -> (car, damper)."""
    from .dampers import default_damper
    from .vehicle import QuarterCar

    car_names = {f.name for f in fields(QuarterCar)}
    damper = default_damper()
    damper_names = {f.name for f in fields(damper)}
    car_kw, damper_kw = {}, {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(f"--param expects NAME=VALUE, got {item!r}")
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
    car = QuarterCar(**car_kw)
    if damper_kw:
        damper = type(damper)(**{**damper.to_dict(), **damper_kw})
    return car, damper


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="semiactive")
def cli() -> None:
    """Semi-active MR-damper quarter-car suspensions: simulate, identify, control."""


@cli.command()
@click.option(
    "--controller", default="passive", show_default=True, help="passive | constant (voltage)."
)
@click.option("--voltage", type=float, default=2.5, show_default=True, help="[V] for constant.")
@click.option("--road", "road_spec", default="paper", show_default=True, help=ROAD_HELP)
@click.option(
    "--duration", type=float, default=None, help="[s]; default 22 (paper), file span, else 10."
)
@click.option("--dt", type=float, default=1e-4, show_default=True, help="Engine step [s].")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of random roads.")
@click.option(
    "--param",
    "params",
    multiple=True,
    metavar="NAME=VALUE",
    help="Override a car (m1, m2, c, k1, k2) or damper parameter (SI); repeatable.",
)
@click.option("--out", "out_dir", default="semiactive-out", show_default=True, type=click.Path())
def simulate(controller, voltage, road_spec, duration, dt, seed, params, out_dir) -> None:
    """Simulate one controller on one road; write time series, J1-J6, config and a plot."""
    from .controllers import make_controller
    from .engine import simulate as run
    from .errors import check_positive
    from .experiments import stage_indices
    from .io import write_json_atomic
    from .plotting import plot_signals, save_figure
    from .roads import CsvRoad, PaperRoad, make_road

    dt = check_positive("--dt", dt)
    road = make_road(road_spec, seed=seed)
    if duration is None:
        if isinstance(road, PaperRoad):
            duration = PaperRoad.PAPER_DURATION
        elif isinstance(road, CsvRoad):
            duration = road.t_end
        else:
            duration = 10.0
    duration = check_positive("--duration", duration)
    if isinstance(road, CsvRoad) and duration > road.t_end + 1e-12:
        raise InputError(
            f"--duration {duration} s exceeds the road file {road.name}, "
            f"which ends at {road.t_end} s"
        )
    ctrl = make_controller(controller, **({"voltage": voltage} if controller == "constant" else {}))
    car, damper = _parse_params(params)
    _echo(f"simulating {controller} on road {road.name} for {duration} s at dt = {dt} s ...")
    res = run(road, ctrl, duration=duration, dt=dt, car=car, damper=damper)

    metrics = res.metrics()
    stages = road.stages() if hasattr(road, "stages") else {}
    stages = {k: w for k, w in stages.items() if w[1] <= duration + 1e-12}
    if stages:
        metrics["stages"] = stage_indices(res, stages)
    config = res.config()
    config["seed"] = seed
    fig = plot_signals(res, title=f"{controller} on {road.name}")

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    from .io import atomic_path

    with atomic_path(out / "timeseries.csv") as tmp:
        res.to_csv(tmp)
    write_json_atomic(out / "metrics.json", metrics)
    write_json_atomic(out / "config.json", config)
    save_figure(fig, out / "signals.png")
    j = "  ".join(f"{k}={v:.4g}" for k, v in metrics.items() if k.startswith("J"))
    click.echo(f"{j}\nwrote {out}/timeseries.csv, metrics.json, config.json, signals.png")


@cli.command()
@click.option("--out", "out_dir", default="semiactive-paper", show_default=True, type=click.Path())
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the random roads.")
@click.option("--dt", type=float, default=1e-4, show_default=True, help="Engine step [s].")
def paper(out_dir, seed, dt) -> None:
    """Run the paper's experiment (22 s timeline: adaptation 0-11 s, bump, sine, C-grade)."""
    from .errors import check_positive
    from .experiments import paper_experiment
    from .io import write_json_atomic, write_text_atomic
    from .metrics import format_table
    from .plotting import plot_compare, save_figure
    from .roads import PaperRoad

    dt = check_positive("--dt", dt)
    results, table = paper_experiment(seed=seed, dt=dt, progress=_echo)
    stages = list(PaperRoad(seed=seed).stages())
    md = format_table(table, stages)
    any_res = next(iter(results.values()))
    figs = {
        "fig6.png": ("x2_ddot", "body accel. [m/s$^2$]", 1.0, "Fig 6: body acceleration"),
        "fig7.png": ("x2", "body displacement [mm]", 1e3, "Fig 7: body displacement"),
        "fig8.png": ("v", "voltage [V]", 1.0, "Fig 8: voltage"),
        "fig9.png": ("f", "damper force [N]", 1.0, "Fig 9: damper force"),
    }
    windows = [("adaptation stage", 0.0, 11.0), ("test stages", 11.0, 22.0)]
    rendered = {
        name: plot_compare(results, sig, ylab, windows, scale=sc, title=title)
        for name, (sig, ylab, sc, title) in figs.items()
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(
        out / "results.json",
        {"controllers": table, "config": {**any_res.config(), "seed": seed}},
    )
    write_text_atomic(out / "table3.md", md + "\n")
    for name, fig in rendered.items():
        save_figure(fig, out / name)
    click.echo(md)
    click.echo(f"wrote {out}/results.json, table3.md, " + ", ".join(figs))


def main(argv: list[str] | None = None) -> int:
    """Console entry point: returns the exit status (2 for any bad input, one line)."""
    try:
        rv = cli.main(args=argv, prog_name="semiactive", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return exc.exit_code
    except click.exceptions.Abort:
        _echo("semiactive: aborted")
        return 1
    except click.ClickException as exc:
        _echo(f"semiactive: error: {exc.format_message()}".replace("\n", " "))
        return 2
    except InputError as exc:
        _echo(f"semiactive: error: {exc}".replace("\n", " "))
        return 2
    except OSError as exc:
        _echo(f"semiactive: error: {exc.filename or ''}: {exc.strerror or exc}")
        return 2
    return rv if isinstance(rv, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
