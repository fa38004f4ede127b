# Fresh machine: `make demo` (set up + main job) and `make test` (set up + tests).
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-all docs bench figures robustness efficiency clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[sim,test,docs]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wbc-modes demo

test: $(STAMP)
	$(PY) -m pytest -m "not slow" -q -n auto

test-all: $(STAMP)
	$(PY) -m pytest -q -n auto

# The documentation site (guides, reports, the API reference from the docstrings) into site/; strict: a broken
# link or a docstring that does not match its signature fails the build.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[sim,test,bench]"
	$(PY) bench/run.py

figures: $(STAMP)
	$(VENV)/bin/wbc-modes figures

# The robustness report (docs/robustness.md + heat maps in docs/robustness/); a re-run resumes the sweep.
# ROBUSTNESS_SPEC=docs/robustness_sweep_reduced.toml for the reduced grid the committed report was made with.
ROBUSTNESS_SPEC ?= docs/robustness_sweep.toml
robustness: $(STAMP)
	$(VENV)/bin/wbc-modes sweep $(ROBUSTNESS_SPEC) --out docs/robustness --report docs/robustness.md

# The swing's energy bound beside the measured elastic / rigid runs and figures (docs/efficiency.md, stamped with
# its commit): ≈ 15 min on 2 cores.
efficiency: $(STAMP)
	$(PY) -m sim.efficiency_report --energies 10 11 12 14 --clearances 0.005 0.01 0.015 0.02 --run-energies 10 12 14 --figures

clean:
	rm -rf $(VENV) logs/* .pytest_cache site
