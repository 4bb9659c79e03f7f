# The README's two commands are `make serve` and `make test`.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: serve test lint bench clean browser nginx postgres screenshots

serve: $(VENV)/.installed
	$(BIN)/costrasterkit serve

# Lint first (ruff, ruff format --check, mypy), so CI checks style and types too.
test: $(VENV)/.installed-test lint browser nginx postgres
	$(BIN)/python -m pytest

# tests/test_page.py drives Debian's chromium through chromedriver. Installed here when
# missing and we are root with apt-get (as CI is); elsewhere that test skips and says why
# (under CI=true it fails instead). Quick when both are there already.
browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing chromium and chromium-driver for the browser test"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y -qq chromium chromium-driver >/dev/null; \
	else \
	  echo "no chromium/chromedriver and not root: the browser test will skip"; \
	fi

# tests/test_deploy_nginx.py runs Debian's nginx in front of two service processes, with
# deploy/nginx/costrasterkit.conf. Installed like chromium above; the system instance the
# package may start is not used (the test runs its own on a free loopback port).
nginx:
	@if command -v nginx >/dev/null || [ -x /usr/sbin/nginx ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing nginx for the deployment test"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y -qq nginx >/dev/null; \
	else \
	  echo "no nginx and not root: the deployment test will skip"; \
	fi

# docs/map.png, the README's picture of the map page, taken from the page as it is.
screenshots: $(VENV)/.installed-test browser
	$(BIN)/python -m tests.page.screenshots

# The scenario store's PostgreSQL variant is tested against Debian's server, started by the
# tests as the postgres user on a free loopback port (tests/postgres.py).
postgres:
	@if ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing postgresql for the scenario store's tests"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y -qq postgresql >/dev/null; \
	else \
	  echo "no postgresql and not root: the PostgreSQL tests will skip"; \
	fi

lint: $(VENV)/.installed-test
	$(BIN)/ruff check service tests bench client
	$(BIN)/ruff format --check --quiet .
	$(BIN)/mypy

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
