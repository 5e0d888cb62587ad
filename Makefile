# Two set-up commands (both work on a fresh machine with only Python 3.11+):
#   make demo   create .venv, install ofrf, run the main job
#   make test   create .venv, install ofrf with test extras, run the whole suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test test-slow bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(VENV)/.installed $@

demo: $(VENV)/.installed
	$(BIN)/ofrf demo
	$(BIN)/ofrf reproduce thesis --out ofrf-report

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

test-slow: $(VENV)/.installed-test
	$(BIN)/python -m pytest -m slow

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/steady_state.py
	$(BIN)/python benchmarks/volterra.py
	$(BIN)/python benchmarks/ofrf_fit.py
	$(BIN)/python benchmarks/cli_startup.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
