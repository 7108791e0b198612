"""``semiactive benchmark``: every controller on every road, against the bound."""

from __future__ import annotations

import click

from semiactive.cli.common import (
    DAMPER_HELP,
    EXIT_SIMULATION_FAILED,
    LEGACY,
    damper_option,
    echo,
    loop_options,
    loop_over,
    name_options,
)
from semiactive.control.registry import BOUND


@click.command()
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
@click.option("--vehicle", "vehicle_name", type=click.Choice(["quarter", "half", "full"]),
              default="quarter", show_default=True,
              help="The car of every run (half, full: the laws for that car, ranked by a_v at "
              "the driver's seat; the bound by default on the half car).")  # fmt: skip
@loop_options("2.5e-5 with --control-dt 1e-4")
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="The " + DAMPER_HELP)  # fmt: skip
@click.option("--out", "out_dir", default="semiactive-benchmark", show_default=True,
              type=click.Path(), help="Result folder (replaced whole).")  # fmt: skip
def benchmark(names, roads, bound_roads, seeds, duration, n_freqs, vehicle_name, dt, control_dt,
              delay, step_check, step_tolerance, damper_file, out_dir) -> int:  # fmt: skip
    """Every controller on every road against the bound no semi-active damper can beat:
    ISO 2631-1 a_w and VDV, tyre load, suspension deflection, coil power (mean and std over
    seeds); the comfort / road-holding plane; frequency responses; benchmark.json, ranking.md,
    report.html."""
    import time

    from semiactive.io.files import ResultFolder, check_output_dir

    t_start = time.perf_counter()
    over = name_options(("controllers", "--controllers", names), ("roads", "--roads", roads),
                        ("bound_roads", "--bound-roads", bound_roads))  # fmt: skip
    check_output_dir(out_dir, legacy=LEGACY["benchmark"])
    over.update(damper_option(damper_file))
    over.update(loop_over(dt, control_dt, delay, step_check, step_tolerance))
    if dt is not None and control_dt is None:  # a --dt alone: decisions every step, as simulate
        over["control_dt"] = None
    from semiactive.models.vehicles import make_vehicle
    from semiactive.studies.benchmark import BenchmarkConfig, run_benchmark, undefined_reason

    cfg = BenchmarkConfig(seeds=seeds, duration=duration, n_freqs=n_freqs,
                          vehicle=make_vehicle(vehicle_name), **over)  # fmt: skip
    if BOUND in cfg.controllers and cfg.bound_roads:
        from semiactive.control.optimal import require_casadi

        require_casadi()
    results = run_benchmark(cfg, progress=echo)
    from semiactive.studies.benchmark_report import (
        benchmark_figures,
        benchmark_html,
        ranking_markdown,
    )

    echo("rendering figures ...")
    md = ranking_markdown(results)
    figs = benchmark_figures(results)
    page = benchmark_html(results, md, figs)
    with ResultFolder(out_dir, "benchmark", legacy=LEGACY["benchmark"]) as folder:
        folder.write_json("benchmark.json", results.to_json(), undefined_reason)
        folder.write_text(
            "ranking.md", f"# Benchmark: ranking by ISO 2631-1 {cfg.comfort}\n\n" + md + "\n"
        )
        folder.write_text("report.html", page)
        for name, png in figs.items():
            folder.write_bytes(name, png)
    click.echo(md)
    if results.step is not None:
        echo(f"step check: {results.step.advice()}")
    took = time.perf_counter() - t_start
    click.echo(f"wrote {folder.path}/: benchmark.json, ranking.md, report.html, "
               + ", ".join(figs) + f", manifest.json in {took:.0f} s")  # fmt: skip
    failed = [f"{c} on {r} ({len(why)}x, e.g. {why[0]})" for c, by in results.failures.items()
              for r, why in by.items() if why]  # fmt: skip
    if failed:
        echo("semiactive: simulation failed: " + "; ".join(failed) + " (see benchmark.json)")
        return EXIT_SIMULATION_FAILED
    return 0
