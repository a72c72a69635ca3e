"""Tests of mbs_models.hydro_coefficients: geometry-derived coefficients and Fossen force terms."""
import numpy as np
import pytest
from scipy.integrate import quad

from mbs_models.hydro_coefficients import (
    HydroCoefficients,
    box_coefficients,
    cylinder_coefficients,
    cylinder_transverse_coefficient,
    ellipsoid_added_mass,
    stack_coefficients,
)

RHO = 1025.0


def _box(l, b, h, cd=(1.0, 1.0, 1.0), cd_rot=1.0, mass=150.0, tau=20.0, **kw):
    return box_coefficients(l, b, h, RHO, cd, cd_rot, mass, tau, **kw)


def _cyl(L, D=0.2, cd_cross=1.2, cd_axial=0.9, mass=10.0, tau=20.0):
    return cylinder_coefficients(L, D, RHO, cd_cross, cd_axial, mass, tau)


# --------------------------------------------------------------------------- ellipsoid (Lamb)

def test_sphere_added_mass_is_half_displaced_mass_and_no_rotation():
    m = ellipsoid_added_mass((0.3, 0.3, 0.3), RHO)
    vol = 4.0 / 3.0 * np.pi * 0.3 ** 3
    np.testing.assert_allclose(m[:3], 0.5 * RHO * vol, rtol=1e-12, err_msg="sphere C_A = 1/2")
    np.testing.assert_allclose(m[3:], 0.0, atol=1e-12, err_msg="sphere rotation")


def test_prolate_spheroid_matches_lamb_table():
    # Lamb (1932) sec. 373 / DNV-RP-H103 Table A-2, spheroid a/b = 2:
    # axial 0.209, lateral 0.702 (on rho V), rotation 0.240 (on rho V (a^2 + b^2) / 5).
    a, b = 2.0, 1.0
    m = ellipsoid_added_mass((a, b, b), 1.0)
    vol = 4.0 / 3.0 * np.pi * a * b * b
    assert m[0] / vol == pytest.approx(0.209, abs=2e-3), "axial coefficient"
    assert m[1] / vol == pytest.approx(0.702, abs=3e-3), "lateral coefficient"
    assert m[2] == pytest.approx(m[1], rel=1e-12)
    assert m[3] == 0.0, "no added inertia about the axis of revolution"
    assert m[4] / (vol * (a * a + b * b) / 5.0) == pytest.approx(0.240, abs=2e-3), "rotation"
    assert m[5] == pytest.approx(m[4], rel=1e-12)


def test_ellipsoid_is_permutation_equivariant():
    m = ellipsoid_added_mass((0.5, 0.3, 0.2), RHO)
    p = ellipsoid_added_mass((0.3, 0.2, 0.5), RHO)      # axes cycled x<-y<-z<-x
    np.testing.assert_allclose(p[[2, 0, 1]], m[:3], rtol=1e-12)
    np.testing.assert_allclose(p[[5, 3, 4]], m[3:], rtol=1e-12)


# --------------------------------------------------------------------------- box

def test_cube_added_mass_is_dnv_value():
    # DNV-RP-H103 (2011) Table A-2, square prism b/a = 1: C_A = 0.68 on V_R = a^3.
    a = 0.7
    c = _box(a, a, a)
    np.testing.assert_allclose(c.added_mass[:3], 0.68 * RHO * a ** 3, rtol=1e-12)
    assert 0.6 < c.added_mass[0] / (RHO * a ** 3) < 0.7


def test_long_square_prism_axial_and_transverse():
    a = 0.5
    c = _box(10 * a, a, a)
    # Table A-2 square prism, b/a = 10: C_A = 0.08 on a^2 b.
    assert c.added_mass[0] == pytest.approx(0.08 * RHO * a ** 2 * 10 * a, rel=1e-12)
    # beyond the table the axial added mass stays at its end-dominated value
    assert _box(20 * a, a, a).added_mass[0] == pytest.approx(c.added_mass[0], rel=1e-12)
    # transverse: somewhat below the 2-D strip value of a square section, C_A = 1.19 on a^2 L
    strip = 1.19 * RHO * a * a * 10 * a
    assert 0.75 * strip < c.added_mass[1] < strip


def test_square_block_symmetry_and_axis_permutation():
    c = _box(2.0, 1.0, 1.0, cd=(1.0, 1.3, 1.3))
    for name in ("added_mass", "linear_damping", "quadratic_damping"):
        v = getattr(c, name)
        assert v[1] == pytest.approx(v[2], rel=1e-12), f"{name}: sway vs heave"
        assert v[4] == pytest.approx(v[5], rel=1e-12), f"{name}: pitch vs yaw"
    assert c.added_mass[3] == pytest.approx(0.0, abs=1e-9), "square section: no roll added inertia"
    # swapping length and breadth swaps x and y entries
    p = _box(0.8, 0.6, 0.4, cd=(1.0, 1.2, 1.4), cd_rot=(0.9, 1.1, 1.0))
    q = _box(0.6, 0.8, 0.4, cd=(1.2, 1.0, 1.4), cd_rot=(1.1, 0.9, 1.0))
    idx = [1, 0, 2, 4, 3, 5]
    for name in ("added_mass", "linear_damping", "quadratic_damping"):
        np.testing.assert_allclose(getattr(q, name), getattr(p, name)[idx], rtol=1e-12,
                                   err_msg=name)


