"""The claims of sec. 4.1 of Conti et al. (RAS 2015) as data, evaluated on a run's metrics.

One list, :data:`CLAIMS`, holds every claim the package checks on the reproduced paper scenario:
its text (in the package's words), the metric it reads from ``metrics.json`` (the output of
:func:`study.analysis.metrics.compute`), the comparison, the threshold and the reason for that threshold.
:func:`evaluate` turns a metrics dict into one row per checked quantity. ``tests/test_paper.py``
asserts these rows and the report (:mod:`study.analysis.report`) typesets them, so both use the same code.

A claim whose metric is absent from the dict (an older ``metrics.json``, or a scenario without
obstacles) gives a row with ``value None`` and ``passed None``: not evaluated, never a pass.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Callable

from study.analysis import tolerances as tol

__all__ = ["Claim", "ClaimRow", "CLAIMS", "evaluate", "margin", "verdicts", "wilson_interval"]

_COMPARE: dict[str, Callable[[float, float], bool]] = {
    "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge, "==": operator.eq,
}


@dataclass(frozen=True)
class ClaimRow:
    """One evaluated quantity of a claim."""
    group: str             #: key of the claim (one test per claim group)
    claim: str             #: the claim in words
    metric: str            #: the metric and the part of it that is compared
    value: float | None    #: the measured value (None: metric not stored)
    comparison: str        #: one of <, <=, >, >=, ==
    threshold: float | None
    unit: str
    passed: bool | None    #: None when not evaluated
    basis: str             #: why this threshold

    @property
    def status(self) -> str:
        return {True: "pass", False: "FAIL", None: "not evaluated"}[self.passed]


@dataclass(frozen=True)
class Claim:
    """A claim of sec. 4.1 and how it is checked.

    ``rows(metrics, parameters)`` yields ``(metric label, value, threshold)`` for every compared
    quantity (several for a per-obstacle claim); it raises KeyError when a metric is missing.
    """
    group: str
    text: str
    comparison: str
    unit: str
    basis: str
    rows: Callable[[dict, object], list[tuple[str, float, float]]]


def _v(m: dict, key: str):
    return m[key]["value"]


def _final_sphere(m, p):
    return [("max over vehicles of final_distance_to_gd", max(_v(m, "final_distance_to_gd")),
             float(p.vehicle_vehicle.R))]


def _formation(m, p):
    dev = _v(m, "max_inter_vehicle_distance_deviation")
    d0 = _v(m, "initial_inter_vehicle_distance")
    return [("max over pairs of max_inter_vehicle_distance_deviation", max(dev.values()), tol.FORMATION_DEVIATION_FRACTION * min(d0.values()))]


def _collision_force(m, p):
    return [("max_collisions_force", _v(m, "max_collisions_force"), tol.COLLISION_FORCE_FRACTION * _v(m, "vehicle1_mean_force")["swarm"])]


def _ws_force(m, p):
    return [("max_ws_force", _v(m, "max_ws_force"), 0.0)]


def _racoll_force(m, p):
    return [("max_racoll_force", _v(m, "max_racoll_force"), 0.0)]


def _swarm_largest(m, p):
    share = _v(m, "vehicle1_force_share")
    others = {k: v for k, v in share.items() if k != "swarm"}
    return [("vehicle1_force_share[swarm] vs the largest other share", share["swarm"], max(others.values()))]


def _polygon_cv(m, p):
    return [("polygon_force_cv", _v(m, "polygon_force_cv"), tol.POLYGON_FORCE_CV_MAX)]


def _per_obstacle(key, label, reduce, threshold):
    def rows(m, p):
        d = _v(m, key)
        if not d:
            raise KeyError(f"{key} holds no obstacle")
        return [(f"{label} {k}", float(reduce(v)), threshold) for k, v in d.items()]
    return rows


def _acceleration(m, p):
    return [("max_vehicle_acceleration", _v(m, "max_vehicle_acceleration"), tol.MAX_ACCELERATION)]


def _tilt(m, p):
    return [("max_roll_pitch", _v(m, "max_roll_pitch"), tol.MAX_TILT)]


def _grasp(m, p):
    return [("max_grasp_violation", _v(m, "max_grasp_violation"), tol.MAX_GRASP_VIOLATION)]


def _neighbour_error(m, p):
    e = _v(m, "estimation_error")["neighbour_vectors"]
    # limits and their reason (the compensated magnetometer's heading error): study.analysis.tolerances
    return [("estimation_error neighbour_vectors rms", e["rms"], tol.NEIGHBOUR_RMS_MAX),
            ("estimation_error neighbour_vectors max", e["max"], tol.NEIGHBOUR_MAX_MAX)]


def _world_error(m, p):
    return [("estimation_error world_position rms", _v(m, "estimation_error")["world_position"]["rms"], tol.WORLD_POSITION_RMS_MAX)]


#: The claims, in the order of sec. 4.1 and of ``tests/test_paper.py``.
CLAIMS: tuple[Claim, ...] = (
    Claim("final_sphere", "Every vehicle ends inside the final desired sphere of radius R around G_d.",
          "<=", "m", "the claim is 'within the sphere': no tolerance beyond R (Table 1) itself", _final_sphere),
    Claim("formation", "The formation is kept: the inter-vehicle distances stay nearly constant.",
          "<", "m", "3 % of the shortest initial distance separates servo compliance from a formation that "
          "opens or closes", _formation),
    Claim("collision_force", "The vehicle-vehicle collision force is nearly zero throughout.",
          "<=", "N", "eq. 8 acts only below d_c; 'nearly zero' is below 1 % of the mean swarm force on vehicle 1",
          _collision_force),
    Claim("workspace_force", "The workspace force (eq. 11) is zero throughout.", "==", "N",
          "the arm keeps the end-effector inside [WS_min, WS_max]: exactly zero, not merely small", _ws_force),
    Claim("arm_collision_force", "The arm-collision force (eq. 13) is zero throughout.", "==", "N",
          "the arm keeps the end-effector inside [WS_min, WS_max]: exactly zero, not merely small", _racoll_force),
    Claim("swarm_largest", "The swarm potential gives the largest force contribution on vehicle 1.", ">", "1",
          "mean magnitude over the run, shares of the sum over contributions", _swarm_largest),
    Claim("polygon_constant", "The polygon force is nearly constant.", "<", "1",
          "it depends only on the nearly constant inter-vehicle distances; a 10 % coefficient of variation "
          "allows for their centimetre-level changes", _polygon_cv),
    Claim("obstacle_bend", "Each obstacle bends the object's path measurably.", ">", "m",
          "well above the centimetre-level position noise of the object on a straight run",
          _per_obstacle("max_lateral_deviation_near_obstacle", "max_lateral_deviation_near_obstacle", float, tol.LATERAL_DEVIATION_MIN)),
    Claim("obstacle_vehicles", "The vehicles avoid each obstacle: their hulls never touch it.", ">", "m",
          "the hull's bounding sphere must stay clear of the sphere",
          _per_obstacle("min_hull_obstacle_clearance", "min over vehicles of min_hull_obstacle_clearance", min, 0.0)),
    Claim("obstacle_object", "The object avoids each obstacle.", ">", "m",
          "the object's box (Table 8) must stay clear of the sphere",
          _per_obstacle("min_object_obstacle_clearance", "min_object_obstacle_clearance", float, 0.0)),
    Claim("smooth_acceleration", "The avoidance is smooth: the vehicles' acceleration stays small.", "<", "m/s^2",
          "potential forces of tens of N on tonnes of vehicles, arms and object (rigid plus added mass) give "
          "cm/s^2; 0.1 m/s^2 is an order of magnitude above that and far below a jerky manoeuvre; judged from the "
          "start of the desired motion (t_start) on", _acceleration),
    Claim("smooth_attitude", "The avoidance is smooth: roll and pitch stay small.", "<", "rad",
          "0.1 rad (about 6 deg) of roll or pitch", _tilt),
    Claim("grasps_hold", "The rigid grasps hold.", "<", "m or rad",
          "a weld drifting beyond 1e-8 would mean the solver lost the constraints", _grasp),
    Claim("neighbour_estimation", "The neighbour distance vectors (eq. 16-18) are estimated to about a decimetre.", "<",
          "m", "heading error of a calibrated magnetometer (1 deg RMS, 3 deg at most) times distance: "
          "rms below 15 cm, max below 30 cm", _neighbour_error),
    Claim("world_estimation", "The world position (eq. 19) is estimated to decimetres.", "<", "m",
          "GPS (5 cm) + USBL + propagation between fixes: rms below 0.3 m", _world_error),
)


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def evaluate(metrics: dict, parameters=None) -> list[ClaimRow]:
    """One :class:`ClaimRow` per compared quantity of every claim in :data:`CLAIMS`.

    Parameters
    ----------
    metrics : dict
        ``metrics.json`` of a run (``{name: {"value": ..., "unit": ...}}``; extra keys ignored).
    parameters : study.parameters.Parameters, optional
        For thresholds taken from the tables (R of Table 1); default ``load_parameters()``.
    """
    if parameters is None:
        from study.parameters import load_parameters
        parameters = load_parameters()
    out = []
    for c in CLAIMS:
        try:
            rows = c.rows(metrics, parameters)
        except (KeyError, TypeError, ValueError) as exc:
            out.append(ClaimRow(c.group, c.text, f"not stored ({exc})", None, c.comparison, None, c.unit, None,
                                c.basis))
            continue
        for label, value, threshold in rows:
            value = float(value)
            passed = bool(_COMPARE[c.comparison](value, threshold)) if _finite(value) else False
            out.append(ClaimRow(c.group, c.text, label, value, c.comparison, float(threshold), c.unit, passed,
                                c.basis))
    return out


def margin(value: float | None, comparison: str, threshold: float | None) -> float | None:
    """Signed distance of ``value`` from its limit, positive on the passing side, in the claim's unit:
    ``threshold - value`` for < and <=, ``value - threshold`` for > and >=, ``-|value - threshold|`` for ==
    (zero is then the only pass). None when not evaluated; -inf for a non-finite value (a failed row)."""
    if value is None or threshold is None:
        return None
    if not _finite(value):
        return float("-inf")
    if comparison in ("<", "<="):
        return float(threshold - value)
    if comparison in (">", ">="):
        return float(value - threshold)
    return -abs(float(value - threshold))


def verdicts(metrics: dict, parameters=None) -> dict:
    """The mission outcome of one run, as stored in its ``metrics.json`` and its study record.

    Returns ``{"passed": bool (every evaluated claim passed, at least one evaluated), "n_passed",
    "n_evaluated", "claims": {group: {"passed": bool | None, "margin": float | None (the least row margin,
    :func:`margin`), "unit", "rows": [{"metric", "value", "comparison", "threshold", "margin",
    "passed"}]}}}``. A claim passes when every one of its rows passes; a claim with an unevaluated row is
    not evaluated (None), never a pass.
    """
    rows = evaluate(metrics, parameters)
    out: dict[str, dict] = {}
    for r in rows:
        c = out.setdefault(r.group, {"passed": True, "margin": None, "unit": r.unit, "rows": []})
        mg = margin(r.value, r.comparison, r.threshold)
        c["rows"].append({"metric": r.metric, "value": r.value, "comparison": r.comparison,
                          "threshold": r.threshold, "margin": mg, "passed": r.passed})
        if r.passed is None or c["passed"] is None:
            c["passed"] = None
        else:
            c["passed"] = bool(c["passed"] and r.passed)
        if mg is not None:
            c["margin"] = mg if c["margin"] is None else min(c["margin"], mg)
    evaluated = [c for c in out.values() if c["passed"] is not None]
    n_pass = sum(1 for c in evaluated if c["passed"])
    return {"passed": bool(evaluated) and n_pass == len(evaluated), "n_passed": n_pass,
            "n_evaluated": len(evaluated), "claims": out}


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (without continuity correction) of a binomial proportion: SciPy's
    ``binomtest(k, n).proportion_ci(method="wilson")``; ``(low, high)``, ``(nan, nan)`` for ``n = 0``."""
    if n <= 0:
        return float("nan"), float("nan")
    from scipy.stats import binomtest
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)
