"""``semiactive front``: the bound's fronts of comfort against body displacement and tyre load,
with every controller placed against them."""

from __future__ import annotations

import click

from semiactive.cli.common import (
    EXIT_SIMULATION_FAILED,
    LEGACY,
    damper_option,
    echo,
    name_options,
    numbers,
    write_study,
)


@click.command()
@click.option("--roads", default=None, metavar="A,B,...",
              help="paper-bump, paper-sine, paper-cgrade (the paper's stages, from rest) and "
              "any road of simulate [default: the three stages, iso-C, bump].")  # fmt: skip
@click.option("--fronts", default=None, metavar="A,B",
              help="displacement (comfort against J1) and/or tyre (against the tyre load) "
              "[default: both].")  # fmt: skip
@click.option("--controllers", "names", default=None, metavar="A,B,...",
              help="The controllers placed against the fronts (needs passive and hinf) "
              "[default: the benchmark's].")  # fmt: skip
@click.option("--seed", type=int, default=1, show_default=True,
              help="Seed of the random roads and of the paper's C-grade stage.")  # fmt: skip
@click.option("--duration", type=float, default=2.0, show_default=True,
              help="[s] of the roads other than the paper's stages.")  # fmt: skip
@click.option("--factors", default=None, metavar="W,W,...",
              help="The weights of the points, in units of passive's comfort^2 / other^2, "
              "increasing [default: 0,0.1,0.3,1,3,10,30,100].")  # fmt: skip
@click.option(
    "--refine/--no-refine",
    default=True,
    show_default=True,
    help="Check every point with the interval and the step halved (doubles it).",
)
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="A lugre damper parameter file (semiactive identify --out) [default: the "
              "identified damper].")  # fmt: skip
@click.option("--corner-points", type=int, default=3, show_default=True,
              help="Points added where a front crosses passive's comfort.")  # fmt: skip
@click.option("--workers", type=int, default=None,
              help="Processes the fronts are traced in [default: one per core].")  # fmt: skip
@click.option("--out", "out_dir", default="semiactive-front", show_default=True,
              type=click.Path(), help="Result folder (replaced whole).")  # fmt: skip
def front(roads, fronts, names, seed, duration, factors, refine, damper_file, corner_points,
          workers, out_dir) -> int:  # fmt: skip
    """The bound's Pareto fronts, comfort (J4 on the paper's stages, a_w elsewhere) against body
    displacement J1 and against tyre load, every point a checked bound solve, with every
    controller as a point and the paper's target region: front.json, front.md, front.png (and
    front_corner.png, zoomed where the fronts cross passive's comfort)."""
    from semiactive.io.files import check_output_dir

    check_output_dir(out_dir, legacy=LEGACY["front"])
    over = name_options(("roads", "--roads", roads), ("fronts", "--fronts", fronts),
                        ("controllers", "--controllers", names))  # fmt: skip
    if factors is not None:
        over["factors"] = numbers("--factors", factors)
    over.update(damper_option(damper_file))
    from semiactive.studies.front import FrontConfig, run_fronts

    cfg = FrontConfig(seed=seed, duration=duration, refine=refine, corner_points=corner_points,
                      workers=workers, **over)  # fmt: skip
    from semiactive.io.plotting import figure_png
    from semiactive.studies.front_report import front_figure, front_markdown

    res = run_fronts(cfg, progress=echo)
    md = front_markdown(res)
    files = {"front.json": res.to_json(), "front.md": md,
             "front.png": figure_png(front_figure(res)),
             "front_corner.png": figure_png(front_figure(res, corner=True))}  # fmt: skip
    write_study(out_dir, "front", files, md, res.seconds)
    return EXIT_SIMULATION_FAILED if res.failures else 0
