"""Working-pose trim of each I-AUV (issue [fidelity] item 1).

Foam and lead are derived for each I-AUV's initial grasp configuration so that weight and
buoyancy give no moment with the vehicle level; a released I-AUV (no thrust, no grasp, arm held
by its servos in the grasp pose) must then float level to within the printed free-trim angle.
"""
from __future__ import annotations

import numpy as np
import exudyn as exu
import pytest

from mbs_models.system import build_system, displaced_volumes

pytestmark = pytest.mark.slow

MAX_FREE_TRIM_DEG = 1.0      # the bound on the free-trim angle


@pytest.fixture(scope="module")
def released(params):
    # vehicles 1 and 2 hold mirror-image grasps (3 and 4 repeat them): both kinds of pose
    return build_system(params, n_vehicles=2, object_position=(0.0, 0.0, 20.0), grasp=False)


def test_trim_is_derived_keeps_the_table5_mass_and_a_positive_metacentric_height(released, params):
    p = params
    vol = displaced_volumes(p)["vehicle"]
    for k, tr in enumerate(released.trims):
        assert abs(tr.mass - p.vehicle.mass) < 1e-9, f"vehicle {k + 1}: body mass {tr.mass} kg != Table 5 {p.vehicle.mass} kg"
        assert abs(tr.volume - vol) < 1e-12, f"vehicle {k + 1}: displaced volume {tr.volume} != neutral-trim volume {vol} m^3"
        assert np.all(tr.lead_mass >= 0) and np.all(tr.foam_volume >= 0), f"vehicle {k + 1}: negative trim amounts"
        assert np.max(np.abs(tr.residual_moment)) < 1e-9, f"vehicle {k + 1}: residual trim moment {tr.residual_moment} N m"
        assert np.degrees(tr.free_trim_angle) <= MAX_FREE_TRIM_DEG, f"vehicle {k + 1}: free-trim angle {np.degrees(tr.free_trim_angle):.3f} deg"
        assert tr.metacentric_height > 0, f"vehicle {k + 1}: metacentric height {tr.metacentric_height} m"
        # without the trim the arm pose tips the vehicle far over: the trim is what keeps it level
        assert np.degrees(tr.untrimmed_angle) > 10.0, f"vehicle {k + 1}: untrimmed angle {np.degrees(tr.untrimmed_angle):.1f} deg"


def test_released_iauv_floats_level_within_the_free_trim_angle(released):
    m = released
    exu.SolveDynamic(m.mbs, m.simulation_settings(30.0))
    for i in range(len(m.vehicles)):
        R = m.vehicle_pose(i)[:3, :3]
        tilt = np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
        assert tilt <= MAX_FREE_TRIM_DEG, f"released vehicle {i + 1} tilted {tilt:.3f} deg after 30 s (> {MAX_FREE_TRIM_DEG} deg)"
