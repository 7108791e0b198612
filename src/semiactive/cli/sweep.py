"""``semiactive sweep``: a Monte Carlo study of the controllers on drawn vehicles."""

from __future__ import annotations

import click

from semiactive.cli.common import EXIT_SIMULATION_FAILED, echo, sweep_progress
from semiactive.core.errors import InputError


@click.command()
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
    echo(f"sweep: {study.runs} vehicles x {len(study.controllers)} controllers in "
          f"{len(study.chunks())} chunks, {where} ...")  # fmt: skip
    bar = sweep_progress()
    try:
        rep = run_sweep(study, out_dir, scheduler=scheduler, workers=workers, resume=resume,
                        progress=bar)  # fmt: skip
    except KeyboardInterrupt:
        raise click.exceptions.Abort(interrupted_sweep(study, out_dir)) from None
    finally:
        bar.close()
    if rep.failed:
        for i, why in sorted(rep.failed.items()):
            echo(f"semiactive: chunk {i} failed: {why}")
        echo(f"semiactive: {len(rep.failed)} of {rep.chunks} chunks failed; the others are in "
              f"{out_dir}/chunks; run again with --resume to retry them")  # fmt: skip
        return EXIT_SIMULATION_FAILED
    if rep.runs_ok == 0:
        echo(f"semiactive: simulation failed: no run succeeded ({rep.failures_line()}); the "
              f"table and the reasons are in {out_dir}/")  # fmt: skip
        return EXIT_SIMULATION_FAILED
    if rep.failed_runs:
        echo(f"semiactive: {rep.failures_line()}")
    click.echo(f"{rep.chunks - rep.resumed} chunks in {rep.seconds:.1f} s"
               + (f" ({rep.resumed} from before)" if rep.resumed else "")
               + f"; wrote {out_dir}/: {', '.join(rep.files)}")  # fmt: skip
    return 0
