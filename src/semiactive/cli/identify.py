"""``semiactive identify`` and ``semiactive evaluate``: damper models from rig tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from semiactive.cli.common import echo
from semiactive.core.errors import InputError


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


@click.command()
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
              "every model, cross-validate, keep the best by --select).")  # fmt: skip
@click.option("--select", "rule", type=click.Choice(["heldout", "extrapolation"]),
              default="heldout", show_default=True,
              help="With --model all: keep the model of lowest mean held-out NRMSE, or of "
              "lowest mean held-out NRMSE times its error's growth when extrapolating to the "
              "smallest strokes.")  # fmt: skip
def identify(files, dataset, current, resistance, offset, out_file, plot_dir, source,
             model, rule) -> None:  # fmt: skip
    """Identify a damper model (default: the modified LuGre model (2)-(3)) from rig tests FILES
    (UTFSM .txt or .csv) and/or a shipped --dataset."""
    from semiactive.io.files import check_output_dir, check_output_file
    from semiactive.models.dampers import DAMPER_MODELS

    if model != "all" and model not in DAMPER_MODELS:
        raise InputError(f"--model {model!r}: choose one of {', '.join(DAMPER_MODELS)} or all")
    if rule != "heldout" and model != "all":
        raise InputError("--select chooses among the models of --model all")
    if offset and model != "lugre":
        raise InputError("--offset is for --model lugre; the other models fit their own "
                         "f_offset")  # fmt: skip

    check_output_file(out_file, "--out")
    if plot_dir:
        check_output_dir(plot_dir, "--plots")
        plots, out = Path(plot_dir).resolve(), Path(out_file).resolve()
        if out.parent == plots or plots in out.parents:
            raise InputError(f"--out {out_file} is inside --plots {plot_dir}, which is replaced "
                             "whole; write it elsewhere")  # fmt: skip
    tests = _load_tests(files, dataset, current, resistance)
    if model != "lugre":
        return _identify_zoo(
            tests,
            model,
            dataset,
            resistance,
            source,
            out_file,
            plot_dir,
            _data_label(files, dataset),
            rule,
        )
    from semiactive.ident.identification import LuGreIdentifier, provenance_tables
    from semiactive.models.dampers import LUGRE_UNITS, lugre_toml

    echo(f"identifying from {len(tests)} test(s), {sum(t.t.size for t in tests)} samples ...")
    ident = LuGreIdentifier(offset=offset).fit(tests)
    tables = provenance_tables(ident, files=[t.name for t in tests], resistance=resistance)
    if dataset:
        tables["provenance"]["dataset"] = dataset
    if source:
        tables["provenance"]["data_source"] = source
    text = lugre_toml(_enveloped(ident.params_, _data_label(files, dataset)), **tables)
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
    _write(out_file, text, plot_dir, figs)


def _data_label(files, dataset) -> str:
    """What the tests are, for the fit envelope: ``dataset NAME``, ``N files`` or both."""
    parts = [f"{len(files)} file(s)"] if files else []
    return " and ".join(parts + ([f"dataset {dataset}"] if dataset else []))


def _enveloped(damper, label: str):
    """``damper`` with its fit envelope named ``label``, and that envelope printed."""
    from dataclasses import replace

    from semiactive.models.envelope import ENVELOPE_QUANTITIES

    env = replace(damper.envelope, source=label)
    parts = []
    for q, (name, unit, k) in ENVELOPE_QUANTITIES.items():
        lo, hi = env.range_of(q)
        parts.append(f"{name} unknown" if lo != lo else f"{name} {k * lo:.3g}-{k * hi:.3g} {unit}")
    click.echo(f"fitted on {label}: " + ", ".join(parts))
    return replace(damper, envelope=env)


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


def _identify_zoo(
    tests, model, dataset, resistance, source, out_file, plot_dir, label: str, rule: str
) -> None:
    """``identify --model NAME`` for the models other than lugre, and ``--model all``."""
    import json

    import numpy as np

    from semiactive.ident.identification import DamperIdentifier
    from semiactive.ident.model_selection import RULES, ranked, select_model, selection_markdown
    from semiactive.io.files import strict_json
    from semiactive.models.dampers import DAMPER_MODELS, damper_toml

    n = sum(t.t.size for t in tests)
    selection: dict[str, Any] | None = None
    if model == "all":
        echo(f"fitting {len(DAMPER_MODELS)} models on {len(tests)} test(s), {n} samples, and "
              "cross-validating (this takes minutes) ...")  # fmt: skip
        scores, fs = select_model(tests, list(DAMPER_MODELS), progress=echo)
        table = selection_markdown(scores, fs)
        click.echo(table)
        for name, meaning in RULES.items():
            top = ranked(scores, name)[0]
            value = top.heldout if name == "heldout" else top.extrapolation_score
            click.echo(f"best by {meaning}: {top.model} ({value:.4f})")
        best = ranked(scores, rule)[0]
        if best.fit is None or not np.isfinite(best.heldout):
            raise InputError(
                "no model could be fitted and cross-validated: "
                + "; ".join(f"{s.model}: {s.failures}" for s in scores)
            )
        click.echo(f"kept (--select {rule}): {best.model}")
        ident, model = best.fit, best.model
        selection = {
            "table": table,
            "rule": rule,
            "folds": [f.__dict__ for f in fs],
            "scores": {s.model: {"heldout": s.heldout, "folds": s.folds, "failures": s.failures,
                                 "amplitudes": {f"{a:g} mm": e for a, e in s.amplitudes.items()},
                                 "growth_to_smaller": s.growth_to_smaller,
                                 "extrapolation_score": s.extrapolation_score,
                                 "train": None if s.fit is None else s.fit.mean_nrmse_,
                                 "aic": None if s.fit is None else s.fit.aic_,
                                 "bic": None if s.fit is None else s.fit.bic_}
                       for s in scores},
        }  # fmt: skip
        selection = json.loads(strict_json(selection))
    else:
        echo(f"identifying {model} from {len(tests)} test(s), {n} samples ...")
        ident = DamperIdentifier(model).fit(tests)
    _echo_fit(ident, getattr(type(ident.params_), "units", {}), "no interval")
    half = np.concatenate([np.diff(ident.predict_interval(t)[1:], axis=0)[0] / 2 for t in tests])
    click.echo(f"95 % interval of the model force from the parameters' uncertainty: median "
               f"+-{np.median(half):.3g} N, largest +-{np.max(half):.3g} N")  # fmt: skip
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
        tables["selection"] = {"rule": rule, **{
            m: {"mean_heldout_nrmse": v["heldout"], "growth_to_smaller": v["growth_to_smaller"],
                "extrapolation_score": v["extrapolation_score"]}
            for m, v in selection["scores"].items()}}  # fmt: skip
    text = damper_toml(_enveloped(ident.params_, label), **tables)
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
    texts = {} if selection is None else {"selection.md": selection["table"] + "\n"}
    _write(out_file, text, plot_dir, figs, texts)


def _write(out_file: str, text: str, plot_dir: str | None, figs: dict[str, bytes],
           texts: dict[str, str] | None = None) -> None:  # fmt: skip
    """Everything is computed: write the plots' folder (whole: ``figs`` and ``texts``) and then
    the parameter file ``out_file`` (``text``)."""
    from semiactive.io.files import ResultFolder, write_text_atomic

    if plot_dir:
        with ResultFolder(plot_dir, "identify", "--plots") as folder:
            for name, png in figs.items():
                folder.write_bytes(name, png)
            for name, page in (texts or {}).items():
                folder.write_text(name, page)
            write_text_atomic(out_file, text)
    else:
        write_text_atomic(out_file, text)
    click.echo(f"wrote {out_file}" + (f" and {len(figs)} plots in {plot_dir}" if plot_dir else ""))


@click.command()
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
