"""The typed definition of a study: its factors, its design and the error a bad study file raises.

The loader (:mod:`study.sweeps.spec`) builds these from ``params/studies/NAME.toml``; the design, the cases
and the engine only read them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

#: The design kinds a study file may name (each has its run and its analysis in
#: :data:`study.sweeps.kinds.STUDY_KINDS`).
DESIGNS = ("oat", "grid", "lhs", "sobol", "morris", "saltelli", "optuna", "montecarlo")


class StudyError(ValueError):
    """A study file is missing or holds an inadmissible entry (the message names the file and the key)."""


@dataclass(frozen=True)
class Factor:
    name: str
    target: str
    low: float | None = None
    high: float | None = None
    values: tuple | None = None
    scale: bool = False
    also: tuple = ()
    tie: tuple = ()                 # ((target, coefficient), ...)
    unit: str = ""
    paper: object = None
    log: bool = False

    @property
    def is_range(self) -> bool:
        return self.values is None

    def targets(self):
        """(target, coefficient) pairs: the factor's value times coefficient is set on each."""
        return [(self.target, 1.0)] + [(t, 1.0) for t in self.also] + list(self.tie)

    def from_unit(self, u: float) -> float:
        """Map u in [0, 1] onto the range (uniform, or uniform in log10)."""
        if self.log:
            return float(10 ** (math.log10(self.low) + u * (math.log10(self.high) - math.log10(self.low))))
        return float(self.low + u * (self.high - self.low))

    def as_dict(self) -> dict:
        return {"name": self.name, "target": self.target, "low": self.low, "high": self.high,
                "values": list(self.values) if self.values is not None else None, "unit": self.unit,
                "scale": self.scale, "also": list(self.also), "tie": [list(x) for x in self.tie],
                "paper": self.paper, "log": self.log}


@dataclass(frozen=True)
class Design:
    kind: str
    n: int | None = None
    levels: int = 4
    seed: int = 1
    objective: tuple = ()          # ((metric, weight), ...)
    constraints: tuple = ()        # ((metric, "min"|"max", bound), ...)


@dataclass(frozen=True)
class StudySpec:
    name: str
    question: str
    scenario: str | None
    function: str | None
    duration: float | None
    metrics: tuple
    seeds: tuple | None
    expected_wall_time_s: float
    wall_time_note: str
    design: Design
    factors: tuple
    path: Path
    fixed: dict = field(default_factory=dict)
    limit: dict | None = None       # {"metric", "below", "along"}: where a metric crosses a bound (analysis)
    keep_timeseries: bool = False   # store each scenario case's time series beside its record (replays)
    raw: dict = field(repr=False, default_factory=dict)

    def problem(self) -> dict:
        """SALib problem of the range factors (bounds in the factors' own units, or log10)."""
        fs = [f for f in self.factors if f.is_range]
        return {"num_vars": len(fs), "names": [f.name for f in fs], "bounds": [[0.0, 1.0]] * len(fs)}
