# Two commands for a newcomer:
#   make run   — install into .venv and start TrackVib on its embedded default (no external services)
#   make test  — install what the tests need (Python packages, Debian's chromium) and run the whole suite
# and for the edit–test loop:
#   make test-fast — unit and verification tests only (-m "not slow and not e2e"), under 2 minutes
#   make screenshots — the browser tests alone, writing their screenshots (tests/e2e/screenshots/)
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# pytest-xdist workers; tests sharing a server or cluster stay on one worker (tests/conftest.py).
# Three on two cores: many service tests wait (restarts, grace periods, a browser), and a third
# worker fills those waits (quiet 2-core machine: two workers kept 1.36 cores busy, three 1.9)
JOBS ?= 3
# Bytecode is written (__pycache__, ignored by git) even where PYTHONDONTWRITEBYTECODE is set:
# without it pytest rewrites the assertions of every test module and plugin at each start, in
# each worker: collecting took 10.0 CPU-s per worker, 4.7 with the cache (issue 17)
PYTEST := PATH="$(abspath $(BIN)):$$PATH" PYTHONDONTWRITEBYTECODE= $(BIN)/python -m pytest -q -n $(JOBS) --dist loadgroup

.PHONY: run test test-fast screenshots install install-test clean

$(BIN)/trackvib: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	@touch $@

install: $(BIN)/trackvib

run: install
	$(BIN)/trackvib serve

# The browser tests drive Debian's chromium-headless-shell (the old headless mode, what Playwright
# itself runs headless: less CPU per page than the full chromium, tests/e2e/conftest.py) and fall
# back to Debian's chromium where the shell cannot be installed.
install-test: install
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium for the browser tests"; \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq chromium; \
	  else sudo apt-get update -qq && sudo apt-get install -y -qq chromium; fi; }
	@command -v chromium-headless-shell >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium-headless-shell for the browser tests"; \
	  SUDO=; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get install -y -qq chromium-headless-shell 2>/dev/null || \
	  { $$SUDO apt-get update -qq && $$SUDO apt-get install -y -qq chromium-headless-shell; } || \
	  echo "no chromium-headless-shell: the browser tests drive chromium"; }

# The suite writes no screenshots (tests/e2e/conftest.py SCREENSHOTS: no test reads them, and
# with the resizes to their widths they cost 53 CPU-s of the browser tests' 384); `make screenshots` writes them.
test: install-test
	TRACKVIB_E2E_SCREENSHOTS=0 $(PYTEST)

screenshots: install-test
	TRACKVIB_E2E_SCREENSHOTS=1 $(PYTEST) tests/e2e

test-fast: install
	$(PYTEST) -m "not slow and not e2e"

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
