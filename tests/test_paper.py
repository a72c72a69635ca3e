"""The paper's claims of sec. 4.1 on the reproduced run of ``params/scenarios/paper.toml``.

One session-scoped run of the whole scenario (about 80 s of wall time); every test reads its
stored time series or its metrics (pure functions of the time series).
"""
from __future__ import annotations

import numpy as np
import pytest

from study import metrics as metrics_mod
from study.runner import run_scenario
from study.scenario import load_scenario

pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def paper_run(params):
    r = run_scenario("paper", parameters=params)
    assert r.failure is None, r.failure
    return r


@pytest.fixture(scope="session")
def paper_metrics(paper_run, params):
    return metrics_mod.compute(paper_run.timeseries, paper_run.scenario, params, paper_run.network_log)


def value(m, key):
    return m[key]["value"]


def test_vehicles_reach_the_final_desired_sphere(paper_metrics, params):
    R = params.vehicle_vehicle.R
    final = value(paper_metrics, "final_distance_to_gd")
    # the claim is "within the sphere": no tolerance beyond R itself
    assert max(final) <= R, f"final distances to G_d {np.round(final, 2)} m, sphere radius R = {R} m"
    assert value(paper_metrics, "all_within_final_sphere") is True


def test_formation_is_kept_and_collision_force_is_nearly_zero(paper_metrics, paper_run):
    dev = value(paper_metrics, "max_inter_vehicle_distance_deviation")
    d0 = []
    df = paper_run.timeseries
    for pair in dev:
        i, j = (int(x) for x in pair.split("-"))
        d0.append(np.linalg.norm(metrics_mod.positions(df, i)[0] - metrics_mod.positions(df, j)[0]))
    # "nearly constant": the arms and grasps are rigid up to servo compliance; 3 % of the shortest
    # initial distance (2.1 m -> 6 cm) separates compliance from a formation that opens or closes
    limit = 0.03 * min(d0)
    assert max(dev.values()) < limit, f"inter-vehicle distance deviations {dev} m exceed {limit:.3f} m"
    # collision potential (eq. 8) active only below d_c: nearly zero means below 1 % of the mean
    # swarm force on vehicle 1 at any time
    swarm_mean = value(paper_metrics, "vehicle1_mean_force")["swarm"]
    assert value(paper_metrics, "max_collisions_force") <= 0.01 * swarm_mean, "collision force not nearly zero"


def test_workspace_and_arm_collision_forces_are_zero_throughout(paper_metrics):
    # eq. 11 and 13 vanish inside [WS_min, WS_max]: the arm controller keeps the end-effector there,
    # so the forces must be exactly zero, not merely small
    assert value(paper_metrics, "max_ws_force") == 0.0, "workspace force acted"
    assert value(paper_metrics, "max_racoll_force") == 0.0, "arm-collision force acted"


def test_swarm_potential_is_the_largest_contribution_and_polygon_force_nearly_constant(paper_metrics):
    share = value(paper_metrics, "vehicle1_force_share")
    others = {k: v for k, v in share.items() if k != "swarm"}
    assert share["swarm"] > max(others.values()), f"vehicle 1 force shares {share}"
    # "quite constant": the polygon force depends only on the nearly constant inter-vehicle distances;
    # a coefficient of variation of 10 % allows for their centimetre-level changes
    cv = value(paper_metrics, "polygon_force_cv")
    assert cv < 0.10, f"polygon force coefficient of variation {cv:.3f}"


def test_obstacles_bend_the_path_and_are_avoided_by_vehicles_and_object(paper_metrics):
    lat = value(paper_metrics, "max_lateral_deviation_near_obstacle")
    hull = value(paper_metrics, "min_hull_obstacle_clearance")
    obj = value(paper_metrics, "min_object_obstacle_clearance")
    for k in lat:
        # measurable: well above the position noise of the object on a straight run (centimetres)
        assert lat[k] > 0.3, f"{k}: lateral deviation {lat[k]:.2f} m is not a measurable bend"
        # avoided: the hull's bounding sphere never touches the sphere, nor does the object's box
        assert min(hull[k]) > 0.0, f"{k}: hull clearances {np.round(hull[k], 3)} m"
        assert obj[k] > 0.0, f"{k}: object clearance {obj[k]:.3f} m"


def test_avoidance_is_smooth(paper_metrics):
    # bounded acceleration during the transport: the potential forces (tens of N) on the assembly
    # (about 2000 kg rigid plus 15000 kg added mass) give centimetres per second squared; 0.1 m/s^2
    # is an order of magnitude above that and far below a jerky manoeuvre
    a = value(paper_metrics, "max_vehicle_acceleration")
    assert a < 0.1, f"max vehicle acceleration {a:.3f} m/s^2"
    tilt = value(paper_metrics, "max_roll_pitch")
    assert tilt < 0.1, f"max roll/pitch {tilt:.3f} rad"


def test_grasps_hold_and_estimation_errors_are_bounded(paper_metrics):
    assert value(paper_metrics, "max_grasp_violation") < 1e-8
    e = value(paper_metrics, "estimation_error")
    # neighbour vectors from the object frame (eq. 16-18): attitude error x distance, a few cm
    assert e["neighbour_vectors"]["rms"] < 0.02 and e["neighbour_vectors"]["max"] < 0.2, e["neighbour_vectors"]
    # world position from relayed USBL fixes (eq. 19): GPS 5 cm + USBL + propagation, decimetres
    assert e["world_position"]["rms"] < 0.3, e["world_position"]


def test_same_seed_gives_identical_results(paper_run, params):
    """A second run of the first 60 s with the same seed reproduces the stored series bit for bit."""
    again = run_scenario("paper", parameters=params, duration=60.0)
    a = paper_run.timeseries.iloc[: len(again.timeseries) - 1]
    b = again.timeseries.iloc[: len(again.timeseries) - 1]
    assert a.shape == b.shape
    assert np.array_equal(a.to_numpy(), b.to_numpy(), equal_nan=True), "same seed, different time series"
    sc = load_scenario("paper")
    ma = metrics_mod.compute(a, sc, params)
    mb = metrics_mod.compute(b, sc, params)
    import json
    assert json.dumps(ma, sort_keys=True) == json.dumps(mb, sort_keys=True), "same seed, different metrics"
