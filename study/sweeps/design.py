"""Designs: the points (factor values) a study runs, in a fixed, seeded order.

A point maps factor name -> value; ``None`` means "not overridden" (the base table or scenario
value), which is how the one-at-a-time design keeps the other factors at their base. Range factors
are sampled in the unit cube and mapped onto their range (:meth:`Factor.from_unit`); the unit
coordinates are kept (``unit``) because the Morris and Sobol analyses work on them: an elementary
effect is then the change of a metric over the factor's whole range.

kinds
-----
oat       the base case, then each factor alone over its values (or ``n`` levels of its range, default 5);
          a level equal to the factor's ``paper`` value is the base case itself and is not run twice
grid      every combination of the factors' values (or ``n`` levels of each range, default 3)
lhs       Latin hypercube of ``n`` points (``scipy.stats.qmc.LatinHypercube``, seeded)
sobol     ``n`` points of a scrambled Sobol sequence (``scipy.stats.qmc.Sobol``, seeded)
morris    ``n`` Morris trajectories of ``levels`` levels (SALib), r (D + 1) points
saltelli  Saltelli's scheme for Sobol indices (SALib ``sample.sobol``, first and total order), N (D + 2) points
optuna    points are proposed during the run by an optuna sampler (see :mod:`study.sweeps.tuning`)
montecarlo  every combination of the factors' values, as grid (one point without factors), each run over
          every seed: the analysis counts the claims' verdicts (pass rates with Wilson intervals, margins)
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from study.sweeps.definition import StudySpec


@dataclass(frozen=True)
class Point:
    index: int
    values: dict          # factor name -> value (None: base)
    unit: tuple | None    # unit-cube coordinates of the range factors (morris, saltelli, lhs, sobol)


def _levels(f, n):
    if f.values is not None:
        return list(f.values)
    return [f.from_unit(u) for u in np.linspace(0.0, 1.0, n)]


def _from_matrix(spec: StudySpec, U: np.ndarray) -> list[Point]:
    fs = [f for f in spec.factors if f.is_range]
    out = []
    for i, row in enumerate(U):
        out.append(Point(i, {f.name: f.from_unit(float(u)) for f, u in zip(fs, row)}, tuple(float(u) for u in row)))
    return out


def unit_matrix(spec: StudySpec) -> np.ndarray | None:
    """The unit-cube sample of a sampled design (None for oat, grid, optuna)."""
    d, k = spec.design, sum(f.is_range for f in spec.factors)
    if d.kind == "lhs":
        from scipy.stats import qmc
        return qmc.LatinHypercube(d=k, seed=np.random.default_rng(d.seed)).random(d.n)
    if d.kind == "sobol":
        from scipy.stats import qmc
        return qmc.Sobol(d=k, scramble=True, seed=np.random.default_rng(d.seed)).random(d.n)
    if d.kind == "morris":
        from SALib.sample import morris
        return morris.sample(spec.problem(), d.n, num_levels=d.levels, seed=d.seed)
    if d.kind == "saltelli":
        from SALib.sample import sobol
        return sobol.sample(spec.problem(), d.n, calc_second_order=False, seed=d.seed)
    return None


def points(spec: StudySpec) -> list[Point]:
    """Every point of the study's design, in design order."""
    d = spec.design
    if d.kind == "oat":
        pts = [Point(0, {f.name: None for f in spec.factors}, None)]
        for f in spec.factors:
            for v in _levels(f, d.n or 5):
                if f.paper is not None and v == f.paper:
                    continue                        # the base case (the study file marks it as the paper's value)
                vals = {g.name: None for g in spec.factors}
                vals[f.name] = v
                pts.append(Point(len(pts), vals, None))
        return pts
    if d.kind in ("grid", "montecarlo"):
        names = [f.name for f in spec.factors]
        combos = itertools.product(*[_levels(f, d.n or 3) for f in spec.factors])
        return [Point(i, dict(zip(names, c)), None) for i, c in enumerate(combos)]
    if d.kind == "optuna":
        return []
    return _from_matrix(spec, unit_matrix(spec))


def describe(spec: StudySpec, n_points: int | None = None) -> str:
    """One line for summary.json: the design and its size."""
    d = spec.design
    k = len(spec.factors)
    seeds = len(spec.seeds) if spec.seeds else 1
    n = n_points if n_points is not None else (len(points(spec)) if d.kind != "optuna" else d.n)
    extra = {"morris": f", r = {d.n} trajectories, {d.levels} levels", "saltelli": f", N = {d.n}, first and total order",
             "lhs": f", n = {d.n}", "sobol": f", n = {d.n}", "optuna": f", {d.n} trials (TPE, seed {d.seed})"}.get(d.kind, "")
    return f"{d.kind}: {k} factor(s){extra}; {n} point(s) x {seeds} seed(s)"
