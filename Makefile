# Two commands do everything on a fresh machine: `make test` and `make demo`.
# The venv lives in .venv (COLCON_IGNORE inside, excluded from pytest collection).

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# DDS stays on this host: the test suite (test/conftest.py) and `pjm run` choose the discovery
# range and a free, leased domain in one place, pjm_sim.engines.common.local_dds_environment.
RUN_DIR ?= runs/demo-$(shell date +%Y%m%d-%H%M%S)
# PyPI has pybullet wheels for CPython 3.10 and 3.11 only; elsewhere (Ubuntu 24.04's 3.12) pip
# compiles it for minutes, so say so before it starts. A version check, because asking pip
# (pip download --only-binary) would be a network call of its own.
PYBULLET_WHEEL := import sys; sys.exit(sys.version_info[:2] not in {(3, 10), (3, 11)})
PY_VERSION := import sys; print("%d.%d" % sys.version_info[:2])

.PHONY: test demo venv bench clean pybullet-note

venv: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else "Python >= 3.10 is needed")'
	@$(PYTHON) -m venv $(VENV) || { echo "python3 -m venv failed: on Debian/Ubuntu run 'sudo apt-get install python3-venv'"; exit 1; }
	@touch $(VENV)/COLCON_IGNORE
	$(PY) -m pip install --quiet --upgrade pip
	@$(MAKE) --no-print-directory pybullet-note
	$(PY) -m pip install --quiet -e '.[ros,test,sweep]'
	@touch $(STAMP)

pybullet-note:
	@$(PY) -c 'import pybullet' >/dev/null 2>&1 || $(PY) -c '$(PYBULLET_WHEEL)' || \
	  echo "No pybullet wheel for Python $$($(PY) -c '$(PY_VERSION)'): pip now compiles it (about 8 min; needs build-essential python3-dev). To avoid it: make clean && make PYTHON=python3.11 test"

test: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(PY) -m pytest -q

demo: venv
	$(VENV)/bin/pjm run regulation --out $(RUN_DIR)

bench: venv
	$(PY) benchmarks/run_all.py $(BENCH_ARGS)

clean:
	rm -rf $(VENV) build install log *.egg-info
