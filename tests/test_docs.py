"""The Examples sections of the docstrings run and give what they say."""

import doctest
import importlib

import pytest

MODULES = [
    "vehicles",
    "layout",
    "dampers",
    "roads",
    "controllers",
    "engine",
    "metrics",
    "identification",
    "adaptive",
    "hinf",
    "robust",
    "rigdata",
    "paper",
    "datasets",
    "registry",
    "io",
    "csvtable",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(f"semiactive.{name}")
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