def test_flat_block_tends_to_plate_and_is_continuous():
    # a very thin block moving normal to its face: rectangular plate, Table A-2, b/a = 2 -> 0.757
    c = _box(1e-10, 1.0, 2.0)
    assert c.added_mass[0] == pytest.approx(0.757 * RHO * np.pi / 4 * 1.0 * 2.0, rel=1e-4)
    # the two branches (flat: thickness formula, slender: prism table) meet at t = 1
    a = 0.6
    below = _box(a * (1 - 1e-9), a, a).added_mass[0]
    above = _box(a * (1 + 1e-9), a, a).added_mass[0]
    assert below == pytest.approx(above, rel=1e-6)
    # added mass grows with the extent along the motion
    ext = np.linspace(0.01, 3.0, 60)
    m = [_box(e, 0.6, 0.4).added_mass[0] for e in ext]
    assert np.all(np.diff(m) > -1e-9 * max(m))


def test_box_drag_and_rotational_strip_integral():
    l, b, h, cd, cdr = 0.8, 0.6, 0.4, (1.0, 1.1, 1.2), (0.9, 1.0, 1.3)
    c = _box(l, b, h, cd=cd, cd_rot=cdr)
    np.testing.assert_allclose(c.quadratic_damping[:3],
                               0.5 * RHO * np.array(cd) * [b * h, l * h, l * b], rtol=1e-12)

    def strips(extent, width, cdv):
        # moment of strips of width 'width' spread over 'extent', unit rate: 1/2 rho Cd w |s|^3
        return quad(lambda s: 0.5 * RHO * cdv * width * abs(s) ** 3, -extent / 2, extent / 2)[0]

    expected = [strips(b, l, cdr[0]) + strips(h, l, cdr[0]),
                strips(l, b, cdr[1]) + strips(h, b, cdr[1]),
                strips(l, h, cdr[2]) + strips(b, h, cdr[2])]
    np.testing.assert_allclose(c.quadratic_damping[3:], expected, rtol=1e-10)


def test_box_linear_damping_and_added_mass_factor():
    m, tau, l, b, h = 150.0, 20.0, 0.8, 0.6, 0.4
    c = _box(l, b, h, mass=m, tau=tau)
    rigid = np.array([m, m, m, m * (b * b + h * h) / 12, m * (l * l + h * h) / 12,
                      m * (l * l + b * b) / 12])
    np.testing.assert_allclose(c.linear_damping, (rigid + c.added_mass) / tau, rtol=1e-12)
    c2 = _box(l, b, h, mass=m, tau=tau, added_mass_factor=0.5)
    np.testing.assert_allclose(c2.added_mass, 0.5 * c.added_mass, rtol=1e-12)
    np.testing.assert_allclose(c2.quadratic_damping, c.quadratic_damping, rtol=1e-12)


@pytest.mark.parametrize("coeffs", [
    _box(0.8, 0.6, 0.4),
    box_coefficients(1.75, 4.0, 1.0, RHO, (1.5, 1.5, 1.5), 1.5, 500.0, 20.0),
    _cyl(0.3), _cyl(0.2), _cyl(3.0, D=0.05),
], ids=["vehicle", "object", "link_0.3", "link_0.2", "slender_rod"])
def test_coefficients_positive_and_finite(coeffs):
    for name in ("added_mass", "linear_damping", "quadratic_damping"):
        v = getattr(coeffs, name)
        assert v.shape == (6,)
        assert np.all(np.isfinite(v)), name
        assert np.all(v >= 0), name
    assert np.all(coeffs.linear_damping > 0)
    if coeffs.added_mass[5] > 0:          # boxes: every entry strictly positive
        assert np.all(coeffs.added_mass > 0) and np.all(coeffs.quadratic_damping > 0)


