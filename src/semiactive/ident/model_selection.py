"""Choosing a damper model on held-out rig data.

Every model of :data:`semiactive.models.dampers.DAMPER_MODELS` is fitted
(:class:`~semiactive.ident.identification.DamperIdentifier`) on all tests (train NRMSE, AIC, BIC)
and
in group cross-validation folds, each fitted on some tests and scored on the others:

* **amplitude**: leave one stroke amplitude out (with the UTFSM data: fit on 25 mm, test on
  10 mm, and back);
* **frequency**: leave one excitation frequency out.

A test's amplitude [mm] and frequency [Hz] come from its name where it follows the UTFSM
pattern (``25mm0x1Hz...``), else from its stroke (half its range; its mid-stroke crossings).
The best model is the one with the lowest mean held-out NRMSE over all folds.
"""

from __future__ import annotations

import math
import re
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from semiactive.core.errors import InputError
from semiactive.core.interrupts import usable_cores
from semiactive.ident.identification import DamperIdentifier, IdentificationError, fit_mask, nrmse
from semiactive.ident.rigdata import RigTest
from semiactive.models.envelope import stroke_frequency

__all__ = [
    "RULES",
    "Fold",
    "ModelScore",
    "folds",
    "ranked",
    "rig_groups",
    "select_model",
    "selection_markdown",
]

_NAME_RE = re.compile(r"(\d+(?:x\d+)?)mm(\d+(?:x\d+)?)Hz", re.IGNORECASE)


def _number(text: str) -> float:
    return float(text.replace("x", "."))


def rig_groups(test: RigTest) -> tuple[float, float]:
    """``(amplitude [mm], frequency [Hz])`` of a rig test: from a UTFSM-style name, else from
    its stroke (half the range, rounded to 0.5 mm; the rate of its upward mid-stroke
    crossings, 2 significant digits; NaN with fewer than two)."""
    m = _NAME_RE.search(test.name)
    if m:
        return _number(m.group(1)), _number(m.group(2))
    amp = round(float(np.ptp(test.x)) / 2 * 1e3 * 2) / 2
    f = stroke_frequency(test.x, test.t)
    return amp, f if math.isnan(f) else float(f"{f:.2g}")


@dataclass(frozen=True)
class Fold:
    """One cross-validation fold: a name (``"25 mm -> 10 mm"``), its kind (``"amplitude"`` or
    ``"frequency"``) and the names of its training and test tests."""

    name: str
    kind: str
    train: tuple[str, ...]
    test: tuple[str, ...]


def folds(tests) -> list[Fold]:
    """Leave-one-amplitude-out and leave-one-frequency-out folds (a kind with one group, or
    with a test whose group is unknown, e.g. a random stroke, gives none; a split already
    made by an earlier fold is not repeated)."""
    groups = {t.name: rig_groups(t) for t in tests}
    out: list[Fold] = []
    for kind, i, unit in (("amplitude", 0, "mm"), ("frequency", 1, "Hz")):
        values = sorted({g[i] for g in groups.values()})
        if len(values) < 2 or any(math.isnan(v) for v in values):
            continue
        for held in values:
            train = tuple(n for n, g in groups.items() if g[i] != held)
            test = tuple(n for n, g in groups.items() if g[i] == held)
            if any(f.train == train and f.test == test for f in out):
                continue  # the same split as an earlier fold (e.g. 10 mm = the 1 Hz tests)
            rest = ", ".join(f"{v:g}" for v in values if v != held)
            out.append(Fold(f"{rest} {unit} -> {held:g} {unit}", kind, train, test))
    return out


@dataclass
class ModelScore:
    """One model's fits: on all tests (``fit``), per fold the mean training NRMSE, the mean
    and worst held-out NRMSE and each held-out test's (``None`` and a ``failures`` entry when
    the fold's fit was refused), and per stroke amplitude its error in and out of sample."""

    model: str
    fit: DamperIdentifier | None
    folds: dict = field(default_factory=dict)  # fold name -> {"train", "test", "worst", "tests"}
    failures: dict = field(default_factory=dict)  # "all" or fold name -> reason
    amplitudes: dict = field(default_factory=dict)  # amplitude [mm] -> {"fit", "heldout"}

    @property
    def heldout(self) -> float:
        """Mean held-out NRMSE over the folds (NaN if any fold failed)."""
        vals = [f["test"] for f in self.folds.values()]
        if not vals or len(self.failures):
            return math.nan
        return float(np.mean(vals))

    @property
    def growth_to_smaller(self) -> float:
        """How much the error at the smallest stroke amplitude grows when the model has to
        extrapolate to it: the mean NRMSE of those tests held out (fitted on the larger
        strokes only) over theirs in the fit on all tests. NaN without two amplitudes."""
        if len(self.amplitudes) < 2:
            return math.nan
        small = self.amplitudes[min(self.amplitudes)]  # NaN where its fold was refused
        return small["heldout"] / small["fit"] if small["fit"] > 0.0 else math.nan

    @property
    def extrapolation_score(self) -> float:
        """The selection rule that penalises extrapolation to smaller strokes: the mean
        held-out NRMSE times :attr:`growth_to_smaller` where that is above 1 (a model whose
        error does not grow is not rewarded); NaN where either is."""
        growth = self.growth_to_smaller
        return math.nan if math.isnan(growth) else self.heldout * max(1.0, growth)


