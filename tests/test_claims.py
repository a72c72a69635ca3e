"""The claims module (study.analysis.claims): rows, comparisons and claims that cannot be evaluated."""
from __future__ import annotations

import copy

import pytest

from study.analysis import claims


def _metrics(R):
    """A metrics dict shaped like metrics.json in which every claim holds."""
    def m(v):
        return {"value": v, "unit": "-"}
    return {
        "final_distance_to_gd": m([0.5 * R, 0.9 * R]),
        "max_inter_vehicle_distance_deviation": m({"1-2": 0.01, "1-3": 0.02}),
        "initial_inter_vehicle_distance": m({"1-2": 2.1, "1-3": 4.0}),
        "max_collisions_force": m(0.0),
        "vehicle1_mean_force": m({"swarm": 10.0, "polygon": 1.0}),
        "max_ws_force": m(0.0), "max_racoll_force": m(0.0),
        "vehicle1_force_share": m({"swarm": 0.6, "polygon": 0.3, "obstacle1": 0.1}),
        "polygon_force_cv": m(0.05),
        "max_lateral_deviation_near_obstacle": m({"obstacle1": 0.8, "obstacle2": 0.7}),
        "min_hull_obstacle_clearance": m({"obstacle1": [0.4, 0.2], "obstacle2": [0.3, 0.5]}),
        "min_object_obstacle_clearance": m({"obstacle1": 1.0, "obstacle2": 2.0}),
        "max_vehicle_acceleration": m(0.01), "max_roll_pitch": m(0.02),
        "max_grasp_violation": m(1e-12),
        "estimation_error": m({"neighbour_vectors": {"rms": 0.01, "max": 0.05},
                               "world_position": {"rms": 0.1, "max": 0.3}}),
    }


def test_every_claim_passes_on_metrics_that_meet_it(params):
    rows = claims.evaluate(_metrics(params.vehicle_vehicle.R), params)
    assert {r.group for r in rows} == {c.group for c in claims.CLAIMS}, "a claim gave no row"
    assert all(r.passed is True for r in rows), [r for r in rows if r.passed is not True]
    # per-obstacle claims give one row per obstacle
    assert sum(r.group == "obstacle_bend" for r in rows) == 2


def test_thresholds_follow_the_tables_and_failures_are_reported(params):
    R = params.vehicle_vehicle.R
    m = _metrics(R)
    m["final_distance_to_gd"]["value"] = [0.5 * R, R + 0.01]
    m["min_hull_obstacle_clearance"]["value"]["obstacle2"] = [0.3, -0.05]
    rows = {(r.group, r.metric): r for r in claims.evaluate(m, params)}
    final = rows[("final_sphere", "max over vehicles of final_distance_to_gd")]
    assert final.threshold == R and final.passed is False and final.value == pytest.approx(R + 0.01)
    hull = rows[("obstacle_vehicles", "min over vehicles of min_hull_obstacle_clearance obstacle2")]
    assert hull.passed is False and hull.value == pytest.approx(-0.05)
    formation = next(r for r in rows.values() if r.group == "formation")
    assert formation.threshold == pytest.approx(0.03 * 2.1), "3 % of the shortest initial distance"


def test_missing_metric_is_not_evaluated_never_passed(params):
    m = copy.deepcopy(_metrics(params.vehicle_vehicle.R))
    del m["initial_inter_vehicle_distance"]
    m["max_lateral_deviation_near_obstacle"]["value"] = {}
    rows = claims.evaluate(m, params)
    for group in ("formation", "obstacle_bend"):
        (r,) = [r for r in rows if r.group == group]
        assert r.passed is None and r.value is None and r.status == "not evaluated", r
    # a non-finite value fails
    m["polygon_force_cv"]["value"] = float("nan")
    (r,) = [r for r in claims.evaluate(m, params) if r.group == "polygon_constant"]
    assert r.passed is False
