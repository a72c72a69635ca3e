# Reproducible entry points. `make` alone prints this help.
.DEFAULT_GOAL := help
SHELL := /bin/bash
PYTHON_SYS ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
LOCK := constraints.txt

.PHONY: help install lock wheel wheel-check test test-fast bench stepcheck run reproduce profile params scenarios sweep analyze bench-sweeps report replay all clean

# Optional arguments passed through to the CLI: SCENARIO=NAME|FILE, DURATION=SECONDS, PARAMS=FOLDER (relative to this folder).
# Exit status: a failing command makes make stop with its own status 2 ("Error N" names the command's
# code: 1 run failed, 2 bad input); Ctrl-C stops make with 130. `python -m study ...` returns the
# codes themselves (see README, "Exit status").
ARGS = $(if $(SCENARIO),--scenario $(SCENARIO)) $(if $(PARAMS),--params $(PARAMS))

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml $(LOCK)
	@test -x $(PY) || $(PYTHON_SYS) -m venv $(VENV)
	$(PY) -m pip install --quiet -c $(LOCK) --upgrade pip setuptools
	$(PY) -m pip install --quiet -c $(LOCK) -e '.[test]'
	@touch $(STAMP)

install: $(STAMP) ## create .venv and install the package with its test dependencies, at the versions of constraints.txt

lock: ## re-pin every dependency: a fresh venv installs the package with all extras; its versions -> constraints.txt
	@set -euo pipefail; tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; \
	$(PYTHON_SYS) -m venv "$$tmp/venv"; \
	"$$tmp/venv/bin/python" -m pip install --quiet --upgrade pip setuptools; \
	"$$tmp/venv/bin/python" -m pip install --quiet '.[test,cluster]'; \
	{ sed -n '/^#/p' $(LOCK); "$$tmp/venv/bin/python" -m pip freeze --all --exclude-editable | grep -vi '^iauv-coop=='; } > "$$tmp/lock"; \
	mv "$$tmp/lock" $(LOCK); echo "$(LOCK): $$(grep -vc '^#' $(LOCK)) pinned distributions"

wheel: $(STAMP) ## build the wheel (every sub-package, the shipped params/ as package data) -> dist/
	$(PY) -m pip wheel --quiet --no-deps --no-build-isolation -w dist .

wheel-check: ## build the wheel, install it in a fresh venv and run params, scenarios, run, sweep smoke outside the repository
	bash .ci/wheel-check

test: $(STAMP) ## run the whole test suite (the README's and CI's test command)
	MPLBACKEND=Agg $(PY) -m pytest -q

test-fast: $(STAMP) ## run the tests without the multibody simulations marked slow
	MPLBACKEND=Agg $(PY) -m pytest -q -m "not slow"

bench: $(STAMP) ## benchmark: core model and full scenario [SCENARIO=paper] with its split -> reports/bench/core.json, scenario.json
	$(PY) -m study bench $(ARGS) $(if $(DURATION),--duration $(DURATION))

stepcheck: $(STAMP) ## the solver step against h/2 and h/4 on the paper scenario [SCENARIO, DURATION, PARAMS] (3 full runs) -> reports/stepcheck/summary.json
	$(PY) -m study stepcheck $(ARGS) $(if $(DURATION),--duration $(DURATION))

run: $(STAMP) ## run one scenario: make run SCENARIO=hold [DURATION=5] -> reports/runs/SCENARIO[-5s]/
	$(PY) -m study run --scenario $(or $(SCENARIO),hold) $(if $(DURATION),--duration $(DURATION)) $(if $(PARAMS),--params $(PARAMS))

reproduce: $(STAMP) ## the main job: the paper scenario end to end -> reports/paper/, reports/figures/
	MPLBACKEND=Agg $(PY) -m study reproduce --scenario $(or $(SCENARIO),paper) $(if $(DURATION),--duration $(DURATION)) $(if $(PARAMS),--params $(PARAMS))

profile: $(STAMP) ## the paper scenario on a network profile: make profile PROFILE=lowrate [DURATION] -> reports/profiles/PROFILE/
	$(PY) -m study profile $(or $(PROFILE),lowrate) $(if $(DURATION),--duration $(DURATION)) $(if $(PARAMS),--params $(PARAMS))

params: $(STAMP) ## validate the parameter tables [PARAMS=FOLDER] [SCENARIO=NAME] and print derived quantities
	$(PY) -m study params $(ARGS)

scenarios: $(STAMP) ## list the scenarios with their one-line descriptions
	$(PY) -m study scenarios

sweep: $(STAMP) ## run or resume a study: make sweep STUDY=smoke [WORKERS=N] -> reports/studies/STUDY/
	$(PY) -m study sweep $(or $(STUDY),smoke) $(if $(WORKERS),--workers $(WORKERS))

analyze: $(STAMP) ## analyse a stored study: make analyze STUDY=smoke -> reports/studies/STUDY/analysis/
	MPLBACKEND=Agg $(PY) -m study analyze $(or $(STUDY),smoke)

bench-sweeps: $(STAMP) ## throughput of smoke-sized cases, 2 workers vs 1 -> reports/bench/sweeps.json
	$(PY) -m study bench-sweeps

report: $(STAMP) ## the PDF report from the stored results (reports/paper/, studies, params/) -> reports/report.pdf
	MPLBACKEND=Agg $(PY) -m study report

all: $(STAMP) ## what a fresh user needs: reproduce, the step check, the quick tier of every shipped study, the report (at most 30 min on 2 cores)
	@set -u; t0=$$SECONDS; failed=""; \
	MPLBACKEND=Agg $(PY) -m study reproduce --scenario paper; rc=$$?; [ $$rc = 0 ] || exit $$rc; \
	echo "make all: reproduce done after $$((SECONDS - t0)) s" >&2; \
	$(PY) -m study stepcheck; rc=$$?; [ $$rc = 130 ] && exit 130; [ $$rc = 0 ] || failed="$$failed stepcheck"; \
	echo "make all: step check done after $$((SECONDS - t0)) s (exit $$rc)" >&2; \
	for f in params/studies/*.toml; do s=$$(basename "$$f" .toml); \
	  MPLBACKEND=Agg $(PY) -m study sweep "$$s" --quick --analyze --no-progress; rc=$$?; \
	  [ $$rc = 130 ] && exit 130; [ $$rc = 0 ] || failed="$$failed $$s"; \
	  echo "make all: quick $$s done after $$((SECONDS - t0)) s (exit $$rc)" >&2; done; \
	MPLBACKEND=Agg $(PY) -m study report; rc=$$?; [ $$rc = 0 ] || exit $$rc; \
	echo "make all: finished in $$((SECONDS - t0)) s" >&2; \
	if [ -n "$$failed" ]; then echo "make all: jobs with a failed case or an error:$$failed" >&2; exit 1; fi

replay: $(STAMP) ## the 3-D replay of a stored run [RUN=FOLDER, default reports/paper/] [MP4=1] -> FOLDER/replay.html, FOLDER/replay/
	MPLBACKEND=Agg $(PY) -m study replay $(RUN) $(if $(MP4),--mp4)

clean: ## remove generated outputs under reports/ (keeps reports/README.md)
	find reports -mindepth 1 ! -name README.md -exec rm -rf {} +
