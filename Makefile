# The two commands of the README:  make repro   and   make test
# Both create .venv if it is missing and install the pinned environment once
# (re-installed only when requirements.lock or pyproject.toml change).
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export PATH := $(abspath $(VENV))/bin:$(PATH)
# one BLAS / torch thread per process: the pipeline parallelises across processes itself
export OMP_NUM_THREADS ?= 1
export MPLBACKEND := Agg
export PYDEVD_DISABLE_FILE_VALIDATION := 1

.PHONY: setup repro repro-quick test test-fast benchmarks strip stages plots

setup: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.lock
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) -m ipykernel install --sys-prefix --name python3 --display-name "Python 3 (reprolib)" > /dev/null
	touch $(STAMP)

## Rebuild every table, figure, benchmark and the report page (paper-scale parameters of params.yaml).
## With a DVC remote configured (README), first fetch what others computed; missing objects are skipped.
repro: $(STAMP)
	@if [ -n "$$(dvc remote list)" ]; then dvc pull --allow-missing || echo "dvc pull failed: computing locally"; fi
	dvc repro

## The whole pipeline with small budgets (params-quick.yaml) as a temporary DVC experiment;
## the workspace and its committed paper-scale artifacts are left untouched. `dvc exp show` lists it.
repro-quick: $(STAMP)
	dvc exp run --temp $$($(PY) -m reprolib.pipeline.profiles params-quick.yaml)

## The test suite (unit tests, notebook runs with quick parameters, pipeline wiring).
test: $(STAMP)
	$(PY) -m pytest

test-fast: $(STAMP)
	$(PY) -m pytest -m "not notebook and not pipeline"

benchmarks: $(STAMP)
	dvc repro benchmarks

## Strip outputs from every notebook before committing.
strip: $(STAMP)
	nbstripout --keep-id notebooks/*/*.ipynb

## Regenerate dvc.yaml from the stage table (src/reprolib/pipeline/stages.py).
stages: $(STAMP)
	$(PY) -m reprolib.pipeline.stages

## `dvc plots show` as an HTML page that renders offline (dvc_plots/index.html).
plots: $(STAMP)
	$(PY) -m reprolib.pipeline.plots show
