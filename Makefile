# One task runner. Every target sets up what it needs (virtual environments under .venv/).
#   make demo   the main job (a core demo on a shared mesh until the Blender layer lands)
#   make test   every test, on Python 3.11 (numpy 1.26, as in Blender 4.5) and 3.13 (numpy 2)
#   make bench  the benchmarks

# pyenv's interpreters are taken directly: its shims refuse versions that are not selected.
find_python = $(or $(shell ls -d $$(pyenv root 2>/dev/null)/versions/$(1)*/bin/python$(1) 2>/dev/null | sort -V | tail -n 1),$(shell command -v python$(1)))
PY311 ?= $(call find_python,3.11)
PY313 ?= $(call find_python,3.13)

VENV311 := .venv/py311
VENV313 := .venv/py313

.PHONY: demo test test-core311 test-core313 bench clean

$(VENV311)/ready: requirements/core-py311.txt requirements/test.txt
	rm -rf $(VENV311)
	$(PY311) -m venv $(VENV311)
	$(VENV311)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements/core-py311.txt -r requirements/test.txt
	touch $@

$(VENV313)/ready: requirements/core-py313.txt requirements/test.txt
	@test -n "$(PY313)" || { echo "Python 3.13 not found (pyenv provides it on these machines); set PY313=/path/to/python3.13"; exit 1; }
	rm -rf $(VENV313)
	$(PY313) -m venv $(VENV313)
	$(VENV313)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements/core-py313.txt -r requirements/test.txt
	touch $@

demo: $(VENV311)/ready
	$(VENV311)/bin/python scripts/demo_core.py

test: test-core311 test-core313

test-core311: $(VENV311)/ready
	$(VENV311)/bin/python -m pytest tests -q

test-core313: $(VENV313)/ready
	$(VENV313)/bin/python -m pytest tests -q

bench: $(VENV311)/ready
	$(VENV311)/bin/python bench/bench_foundation.py
	$(VENV311)/bin/python bench/bench_design.py

clean:
	rm -rf .venv out dist
