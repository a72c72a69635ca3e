"""Object construction presets: one construction gives mass, displaced
volume, inertia, added mass and drag; the swarm can carry each preset's net weight."""
from __future__ import annotations

import numpy as np
import pytest

from mbs_models.hydro_coefficients import box_coefficients
from mbs_models.system import object_model
from mbs_models.thrusters import max_pure_wrench
from study.parameters import OBJECT_CONSTRUCTIONS, with_object_construction

#: Stated margin: the swarm's pure-heave thrust must be at least twice the object's net weight, so
#: that half of it stays free for attitude control, the swarm potentials and disturbances.
HEAVE_MARGIN = 2.0


@pytest.mark.parametrize("construction", sorted(OBJECT_CONSTRUCTIONS))
def test_swarm_heave_thrust_carries_the_net_weight_with_margin(params, construction):
    p = with_object_construction(params, construction)
    obj = object_model(p)
    w = obj.weight_in_water(p.environment.rho_w, p.environment.g)
    up = max_pure_wrench(p.thrusters.H, p.thrusters.max_thrust, [0, 0, -1, 0, 0, 0])
    assert w > 0, f"{obj.name}: net weight {w:.1f} N, but Table 8 says the object sinks"
    n = 4                                   # the paper's swarm (params/grasps.csv holds rows for up to 10)
    assert n * up >= HEAVE_MARGIN * w, (
        f"{obj.name}: heave thrust of {n} vehicles {n * up:.0f} N < {HEAVE_MARGIN} x net weight {w:.0f} N")
    assert obj.mass == p.object_mass.mass and obj.volume == p.object_mass.volume, "object model and tables disagree"


def test_closed_box_has_the_envelope_mass_and_added_mass(params):
    p = with_object_construction(params, 1)
    obj = object_model(p)
    l, b, h, rho = p.object.length, p.object.breadth, p.object.height, p.environment.rho_w
    assert obj.volume == pytest.approx(l * b * h, rel=1e-12), "closed box volume is not the envelope"
    assert obj.mass == pytest.approx(p.object_mass.box_density_ratio * rho * l * b * h, rel=1e-12)
    env = box_coefficients(l, b, h, rho, cd=(1, 1, 1), cd_rot=1, mass=obj.mass, linear_time_constant=1)
    np.testing.assert_allclose(obj.coefficients.added_mass, env.added_mass, rtol=1e-12,
                               err_msg="closed box: added mass is not the envelope's")
    # sway by hand from DNV-RP-H103 Table A-2: the block is 4 m long along y, face 1.75 x 1 m.
    # square prism row with a = sqrt(1.75 * 1), b/a = 4/a = 3.024: f = C_A b/a between rows 3 (0.24*3) and
    # 4 (0.19*4); the face's shape through the plate rows b/a = 1.59 (0.704) and 2.0 (0.757), in a/b
    a = np.sqrt(l * h)
    t = b / a
    f = 0.72 + (t - 3.0) * (0.76 - 0.72)
    u = h / l                                          # a/b of the 1 x 1.75 face
    ca_face = 0.757 + (u - 0.5) / (1 / 1.59 - 0.5) * (0.704 - 0.757)
    m_sway = ca_face * rho * np.pi / 4 * h * h * l * f / (0.579 * np.pi / 4)
    assert obj.coefficients.added_mass[1] == pytest.approx(m_sway, rel=1e-9), \
        f"closed-box sway added mass {obj.coefficients.added_mass[1]:.1f} kg, DNV by hand {m_sway:.1f} kg"


