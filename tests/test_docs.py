"""The examples in the core's docstrings run as written (from the repository's root, where
``make test`` runs, so that ``../shared/data`` is the shared meshes)."""

import doctest
import inspect
import importlib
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


def test_every_module_with_public_names_has_an_example():
    modules = {obj.__module__ for _, obj in _public()}
    for name in sorted(modules):
        tests = doctest.DocTestFinder().find(importlib.import_module(name))
        assert sum(len(t.examples) for t in tests) >= 3, name


def _public():
    for name in sorted(core.__all__ if hasattr(core, "__all__") else dir(core)):
        obj = getattr(core, name)
        if name.startswith("_") or not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if inspect.isclass(obj) and issubclass(obj, Exception):
            continue
        yield name, obj


@pytest.mark.parametrize("name, obj", list(_public()), ids=[n for n, _ in _public()])
def test_every_public_definition_has_numpydoc_sections(name, obj):
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        assert "Attributes\n---" in doc or "Parameters\n---" in doc, name
        return
    parameters = [p for p in inspect.signature(obj).parameters if p not in ("self",)]
    assert "Returns\n---" in doc or "Yields\n---" in doc, name
    if parameters:
        assert "Parameters\n---" in doc, name
        for p in parameters:
            kind = inspect.signature(obj).parameters[p].kind
            listed = p if kind is not inspect.Parameter.VAR_KEYWORD else "**" + p
            assert listed in doc, f"{name}: {p} is not described"
