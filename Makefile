# The two commands of the README: `make test` and `make report`.
# Each creates .venv when it is missing and installs what it needs into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP_DEV := $(VENV)/.installed-dev
STAMP_NB := $(VENV)/.installed-notebooks

export ENABLE_TAICHI_HEADER_PRINT := 0
export TI_SKIP_VERSION_CHECK := on
export MPLBACKEND := Agg

.PHONY: test report bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP_DEV): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $@

$(STAMP_NB): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[dev,notebooks]"
	touch $@

test: $(STAMP_NB)  # the tests also execute every notebook (quick mode)
	$(PY) -m pytest -q

report: $(STAMP_NB)
	$(PY) -m tongue_ti.report

bench: $(STAMP_DEV)  # timings on this machine → benchmarks/results.json (several minutes)
	$(PY) benchmarks/bench.py

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info
