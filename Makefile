# The two commands a newcomer needs: `make demo` (main job) and `make test`.
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test mutation

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

setup: $(STAMP)

## Main job: synthetic dataset -> U-VIO -> dehazer -> DU-VIO, evaluated under three scenarios;
## ends with the report of its runs ($(DEMO)/report.md and its figures).
DEMO ?= outputs/demo
RELEASED := experiments/motion_from_images/uvio_motion.ckpt
demo: $(STAMP)
	$(BIN)/duvio-synth hydra.run.dir=$(DEMO)/synth
	$(BIN)/duvio-train experiment=quickstart hydra.run.dir=$(DEMO)/uvio
	$(BIN)/duvio-eval ckpt_path=$(DEMO)/uvio/checkpoints/last.ckpt hydra.run.dir=$(DEMO)/uvio_eval
	$(BIN)/duvio-eval ckpt_path=$(RELEASED) hydra.run.dir=$(DEMO)/released_eval
	$(BIN)/duvio-train-dehazer experiment=dehazer_quickstart hydra.run.dir=$(DEMO)/dehazer
	$(BIN)/duvio-eval-dehazer ckpt_path=$(DEMO)/dehazer/dehazer.pt hydra.run.dir=$(DEMO)/dehazer_eval
	$(BIN)/duvio-train experiment=quickstart dehazer.checkpoint=$(DEMO)/dehazer/dehazer.pt hydra.run.dir=$(DEMO)/duvio
	$(BIN)/duvio-eval ckpt_path=$(DEMO)/duvio/checkpoints/last.ckpt hydra.run.dir=$(DEMO)/duvio_eval
	$(BIN)/duvio-compare $(DEMO)/uvio_eval/metrics.json $(DEMO)/duvio_eval/metrics.json $(DEMO)/released_eval/metrics.json \
	    --names U-VIO DU-VIO released
	$(BIN)/duvio-report $(DEMO)

## The test suite (tests marked gpu skip without CUDA).
test: $(STAMP)
	$(BIN)/python -m pytest

## Mutation testing of the numerical core (slow; not part of `make test`): the score per module and
## the surviving mutants. `mutmut show NAME` prints one; tests/equivalent_mutants.txt lists the judged ones.
mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,mutation]'
	$(BIN)/mutmut run
	$(BIN)/python -m tests.mutation_score
