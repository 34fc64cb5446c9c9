# ldips — common tasks. `make demo` and `make test` work on a fresh machine:
# both create .venv and install the package with its extras on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
LDIPS  := $(VENV)/bin/ldips
STAMP  := $(VENV)/.installed
SHARED ?= ../shared

.PHONY: install test test-slow typecheck conformance mutation demo bench reproduce reproduce-quick clean

install: $(STAMP)

$(STAMP): pyproject.toml setup.py
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[all]"
	@# An editable install does not carry the wheel's ldips_gym.pth (setup.py): put it in place,
	@# so gymnasium.make("ldips/...") works here as after `pip install ldips`.
	$(PY) -m ldips.envs.gym
	touch $(STAMP)

# The default suite (slow experiments excluded) on two processes, then the public
# conformance cases. --dist loadfile keeps a file's tests in one process, so a
# module's fixture (the tiny reproduction, minutes) is made once.
test: install
	$(PY) -m pytest -q -n 2 --dist loadfile --durations=15
	$(MAKE) --no-print-directory typecheck
	$(MAKE) --no-print-directory conformance

# mypy over ldips/ (configuration in pyproject.toml; 0 errors is the bar).
typecheck: install
	$(PY) -m mypy

# The conformance cases live outside the project (../shared, as in CI). On a
# clone without them the step says it was skipped and succeeds; CI sets
# REQUIRE_CONFORMANCE=1 (.ci/run), so there a missing ../shared fails.
conformance: install
	@if [ -f "$(SHARED)/conformance/run.sh" ]; then \
		bash $(SHARED)/conformance/run.sh $(abspath $(LDIPS)); \
	elif [ -n "$(REQUIRE_CONFORMANCE)" ]; then \
		echo "conformance: $(SHARED)/conformance not found (REQUIRE_CONFORMANCE is set); set SHARED=path/to/shared"; exit 1; \
	else echo "conformance: skipped: $(SHARED)/conformance not found (set SHARED=path/to/shared to run it)"; fi

test-slow: install
	$(PY) -m pytest -q -m slow

# Mutation testing (mutmut) of the core stages, each against its own fast test
# files, in copies under out/mutation/ (docs/benchmarks.md: scores and times).
# Hours for every mutant on 2 cores: MUTATION_ARGS="--sample 150" samples each
# stage, "--stage repair" runs one; a second run retries only changed functions.
MUTATION_ARGS ?=
mutation: install
	nice -n 10 $(PY) tests/mutants/mutation.py $(MUTATION_ARGS)

# The main job on bundled data: synthesize the paper's Figure-1 kick sketch and
# the soccer attacker from recorded demonstrations, judge them on fresh rows
# and in the simulator.
demo: install
	@mkdir -p out
	@echo "== ldips synth sketches/kick.asp demos/kick.csv   (L1 + L2: thresholds and a feature)"
	$(LDIPS) synth sketches/kick.asp demos/kick.csv -o out/kick.asp
	@echo "== ldips eval out/kick.asp demos/kick_test.csv   (fresh rows)"
	$(LDIPS) eval out/kick.asp demos/kick_test.csv
	@echo "== ldips synth sketches/attacker.asp demos/attacker.csv   (10 recorded trajectories)"
	$(LDIPS) synth sketches/attacker.asp demos/attacker.csv -o out/attacker.asp
	@echo "== ldips run --env soccer-attacker out/attacker.asp --episodes 2000"
	$(LDIPS) run --env soccer-attacker out/attacker.asp --episodes 2000

# The paper's evaluation (docs/reproduce.md): tables, plots and synthesis costs in
# results/, every number from a cell the run computed (cached in results/.cache,
# so an interrupted run resumes). Hours on 2 cores.
reproduce: install
	nice -n 10 $(PY) -m ldips.reproduce --scale full --out results
	$(PY) -m ldips.reproduce --readme --out results

# The same at small sizes, a few minutes: out/reproduce-quick/ (not committed).
reproduce-quick: install
	nice -n 10 $(PY) -m ldips.reproduce --scale quick --out out/reproduce-quick

bench: install
	$(PY) benchmarks/bench_eval.py
	$(PY) benchmarks/bench_synth.py

# Everything the build and the tools leave (the venv too): a build/ copy of the
# package would double every search of the tree.
clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .hypothesis .mypy_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
