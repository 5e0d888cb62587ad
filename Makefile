# Two set-up commands (both work on a fresh machine with only Python 3.11+):
#   make demo   create .venv, install ofrf, run the main job
#   make test   create .venv, install ofrf with test extras, run the whole suite
# and `make docs` builds the documentation into docs/_build/html.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test test-slow bench clean browser docs

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(VENV)/.installed $@

$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $(VENV)/.installed $@

demo: $(VENV)/.installed
	$(BIN)/ofrf compile
	$(BIN)/ofrf demo
	@# exit code 1 = some point did not converge (the thesis's own designs have unstable orbits); results written
	$(BIN)/ofrf reproduce thesis --out ofrf-report || [ $$? -eq 1 ]

# (the solvers' kernels compiled first, their groups in parallel processes: see ofrf.solve.precompile)
test: $(VENV)/.installed-test browser
	$(BIN)/ofrf compile
	$(BIN)/python -m pytest

# Headless Chromium for the report's browser test (Debian packages; best effort: without it that test skips)
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing Chromium for the browser test (apt-get install chromium chromium-driver)"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
	      chromium chromium-driver) >/dev/null 2>&1 || echo "note: Chromium could not be installed; the browser test will skip"; \
	  else echo "note: Chromium not installed (needs root and apt-get); the browser test will skip"; fi; }

# The documentation site (Sphinx, MyST, numpydoc): every warning is an error → docs/_build/html/index.html
docs: $(VENV)/.installed-docs
	$(BIN)/python -m sphinx -W --keep-going -b html docs docs/_build/html

test-slow: $(VENV)/.installed-test
	$(BIN)/python -m pytest -m slow

bench: $(VENV)/.installed
	$(BIN)/python benchmarks/steady_state.py
	$(BIN)/python benchmarks/volterra.py
	$(BIN)/python benchmarks/ofrf_fit.py
	$(BIN)/python benchmarks/cli_startup.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache docs/_build
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
