"""The core must run without Blender and import itself only relatively."""

import ast
import os
import sys

from conftest import ROOT

BLENDER_MODULES = {"bpy", "bmesh", "mathutils", "gpu", "bgl", "blf", "bpy_extras", "idprop"}


def _imports(path):
    tree = ast.parse(open(path, encoding="utf-8").read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, 0
        elif isinstance(node, ast.ImportFrom):
            yield node.lineno, node.module or "", node.level


def test_core_has_no_blender_and_no_absolute_self_import():
    core_dir = os.path.join(ROOT, "core")
    problems = []
    files = [os.path.join(d, f) for d, _, fs in os.walk(core_dir) for f in fs if f.endswith(".py")]
    assert len(files) > 5
    for path in files:
        for line, module, level in _imports(path):
            top = module.split(".")[0]
            if level == 0 and top in BLENDER_MODULES:
                problems.append(f"{path}:{line} imports Blender module {module}")
            if level == 0 and top == "core":
                problems.append(f"{path}:{line} imports the core by absolute name")
            if level == 0 and top not in {"numpy", "scipy", "__future__"} and top not in sys.stdlib_module_names:
                problems.append(f"{path}:{line} imports third-party module {module}")
    assert not problems, "\n".join(problems)