def test_open_frame_added_mass_equals_strip_theory_closed_form(params):
    p = with_object_construction(params, 2)
    obj = object_model(p)
    om = p.object_mass
    D = om.frame_member_diameter
    rho = p.environment.rho_w
    Lx, Ly, Lz = p.object.length - D, p.object.breadth - D, p.object.height - D
    ax, ay, az = Lx / 2, Ly / 2, Lz / 2                # half distances between the member centre lines
    m1 = om.frame_member_CA * rho * np.pi * D * D / 4  # added mass per length, normal to a member
    expected = m1 * np.array([
        4 * (Ly + Lz), 4 * (Lx + Lz), 4 * (Lx + Ly),
        4 * Lx * (ay ** 2 + az ** 2) + 4 * (Ly ** 3 + Lz ** 3) / 12,
        4 * Ly * (ax ** 2 + az ** 2) + 4 * (Lx ** 3 + Lz ** 3) / 12,
        4 * Lz * (ax ** 2 + ay ** 2) + 4 * (Lx ** 3 + Ly ** 3) / 12])
    np.testing.assert_allclose(obj.coefficients.added_mass, expected, rtol=1e-12,
                               err_msg="open frame added mass vs strip-theory closed form")
    # translational drag: 1/2 rho Cd D times the member length normal to the motion
    drag = 0.5 * rho * om.frame_member_Cd * D * np.array([4 * (Ly + Lz), 4 * (Lx + Lz), 4 * (Lx + Ly)])
    np.testing.assert_allclose(obj.coefficients.quadratic_damping[:3], drag, rtol=1e-12)
    # mass and displaced volume of the sealed members, nothing entrained; the node overlaps are
    # checked in test_open_frame_volume_and_mass_by_hand_with_the_node_overlaps
    L = 4 * (Lx + Ly + Lz)
    assert obj.volume < np.pi / 4 * D * D * L and obj.mass < om.frame_material_density * np.pi / 4 * (
        D ** 2 - (D - 2 * om.frame_member_wall) ** 2) * L, "the node overlaps are not subtracted"
    assert obj.coefficients.added_mass[2] < 0.1 * object_model(with_object_construction(params, 1)).coefficients.added_mass[2]


def _node_union_excess_by_voxels(r: float, n: int = 200) -> float:
    """Volume counted twice at one frame node, by counting grid cells: the sum of the three member pieces
    (cylinders of radius r running from the node centre along -x, -y and -z) minus their union, in the
    cube [-r, r]^3 outside which they do not meet (an oracle independent of the Steinmetz closed forms)."""
    x = -r + (np.arange(n) + 0.5) / n * (2 * r)
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    a = (X <= 0) & (Y ** 2 + Z ** 2 <= r * r)              # the member along -x
    b = (Y <= 0) & (X ** 2 + Z ** 2 <= r * r)
    c = (Z <= 0) & (X ** 2 + Y ** 2 <= r * r)
    cell = (2 * r / n) ** 3
    return float((a.sum(dtype=np.int64) + b.sum(dtype=np.int64) + c.sum(dtype=np.int64)
                  - (a | b | c).sum(dtype=np.int64)) * cell)


def test_open_frame_volume_and_mass_by_hand_with_the_node_overlaps(params):
    """The frame of 12 members meeting at 8 welded nodes: the displaced volume is that of the union of the
    outer cylinders and the steel that of the outer union less the inner union (joined bores). By hand:
    the members' sum minus, at each node, what the three pieces share (counted by voxels here)."""
    p = with_object_construction(params, 2)
    obj = object_model(p)
    om = p.object_mass
    D, t, rho_s = om.frame_member_diameter, om.frame_member_wall, om.frame_material_density
    L = 4 * ((p.object.length - D) + (p.object.breadth - D) + (p.object.height - D))
    ro, ri = D / 2, D / 2 - t
    excess_o, excess_i = _node_union_excess_by_voxels(ro), _node_union_excess_by_voxels(ri)
    volume = np.pi * ro ** 2 * L - 8 * excess_o
    mass = rho_s * (np.pi * (ro ** 2 - ri ** 2) * L - 8 * (excess_o - excess_i))
    assert obj.volume == pytest.approx(volume, rel=2e-4), f"frame volume {obj.volume:.5f} m^3, by hand {volume:.5f}"
    assert obj.mass == pytest.approx(mass, rel=2e-3), f"frame mass {obj.mass:.2f} kg, by hand {mass:.2f} kg"
    # what the nodes take off: 0.0273 m^3 and about 42 kg for the 0.2 m, 7 mm tubes
    assert 8 * excess_o == pytest.approx(8 * (2 + np.sqrt(2)) * ro ** 3, rel=5e-3)
    w = obj.weight_in_water(p.environment.rho_w, p.environment.g)
    assert 0 < w < 0.5 * (rho_s * np.pi * (ro ** 2 - ri ** 2) * L - p.environment.rho_w * np.pi * ro ** 2 * L) * p.environment.g, (
        f"net weight {w:.1f} N: the merged nodes must take about half of the unmerged 269 N")
