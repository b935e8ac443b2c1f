# The two commands a newcomer needs: `make demo` (main job) and `make test`.
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-all clean-data

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

## Main job: generate the default synthetic AQUALOC-format dataset and print its summary.
demo: $(STAMP)
	$(BIN)/duvio-synth
	$(BIN)/duvio-data info data/synthetic

## Fast test suite (slow tests deselected).
test: $(STAMP)
	$(BIN)/python -m pytest

## Everything, slow tests included.
test-all: $(STAMP)
	$(BIN)/python -m pytest -m ''
