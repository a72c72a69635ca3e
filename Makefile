# Reproducible entry points. `make` alone prints this help.
.DEFAULT_GOAL := help
SHELL := /bin/bash
PYTHON_SYS ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: help install test test-fast bench run reproduce clean

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	@touch $(STAMP)

install: $(STAMP) ## create .venv and install the package with its test dependencies

test: $(STAMP) ## run the whole test suite (the README's and CI's test command)
	MPLBACKEND=Agg $(PY) -m pytest -q

test-fast: $(STAMP) ## run the tests without the multibody simulations marked slow
	MPLBACKEND=Agg $(PY) -m pytest -q -m "not slow"

bench: $(STAMP) ## benchmark: real-time factors with and without hydrodynamics -> reports/bench/core.json
	$(PY) -m study bench

run: $(STAMP) ## run one scenario: make run SCENARIO=hold -> reports/runs/SCENARIO/
	$(PY) -m study run --scenario $(or $(SCENARIO),hold)

reproduce: $(STAMP) ## the main job: the paper scenario end to end -> reports/paper/, reports/figures/
	MPLBACKEND=Agg $(PY) -m study reproduce --scenario $(or $(SCENARIO),paper)

clean: ## remove generated outputs under reports/ (keeps reports/README.md)
	find reports -mindepth 1 ! -name README.md -exec rm -rf {} +
