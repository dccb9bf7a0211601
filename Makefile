# apf — make help lists the targets.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install run test bench clean

help:  ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*## "}{printf "  %-18s %s\n",$$1,$$2}'

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)  ## create .venv and install apf (editable, with the dev extra)

run: $(STAMP)  ## run the default experiment (setup 1, level 1, kappa=15, 2500 episodes)
	$(BIN)/apf

test: $(STAMP)  ## run the test suite
	$(BIN)/python -m pytest -q

clean:  ## remove the venv and caches (keeps outputs/)
	rm -rf $(VENV) .pytest_cache .hypothesis build dist *.egg-info
