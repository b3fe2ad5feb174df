# Two commands: `make run` (the main job on the embedded default config) and `make test` (the whole test suite).
VENV := .venv
PY := $(VENV)/bin/python
CONFIG ?= quick
CORES ?= 2

.PHONY: bootstrap run test test-fast test-slow benchmarks clean

bootstrap:
	@bash environment/bootstrap.sh

run: bootstrap
	$(VENV)/bin/snakemake --profile workflow/profiles/default --configfile workflow/config/$(CONFIG).yaml --cores $(CORES)

# Two stages: the fast suite (one test file per core), then the slow physics checks (coupled DEM, engine
# cross-checks, workflow smoke run), one at a time: they run their own engines side by side and time their kills.
# The slow stage lists its 15 slowest tests: where CI's 25-minute budget goes.
test: bootstrap
	$(PY) -m pytest -m "not slow" -q -n $(CORES) --dist loadfile
	$(PY) -m pytest -m slow -q --durations=15 || [ $$? -eq 5 ]

test-fast: bootstrap
	$(PY) -m pytest -m "not slow" -q -n $(CORES) --dist loadfile

test-slow: bootstrap
	$(PY) -m pytest -m slow -q

# Every benchmark, then BENCHMARKS.md rendered from their result files (`run_all.py --render` renders only).
benchmarks: bootstrap
	$(PY) benchmarks/run_all.py

clean:
	rm -rf results .snakemake
