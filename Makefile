# ldips — common tasks. `make demo` and `make test` work on a fresh machine:
# both create .venv and install the package with its extras on first use.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
LDIPS  := $(VENV)/bin/ldips
STAMP  := $(VENV)/.installed
SHARED ?= ../shared

.PHONY: install test test-slow conformance demo bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e ".[all]"
	touch $(STAMP)

# The default suite (slow experiments excluded), then the public conformance cases.
test: install
	$(PY) -m pytest -q
	$(MAKE) --no-print-directory conformance

conformance: install
	@if [ -x "$(SHARED)/conformance/run.sh" ] || [ -f "$(SHARED)/conformance/run.sh" ]; then \
		bash $(SHARED)/conformance/run.sh $(abspath $(LDIPS)); \
	else echo "conformance: $(SHARED)/conformance not found; set SHARED=path/to/shared"; exit 1; fi

test-slow: install
	$(PY) -m pytest -q -m slow

demo: install
	@echo "== ldips check sketches/kick.asp"
	$(LDIPS) check -v sketches/kick.asp demos/kick.csv
	@echo "== ldips eval sketches/kick_program.asp demos/kick_test.csv"
	$(LDIPS) eval sketches/kick_program.asp demos/kick_test.csv

bench: install
	$(PY) benchmarks/bench_eval.py

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache .hypothesis