@pytest.mark.parametrize("kwargs, name", [
    (dict(length=-1.0), "length"), (dict(rho=0.0), "rho"), (dict(cd=(1.0, 1.0)), "cd"),
    (dict(cd_rot=-1.0), "cd_rot"), (dict(mass=np.nan), "mass"),
    (dict(linear_time_constant=0.0), "linear_time_constant"),
])
def test_box_rejects_bad_arguments(kwargs, name):
    args = dict(length=0.8, breadth=0.6, height=0.4, rho=RHO, cd=(1, 1, 1), cd_rot=1.0,
                mass=150.0, linear_time_constant=20.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        box_coefficients(**args)


# --------------------------------------------------------------------------- cylinder

def test_cylinder_transverse_tends_to_strip_value():
    D = 0.1
    ratios = [cylinder_coefficients(k * D, D, RHO, 1.2, 0.9, 1.0, 20.0).added_mass[0]
              / (RHO * np.pi * (D / 2) ** 2 * k * D) for k in (2, 5, 20, 200)]
    assert np.all(np.diff(ratios) > 0)
    assert ratios[-1] == pytest.approx(1.0, abs=0.01)
    # table rows are reproduced (DNV Table A-2, right circular cylinder)
    for ld, ca in ((1.2, 0.62), (2.5, 0.78), (5.0, 0.90), (9.0, 0.96)):
        assert cylinder_transverse_coefficient(ld) == pytest.approx(ca, rel=1e-12)
    # below the table the value keeps decreasing smoothly
    assert 0.4 < cylinder_transverse_coefficient(1.0) < 0.62
    assert cylinder_transverse_coefficient(1.19) == pytest.approx(0.62, abs=0.01)


def test_cylinder_formulas():
    L, D, m, tau, cdc, cda = 0.3, 0.2, 10.0, 20.0, 1.2, 0.9
    c = cylinder_coefficients(L, D, RHO, cdc, cda, m, tau)
    r = D / 2
    assert c.added_mass[0] == c.added_mass[1]
    assert c.added_mass[3] == pytest.approx(RHO * np.pi * r * r * L ** 3 / 12, rel=1e-12)
    assert c.added_mass[4] == c.added_mass[3] and c.added_mass[5] == 0.0
    # axial: end disc rho D^3/3 times a thickness factor between 1 and 1 + 1/sqrt(2)
    disc = RHO * D ** 3 / 3
    assert disc < c.added_mass[2] < (1 + 2 ** -0.5) * disc
    np.testing.assert_allclose(
        c.quadratic_damping,
        [0.5 * RHO * cdc * D * L] * 2 + [0.5 * RHO * cda * np.pi * r * r]
        + [RHO * cdc * D * L ** 4 / 64] * 2 + [0.0], rtol=1e-12)
    strip = 2 * quad(lambda s: 0.5 * RHO * cdc * D * s ** 3, 0, L / 2)[0]
    assert c.quadratic_damping[3] == pytest.approx(strip, rel=1e-10)
    i_t = m * (3 * r * r + L * L) / 12
    rigid = np.array([m, m, m, i_t, i_t, m * r * r / 2])
    np.testing.assert_allclose(c.linear_damping, (rigid + c.added_mass) / tau, rtol=1e-12)


# --------------------------------------------------------------------------- overrides

def test_overrides_replace_exactly_the_given_entries():
    c = _box(0.8, 0.6, 0.4)
    o = c.with_overrides({0: (10.0, None, 3.0), 5: (None, 7.0, None)})
    expected = [c.added_mass.copy(), c.linear_damping.copy(), c.quadratic_damping.copy()]
    expected[0][0], expected[2][0], expected[1][5] = 10.0, 3.0, 7.0
    np.testing.assert_array_equal(o.added_mass, expected[0])
    np.testing.assert_array_equal(o.linear_damping, expected[1])
    np.testing.assert_array_equal(o.quadratic_damping, expected[2])
    assert c == _box(0.8, 0.6, 0.4), "original unchanged"
    assert c.with_overrides({}) == c
    with pytest.raises(ValueError):
        c.with_overrides({6: (1.0, None, None)})
    with pytest.raises(ValueError):
        c.with_overrides({1: (-1.0, None, None)})
    with pytest.raises(ValueError):
        c.with_overrides({1: (1.0, None)})


def test_coefficients_are_read_only():
    c = _box(0.8, 0.6, 0.4)
    with pytest.raises(ValueError):
        c.added_mass[0] = 1.0
    with pytest.raises(Exception):
        c.added_mass = np.zeros(6)
    with pytest.raises(ValueError):
        HydroCoefficients(np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(ValueError):
        HydroCoefficients(-np.ones(6), np.zeros(6), np.zeros(6))


# --------------------------------------------------------------------------- stacking

def test_stack_coefficients_stacks_each_body_in_order():
    bodies = [_box(0.8, 0.6, 0.4), _cyl(0.3), _cyl(0.2)]
    ma, dl, dq = stack_coefficients(bodies)
    assert ma.shape == dl.shape == dq.shape == (3, 6)
    for k, body in enumerate(bodies):
        np.testing.assert_array_equal(ma[k], body.added_mass, err_msg=f"added mass of body {k}")
        np.testing.assert_array_equal(dl[k], body.linear_damping, err_msg=f"linear damping of body {k}")
        np.testing.assert_array_equal(dq[k], body.quadratic_damping, err_msg=f"quadratic damping of body {k}")
