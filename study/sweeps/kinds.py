"""The kinds of study, registered as data: each design kind names how its cases run and how its stored
results are analysed, as SALib pairs a sampler with its analyzer.

A new kind is one entry of :data:`STUDY_KINDS` (and its name in :data:`study.sweeps.definition.DESIGNS`).
"""
from __future__ import annotations

from pathlib import Path

import sys

from study.sweeps import analyze as analyses
from study.sweeps import montecarlo, size, tuning
from study.sweeps.definition import StudySpec
from study.sweeps.execute import run_design
from study.sweeps.store import Store

#: design kind -> (run(spec, **options) -> summary, analyze(df, summary, rows, figs, out, notes, store)).
STUDY_KINDS = {
    "oat": (run_design, analyses.oat),
    "grid": (run_design, analyses.grid),
    "lhs": (run_design, analyses.sampled),
    "sobol": (run_design, analyses.sampled),
    "morris": (run_design, analyses.morris),
    "saltelli": (run_design, analyses.sobol),
    "optuna": (tuning.tune, tuning.analyze_tuning),
    "montecarlo": (run_design, montecarlo.analyze_montecarlo),
}


def sweep(spec: StudySpec, yes: bool = False, cap: int | None = None, **options) -> dict:
    """Run (or resume) study ``spec`` with its kind's engine; returns its summary (raises
    :class:`study.sweeps.common.Interrupted` on Ctrl-C or SIGTERM).

    Its size (cases, estimated wall time) is printed and checked first: above the caps of
    :mod:`study.sweeps.size` it raises :class:`~study.sweeps.definition.StudyError` unless ``yes`` or a
    cap (of cases) it fits under is given."""
    from study.sweeps.runners import default_workers
    workers = 1 if options.get("scheduler") else (options.get("dask") or options.get("workers") or default_workers())
    s = size.check_size(spec, workers, yes=yes, max_cases=cap)
    print(f"study '{spec.name}': {s.text()}"
          + (" (per worker of the scheduler)" if options.get("scheduler") else ""), file=sys.stderr)
    run, _ = STUDY_KINDS[spec.design.kind]
    with Store(spec.name, options.get("folder")).lock():
        return _run(run, spec, options)


def _run(run, spec, options):
    if run is tuning.tune:                          # the tuner asks its own points: no resume by case list
        options = {k: v for k, v in options.items() if k not in ("retry_failed", "batch")}
    return run(spec, **options)


def analyze(name: str, folder: Path | None = None) -> dict:
    """Analyse the stored results of study ``name`` with the analysis of its kind."""
    return analyses.analyze(name, {kind: fn for kind, (_run, fn) in STUDY_KINDS.items()}, folder)
