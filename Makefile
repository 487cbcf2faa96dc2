# Quick start: `make serve` runs the service (HOST=127.0.0.1 PORT=8000 by default: `make serve PORT=8080`),
# `make test` runs the tests. Each creates .venv if missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: serve test browser openapi bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e '.[test]'
	touch $(VENV)/.installed $@

serve: $(VENV)/.installed
	$(BIN)/uvicorn service.app:app --http service.protocol:ServiceProtocol --host $(HOST) --port $(PORT) --no-access-log

# Debian's Chromium for the browser test (tests/browser), installed with apt-get when missing.
browser:
	scripts/install-browser

test: $(VENV)/.installed-test browser
	$(BIN)/python -m pytest

openapi: $(VENV)/.installed
	$(BIN)/python -m openapi.generate

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/pip install -e '.[test,bench]'
	touch $(VENV)/.installed $(VENV)/.installed-test $@

bench: $(VENV)/.installed-bench
	$(BIN)/python -m benchmarks.linkage_accuracy
	$(BIN)/python -m benchmarks.plan_latency
	$(BIN)/python -m benchmarks.presets
	$(BIN)/python -m benchmarks.serialization
	$(BIN)/python -m benchmarks.planner_comparison
	$(BIN)/python -m benchmarks.min_jerk_speed
	$(BIN)/python -m benchmarks.simulation_speed
	$(BIN)/python -m benchmarks.tracking
	$(BIN)/python -m benchmarks.load_test

clean:
	rm -rf $(VENV)
