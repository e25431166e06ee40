"""The examples in the core's docstrings run as written (from the repository's root, where
``make test`` runs, so that ``../shared/data`` is the shared meshes)."""

import doctest
import importlib
import os
import pkgutil

import pytest

import core
from conftest import ROOT

MODULES = sorted(m.name for m in pkgutil.iter_modules(core.__path__, "core."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, monkeypatch):
    monkeypatch.chdir(ROOT)
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_the_restructured_modules_have_examples():
    for name in ("field_design", "quad_density", "robust_integration", "vertex_placement"):
        tests = doctest.DocTestFinder().find(importlib.import_module("core." + name))
        assert sum(len(t.examples) for t in tests) >= 5, name
