"""The model's read-outs from one coordinate read against Exudyn's own output calls, and the key
table of the recorded row."""
from __future__ import annotations

import numpy as np
import pytest



@pytest.mark.slow
def test_kinematic_state_from_coordinates_matches_the_output_calls(params):
    """Model.kinematic_state (one coordinate read) equals the per-item output calls it replaces."""
    import exudyn as exu
    from study.world.runner import run_scenario
    OVT = exu.OutputVariableType
    r = run_scenario("paper", parameters=params, duration=2.0)
    m = r.world.model
    mbs = m.mbs
    s = m.kinematic_state()
    for i, v in enumerate(m.vehicles):
        np.testing.assert_allclose(s["vehicle_T"][i], m.vehicle_pose(i), atol=1e-12)
        np.testing.assert_allclose(s["vehicle_vel"][i], mbs.GetNodeOutput(v.node, OVT.Velocity), atol=1e-12)
        np.testing.assert_allclose(s["vehicle_acc"][i], mbs.GetNodeOutput(v.node, OVT.Acceleration), atol=1e-9)
        np.testing.assert_allclose(s["vehicle_omega"][i],
                                   mbs.GetObjectOutputBody(v.body, OVT.AngularVelocityLocal, [0, 0, 0]), atol=1e-12)
        np.testing.assert_allclose(s["ee_T"][i], m.end_effector_pose(i), atol=1e-12)
        theta = [mbs.GetObjectOutput(sv, OVT.Rotation) for sv in m.arms[i].servos]
        np.testing.assert_allclose(s["theta"][i], theta, atol=1e-11)   # the servo's own last angle
    np.testing.assert_allclose(s["object_T"], m.body_pose(m.object_body), atol=1e-12)
    loads = m.grasp_load_norms()
    for i, w in enumerate(m.grasp_joints):
        np.testing.assert_allclose(loads[i], [np.linalg.norm(mbs.GetObjectOutput(w, OVT.ForceLocal)),
                                              np.linalg.norm(mbs.GetObjectOutput(w, OVT.TorqueLocal))], rtol=1e-12)
    assert loads.min() > 1.0, "the welds carry the object: the comparison is not vacuous"
    assert np.abs(s["vehicle_vel"]).max() > 1e-6, "the vehicles move: the comparison is not vacuous"


@pytest.mark.parametrize("n, m", [(4, 2), (6, 0), (8, 3)])
def test_row_key_table_names_time_series_columns_once(n, m):
    """The per-world key table of the recorded row names existing columns, each at most once."""
    from types import SimpleNamespace
    from study.world.runner import _row_keys, columns
    keys = _row_keys(SimpleNamespace(n=n, obstacle_radii=np.ones(m)))
    flat = list(keys["obj"]) + [k for group in ("pose", "forces", "est", "dobs", "q") for per in keys[group] for k in per]
    assert len(flat) == len(set(flat)), "a column named twice"
    missing = set(flat) - set(columns(n, m))
    assert not missing, f"keys that are not columns: {sorted(missing)[:5]}"
    assert len(keys["forces"]) == n and len(keys["forces"][0]) == 3 * (5 + m + 2)      # + clutter and total
