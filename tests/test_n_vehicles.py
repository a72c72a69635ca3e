"""More vehicles than the paper's four: the 6- and 8-vehicle grasp layouts and a short 6-vehicle run."""
from __future__ import annotations

import numpy as np
import pytest

from mbs_models import arm as arm_kin
from mbs_models.system import grasp_configurations, grasp_frames, homogeneous, rpy_to_rotation
from study.analysis import tolerances as tol
from study.world.runner import columns, run_scenario


@pytest.mark.parametrize("n", [6, 8])
def test_layout_frames_start_with_the_corners_and_lie_on_the_object(params, n):
    frames = grasp_frames(params, n)
    assert frames.shape == (n, 4, 4), f"{n} grasp frames"
    np.testing.assert_allclose(frames[:4], grasp_frames(params, 4), atol=0, err_msg="vehicles 1-4 keep the corners")
    half = 0.5 * np.array([params.object.length, params.object.breadth, params.object.height])
    p = frames[:, :3, 3]
    # every grasp on the envelope: on at least one face, inside the others
    on_face = np.isclose(np.abs(p), half, atol=1e-9)
    assert np.all(on_face.any(axis=1)) and np.all(np.abs(p) <= half + 1e-9), f"grasp points {p}"
    # the approach axis points into the face it sits on
    for k in range(n):
        face = int(np.flatnonzero(on_face[k])[0])
        inward = -np.sign(p[k, face]) * np.eye(3)[face]
        np.testing.assert_allclose(frames[k, :3, 2], inward, atol=1e-12, err_msg=f"grasp {k + 1} approach axis")


def test_eight_vehicles_start_at_the_grasps_of_their_layout(params):
    """Each vehicle's initial arm reaches the grasp row it is welded to (rows g1-g4, g7-g10 for 8 vehicles,
    not the first eight rows of the table: that mismatch started the 8-vehicle model 2.4 m off its welds)."""
    frames = grasp_frames(params, 8)
    dh = arm_kin.DHTable.from_parameters(params)
    base = homogeneous(rpy_to_rotation(params.arm_mounting.base_rpy), params.arm_mounting.base_position)
    for k, sol in enumerate(grasp_configurations(params, 8)):
        T_ee = sol.T_world_vehicle @ base @ arm_kin.forward_kinematics(sol.q, dh)
        np.testing.assert_allclose(T_ee, frames[k], atol=1e-6, err_msg=f"vehicle {k + 1} end-effector vs its grasp")


def test_time_series_columns_follow_n():
    cols = columns(6, 2)
    assert "v6_x" in cols and "v6_f_total_z" in cols and "v7_x" not in cols


@pytest.mark.slow
def test_six_vehicles_keep_formation_and_grasps_over_a_short_stretch(params):
    r = run_scenario("paper", parameters=params, n_vehicles=6, duration=3.0)
    assert r.failure is None, r.failure
    df = r.timeseries
    assert all(f"v{i}_x" in df.columns for i in range(1, 7)), "six vehicles in the time series"
    assert df["grasp_violation"].max() < tol.MAX_GRASP_VIOLATION, f"grasp violation {df['grasp_violation'].max():.3g}"
    P = np.stack([df[[f"v{i}_x", f"v{i}_y", f"v{i}_z"]].to_numpy() for i in range(1, 7)], axis=1)
    D = np.linalg.norm(P[:, :, None] - P[:, None], axis=-1)
    iu = np.triu_indices(6, 1)
    d0 = D[0][iu]
    dev = np.max(np.abs(D[:, iu[0], iu[1]] - d0), axis=0)
    limit = tol.FORMATION_DEVIATION_FRACTION * d0.min()
    assert dev.max() < limit, f"inter-vehicle distance deviation {dev.max():.4f} m > {limit:.4f} m"
    # the object is held: its centre stays within a few cm of where it started over 3 s at rest
    moved = np.linalg.norm(df[["obj_x", "obj_y", "obj_z"]].to_numpy() - df[["obj_x", "obj_y", "obj_z"]].to_numpy()[0], axis=1)
    assert moved.max() < 0.05, f"object drifted {moved.max():.3f} m in 3 s"
