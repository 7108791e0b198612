"""``semiactive maps``: when semi-active control pays, the bound's and the best causal law's
comfort gain over passive mapped over the damper and the car."""

from __future__ import annotations

import click

from semiactive.cli.common import (
    EXIT_SIMULATION_FAILED,
    LEGACY,
    echo,
    name_options,
    numbers,
    write_study,
)


@click.command()
@click.option(
    "--maps",
    "names",
    default=None,
    metavar="A,B,...",
    help="friction-viscous, authority, mass-spring [default: all three].",
)
@click.option(
    "--roads", default=None, metavar="A,B,...", help="Roads of simulate [default: iso-C,bump]."
)
@click.option("--seed", type=int, default=1, show_default=True, help="Seed of a random road.")
@click.option("--duration", type=float, default=2.0, show_default=True, help="[s] of each run.")
@click.option(
    "--damper-scales",
    default=None,
    metavar="S,S,...",
    help="Scale factors of a damper axis [default: 0.1,0.3,0.6,1,1.5].",
)
@click.option(
    "--car-scales",
    default=None,
    metavar="S,S,...",
    help="Scale factors of a car axis [default: 0.7,0.85,1,1.15,1.3].",
)
@click.option("--controllers", default=None, metavar="A,B,...",
              help="The causal laws (the sweep's batch engine) [default: the standard laws "
              "and hinf].")  # fmt: skip
@click.option(
    "--bound/--no-bound", default=True, show_default=True, help="Solve the bound in every cell."
)
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT|inline",
              help="The causal laws' sweeps: an existing Dask cluster, or this process "
              "[default: an embedded cluster].")  # fmt: skip
@click.option(
    "--workers",
    type=int,
    default=None,
    help="Processes of the bound and of an embedded cluster [default: the cores].",
)
@click.option("--out", "out_dir", default="semiactive-maps", show_default=True,
              type=click.Path(), help="Result folder (replaced whole).")  # fmt: skip
def maps(names, roads, seed, duration, damper_scales, car_scales, controllers, bound, scheduler,
         workers, out_dir) -> int:  # fmt: skip
    """When semi-active control pays: the bound's and the best causal law's J4 gain over passive
    on a grid of scale factors on the damper's 0 V friction and viscous force, its voltage
    authority, and the car's body mass and spring: maps.json, maps.md, maps.png."""
    from semiactive.io.files import check_output_dir

    check_output_dir(out_dir, legacy=LEGACY["maps"])
    over = name_options(("maps", "--maps", names), ("roads", "--roads", roads),
                        ("controllers", "--controllers", controllers))  # fmt: skip
    for key, option, text in (("damper_scales", "--damper-scales", damper_scales),
                              ("car_scales", "--car-scales", car_scales)):  # fmt: skip
        got = numbers(option, text)
        if got is not None:
            over[key] = got
    from semiactive.studies.gain_map import GainMapConfig, run_gain_maps

    cfg = GainMapConfig(seed=seed, duration=duration, bound=bound, scheduler=scheduler,
                        workers=workers, **over)  # fmt: skip
    from semiactive.io.plotting import figure_png
    from semiactive.studies.gain_map_report import gain_map_figure, gain_map_markdown

    res = run_gain_maps(cfg, progress=echo)
    md = gain_map_markdown(res)
    write_study(out_dir, "maps", {"maps.json": res.to_json(), "maps.md": md,
                                  "maps.png": figure_png(gain_map_figure(res))}, md,
                res.seconds)  # fmt: skip
    failed = any(m["failures"] for m in res.maps.values())
    return EXIT_SIMULATION_FAILED if failed else 0
