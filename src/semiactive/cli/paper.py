"""``semiactive paper``: the paper's experiment, its table, claims, figures and report."""

from __future__ import annotations

import click

from semiactive.cli.common import (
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
@click.option("--out", "out_dir", default="semiactive-paper", show_default=True, type=click.Path(),
              help="Result folder (replaced whole).")  # fmt: skip
@click.option("--config", "config_file", default=None, type=click.Path(),
              help="TOML file overriding the experiment's configuration.")  # fmt: skip
@click.option("--seed", type=int, default=None, help="Seed of the random roads [default: 0].")
@loop_options("1e-4")
@click.option("--controllers", "names", default=None, metavar="A,B,...",
              help="Comma-separated controllers to run (registry names or "
              "package.module:ClassName) [default: passive, hinf, the adaptive ones].")  # fmt: skip
@click.option("--damper", "damper_file", default=None, type=click.Path(), metavar="FILE.toml",
              help="The true damper's parameter file, of the lugre model (the experiment is "
              "built on it) [default: the package's identified damper]; not with a --config "
              "that has a [damper] table.")  # fmt: skip
def paper(out_dir, config_file, seed, dt, control_dt, delay, step_check, step_tolerance, names,
          damper_file) -> int:  # fmt: skip
    """Run the paper's experiment: adaptation on a random road (0-11 s), then bump, sine and
    C-grade tests, for passive, H-infinity and the adaptive controllers; Table 3, claims,
    Figs 3-9 and report.html."""
    import time

    from semiactive.core.errors import check_seed
    from semiactive.io.files import ResultFolder, check_output_dir

    t_start = time.perf_counter()
    if seed is not None:
        check_seed("--seed", seed)
    check_output_dir(out_dir, legacy=LEGACY["paper"])
    over = loop_over(dt, control_dt, delay, step_check, step_tolerance)
    if seed is not None:
        over["seed"] = seed
    over.update(name_options(("controllers", "--controllers", names)))
    for name in over.get("controllers", ()):
        CONTROLLERS.validate(name)
    over.update(damper_option(damper_file))
    if config_file:  # readable and valid TOML, found before the experiment's modules load
        from semiactive.io.files import read_toml

        read_toml(config_file)
    from semiactive.studies.paper import PaperConfig, run_paper

    cfg = PaperConfig.from_toml(config_file, **over) if config_file else PaperConfig(**over)
    results = run_paper(cfg, progress=echo)
    if not results.runs:  # nothing to report: say why, write nothing
        for name, reason in results.failures.items():
            echo(f"semiactive: {name}: {reason}")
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

    echo("Fig 3: simulating the rig experiment and identifying the damper ...")
    test, _ = rig_experiment(seed=cfg.seed, noise=0.02, damper=cfg.damper)
    ident = LuGreIdentifier().fit([test])
    echo("rendering figures ...")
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
    click.echo(table3_markdown(results.table, results.half_step, cfg.dt, results.step))
    click.echo("The paper's claims ('holds' = the claim's direction is reproduced):")
    click.echo(claims_text(results.claims))
    if results.targets:
        click.echo("\nTargets of a chattering-free variant:")
        click.echo(targets_markdown(results.targets, results.heldout, cfg.seed))
    click.echo(f"\nwrote {folder.path}/: results.json, table3.md, report.html, " + ", ".join(figs)
               + f", manifest.json in {time.perf_counter() - t_start:.1f} s")  # fmt: skip
    for name, reason in results.failures.items():
        echo(f"semiactive: simulation failed: {name}: {reason} (no claim uses this run)")
    return EXIT_SIMULATION_FAILED if results.failures else 0
