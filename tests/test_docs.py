"""The Examples sections of the docstrings run and give what they say."""

import doctest
import importlib
import pkgutil

import pytest

import semiactive

MODULES = [
    "control.controllers",
    "models.dampers",
    "ident.datasets",
    "sim.engine",
    "control.hinf",
    "ident.identification",
    "core.jit",
    "core.layout",
    "analysis.metrics",
    "models.roads.deterministic",
    "models.roads.factory",
    "models.roads.paper",
    "models.roads.random",
    "models.roads.table",
    "control.robust",
    "models.vehicles",
    "sim.timegrid",
]
"""The modules whose docstrings hold examples (each is required to keep at least one)."""


# jit's example compiles a function defined in the doctest itself, which has no file to cache in
@pytest.mark.filterwarnings("ignore:compiled code is not cached on disk")
@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(f"semiactive.{name}")
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"semiactive.{name} has no docstring example left to run"
    assert result.failed == 0


def test_every_module_with_examples_is_run():
    """A module that gains examples is added to MODULES (a module without any is not listed,
    where its run would pass vacuously)."""
    finder = doctest.DocTestFinder()
    with_examples = set()
    for info in pkgutil.walk_packages(semiactive.__path__, "semiactive."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        if any(t.examples for t in finder.find(module)):
            with_examples.add(info.name.removeprefix("semiactive."))
    assert with_examples == set(MODULES)
