"""The README's core example runs as written, with nothing given to it (on the data it names)."""

import os
import re

from conftest import DATA, ROOT


def test_the_core_example_in_the_readme_runs(monkeypatch):
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    (code,) = re.findall(r"```python\n(import core.*?)```", text, flags=re.S)
    monkeypatch.chdir(DATA)
    scope = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["remeshed"].pure_quad
