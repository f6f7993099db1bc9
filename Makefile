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
# compiles it for 8-20 minutes, so say so before it starts, and let pip show that it is still working. A version check, because asking pip
# (pip download --only-binary) would be a network call of its own.
PYBULLET_WHEEL := import sys; sys.exit(sys.version_info[:2] not in {(3, 10), (3, 11)})
PY_VERSION := import sys; print("%d.%d" % sys.version_info[:2])
# setup.py's pybullet requirement, for the source build that runs alone, with pip's progress.
PYBULLET_REQUIREMENT := import re; print(re.search(r"\x27(pybullet[^\x27]*)\x27", open("setup.py").read()).group(1))

# The documentation (doc/, Sphinx + MyST): built incrementally into doc/_build/html; a failed build
# removes it, so that the next build reads every page again and shows every warning again.
DOC_OUT := doc/_build/html
# pip >= 25 shows the build backend's warnings. setuptools' editable install emits one that is
# information only ("Editable installation ... be careful with folders in your working directory with the
# same name as your package": here they are the package itself); this filter hides exactly that one.
EDITABLE_NOTE := -W 'ignore:Editable installation:UserWarning'

.PHONY: test demo venv bench clean docs pybullet-note

venv: $(STAMP)

$(STAMP): setup.py setup.cfg package.xml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else "Python >= 3.10 is needed")'
	@$(PYTHON) -m venv $(VENV) || { echo "python3 -m venv failed: on Debian/Ubuntu run 'sudo apt-get install python3-venv'"; exit 1; }
	@touch $(VENV)/COLCON_IGNORE
	$(PY) -m pip install --quiet --upgrade pip
	@$(MAKE) --no-print-directory pybullet-note
	@$(PY) -c 'import pybullet' >/dev/null 2>&1 || $(PY) -c '$(PYBULLET_WHEEL)' || \
	  $(PY) -m pip install --progress-bar on "$$($(PY) -c '$(PYBULLET_REQUIREMENT)')"
	$(PY) $(EDITABLE_NOTE) -m pip install --quiet -e '.[ros,test,sweep,docs]'
	@touch $(STAMP)

pybullet-note:
	@$(PY) -c 'import pybullet' >/dev/null 2>&1 || $(PY) -c '$(PYBULLET_WHEEL)' || \
	  echo "No pybullet wheel for Python $$($(PY) -c '$(PY_VERSION)'): pip now compiles it (8-20 min, depending on the load; needs build-essential python3-dev). To avoid it: make clean && make PYTHON=python3.11 test"

test: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	@$(MAKE) --no-print-directory docs
	$(PY) -m pytest -q

docs: venv
	$(VENV)/bin/sphinx-build -W -q -b html doc $(DOC_OUT) || { rm -rf $(DOC_OUT); exit 1; }
	@echo "documentation: $(DOC_OUT)/index.html"

demo: venv
	$(VENV)/bin/pjm run regulation --out $(RUN_DIR)

bench: venv
	$(PY) benchmarks/run_all.py $(BENCH_ARGS)

clean:
	rm -rf $(VENV) build install log *.egg-info doc/_build doc/_api
