"""The Object-Environment layer (sec. 2.1.4, "may be extended").

Each agent builds the layer's input only from what it knows: the object's box a priori, its own
pose in the object frame (eq. 16) and its echosounder's obstacle vectors (the same rows its
Vehicle-Environment layer uses). The scenario ``boulder`` carries the object over a boulder that the
vehicles pass clear of: without the layer the object's underside passes within 0.5 m of it, with
the layer above 1 m, and the paper's claims on formation, forces and grasps still hold.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mbs_models.rotations import rpy_to_rotation
from study.analysis import metrics as metrics_mod
from study.vehicle.potentials import (
    ObjectEnvironmentInput,
    PotentialGains,
    box_sphere_clearance,
    object_environment_force,
    object_environment_from_vehicle,
)
from study.world.runner import run_scenario
from study.world.scenario import load_scenario


def test_agent_input_is_the_world_geometry_seen_from_the_vehicle(params, rng):
    half = 0.5 * params.object.dimensions
    gains = PotentialGains.from_parameters(params)
    for _ in range(20):
        R_wo = rpy_to_rotation(rng.uniform(-0.3, 0.3, 3))
        c_obj = rng.uniform(-5, 5, 3)
        eta_obj = np.array([rng.uniform(-1, 1), 2.5 * rng.choice([-1, 1]), rng.uniform(-0.3, 0.3)])  # vehicle at an end
        R_ov = rpy_to_rotation(rng.uniform(-np.pi, np.pi, 3))
        R_wv = R_wo @ R_ov                                   # so that R_wv R_ov^T = R_wo
        p_v = c_obj + R_wo @ eta_obj
        points = c_obj + rng.uniform(-8, 8, (3, 3))          # sensed obstacle surface points, world
        d_obs = np.vstack([p_v - points, [np.nan] * 3])      # surface point -> vehicle rows, one unseen
        env = object_environment_from_vehicle(half, eta_obj, R_ov, R_wv, d_obs)
        truth = ObjectEnvironmentInput(c_obj, R_wo, half, points, np.zeros(3))
        np.testing.assert_allclose(object_environment_force(env, gains.d_oe, gains.k_oe),
                                   object_environment_force(truth, gains.d_oe, gains.k_oe), rtol=1e-9, atol=1e-12,
                                   err_msg="agent-built Object-Environment force vs the world geometry")
        cl_agent, _ = box_sphere_clearance(env.centre, env.rotation, half, env.sphere_centres, 0.0)
        cl_true, _ = box_sphere_clearance(c_obj, R_wo, half, points, 0.0)
        np.testing.assert_allclose(cl_agent, cl_true, atol=1e-12, err_msg="clearance to the sensed points")


def test_scenario_key_is_validated(tmp_path):
    from study.world.scenario import ScenarioError, scenario_path
    text = scenario_path("boulder").read_text().replace("object_environment = true", 'object_environment = "yes"')
    bad = tmp_path / "boulder.toml"
    bad.write_text(text)
    with pytest.raises(ScenarioError, match="object_environment"):
        load_scenario(bad)
    assert load_scenario("boulder").object_environment is True
    assert load_scenario("paper").object_environment is False, "the paper scenario runs without the layer"


def _clearance(result, params):
    o = result.scenario.obstacles[0]
    return float(metrics_mod.object_obstacle_clearance(result.timeseries, params, o.centre, o.radius).min())


@pytest.mark.slow
def test_layer_lifts_the_object_clear_of_the_boulder_and_the_claims_hold():
    """The boulder lies below the object. The default echosounder is a horizontal scanning head, which cannot
    see below the vehicle; the scenario file sets the field-of-view echosounder itself (its
    ``[parameters."sensors.csv"]`` row), as an I-AUV working over the seabed carries a downward-looking sonar.

    With the layer the whole scenario runs and the paper's claims that apply to it hold (those of
    tests/test_paper.py, through study.analysis.claims); without it the run stops once the object has passed
    the boulder (its closest approach, at about t = 150 s measured)."""
    from study.analysis import claims
    from study.world.runner import scenario_parameters
    sc = load_scenario("boulder")
    params = scenario_parameters(sc)
    assert params.sensors.echo_scan_period == 0.0, "the boulder scenario's own sensor row was not applied"
    with_layer = run_scenario(sc, parameters=params)
    without = run_scenario(dataclasses.replace(sc, object_environment=False), parameters=params, duration=180.0)
    assert with_layer.failure is None and without.failure is None, (with_layer.failure, without.failure)
    c_off, c_on = _clearance(without, params), _clearance(with_layer, params)
    assert c_off < 0.5, f"without the layer the object clears the boulder by {c_off:.3f} m: the scenario tests nothing"
    assert c_on > 1.0, f"with the layer the object clears the boulder by only {c_on:.3f} m (without: {c_off:.3f} m)"
    m = metrics_mod.compute(with_layer.timeseries, sc, with_layer.parameters, with_layer.network_log)
    # every claim of sec. 4.1 but the bend of the path beside each obstacle (the boulder lies under the path,
    # so the swarm is meant to pass over it, not round it)
    groups = {"final_sphere", "formation", "collision_force", "workspace_force", "arm_collision_force",
              "swarm_largest", "polygon_constant", "obstacle_vehicles", "obstacle_object", "smooth_acceleration",
              "smooth_attitude", "grasps_hold", "neighbour_estimation", "world_estimation"}
    rows = [r for r in claims.evaluate(m, with_layer.parameters) if r.group in groups]
    assert {r.group for r in rows} == groups, f"claims not all evaluated: {groups - {r.group for r in rows}}"
    failed = [f"{r.claim} {r.metric} = {r.value!r} {r.unit}, required {r.comparison} {r.threshold!r}"
              for r in rows if r.passed is not True]
    assert not failed, f"with the Object-Environment layer over the boulder: {failed}"