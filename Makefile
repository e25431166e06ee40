# One task runner. Every target sets up what it needs (virtual environments under .venv/).
#   make demo       the main job: build and install the extension into a throwaway Blender
#                   user folder, run the pipeline headless on Suzanne, save a .blend, render
#   make demo-core  the same steps with the core alone, on a shared mesh, writing files
#   make test       every test: the core on Python 3.11 (numpy 1.26, as in Blender 4.5) and 3.13
#                   (numpy 2), then the extension inside Blender 4.5 LTS and Blender 5.3
#   make extension  the extension zips, one per Blender Python and platform, into dist/
#   make bench      the benchmarks of the core
#   make bench-remesh  quad remeshers side by side (this project, QuadriFlow, Instant Meshes)

# pyenv's interpreters are taken directly: its shims refuse versions that are not selected.
find_python = $(or $(shell ls -d $$(pyenv root 2>/dev/null)/versions/$(1)*/bin/python$(1) 2>/dev/null | sort -V | tail -n 1),$(shell command -v python$(1)))
PY311 ?= $(call find_python,3.11)
PY313 ?= $(call find_python,3.13)

VENV311 := .venv/py311
VENV313 := .venv/py313
# Blender as a Python module; these environments hold bpy and pytest only (no scipy),
# so the extension's bundled wheels are what runs.
BLENDER45 := .venv/blender45
BLENDER53 := .venv/blender53
BENCH := .venv/bench-remesh
BL_SCRIPTS := $(BLENDER45)/lib/python3.11/site-packages/bpy/4.5/scripts
SOURCES := manifest.toml tools/build_extension.py $(shell find core directional_addon -name '*.py')

.PHONY: demo demo-core test test-core311 test-core313 test-blender45 test-blender53 extension bench bench-remesh clean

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

$(BLENDER45)/ready: requirements/blender45.txt
	rm -rf $(BLENDER45)
	$(PY311) -m venv $(BLENDER45)
	$(BLENDER45)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements/blender45.txt
	touch $@

$(BLENDER53)/ready: requirements/blender53.txt
	@test -n "$(PY313)" || { echo "Python 3.13 not found; set PY313=/path/to/python3.13"; exit 1; }
	rm -rf $(BLENDER53)
	$(PY313) -m venv $(BLENDER53)
	$(BLENDER53)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements/blender53.txt
	touch $@

dist/.built: $(SOURCES) $(VENV311)/ready $(BLENDER45)/ready
	$(VENV311)/bin/python tools/build_extension.py \
		--blender-ext $(BL_SCRIPTS)/addons_core/bl_pkg/cli/blender_ext.py \
		--valid-tags $(BL_SCRIPTS)/modules/_bpy_internal/extensions/tags.py
	touch $@

extension: dist/.built

demo: dist/.built $(BLENDER45)/ready
	$(BLENDER45)/bin/python scripts/headless_pipeline.py -- \
		--install "$$(ls dist/*-py311-linux_x64.zip | tail -n 1)" --output out/pipeline

demo-core: $(VENV311)/ready
	$(VENV311)/bin/python scripts/demo_core.py

test: test-core311 test-core313 test-blender45 test-blender53

test-core311: $(VENV311)/ready
	$(VENV311)/bin/python -m pytest tests -q

test-core313: $(VENV313)/ready
	$(VENV313)/bin/python -m pytest tests -q

test-blender45: dist/.built $(BLENDER45)/ready
	$(BLENDER45)/bin/python -m pytest blender_tests -q

test-blender53: dist/.built $(BLENDER53)/ready
	$(BLENDER53)/bin/python -m pytest blender_tests -q

$(BENCH)/ready: requirements/bench-remesh.txt
	rm -rf $(BENCH)
	$(PY311) -m venv $(BENCH)
	$(BENCH)/bin/python -m pip install --quiet --disable-pip-version-check -r requirements/bench-remesh.txt
	touch $@

bench-remesh: $(BENCH)/ready
	$(BENCH)/bin/python bench/bench_remesh.py
	$(BENCH)/bin/python bench/bench_remesh.py dense

bench: $(VENV311)/ready
	$(VENV311)/bin/python bench/bench_foundation.py
	$(VENV311)/bin/python bench/bench_design.py
	$(VENV311)/bin/python bench/bench_integration.py
	$(VENV311)/bin/python bench/bench_rounding.py

clean:
	rm -rf .venv out dist build
