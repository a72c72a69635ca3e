"""The size of a study, known before anything is sampled or run: its number of cases and an estimate
of its wall time, checked against the limits of ``params/studies/engine_limits.csv``.

The count is arithmetic on the design (a Morris design of ``r`` trajectories over ``D`` factors has
``r (D + 1)`` points, Saltelli's scheme ``N (D + 2)``, a grid the product of its levels), so a study
file asking for 2^40 points is refused at once instead of exhausting the memory while sampling.

Two limits:

* ``hard_max_cases``: the engine holds every planned case in memory (about 2 kB each); larger
  studies are refused whatever the user says.
* ``max_cases`` and ``max_wall_time_s``: the default caps of one run; a larger study runs only when the
  user accepts it (``--yes``) or states a higher cap (``--max-cases``).
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache

from study import paths
from study.sweeps.definition import StudyError, StudySpec

LIMITS_FILE = "engine_limits.csv"


@lru_cache(maxsize=1)
def limits() -> dict[str, float]:
    """symbol -> value of ``params/studies/engine_limits.csv`` (every row a positive number)."""
    path = paths.STUDY_DEFS_DIR / LIMITS_FILE
    out = {}
    with open(path, newline="", encoding="utf-8") as fh:
        for i, row in enumerate(csv.DictReader(fh), start=2):
            try:
                value = float(row["value"])
            except (TypeError, ValueError, KeyError):
                raise StudyError(f"{path}: row {i} ({row.get('symbol')!r}): 'value' must be a number") from None
            if not math.isfinite(value) or value <= 0:
                raise StudyError(f"{path}: row {i} ({row.get('symbol')!r}): 'value' must be > 0, got {value!r}")
            out[row["symbol"]] = value
    need = {"hard_max_cases", "max_cases", "max_wall_time_s", "function_case_s", "case_setup_s",
            "core_s_per_simulated_s"}
    if need - set(out):
        raise StudyError(f"{path}: missing row(s) {sorted(need - set(out))}")
    return out


def _levels(f, n) -> int:
    return len(f.values) if f.values is not None else n


def n_points(spec: StudySpec) -> int:
    """Number of design points (before seeds), computed without building them."""
    d = spec.design
    k = sum(f.is_range for f in spec.factors)
    if d.kind == "oat":
        total = 1
        for f in spec.factors:
            if f.values is not None:
                total += sum(1 for v in f.values if not (f.paper is not None and v == f.paper))
            else:
                total += d.n or 5               # a level equal to 'paper' is skipped: at most one less
        return total
    if d.kind in ("grid", "montecarlo"):
        return math.prod(_levels(f, d.n or 3) for f in spec.factors)
    if d.kind == "morris":
        return d.n * (k + 1)
    if d.kind == "saltelli":
        return d.n * (k + 2)
    return d.n                                  # lhs, sobol: samples; optuna: trials


def n_cases(spec: StudySpec) -> int:
    return n_points(spec) * (len(spec.seeds) if spec.seeds else 1)


def case_seconds(spec: StudySpec) -> float:
    """Estimated cost of one case on one core of this machine [s] (engine_limits.csv)."""
    lim = limits()
    if spec.function:
        return lim["function_case_s"]
    duration = spec.duration
    if duration is None:
        from study.world.scenario import load_scenario
        duration = load_scenario(spec.scenario).duration
    return lim["case_setup_s"] + lim["core_s_per_simulated_s"] * duration


@dataclass(frozen=True)
class Size:
    cases: int
    wall_time_s: float                          # estimated, on ``workers`` workers
    workers: int

    def text(self) -> str:
        return (f"{self.cases} case(s), estimated {_duration_text(self.wall_time_s)} on {self.workers} "
                f"worker(s)")


def _duration_text(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def size(spec: StudySpec, workers: int = 1) -> Size:
    cases = n_cases(spec)
    return Size(cases, cases * case_seconds(spec) / max(1, workers), max(1, workers))


def check_hard(spec: StudySpec) -> None:
    """Refuse a study the engine cannot hold in memory (raises :class:`StudyError` naming the design)."""
    hard = int(limits()["hard_max_cases"])
    n = n_cases(spec)
    if n > hard:
        raise StudyError(f"{spec.path}: 'design' ({spec.design.kind}, n = {spec.design.n}) asks for {n} cases; "
                         f"the engine holds every case in memory and runs at most {hard} "
                         f"(params/studies/{LIMITS_FILE}: hard_max_cases)")


def check_size(spec: StudySpec, workers: int = 1, yes: bool = False, max_cases: int | None = None) -> Size:
    """The study's size; :class:`StudyError` if it exceeds the caps and the user neither accepted it
    (``yes``) nor stated a cap it fits under (``max_cases``)."""
    check_hard(spec)
    s = size(spec, workers)
    if yes:
        return s
    lim = limits()
    cap = int(max_cases) if max_cases is not None else int(lim["max_cases"])
    if s.cases > cap:
        raise StudyError(f"{spec.path}: 'design' gives {s.text()}, more than the cap of {cap} cases; rerun with "
                         f"--yes, or --max-cases N with N >= {s.cases}")
    if max_cases is None and s.wall_time_s > lim["max_wall_time_s"]:
        raise StudyError(f"{spec.path}: 'design' gives {s.text()}, longer than the cap of "
                         f"{_duration_text(lim['max_wall_time_s'])}; rerun with --yes to run it anyway")
    return s
