# The README's two commands are `make serve` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: serve test lint bench clean

serve: $(VENV)/.installed
	$(BIN)/costrasterkit serve

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest

lint: $(VENV)/.installed-test
	$(BIN)/ruff check service tests bench

# Every benchmark side by side with scikit-image (tens of minutes; see bench/run.py).
bench: $(VENV)/.installed-test
	$(BIN)/python -m bench.run

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -c 'import sys; sys.exit("costrasterkit needs Python 3.10+, this is " + sys.version.split()[0]) if sys.version_info < (3, 10) else None'
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .hypothesis
	find . -name "*.nbi" -delete -o -name "*.nbc" -delete  # numba caches (see service/engine)
