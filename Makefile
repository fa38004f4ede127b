# Fresh machine: `make demo` (set up + main job) and `make test` (set up + tests).  The set-up compiles the numba
# kernels once (sim/warmup.py), so that the first runs load them instead of compiling them in every process.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test test-all docs bench figures robustness robustness-full range reports efficiency a1 clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[sim,test,docs]"
	env -u PYTHONDONTWRITEBYTECODE $(PY) -m sim.warmup
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/wbc-modes demo

# Bytecode is cached for the tests even where the environment sets PYTHONDONTWRITEBYTECODE: every worker and
# every command a test starts would otherwise compile the project's modules (and pytest rewrite the tests) again.
test: $(STAMP)
	env -u PYTHONDONTWRITEBYTECODE $(PY) -m pytest -m "not slow" -q -n auto --dist worksteal

test-all: $(STAMP)
	env -u PYTHONDONTWRITEBYTECODE $(PY) -m pytest -q -n auto --dist worksteal

# The documentation site (guides, reports, the API reference from the docstrings) into site/; strict: a broken
# link or a docstring that does not match its signature fails the build.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

bench: $(STAMP)
	$(PY) -m pip install --quiet -e ".[sim,test,bench]"
	$(PY) bench/run.py

figures: $(STAMP)
	$(VENV)/bin/wbc-modes figures

# The robustness report (docs/robustness.md + heat maps in docs/robustness/, the reduced grid), and the full
# grid (docs/robustness_full/, ≈ 1 h on 2 cores); --refresh re-runs the rows an older commit made, and resumes.
robustness: $(STAMP)
	$(VENV)/bin/wbc-modes sweep docs/robustness_sweep_reduced.toml --out docs/robustness --report docs/robustness.md --refresh

robustness-full: $(STAMP)
	$(VENV)/bin/wbc-modes sweep docs/robustness_sweep.toml --out docs/robustness_full --report docs/robustness_full/robustness.md --refresh

# The range runs (docs/range/*_default_20.json: both gaits at 9.5-20 J, 20 s, with the rigid baseline) and the
# range figures and table (the table is printed for docs/range.md): ≈ 20 min on 2 cores.
RANGE_ENERGIES := 9.5 10 11 12 13 14 15 16 17 18 19 20
range: $(STAMP)
	for g in trot pronk; do for e in $(RANGE_ENERGIES); do \
	  $(VENV)/bin/wbc-modes run $$g --energy $$e --duration 20 --option baseline=true --no-record --no-progress \
	    --json docs/range/$${g}_$${e}_default_20.json || exit 1; done; done
	$(PY) docs/range/make_range.py docs/range/*_default_20.json
	$(PY) docs/range/make_limits.py

# Every committed report (the sweeps of sim/reports.py's registry re-run where older code made their rows; hours
# on 2 cores, resumable), then their provenance: which commits their runs were made at.
reports: efficiency range a1 bench
	$(PY) -m sim.reports --run --render

# The swing's energy bound beside the measured elastic / rigid runs and figures (docs/efficiency.md, stamped with
# its commit), and which of the swing problem's assumptions binds: ≈ 45 min on 2 cores.
efficiency: $(STAMP)
	$(PY) -m sim.efficiency_report --energies 10 11 12 14 --clearances 0.005 0.01 0.015 0.02 --run-energies 10 12 14 --path-weights 1 5 20 --figures

# The planar A1's 20 s trots and pronks at 0.45-0.65 m/s, with and without the speed loop (docs/robots/a1_runs.json,
# each row with its commit): ≈ 6 min on 2 cores.
a1: $(STAMP)
	$(PY) docs/robots/make_a1_runs.py

clean:
	rm -rf $(VENV) logs/* .pytest_cache site
