# The two commands a newcomer needs: `make demo` (main job) and `make test`.
# The newest Python >= 3.11 on the PATH (override with PYTHON=...).
PYTHON ?= $(shell for p in python3.13 python3.12 python3.11 python3; do \
	$$p -c 'import sys; sys.exit(sys.version_info < (3, 11))' >/dev/null 2>&1 && { echo $$p; break; }; done)
VENV ?= .venv
BIN := $(VENV)/bin
DEMO_STAMP := $(VENV)/.installed-demo
STAMP := $(VENV)/.installed-dev

.PHONY: setup first-look demo test mutation

$(BIN)/python:
	@test -n "$(PYTHON)" || { echo "no Python >= 3.11 found: make PYTHON=/path/to/python3.11 ..."; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

## What the demo runs: duvio and its core dependencies only.
$(DEMO_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

## The tests' tools and the optional extras as well (export, ros, launchers, gpu).
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@ $(DEMO_STAMP)

setup: $(STAMP)

## One minute once the venv exists: the released U-VIO on a 200-frame synthetic h07, clean and turbid.
FIRST_LOOK ?= outputs/first_look
first-look: $(DEMO_STAMP)
	$(BIN)/duvio-synth out_dir=data/first_look sequences=[7] num_frames=200 progress=false hydra.run.dir=$(FIRST_LOOK)/synth
	$(BIN)/duvio-eval ckpt_path=$(RELEASED) data.root=data/first_look data.test_sequences=[7] scenarios=[original,turbid] \
	    hydra.run.dir=$(FIRST_LOOK)/eval

## Main job: synthetic dataset -> U-VIO -> dehazer -> DU-VIO, evaluated under three scenarios;
## ends with the report of its runs ($(DEMO)/report.md and its figures).
DEMO ?= outputs/demo
RELEASED := experiments/motion_from_images/uvio_motion.ckpt
RELEASED_DEHAZER := experiments/dehazing_effect/dehazer_flakes.pt
demo: $(DEMO_STAMP)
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
	$(BIN)/duvio-eval ckpt_path=$(RELEASED) scenarios=[turbid] severity=1.0 hydra.run.dir=$(DEMO)/released_turbid_1.0
	$(BIN)/duvio-eval ckpt_path=$(RELEASED) dehazer_checkpoint=$(RELEASED_DEHAZER) scenarios=[turbid] severity=1.0 \
	    hydra.run.dir=$(DEMO)/released_dehazed_turbid_1.0
	$(BIN)/duvio-compare $(DEMO)/released_turbid_1.0/metrics.json $(DEMO)/released_dehazed_turbid_1.0/metrics.json \
	    --names "released (turbid 1.0)" "released + dehazer (turbid 1.0)"
	$(BIN)/duvio-report $(DEMO)

## The test suite (tests marked gpu skip without CUDA), one worker per core (at most 4), a file per worker at a time.
test: $(STAMP)
	$(BIN)/python -m pytest -n auto --maxprocesses 4 --dist loadfile

## Mutation testing of the numerical core (slow; not part of `make test`): the score per module and
## the surviving mutants. `mutmut show NAME` prints one; tests/judged_mutants.toml records the judged ones by content.
mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,mutation]'
	$(BIN)/mutmut run
	$(BIN)/python -m tests.mutation_score
