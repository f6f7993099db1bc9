# Two commands do everything on a fresh machine: `make test` and `make demo`.
# The venv lives in .venv (COLCON_IGNORE inside, excluded from pytest collection).

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# DDS stays on this host: the test suite (test/conftest.py) and `pjm run` choose the discovery
# range and a run-unique domain in one place, pjm_sim.engines.common.local_dds_environment.
RUN_DIR ?= runs/demo-$(shell date +%Y%m%d-%H%M%S)

.PHONY: test demo venv bench clean

venv: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else "Python >= 3.10 is needed")'
	@$(PYTHON) -m venv $(VENV) || { echo "python3 -m venv failed: on Debian/Ubuntu run 'sudo apt-get install python3-venv'"; exit 1; }
	@touch $(VENV)/COLCON_IGNORE
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[ros,test,sweep]'
	@touch $(STAMP)

test: venv
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -q

demo: venv
	$(VENV)/bin/pjm run regulation --out $(RUN_DIR)

bench: venv
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) build install log *.egg-info
