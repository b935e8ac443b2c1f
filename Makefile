# The two commands a newcomer needs: `make demo` (main job) and `make test`.
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-all

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

## Main job: the default synthetic dataset, the quickstart U-VIO, its evaluation under three scenarios.
DEMO ?= outputs/demo
demo: $(STAMP)
	$(BIN)/duvio-synth hydra.run.dir=$(DEMO)/synth
	$(BIN)/duvio-train experiment=quickstart hydra.run.dir=$(DEMO)/uvio
	$(BIN)/duvio-eval ckpt_path=$(DEMO)/uvio/checkpoints/last.ckpt hydra.run.dir=$(DEMO)/uvio_eval

## Fast test suite (slow tests deselected).
test: $(STAMP)
	$(BIN)/python -m pytest

## Everything, slow tests included.
test-all: $(STAMP)
	$(BIN)/python -m pytest -m ''
