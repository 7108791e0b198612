"""``semiactive mismatch``: the controllers on a plant that is not their model."""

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
from semiactive.control.registry import CONTROLLERS


@click.command()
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
@loop_options("1e-4")
@click.option("--out", "out_dir", default="semiactive-mismatch", show_default=True,
              type=click.Path(), help="Result folder (replaced whole).")  # fmt: skip
def mismatch(names, roads, seed, duration, plant_file, damper_file, coil_lag, noise, dt,
             control_dt, delay, step_check, step_tolerance, out_dir) -> int:  # fmt: skip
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
    over = name_options(("controllers", "--controllers", names), ("roads", "--roads", roads))
    for name in over.get("controllers", ()):  # before the engine loads
        CONTROLLERS.validate(name)
    over.update(damper_option(damper_file))
    over.update(loop_over(dt, control_dt, delay, step_check, step_tolerance))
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
    res = run_mismatch(cfg, progress=echo)
    md = mismatch_markdown(res)
    with ResultFolder(out_dir, "mismatch", legacy=LEGACY["mismatch"]) as folder:
        folder.write_json("mismatch.json", res.to_json(), _mismatch_reason)
        folder.write_text("mismatch.md", "# Controllers on a plant that is not their model\n\n"
                          + md + "\n")  # fmt: skip
    click.echo(md)
    if res.step is not None:
        echo(f"step check: {res.step.advice()}")
    click.echo(f"wrote {folder.path}/: mismatch.json, mismatch.md, manifest.json in "
               f"{res.seconds:.0f} s")  # fmt: skip
    return EXIT_SIMULATION_FAILED if res.failures else 0


def _mismatch_reason(place: str) -> str | None:
    """Why a value of mismatch.json is undefined."""
    if place.endswith(".change"):
        return "the matched value is zero (no change in % of it), e.g. J6 of passive"
    return None
