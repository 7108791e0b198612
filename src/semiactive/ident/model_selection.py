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
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from semiactive.core.errors import InputError
from semiactive.ident.identification import DamperIdentifier, IdentificationError, fit_mask, nrmse
from semiactive.ident.rigdata import RigTest

__all__ = ["Fold", "ModelScore", "folds", "rig_groups", "select_model", "selection_markdown"]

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
    x = test.x - 0.5 * (test.x.max() + test.x.min())
    up = np.flatnonzero((x[:-1] < 0.0) & (x[1:] >= 0.0))  # upward crossings of mid-stroke
    if up.size < 2:
        return amp, math.nan
    f = (up.size - 1) / (test.t[up[-1]] - test.t[up[0]])
    return amp, float(f"{f:.2g}")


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
    """One model's fits: on all tests (``fit``), and per fold the mean training NRMSE, the
    mean and worst held-out NRMSE (``None`` and a ``failures`` entry when the fold's fit was
    refused)."""

    model: str
    fit: DamperIdentifier | None
    folds: dict = field(default_factory=dict)  # fold name -> {"train", "test", "worst"}
    failures: dict = field(default_factory=dict)  # "all" or fold name -> reason

    @property
    def heldout(self) -> float:
        """Mean held-out NRMSE over the folds (NaN if any fold failed)."""
        vals = [f["test"] for f in self.folds.values()]
        if not vals or len(self.failures):
            return math.nan
        return float(np.mean(vals))


def _scores(fit: DamperIdentifier, tests, burn_in: float) -> list[float]:
    out = []
    for t in tests:
        m = fit_mask(t, burn_in)
        out.append(nrmse(fit.predict(t)[m], t.force[m]))
    return out


def select_model(tests, models, burn_in: float = 0.5,
                 progress: Callable[[str], None] | None = None) -> tuple[list, list]:  # fmt: skip
    """Fit every model of ``models`` on all ``tests`` and in every fold of :func:`folds`.

    Returns ``(scores, folds)``: a :class:`ModelScore` per model, best (lowest mean held-out
    NRMSE) first, and the folds. A refused fit (:class:`IdentificationError`) is a failure
    with its reason, never a score.
    """
    tests = list(tests)
    by_name = {t.name: t for t in tests}
    if len(by_name) != len(tests):
        raise InputError("model selection needs tests with distinct names")
    fs = folds(tests)
    scores = []
    for model in models:
        sc = ModelScore(model, None)
        if progress:
            progress(f"{model}: all {len(tests)} tests ...")
        try:
            sc.fit = DamperIdentifier(model, burn_in=burn_in).fit(tests)
        except IdentificationError as exc:
            sc.failures["all"] = str(exc)
        for fold in fs:
            if progress:
                progress(f"{model}: {fold.name} ...")
            try:
                f = DamperIdentifier(model, burn_in=burn_in).fit([by_name[n] for n in fold.train])
            except IdentificationError as exc:
                sc.failures[fold.name] = str(exc)
                continue
            s = _scores(f, [by_name[n] for n in fold.test], burn_in)
            sc.folds[fold.name] = {"train": f.mean_nrmse_, "test": float(np.mean(s)),
                                   "worst": float(np.max(s))}  # fmt: skip
        scores.append(sc)
    scores.sort(key=lambda s: (math.isnan(s.heldout), s.heldout))
    return scores, fs


def selection_markdown(scores, fs) -> str:
    """The model-selection table: per model its parameters, train NRMSE, each fold's held-out
    NRMSE, their mean, AIC and BIC (differences from the best)."""
    fitted = [s for s in scores if s.fit is not None]
    aic0 = min((s.fit.aic_ for s in fitted), default=0.0)
    bic0 = min((s.fit.bic_ for s in fitted), default=0.0)
    head = ["model", "parameters", "train NRMSE"] + [f"test {f.name}" for f in fs]
    head += ["mean held-out", "dAIC", "dBIC"]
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
        cells.append("n/a" if math.isnan(s.heldout) else f"{s.heldout:.4f}")
        if s.fit is None:
            cells += ["n/a", "n/a"]
        else:
            cells += [f"{s.fit.aic_ - aic0:.0f}", f"{s.fit.bic_ - bic0:.0f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
