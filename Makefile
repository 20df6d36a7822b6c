# Two entry points on a fresh machine: `make demo` and `make test` (each sets up .venv first);
# `make check` is the fast tier for the inner loop (no 300-step walks, no slow analyses).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
SCENARIO ?= compass-passive-slope

.PHONY: demo test check benchmark peers clean

$(BIN)/bipedsim: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $@

demo: $(BIN)/bipedsim
	$(BIN)/bipedsim run $(SCENARIO) --json out/$(SCENARIO).json --record out/$(SCENARIO).rrd

test: $(BIN)/bipedsim
	$(BIN)/python -m pytest

check: $(BIN)/bipedsim
	$(BIN)/python -m pytest -m "not slow"

benchmark: $(BIN)/bipedsim
	$(BIN)/python benchmarks/loop_overhead.py

peers: $(BIN)/bipedsim
	$(BIN)/pip install --quiet -e ".[peers]"
	$(BIN)/python benchmarks/peers/compass_gait.py

clean:
	rm -rf $(VENV) out .pytest_cache