RULES = {"heldout": "lowest mean held-out NRMSE",
         "extrapolation": "lowest mean held-out NRMSE times the error's growth when "
                          "extrapolating to the smallest strokes"}  # fmt: skip
"""The rules :func:`ranked` orders models by: the name, and what it means."""


def ranked(scores, rule: str = "heldout") -> list:
    """``scores`` best first by ``rule`` (:data:`RULES`): ``"heldout"``,
    :attr:`ModelScore.heldout`; ``"extrapolation"``, :attr:`ModelScore.extrapolation_score`.
    A model without a score (NaN) comes last."""
    if rule not in RULES:
        raise InputError(f"unknown selection rule {rule!r} (choose {', '.join(RULES)})")

    def key(sc):
        v = sc.heldout if rule == "heldout" else sc.extrapolation_score
        return (math.isnan(v), v)

    return sorted(scores, key=key)


def _amplitude_errors(sc: ModelScore, tests, fs: list[Fold]) -> dict:
    """Per stroke amplitude [mm] of the tests: the mean NRMSE of its tests in the fit on all
    tests and held out (the amplitude fold that leaves exactly them out); NaN where the fit or
    that fold was refused or there is no such fold."""
    groups: dict[float, list[str]] = {}
    for t in tests:
        groups.setdefault(rig_groups(t)[0], []).append(t.name)
    out = {}
    for amp, names in sorted(groups.items()):
        fold = next((f for f in fs if f.kind == "amplitude" and set(f.test) == set(names)), None)
        if sc.fit is None or fold is None or fold.name not in sc.folds:
            out[amp] = {"fit": math.nan, "heldout": math.nan}
            continue
        out[amp] = {
            "fit": float(np.mean([sc.fit.nrmse_[n] for n in names])),
            "heldout": float(np.mean(list(sc.folds[fold.name]["tests"].values()))),
        }
    return out


def _scores(fit: DamperIdentifier, tests, burn_in: float) -> list[float]:
    out = []
    for t in tests:
        m = fit_mask(t, burn_in)
        out.append(nrmse(fit.predict(t)[m], t.force[m]))
    return out


SLOW_MODELS = ("bouc-wen",)
"""Models whose fits take longest (nonlinear least squares in all their parameters): their
fits start first."""

_TESTS: dict[str, RigTest] = {}
"""A worker process's tests by name (set by :func:`_start_worker`)."""


def _start_worker(tests, threads: int) -> None:
    """A worker's tests, and its share of the threads: numba's and BLAS's (the workers' BLAS
    threads would otherwise contend for the same cores)."""
    import numba
    from threadpoolctl import threadpool_limits

    _TESTS.clear()
    _TESTS.update({t.name: t for t in tests})
    numba.set_num_threads(threads)
    threadpool_limits(threads)


def _fit_task(model: str, burn_in: float, train: tuple[str, ...], test: tuple[str, ...],
              tests: dict[str, RigTest] | None = None):  # fmt: skip
    """One fit of :func:`select_model`: ``(fit, scores on test, None)`` or ``(None, None, the
    reason it was refused)``, then its wall time [s] and the warnings it gave (category,
    message)."""
    tests = _TESTS if tests is None else tests
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:  # given back to the caller's process
        warnings.simplefilter("always")
        out: tuple[DamperIdentifier | None, list[float] | None, str | None]
        try:
            fit = DamperIdentifier(model, burn_in=burn_in).fit([tests[n] for n in train])
            out = fit, _scores(fit, [tests[n] for n in test], burn_in), None
        except IdentificationError as exc:
            out = None, None, str(exc)
    said = [(w.category, str(w.message)) for w in caught]
    return *out, time.perf_counter() - t0, said


