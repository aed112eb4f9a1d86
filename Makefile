# glider_sim developer / CI entry points.
#   make venv     create .venv (python3 -m venv) and install requirements.txt
#   make install  (re)install this package into .venv, non-editable, so the
#                 ament index marker and share/ data land in the venv prefix
#   make test     install, then run the test suite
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
# Build backend for `pip install --no-build-isolation .` (needs bdist_wheel,
# which setuptools ships itself from 70.1 on; a bare venv may carry an older one).
BUILD_TOOLS := setuptools==80.9.0

# Environment for anything that runs ROS 2 code from the venv.
RUN_ENV := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
           AMENT_PREFIX_PATH=$(abspath $(VENV)) \
           NUMBA_CACHE_DIR=$(abspath $(VENV))/numba-cache

.PHONY: venv install test demo bench clean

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

test: install
	$(VENV)/bin/ruff check .
	$(RUN_ENV) $(VPY) -m pytest -q test

demo: install
	$(RUN_ENV) $(VENV)/bin/glider-sim demo

bench: install
	$(VPIP) install $(PIP_QUIET) -r requirements-bench.txt
	$(RUN_ENV) $(VPY) bench/run_bench.py

clean:
	rm -rf $(VENV) build dist *.egg-info .pytest_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
