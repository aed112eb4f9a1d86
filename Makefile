# glider_sim developer / CI entry points.
#   make venv     create .venv (python3 -m venv) and install requirements.txt
#   make install  (re)install this package into .venv, non-editable, so the
#                 ament index marker and share/ data land in the venv prefix
#   make test     install, then ruff, lint-imports (.importlinter), mkdocs build --strict and the whole test suite: the non-ROS
#                 tests on two workers (pytest-xdist), then the ROS tests serially
#   make test-fast  install, then ruff, lint-imports and the tests marked neither slow nor ros, on two workers
#   make docs     install the docs requirements, build the site into build/site
#   make demo     install, then run `glider-sim demo`
#   make bench    install + bench-only deps, then run bench/run_bench.py
#   make clean    remove the venv and build artefacts

PYTHON   ?= python3
VENV     := .venv
VPY      := $(VENV)/bin/python
VPIP     := $(VPY) -m pip
# -qq: hide progress and warnings, keep errors visible.
PIP_QUIET ?= -qq
REQ_STAMP := $(VENV)/.req-stamp
DOCS_STAMP := $(VENV)/.docs-req-stamp
PEER_STAMP := $(VENV)/.bench-req-stamp
PYTEST   := $(VPY) -m pytest -q
XDIST    ?= -n 2
PYTEST_ARGS ?=
# Build backend for `pip install --no-build-isolation .` (needs bdist_wheel,
# which setuptools ships itself from 70.1 on; a bare venv may carry an older one).
BUILD_TOOLS := setuptools==80.9.0

# Environment for anything that runs ROS 2 code from the venv.
RUN_ENV := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
           AMENT_PREFIX_PATH=$(abspath $(VENV)) \
           NUMBA_CACHE_DIR=$(abspath $(VENV))/numba-cache

.PHONY: venv install test test-fast docs docs-deps peer-deps demo bench clean

venv: $(REQ_STAMP)

$(VPY):
	@echo ">> creating $(VENV) with $(PYTHON)"
	$(PYTHON) -m venv $(VENV)
	$(VPIP) install $(PIP_QUIET) --upgrade pip "$(BUILD_TOOLS)"

# Reinstall only when requirements.txt changes (or the venv is new).
$(REQ_STAMP): requirements.txt | $(VPY)
	@echo ">> installing requirements.txt into $(VENV) (first time takes a few minutes)"
	$(VPIP) install $(PIP_QUIET) -r requirements.txt
	@touch $@

install: venv
	@$(VPY) -c "import setuptools.command.bdist_wheel" 2>/dev/null || \
		$(VPIP) install $(PIP_QUIET) "$(BUILD_TOOLS)"
	$(VPIP) install --no-deps --no-build-isolation -q .

$(DOCS_STAMP): requirements-docs.txt | $(VPY)
	@echo ">> installing requirements-docs.txt into $(VENV)"
	$(VPIP) install $(PIP_QUIET) -r requirements-docs.txt
	@touch $@

docs-deps: $(DOCS_STAMP)

# The peers (gliderflight): the bench measures beside them, and tests compare with them.
$(PEER_STAMP): requirements-bench.txt | $(VPY)
	@echo ">> installing requirements-bench.txt into $(VENV)"
	$(VPIP) install $(PIP_QUIET) -r requirements-bench.txt
	@touch $@

peer-deps: $(PEER_STAMP)

docs: install docs-deps
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -q

# Two pytest runs, one verdict: any exit code other than 0 and 5 fails with that code; 5 (the run selected
# no test) is reported, and fails the whole when the other run selected none either.
test: install docs-deps peer-deps
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports --no-cache
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -q
	@$(RUN_ENV) $(PYTEST) $(XDIST) -m "not ros" $(PYTEST_ARGS) test; a=$$?; \
	$(RUN_ENV) $(PYTEST) -m ros $(PYTEST_ARGS) test; b=$$?; \
	for rc in $$a $$b; do [ $$rc -eq 0 ] || [ $$rc -eq 5 ] || { echo ">> pytest failed: not ros $$a, ros $$b"; exit $$rc; }; done; \
	[ $$a -ne 5 ] || echo ">> the non-ROS run selected no test"; \
	[ $$b -ne 5 ] || echo ">> the ROS run selected no test"; \
	if [ $$a -eq 5 ] && [ $$b -eq 5 ]; then exit 5; fi

test-fast: install peer-deps
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports --no-cache
	$(RUN_ENV) $(PYTEST) $(XDIST) -m "not slow and not ros" $(PYTEST_ARGS) test

demo: install
	$(RUN_ENV) $(VENV)/bin/glider-sim demo

bench: install peer-deps
	$(RUN_ENV) $(VPY) bench/run_bench.py $(BENCH_ARGS)

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
