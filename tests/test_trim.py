"""Working-pose trim of each I-AUV.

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

MAX_FREE_TRIM_DEG = 1.0      # deg: the bound asked of the free trim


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


def test_trim_blocks_fit_inside_the_hull_at_their_sites(released, params):
    """Foam and lead are blocks centred on their sites: each amount within the largest block that fits
    there, that block inside the hull box and clear of its mirror images (by hand for the shipped sites:
    foam 2 (0.4 - 0.3) x 2 (0.3 - 0.2) x 2 (0.2 - 0.15) m = 4 L)."""
    p = params
    half = 0.5 * np.array([p.vehicle.length, p.vehicle.breadth, p.vehicle.height])
    for k, tr in enumerate(released.trims):
        assert np.all(tr.foam_volume <= tr.foam_capacity * (1 + 1e-12)), f"vehicle {k + 1}: foam {tr.foam_volume} m^3"
        assert np.all(tr.lead_mass <= tr.lead_capacity * (1 + 1e-12)), f"vehicle {k + 1}: lead {tr.lead_mass} kg"
        for sites, cap, rho_b in ((tr.foam_sites, tr.foam_capacity, 1.0), (tr.lead_sites, tr.lead_capacity,
                                                                           p.trim.rho_lead)):
            e = np.minimum(half - np.abs(sites), np.concatenate([np.abs(sites[:, :2]), np.full((4, 1), np.inf)], 1))
            assert np.allclose(cap / rho_b, 8 * np.prod(e, axis=1), rtol=1e-12)
            assert np.all(np.abs(sites) + e <= half + 1e-12)
    x, y, z = p.trim.foam_x, p.trim.foam_y, p.trim.foam_z
    by_hand = 8 * (half[0] - x) * (half[1] - y) * (half[2] - abs(z))
    assert released.trims[0].foam_capacity[0] == pytest.approx(by_hand, rel=1e-12)


def test_released_iauv_floats_level_within_the_free_trim_angle(released):
    """The largest tilt over the 30 s, not only the tilt at the end."""
    m = released
    peak = np.zeros(len(m.vehicles))

    def sample(mbs, t):
        for i in range(len(m.vehicles)):
            R = m.vehicle_pose(i)[:3, :3]
            peak[i] = max(peak[i], np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))

    m.add_prestep(sample)
    exu.SolveDynamic(m.mbs, m.simulation_settings(30.0))
    for i in range(len(m.vehicles)):
        R = m.vehicle_pose(i)[:3, :3]
        tilt = np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
        print(f"released vehicle {i + 1}: tilt {tilt:.3f} deg at 30 s, peak {max(peak[i], tilt):.3f} deg")
        assert max(peak[i], tilt) <= MAX_FREE_TRIM_DEG, (
            f"released vehicle {i + 1} tilted up to {max(peak[i], tilt):.3f} deg within 30 s (> {MAX_FREE_TRIM_DEG} deg)")
