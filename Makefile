# The commands of the README: `make test`, `make report`, `make docs` (and `make bench`).
# Each creates .venv when it is missing and installs what it needs into it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP_DEV := $(VENV)/.installed-dev
STAMP_NB := $(VENV)/.installed-notebooks
STAMP_DOCS := $(VENV)/.installed-docs
# the API reference's modules: the package (its page documents the names of tongue_ti.__all__ and
# brings the modules simulate and sweep) and the public modules; not the Taichi kernels and the
# internal runtime, templating and equilibrium_cache
API_MODULES := tongue_ti tongue_ti.model tongue_ti.engine.results tongue_ti.model.control tongue_ti.engine \
	tongue_ti.engine.config tongue_ti.engine.export tongue_ti.errors tongue_ti.paper.measures tongue_ti.model.postures \
	tongue_ti.engine.modes tongue_ti.model.muscles tongue_ti.model.geometry tongue_ti.model.fem tongue_ti.paper \
	tongue_ti.paper.judges tongue_ti.paper.claims tongue_ti.paper.claims_table tongue_ti.paper.claims_page tongue_ti.studies.calibration tongue_ti.studies.speakers \
	tongue_ti.model.speechart tongue_ti.model.speechart_utterance tongue_ti.studies.speechart_runs tongue_ti.studies.stability tongue_ti.studies.sensitivity tongue_ti.engine.robustness \
	tongue_ti.reports.figures tongue_ti.reports.report tongue_ti.cli

export ENABLE_TAICHI_HEADER_PRINT := 0
export TI_SKIP_VERSION_CHECK := on
export MPLBACKEND := Agg

.PHONY: test report docs bench clean

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP_DEV): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[dev]"
	touch $@

$(STAMP_NB): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[dev,notebooks]"
	touch $@

$(STAMP_DOCS): $(PY) pyproject.toml
	$(PY) -m pip install --quiet -e ".[docs]"
	touch $@

test: $(STAMP_NB)  # the tests also execute every notebook (quick mode); the 15 slowest listed
	$(PY) -m pytest -q --durations=15

report: $(STAMP_NB)
	$(PY) -m tongue_ti.reports.report

docs: $(STAMP_DOCS)  # the API reference (pdoc) → docs/api/index.html (git-ignored)
	rm -rf docs/api
	$(PY) -m pdoc --docformat numpy -o docs/api $(API_MODULES)

bench: $(STAMP_DEV)  # timings on this machine → benchmarks/results.json (several minutes)
	$(PY) benchmarks/bench.py

clean:
	rm -rf $(VENV) .pytest_cache build *.egg-info docs/api