def select_model(tests, models, burn_in: float = 0.5,
                 progress: Callable[[str], None] | None = None,
                 workers: int | None = None) -> tuple[list, list]:  # fmt: skip
    """Fit every model of ``models`` on all ``tests`` and in every fold of :func:`folds`.

    The fits run in ``workers`` processes (default: one per CPU, at most one per fit; 1: in
    this process), numba's threads shared out among them; ``progress(line)`` hears of each
    fit as it ends.

    Returns ``(scores, folds)``: a :class:`ModelScore` per model, best (lowest mean held-out
    NRMSE) first, and the folds. A refused fit (:class:`IdentificationError`) is a failure
    with its reason, never a score.
    """
    tests = list(tests)
    by_name = {t.name: t for t in tests}
    if len(by_name) != len(tests):
        raise InputError("model selection needs tests with distinct names")
    fs = folds(tests)
    everything = tuple(by_name)
    tasks: list[tuple[str, Fold | None, tuple[str, ...], tuple[str, ...]]]
    tasks = [(m, None, everything, ()) for m in models]
    tasks += [(m, f, f.train, f.test) for m in models for f in fs]
    tasks.sort(key=lambda task: task[0] not in SLOW_MODELS)  # stable: the slow ones first
    results: dict = {}

    def done(task, out) -> None:
        model, fold = task[0], task[1]
        results[(model, None if fold is None else fold.name)] = out
        what = f"all {len(tests)} tests" if fold is None else fold.name
        for category, message in out[4]:
            warnings.warn(f"{model} on {what}: {message}", category, stacklevel=3)
        if progress:
            status = "refused" if out[2] is not None else "fitted"
            progress(f"[{len(results)}/{len(tasks)}] {model}: {what}: {status} in {out[3]:.0f} s")

    if workers is None:
        workers = min(usable_cores(), len(tasks))
    if workers < 1:
        raise InputError(f"workers must be >= 1, got {workers}")
    if workers == 1:
        for task in tasks:
            done(task, _fit_task(task[0], burn_in, task[2], task[3], by_name))
    else:
        import concurrent.futures as cf

        import numba

        from semiactive.core.interrupts import worker_pool

        # (numba's configured count: get_num_threads would start its threads before the fork)
        threads = max(1, numba.config.NUMBA_NUM_THREADS // workers)  # type: ignore[attr-defined]
        with worker_pool(workers, _start_worker, (tests, threads)) as pool:
            futures = {pool.submit(_fit_task, t[0], burn_in, t[2], t[3]): t for t in tasks}
            for fut in cf.as_completed(futures):
                done(futures[fut], fut.result())
    scores = []
    for model in models:
        sc = ModelScore(model, None)
        fit, _, reason, *_ = results[(model, None)]
        if reason is None:
            sc.fit = fit
        else:
            sc.failures["all"] = reason
        for fold in fs:
            f, s, reason, *_ = results[(model, fold.name)]
            if reason is not None:
                sc.failures[fold.name] = reason
                continue
            sc.folds[fold.name] = {"train": f.mean_nrmse_, "test": float(np.mean(s)),
                                   "worst": float(np.max(s)),
                                   "tests": dict(zip(fold.test, s, strict=True))}  # fmt: skip
        sc.amplitudes = _amplitude_errors(sc, tests, fs)
        scores.append(sc)
    return ranked(scores), fs


def selection_markdown(scores, fs) -> str:
    """The model-selection table: per model its parameters, train NRMSE, each fold's held-out
    NRMSE, their mean, the NRMSE of each stroke amplitude in the fit on all tests and held
    out, the growth when extrapolating to the smallest strokes, the penalised score of the
    ``"extrapolation"`` rule, the model's rank by each rule, and AIC and BIC (differences
    from the best)."""
    fitted = [s for s in scores if s.fit is not None]
    aic0 = min((s.fit.aic_ for s in fitted), default=0.0)
    bic0 = min((s.fit.bic_ for s in fitted), default=0.0)
    amps = sorted({a for s in scores for a in s.amplitudes})
    rank = {rule: {s.model: i + 1 for i, s in enumerate(ranked(scores, rule))} for rule in RULES}

    def num(v: float) -> str:
        return "n/a" if math.isnan(v) else f"{v:.4f}"

    head = ["model", "parameters", "train NRMSE"] + [f"test {f.name}" for f in fs]
    head += ["mean held-out"] + [f"{a:g} mm fit / held-out" for a in amps]
    head += ["growth to smaller strokes", "penalised", "rank (held-out)",
             "rank (penalised)", "dAIC", "dBIC"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for s in scores:
        cells = [s.model]
        if s.fit is None:
            cells += ["n/a", "refused"]
        else:
            cells += [str(s.fit.n_params_), f"{s.fit.mean_nrmse_:.4f}"]
        for f in fs:
            r = s.folds.get(f.name)
            cells.append("refused" if r is None else f"{r['test']:.4f}")
        cells.append(num(s.heldout))
        for a in amps:
            e = s.amplitudes.get(a, {"fit": math.nan, "heldout": math.nan})
            cells.append(f"{num(e['fit'])} / {num(e['heldout'])}")
        cells += [
            num(s.growth_to_smaller),
            num(s.extrapolation_score),
            str(rank["heldout"][s.model]),
            str(rank["extrapolation"][s.model]),
        ]
        if s.fit is None:
            cells += ["n/a", "n/a"]
        else:
            cells += [f"{s.fit.aic_ - aic0:.0f}", f"{s.fit.bic_ - bic0:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
