"""Hydrodynamic coefficients derived from body geometry for the Fossen-form fluid terms.

The paper (Conti et al., RAS 2015, sec. 3.1, eq. 26-27 and 30-31) applies to every rigid body
of the I-AUV system (hull, arm links, object) the hydrodynamic load of Fossen's model written
in the velocity relative to the water, ``nu_r = nu - nu_c``:

    tau_H = - M_A d(nu_r)/dt - C_A(nu_r) nu_r - D(nu_r) nu_r

with a diagonal added mass ``M_A``, its Coriolis-centripetal matrix ``C_A`` and a diagonal
damping ``D(nu_r) = D_lin + D_quad |nu_r|``. The paper takes the coefficients from CFD look-up
tables that are not published; this module estimates them from the body geometry with textbook
and offshore-practice formulas, and lets chosen entries be replaced afterwards
(:meth:`HydroCoefficients.with_overrides`). The loads themselves are applied in one place, the
compiled :func:`mbs_models.kernels.hydro_terms`.

Conventions
-----------
* Every coefficient is expressed in the body frame about the body's geometric centre, in the
  order ``[surge, sway, heave, roll, pitch, yaw]`` = ``[x, y, z, about x, about y, about z]``.
* Units: added mass [kg] (translation) and [kg m^2] (rotation); linear damping [N s/m] and
  [N m s/rad]; quadratic damping [N s^2/m^2] and [N m s^2/rad^2].
* Boxes: sides ``length`` (x), ``breadth`` (y), ``height`` (z).
* Cylinders: the cylinder axis is the body **z** axis (the DH convention of the arm links,
  where each link frame's z axis is its joint axis / link axis); x and y are transverse.

Sources
-------
[DNV] DNV-RP-H103, *Modelling and Analysis of Marine Operations*, Det Norske Veritas,
      April 2011: App. A, Table A-1 (2-D sections) and Table A-2 (3-D bodies); the simplified
      3-D correction of the flat-plate added mass in sec. 4.6.2.
[Fossen] T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, Wiley,
      2011: sec. 6.3 (added mass; C_A(nu) for a diagonal M_A, eq. 6.43-6.44, the same form
      as the MSS / PythonVehicleSimulator routine ``m2c``), sec. 6.4 (linear plus quadratic
      damping), added mass of the prolate spheroid (Lamb's k-factors).
[Lamb] H. Lamb, *Hydrodynamics*, 6th ed., Cambridge, 1932, sec. 114-115 and 373 (ellipsoid
      moving in an ideal fluid; translational and rotational inertia coefficients).
[Carlson] B. C. Carlson, "Numerical computation of real or complex elliptic integrals",
      Numer. Algorithms 10 (1995): the symmetric integral R_D used for Lamb's integrals
      (``scipy.special.elliprd``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy.special import elliprd

__all__ = [
    "HydroCoefficients",
    "box_coefficients",
    "cylinder_coefficients",
    "cylinder_transverse_coefficient",
    "ellipsoid_added_mass",
    "stack_coefficients",
    "frame_members",
    "frame_mass_volume",
    "frame_wall_sensitivity",
    "node_overlap_volume",
    "frame_inertia",
    "frame_coefficients",
]

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")

# ---------------------------------------------------------------------------------------------
# Table data, [DNV] App. A, Table A-2 ("analytical added mass coefficient for three-dimensional
# bodies in infinite fluid"). Only the rows used below are transcribed.
# ---------------------------------------------------------------------------------------------

# Rectangular flat plate (sides a <= b), motion normal to the plate,
# m_A = C_A * rho * V_R with V_R = (pi/4) a^2 b. Rows b/a -> C_A; b/a = inf gives C_A = 1.
_PLATE_B_OVER_A = np.array([1.00, 1.25, 1.50, 1.59, 2.00, 2.50, 3.00, 3.17, 4.00, 5.00,
                            6.25, 8.00, 10.00, np.inf])
_PLATE_CA = np.array([0.579, 0.642, 0.690, 0.704, 0.757, 0.801, 0.830, 0.840, 0.872, 0.897,
                      0.917, 0.934, 0.947, 1.000])

# Square prism (cross-section a x a, length b along the motion), m_A = C_A * rho * a^2 b.
# Rows b/a -> C_A.
_PRISM_B_OVER_A = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 10.0])
_PRISM_CA = np.array([0.68, 0.36, 0.24, 0.19, 0.15, 0.13, 0.11, 0.08])

# Right circular cylinder (radius a, length b), motion normal to the axis,
# m_A = C_A * rho * pi a^2 b. Rows b/(2a) = L/D -> C_A; L/D = inf gives the 2-D value 1.
_CYL_L_OVER_D = np.array([1.2, 2.5, 5.0, 9.0, np.inf])
_CYL_CA = np.array([0.62, 0.78, 0.90, 0.96, 1.00])

# Circular disc, motion normal to the disc: C_A = 2/pi with V_R = (pi/6) D^3, i.e. the
# classical m_A = rho D^3 / 3 = (8/3) rho r^3 ([DNV] Table A-2; [Lamb] sec. 108).
_DISC_CA = 2.0 / np.pi


def _interp_in_reciprocal(x, x_rows, y_rows):
    """Piecewise-linear interpolation of a table in the reciprocal 1/x (so x = inf maps to 0)."""
    u_rows = 1.0 / x_rows              # decreasing, ends at 0 for x = inf
    return float(np.interp(1.0 / x, u_rows[::-1], y_rows[::-1]))


# ---------------------------------------------------------------------------------------------
# Coefficient container
# ---------------------------------------------------------------------------------------------

def _as_dof_vector(values, name):
    a = np.array(values, dtype=float).reshape(-1)
    if a.shape != (6,):
        raise ValueError(f"HydroCoefficients: '{name}' must have 6 entries, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"HydroCoefficients: '{name}' contains non-finite values: {a}")
    if np.any(a < 0):
        raise ValueError(f"HydroCoefficients: '{name}' must be >= 0, got {a}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class HydroCoefficients:
    """Diagonal hydrodynamic coefficients of one rigid body (Fossen form, paper eq. 27 and 31).

    All three vectors are diagonals in the body frame about the body's geometric centre, in the
    order ``[surge, sway, heave, roll, pitch, yaw]``. They are stored as read-only arrays.

    Parameters
    ----------
    added_mass : array_like, shape (6,)
        Diagonal of the added-mass matrix M_A [kg, kg, kg, kg m^2, kg m^2, kg m^2].
    linear_damping : array_like, shape (6,)
        Diagonal of D_lin [N s/m (translation), N m s/rad (rotation)].
    quadratic_damping : array_like, shape (6,)
        Diagonal of D_quad, multiplied by ``|nu_r|`` componentwise
        [N s^2/m^2 (translation), N m s^2/rad^2 (rotation)].

    Raises
    ------
    ValueError
        If a vector does not have 6 entries or has a negative or non-finite entry.
    """

    added_mass: np.ndarray
    linear_damping: np.ndarray
    quadratic_damping: np.ndarray

    def __post_init__(self):
        for name in ("added_mass", "linear_damping", "quadratic_damping"):
            object.__setattr__(self, name, _as_dof_vector(getattr(self, name), name))

    def __eq__(self, other):
        if not isinstance(other, HydroCoefficients):
            return NotImplemented
        return (np.array_equal(self.added_mass, other.added_mass)
                and np.array_equal(self.linear_damping, other.linear_damping)
                and np.array_equal(self.quadratic_damping, other.quadratic_damping))

    def __hash__(self):
        return hash((self.added_mass.tobytes(), self.linear_damping.tobytes(),
                     self.quadratic_damping.tobytes()))

    def with_overrides(
        self,
        mapping: Mapping[int, Tuple[Optional[float], Optional[float], Optional[float]]],
    ) -> "HydroCoefficients":
        """Copy with chosen entries replaced, e.g. by values of a CFD look-up table.

        Parameters
        ----------
        mapping : mapping of int to 3-tuple
            ``{dof: (added_mass, linear_damping, quadratic_damping)}`` with ``dof`` in 0..5
            (surge, sway, heave, roll, pitch, yaw). An entry given as ``None`` keeps the
            current value.

        Returns
        -------
        HydroCoefficients
            A new object; ``self`` is unchanged.

        Raises
        ------
        ValueError
            If a dof is not an integer in 0..5, a value is not a 3-tuple, or a replacement is
            negative or non-finite.
        """
        new = [self.added_mass.copy(), self.linear_damping.copy(),
               self.quadratic_damping.copy()]
        for dof, values in mapping.items():
            if isinstance(dof, bool) or not isinstance(dof, (int, np.integer)) or not 0 <= dof < 6:
                raise ValueError(f"with_overrides: dof must be an integer in 0..5, got {dof!r}")
            if len(values) != 3:
                raise ValueError(
                    f"with_overrides: dof {dof} needs (added_mass, linear, quadratic), got {values!r}")
            for k, value in enumerate(values):
                if value is not None:
                    new[k][int(dof)] = float(value)
        return HydroCoefficients(*new)

    def as_dict(self) -> dict:
        """Coefficients as ``{name: list of 6 floats}`` (for reports and tables).

        Returns
        -------
        dict
            Keys ``added_mass``, ``linear_damping``, ``quadratic_damping``.
        """
        return {"added_mass": self.added_mass.tolist(),
                "linear_damping": self.linear_damping.tolist(),
                "quadratic_damping": self.quadratic_damping.tolist()}


def stack_coefficients(coefficients: Sequence[HydroCoefficients]):
    """Stack the coefficients of N bodies into the (N,6) arrays the force functions take.

    Parameters
    ----------
    coefficients : sequence of HydroCoefficients
        One entry per body, in the order the bodies are evaluated.

    Returns
    -------
    added_mass, linear_damping, quadratic_damping : ndarray, shape (N,6)
        Fresh, writeable arrays.
    """
    coefficients = list(coefficients)
    if not coefficients:
        z = np.zeros((0, 6))
        return z, z.copy(), z.copy()
    return (np.array([c.added_mass for c in coefficients]),
            np.array([c.linear_damping for c in coefficients]),
            np.array([c.quadratic_damping for c in coefficients]))


# ---------------------------------------------------------------------------------------------
# Argument checks
# ---------------------------------------------------------------------------------------------

def _positive(value, name, fn):
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{fn}: argument '{name}' must be a finite number > 0, got {value!r}")
    return v


def _nonnegative(value, name, fn, size=None):
    a = np.array(value, dtype=float)
    if size is not None:
        if a.ndim == 0:
            a = np.full(size, float(a))
        if a.shape != (size,):
            raise ValueError(f"{fn}: argument '{name}' must be a number or {size} numbers, got {value!r}")
    elif a.ndim != 0:
        raise ValueError(f"{fn}: argument '{name}' must be a single number, got {value!r}")
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{fn}: argument '{name}' must be finite and >= 0, got {value!r}")
    return a if size is not None else float(a)


# ---------------------------------------------------------------------------------------------
# Ellipsoid (Lamb)
# ---------------------------------------------------------------------------------------------

def _lamb_alphas(a):
    """Lamb's integrals alpha_i of an ellipsoid with semi-axes a = (a1, a2, a3).

    alpha_i = a1 a2 a3 * int_0^inf dl / ((a_i^2 + l) sqrt((a1^2+l)(a2^2+l)(a3^2+l)))
            = (2/3) a1 a2 a3 R_D(a_j^2, a_k^2, a_i^2)          ([Lamb] sec. 114, [Carlson])
    They satisfy alpha_1 + alpha_2 + alpha_3 = 2 (2/3 each for a sphere).
    """
    a = np.asarray(a, dtype=float)
    s = a * a
    p = a.prod()
    return np.array([2.0 / 3.0 * p * elliprd(s[1], s[2], s[0]),
                     2.0 / 3.0 * p * elliprd(s[2], s[0], s[1]),
                     2.0 / 3.0 * p * elliprd(s[0], s[1], s[2])])


def ellipsoid_added_mass(semi_axes, rho):
    """Diagonal added mass of a solid ellipsoid in an unbounded ideal fluid.

    Translation along axis i ([Lamb] sec. 373; [Fossen] gives the prolate-spheroid case):

        m_A,i = rho V alpha_i / (2 - alpha_i),        V = (4/3) pi a1 a2 a3

    Rotation about axis i, with (j, k) the other two axes ([Lamb] sec. 373; for the spheroid
    this is Fossen's N_r = M_q formula):

        I_A,i = (rho V / 5) (a_j^2 - a_k^2)^2 (alpha_k - alpha_j)
                / (2 (a_j^2 - a_k^2) + (a_j^2 + a_k^2)(alpha_j - alpha_k))

    which vanishes when a_j = a_k (a body of revolution spinning about its axis).

    Parameters
    ----------
    semi_axes : array_like, shape (3,)
        Semi-axes along body x, y, z [m], all > 0.
    rho : float
        Fluid density [kg/m^3].

    Returns
    -------
    ndarray, shape (6,)
        ``[m_x, m_y, m_z, I_x, I_y, I_z]`` [kg, kg m^2].
    """
    fn = "ellipsoid_added_mass"
    a = np.array([_positive(x, "semi_axes", fn) for x in np.asarray(semi_axes, float).reshape(-1)])
    if a.shape != (3,):
        raise ValueError(f"{fn}: argument 'semi_axes' must have 3 entries, got {semi_axes!r}")
    rho = _positive(rho, "rho", fn)
    alpha = _lamb_alphas(a)
    mass_fluid = rho * 4.0 / 3.0 * np.pi * a.prod()
    out = np.zeros(6)
    out[:3] = mass_fluid * alpha / (2.0 - alpha)
    for i, (j, k) in enumerate(((1, 2), (2, 0), (0, 1))):
        dsq = a[j] ** 2 - a[k] ** 2
        if abs(dsq) <= 1e-12 * max(a[j], a[k]) ** 2:
            continue                                   # axisymmetric about i: exactly 0
        den = 2.0 * dsq + (a[j] ** 2 + a[k] ** 2) * (alpha[j] - alpha[k])
        out[3 + i] = mass_fluid / 5.0 * dsq ** 2 * (alpha[k] - alpha[j]) / den
    return out


# ---------------------------------------------------------------------------------------------
# Rectangular block
# ---------------------------------------------------------------------------------------------

def _plate_added_mass(p, q, rho):
    """Added mass of a rectangular flat plate p x q moving normal to itself.

    [DNV] Table A-2, rectangular plate: m_A = C_A(b/a) rho (pi/4) a^2 b with a = min, b = max.
    C_A is interpolated linearly in a/b between the table rows (a/b = 0 is the row b/a = inf).
    """
    a, b = min(p, q), max(p, q)
    ca = _interp_in_reciprocal(b / a, _PLATE_B_OVER_A, _PLATE_CA)
    return ca * rho * np.pi / 4.0 * a * a * b


# Normalised axial added mass of the square prism, f(t) = m_A / (rho a^3) = C_A(t) * t,
# t = b/a. Between rows the table is interpolated linearly in f (f is nearly constant, 0.68 to
# 0.80, whereas C_A varies by a factor 8); for t > 10 f is held at its last value, the axial
# added mass of a long blunt prism being set by its two ends. The products of the two-digit
# table values dip slightly at t = 5 and t = 7 (0.75 after 0.76, 0.77 after 0.78); a running
# maximum removes the dips, which changes no C_A by more than the table's rounding
# (0.152 -> 0.15, 0.111 -> 0.11), so that a longer block never gets less added mass.
_PRISM_F = np.maximum.accumulate(_PRISM_CA * _PRISM_B_OVER_A)
# Flat-square-plate value f(0) = 0.579 * pi/4.
_PLATE_SQUARE_F = _PLATE_CA[0] * np.pi / 4.0


def _thickness_factor(t):
    """[DNV] sec. 4.6.2 simplified 3-D correction of the flat-plate added mass.

    A_3D = [1 + sqrt((1 - lam^2) / (2 (1 + lam^2)))] A_plate, lam = sqrt(A_p) / (h + sqrt(A_p)),
    with h the body's extent along the motion and A_p its projected area; here t = h / sqrt(A_p),
    so lam = 1 / (1 + t).
    """
    lam = 1.0 / (1.0 + t)
    return 1.0 + np.sqrt((1.0 - lam * lam) / (2.0 * (1.0 + lam * lam)))


# Ratio between the prism table at t = 1 and the thickness formula at t = 1 (0.966): used to
# join the two branches continuously.
_JOIN = (_PRISM_F[0] / _PLATE_SQUARE_F) / _thickness_factor(1.0)


def _block_added_mass(extent, p, q, rho):
    """Added mass of a rectangular block moving along its side ``extent``; the faces normal to
    the motion are p x q.

    Method (own combination of two [DNV] results, stated so it can be checked):

    * t = extent / sqrt(p q) is the block's slenderness along the motion (b/a of the square
      prism with the same cross-sectional area).
    * t >= 1: [DNV] Table A-2 square-prism row, m = rho a^3 f(t), a = sqrt(p q), f = C_A t
      interpolated as described at ``_PRISM_F``; for a non-square section p != q the value is
      multiplied by plate(p, q) / plate(a, a) (the ratio of the rectangular-plate added masses,
      [DNV] Table A-2), i.e. the end faces are credited with their actual shape.
    * t < 1 (flat in the direction of motion, the table's square-prism row stops at t = 1):
      the rectangular plate added mass times the [DNV] sec. 4.6.2 thickness factor, scaled by
      the linear blend (1 - t (1 - 0.966)) so that it is the plate value at t = 0 and joins the
      prism branch continuously at t = 1.
    """
    t = extent / np.sqrt(p * q)
    plate = _plate_added_mass(p, q, rho)
    if t >= 1.0:
        f = float(np.interp(t, _PRISM_B_OVER_A, _PRISM_F))      # held constant beyond t = 10
        return plate * f / _PLATE_SQUARE_F
    return plate * _thickness_factor(t) * (1.0 - t * (1.0 - _JOIN))


def _box_rotational_drag(sides, rho, cd_rot):
    """Quadratic rotational damping of a box from strip drag, about x, y, z.

    Rotation at rate w about z: a strip of the body at lateral position y (width dy, height h,
    projected area h dy normal to x) moves along x at speed |w y| and carries the drag
    dF = 1/2 rho Cd h |w y| (w y) dy, with moment y dF. Integrating over the breadth,

        M_z = 1/2 rho Cd h w|w| int_{-b/2}^{b/2} |y|^3 dy = rho Cd h b^4 / 64 * w|w|,

    and likewise the strips at position x moving along y give rho Cd h l^4 / 64. Hence

        d_quad,z = rho Cd_rot h (l^4 + b^4) / 64,
        d_quad,x = rho Cd_rot l (b^4 + h^4) / 64,
        d_quad,y = rho Cd_rot b (l^4 + h^4) / 64.

    Each strip is counted once with its projected area, as in the translational drag
    1/2 rho Cd A_proj ([DNV] App. B); the strip summation is the reasoning of the cross-flow
    drag principle ([Fossen], nonlinear damping), carried out here for a box.
    """
    l, b, h = sides
    return np.array([rho * cd_rot[0] * l * (b ** 4 + h ** 4) / 64.0,
                     rho * cd_rot[1] * b * (l ** 4 + h ** 4) / 64.0,
                     rho * cd_rot[2] * h * (l ** 4 + b ** 4) / 64.0])


def box_coefficients(length, breadth, height, rho, cd, cd_rot, mass, linear_time_constant,
                     added_mass_factor=1.0) -> HydroCoefficients:
    """Hydrodynamic coefficients of a rectangular block (vehicle hull, object envelope).

    Added mass, translation (per axis i, see ``_block_added_mass``): [DNV] App. A Table A-2,
    square-prism row ``b/a = 1, 2, 3, 4, 5, 6, 7, 10 -> C_A = 0.68 ... 0.08`` for blocks at
    least as long as wide along the motion, rectangular-plate row ``b/a = 1 ... inf -> C_A =
    0.579 ... 1`` for the end faces and for flat blocks, joined to the plate through the
    [DNV] sec. 4.6.2 thickness factor. A cube gets C_A = 0.68 (V_R = a^3).

    Added mass, rotation: the Lamb/[Fossen] ellipsoid formula (``ellipsoid_added_mass``)
    for the ellipsoid with semi-axes proportional to the half-sides and the block's volume,
    semi-axes = (6/pi)^(1/3) * (l, b, h)/2. It is an estimate: it is zero about an axis around
    which the section is square (the ellipsoid is then axisymmetric), where a block's corners
    do move some fluid.

    Damping, quadratic: translation 1/2 rho Cd_i A_i with A_x = b h, A_y = l h, A_z = l b
    ([DNV] App. B form); rotation by strip integration, see ``_box_rotational_drag``:
    d_quad,z = rho Cd_rot h (l^4 + b^4)/64 and cyclically.

    Damping, linear: d_lin,i = (m_rb,i + m_A,i) / linear_time_constant, with m_rb the mass
    (translation) or the uniform-cuboid inertia m (b^2 + h^2)/12, m (l^2 + h^2)/12,
    m (l^2 + b^2)/12 (rotation), so that a free body with only linear damping decays with that
    time constant.

    Parameters
    ----------
    length, breadth, height : float
        Sides along body x, y, z [m], > 0.
    rho : float
        Water density [kg/m^3], > 0.
    cd : sequence of 3 floats
        Translational drag coefficients (Cd_x, Cd_y, Cd_z) [-] on the projected areas above.
    cd_rot : float or sequence of 3 floats
        Drag coefficient of the strips in rotation about x, y, z [-].
    mass : float
        Rigid-body mass [kg], > 0 (uniform cuboid for the inertia).
    linear_time_constant : float
        Decay time of the linear damping alone [s], > 0.
    added_mass_factor : float, optional
        Factor on all six added-mass entries (default 1); the linear damping uses the scaled
        added mass.

    Returns
    -------
    HydroCoefficients
        About the block's geometric centre, body frame.

    Raises
    ------
    ValueError
        If an argument is out of range; the message names the argument.
    """
    fn = "box_coefficients"
    l = _positive(length, "length", fn)
    b = _positive(breadth, "breadth", fn)
    h = _positive(height, "height", fn)
    rho = _positive(rho, "rho", fn)
    cd = _nonnegative(cd, "cd", fn, size=3)
    cd_rot = _nonnegative(cd_rot, "cd_rot", fn, size=3)
    mass = _positive(mass, "mass", fn)
    tau = _positive(linear_time_constant, "linear_time_constant", fn)
    factor = _nonnegative(added_mass_factor, "added_mass_factor", fn)

    added = np.empty(6)
    added[0] = _block_added_mass(l, b, h, rho)
    added[1] = _block_added_mass(b, l, h, rho)
    added[2] = _block_added_mass(h, l, b, rho)
    # Equal-volume ellipsoid: (4/3) pi k^3 (l b h / 8) = l b h  ->  k = (6/pi)^(1/3).
    k = (6.0 / np.pi) ** (1.0 / 3.0)
    added[3:] = ellipsoid_added_mass(k * np.array([l, b, h]) / 2.0, rho)[3:]
    added *= factor

    quadratic = np.empty(6)
    quadratic[:3] = 0.5 * rho * cd * np.array([b * h, l * h, l * b])
    quadratic[3:] = _box_rotational_drag((l, b, h), rho, cd_rot)

    rigid = np.array([mass, mass, mass,
                      mass * (b * b + h * h) / 12.0,
                      mass * (l * l + h * h) / 12.0,
                      mass * (l * l + b * b) / 12.0])
    linear = (rigid + added) / tau
    return HydroCoefficients(added, linear, quadratic)


# ---------------------------------------------------------------------------------------------
# Circular cylinder
# ---------------------------------------------------------------------------------------------

def _spheroid_lateral_coefficient(l_over_d):
    """C_A of a spheroid (axis length L, diameter D) moving normal to its axis, on rho V."""
    m = ellipsoid_added_mass((0.5, 0.5, 0.5 * l_over_d), 1.0)
    return m[0] / (4.0 / 3.0 * np.pi * 0.25 * 0.5 * l_over_d)


def cylinder_transverse_coefficient(l_over_d):
    """3-D added-mass coefficient of a finite circular cylinder moving normal to its axis.

    m_A = C_A rho pi r^2 L. [DNV] Table A-2, right circular cylinder, rows
    L/D = 1.2, 2.5, 5.0, 9.0, inf -> C_A = 0.62, 0.78, 0.90, 0.96, 1.00 (the last is the 2-D
    strip value of [DNV] Table A-1). Interpolated linearly in D/L. Below L/D = 1.2, outside the
    table, the value at 1.2 is carried along the trend of the spheroid of the same L/D:
    C_A(L/D) = 0.62 * C_sph(L/D) / C_sph(1.2), C_sph from ``ellipsoid_added_mass``; it tends
    to 0 for a thin disc moving edgewise, as it should.

    Parameters
    ----------
    l_over_d : float
        Length over diameter, > 0.

    Returns
    -------
    float
        C_A [-].
    """
    t = _positive(l_over_d, "l_over_d", "cylinder_transverse_coefficient")
    if t >= _CYL_L_OVER_D[0]:
        return _interp_in_reciprocal(t, _CYL_L_OVER_D, _CYL_CA)
    return float(_CYL_CA[0] * _spheroid_lateral_coefficient(t)
                 / _spheroid_lateral_coefficient(_CYL_L_OVER_D[0]))


def cylinder_coefficients(length, diameter, rho, cd_cross, cd_axial, mass, linear_time_constant,
                          added_mass_factor=1.0) -> HydroCoefficients:
    """Hydrodynamic coefficients of a solid circular cylinder whose axis is the body z axis.

    The arm links follow the DH convention, in which a link's axis is the z axis of its frame;
    x and y are the transverse directions (surge, sway) and z the axial one (heave).

    Added mass:

    * transverse (x, y): C_A(L/D) rho pi r^2 L, the 2-D strip value rho pi r^2 L ([DNV] Table
      A-1, C_A = 1) reduced for the finite length by [DNV] Table A-2 (right circular cylinder),
      see :func:`cylinder_transverse_coefficient`; tends to rho pi r^2 L for long cylinders;
    * axial (z): the circular disc of the end face, rho D^3 / 3 ([DNV] Table A-2, C_A = 2/pi,
      V_R = pi D^3 / 6), times the [DNV] sec. 4.6.2 thickness factor
      1 + sqrt((1 - lam^2) / (2 (1 + lam^2))), lam = sqrt(pi r^2) / (L + sqrt(pi r^2));
    * rotation about x, y: strip theory, int_{-L/2}^{L/2} rho pi r^2 s^2 ds = rho pi r^2 L^3 / 12;
    * rotation about z: 0 (ideal fluid, body of revolution spinning about its axis).

    Quadratic damping: transverse 1/2 rho Cd_cross D L, axial 1/2 rho Cd_axial pi r^2; rotation
    about x, y from strips of the cross-flow drag, 2 * 1/2 rho Cd_cross D int_0^{L/2} s^3 ds =
    rho Cd_cross D L^4 / 64; about z 0 (skin friction is left to the linear term).

    Linear damping: (m_rb + m_A) / linear_time_constant per axis, m_rb = m (translation),
    m (3 r^2 + L^2) / 12 (about x, y), m r^2 / 2 (about z) for a uniform solid cylinder.

    Parameters
    ----------
    length : float
        Length along the body z axis [m], > 0.
    diameter : float
        Diameter [m], > 0.
    rho : float
        Water density [kg/m^3], > 0.
    cd_cross : float
        Cross-flow drag coefficient on D L [-].
    cd_axial : float
        Axial drag coefficient on pi r^2 [-].
    mass : float
        Rigid-body mass [kg], > 0.
    linear_time_constant : float
        Decay time of the linear damping alone [s], > 0.
    added_mass_factor : float, optional
        Factor on all added-mass entries (default 1).

    Returns
    -------
    HydroCoefficients
        About the cylinder's geometric centre, body frame (axis = z).

    Raises
    ------
    ValueError
        If an argument is out of range; the message names the argument.
    """
    fn = "cylinder_coefficients"
    L = _positive(length, "length", fn)
    D = _positive(diameter, "diameter", fn)
    rho = _positive(rho, "rho", fn)
    cd_cross = _nonnegative(cd_cross, "cd_cross", fn)
    cd_axial = _nonnegative(cd_axial, "cd_axial", fn)
    mass = _positive(mass, "mass", fn)
    tau = _positive(linear_time_constant, "linear_time_constant", fn)
    factor = _nonnegative(added_mass_factor, "added_mass_factor", fn)
    r = 0.5 * D
    area = np.pi * r * r

    m_transverse = cylinder_transverse_coefficient(L / D) * rho * area * L
    sqrt_ap = np.sqrt(area)
    m_axial = (_DISC_CA * rho * np.pi / 6.0 * D ** 3
               * _thickness_factor(L / sqrt_ap))          # lam = sqrt(A_p) / (L + sqrt(A_p))
    i_transverse = rho * area * L ** 3 / 12.0
    added = factor * np.array([m_transverse, m_transverse, m_axial,
                               i_transverse, i_transverse, 0.0])

    d_cross = 0.5 * rho * cd_cross * D * L
    d_axial = 0.5 * rho * cd_axial * area
    d_rot = rho * cd_cross * D * L ** 4 / 64.0
    quadratic = np.array([d_cross, d_cross, d_axial, d_rot, d_rot, 0.0])

    i_t = mass * (3.0 * r * r + L * L) / 12.0
    rigid = np.array([mass, mass, mass, i_t, i_t, 0.5 * mass * r * r])
    linear = (rigid + added) / tau
    return HydroCoefficients(added, linear, quadratic)


# ---------------------------------------------------------------------------------------------
# Open frame of circular members (object preset 'open frame')
# ---------------------------------------------------------------------------------------------

def frame_members(length, breadth, height, diameter):
    """The 12 edge members of an open frame that fills a box envelope.

    Each member is a circular tube of outer diameter ``diameter`` whose centre line runs along an
    edge of the envelope inset by half a diameter, so the frame fits inside the envelope; the
    members meet at the eight corner nodes, each centre line ending at the node's centre. Within a
    node the three tubes overlap; :func:`node_overlap_volume` gives what :func:`frame_mass_volume`
    and :func:`frame_inertia` subtract so that a welded node counts its steel and its displaced
    volume once.

    Returns
    -------
    centres : ndarray (12,3), member mid-points in the body frame [m].
    axes : ndarray (12,3), unit member axes.
    lengths : ndarray (12,), centre-line lengths ``l - D`` (4 along x), ``b - D`` (4 along y),
        ``h - D`` (4 along z) [m].
    """
    fn = "frame_members"
    l, b, h = (_positive(v, n, fn) for v, n in ((length, "length"), (breadth, "breadth"), (height, "height")))
    D = _positive(diameter, "diameter", fn)
    if D >= min(l, b, h):
        raise ValueError(f"{fn}: member diameter {D} m must be below the smallest envelope side {min(l, b, h)} m")
    half = 0.5 * (np.array([l, b, h]) - D)
    centres, axes, lengths = [], [], []
    for ax in range(3):
        o1, o2 = [k for k in range(3) if k != ax]
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                c = np.zeros(3)
                c[o1], c[o2] = s1 * half[o1], s2 * half[o2]
                e = np.zeros(3)
                e[ax] = 1.0
                centres.append(c)
                axes.append(e)
                lengths.append(2.0 * half[ax])
    return np.array(centres), np.array(axes), np.array(lengths)


#: Number of corner nodes of the frame, where three members meet.
N_FRAME_NODES = 8


def node_overlap_volume(radius):
    """Volume counted twice when three mutually perpendicular cylinders of ``radius`` end at one node [m^3].

    At a corner node the three members run from the node's centre along -x, -y and -z (one octant of
    each pair of axes). By inclusion-exclusion the union is the sum of the three cylinder pieces minus
    the pairwise intersections plus the triple one: two perpendicular cylinders of radius r intersect
    in the Steinmetz bicylinder, 16 r^3 / 3, a quarter of which (4 r^3 / 3) lies where both pieces
    run; three intersect in the tricylinder, 8 (2 - sqrt 2) r^3, an eighth of which lies in the
    octant of all three. Counted twice therefore: ``3 (4/3) r^3 - (2 - sqrt 2) r^3 = (2 + sqrt 2) r^3``.
    """
    return (2.0 + np.sqrt(2.0)) * float(radius) ** 3


def frame_mass_volume(length, breadth, height, diameter, wall, material_density):
    """Mass [kg] and displaced volume [m^3] of the open frame of sealed tubes (:func:`frame_members`).

    Displaced volume: ``pi/4 D^2 sum L`` less the volume counted twice at the 8 nodes,
    ``8 (2 + sqrt 2) r_o^3`` (:func:`node_overlap_volume`); the tubes are sealed, so they displace their
    outer volume, and the water between the members is not part of the body. Mass: the steel of the
    same union of outer cylinders less the union of the inner ones (the node is welded, its tubes'
    bores joined), ``rho_m [pi/4 (D^2 - (D - 2 t)^2) sum L - 8 (2 + sqrt 2)(r_o^3 - r_i^3)]``.
    """
    fn = "frame_mass_volume"
    t = _positive(wall, "wall", fn)
    D = _positive(diameter, "diameter", fn)
    if 2.0 * t > D:
        raise ValueError(f"{fn}: wall {t} m thicker than the tube radius {D / 2} m")
    _, _, L = frame_members(length, breadth, height, D)
    ro, ri = D / 2.0, D / 2.0 - t
    wall_area = np.pi / 4.0 * (D * D - (D - 2.0 * t) ** 2)
    steel = wall_area * L.sum() - N_FRAME_NODES * (node_overlap_volume(ro) - node_overlap_volume(ri))
    volume = np.pi / 4.0 * D * D * L.sum() - N_FRAME_NODES * node_overlap_volume(ro)
    return float(_positive(material_density, "material_density", fn) * steel), float(volume)


def frame_wall_sensitivity(length, breadth, height, diameter, wall, material_density, rho):
    """How the frame's net weight in water depends on the wall thickness.

    Returns ``(dm/dt [kg per m of wall], neutral wall thickness [m])``: the derivative of the mass,
    which is that of the net weight in water over g (the displaced volume does not depend on the
    wall), and the wall at which the frame is neutrally buoyant, both for the node-merged frame of
    :func:`frame_mass_volume`. The steel is
    ``rho_m [pi (D t - t^2) sum L - 8 (2 + sqrt 2)(r^3 - (r - t)^3)]``, so ``dm/dt = rho_m [pi (D - 2 t)
    sum L - 24 (2 + sqrt 2)(r - t)^2]``; the neutral wall is found by bisection on ``m(t) = rho V``.
    """
    D = float(diameter)
    _, _, L = frame_members(length, breadth, height, D)
    r = D / 2.0
    dm_dt = float(material_density) * (np.pi * (D - 2.0 * wall) * L.sum()
                                       - N_FRAME_NODES * 3.0 * (2.0 + np.sqrt(2.0)) * (r - wall) ** 2)
    lo, hi = 1e-9, r
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        m, volume = frame_mass_volume(length, breadth, height, D, mid, material_density)
        lo, hi = (mid, hi) if m < rho * volume else (lo, mid)
    return dm_dt, 0.5 * (lo + hi)


def _member_strips(centres, axes, lengths, n):
    """Gauss-Legendre points (M,n,3) and weights (M,n) along every member [m, m]."""
    x, w = np.polynomial.legendre.leggauss(n)
    s = 0.5 * lengths[:, None] * x[None, :]
    pts = centres[:, None, :] + s[:, :, None] * axes[:, None, :]
    return pts, 0.5 * lengths[:, None] * w[None, :]


def frame_inertia(length, breadth, height, diameter, wall, material_density):
    """Rigid-body inertia (3,3) about the frame centre of the sealed-tube frame [kg m^2].

    Each member is a thin line of mass per length ``mu`` (integrated exactly by Gauss points) plus
    its tube section, ``mu (r_o^2 + r_i^2)/2`` about its own axis and half that across it; the steel
    counted twice at the nodes (:func:`node_overlap_volume`) is taken off as point masses at the node
    centres (its own extent, about one tube radius, is neglected).
    """
    D, t = float(diameter), float(wall)
    c, e, L = frame_members(length, breadth, height, D)
    mu = float(material_density) * np.pi / 4.0 * (D * D - (D - 2.0 * t) ** 2)
    pts, w = _member_strips(c, e, L, 4)
    r = pts.reshape(-1, 3)
    ww = (mu * w).reshape(-1)
    I = np.einsum("k,kij->ij", ww, np.einsum("ki,ki->k", r, r)[:, None, None] * np.eye(3) - r[:, :, None] * r[:, None, :])
    ro2_ri2 = (D / 2) ** 2 + (D / 2 - t) ** 2
    for ek, Lk in zip(e, L):
        I += mu * Lk * ro2_ri2 * (0.25 * (np.eye(3) - np.outer(ek, ek)) + 0.5 * np.outer(ek, ek))
    # the steel counted twice at each node (frame_mass_volume), as a point mass at the node's centre
    m_node = float(material_density) * (node_overlap_volume(D / 2) - node_overlap_volume(D / 2 - t))
    half = 0.5 * (np.array([length, breadth, height], float) - D)
    for sx in (1.0, -1.0):
        for sy in (1.0, -1.0):
            for sz in (1.0, -1.0):
                rn = half * np.array([sx, sy, sz])
                I -= m_node * (rn @ rn * np.eye(3) - np.outer(rn, rn))
    return I


def frame_coefficients(length, breadth, height, diameter, rho, cd, ca, mass, rigid_inertia,
                       linear_time_constant) -> HydroCoefficients:
    """Hydrodynamic coefficients of an open frame of circular members (strip theory, no entrained water).

    Every member is a 2-D circular section in cross-flow (independence principle): per unit length
    the added mass ``m' = C_A rho pi D^2 / 4`` and the drag ``1/2 rho C_d D |u_n| u_n`` act on the
    velocity component ``u_n`` normal to the member only ([DNV] App. A Table A-1, circular cylinder
    C_A = 1; [DNV] App. B and sec. 4 for the cross-flow drag of slender members). Nothing moves
    along a member's axis and no water between the members is entrained. For a body motion along
    (or about) the unit axis ``e``, with ``P = I - a a^T`` the projection normal to a member of
    axis ``a``, the diagonal terms are

        m_A,e  = sum over members  int m' |P e|^2 ds,
        I_A,e  = sum over members  int m' |P (e x r)|^2 ds,
        d_q,e  = sum over members  int 1/2 rho C_d D |P e|^3 ds       (translation),
        d_q,e  = sum over members  int 1/2 rho C_d D |P (e x r)|^3 ds (rotation),

    integrated along each member by Gauss-Legendre points (exact for the added mass; 48 points for
    the drag). For the symmetric frame of :func:`frame_members` the added-mass couplings vanish, so
    the diagonal is the whole added-mass matrix; the closed forms are in ``tests``.
    Linear damping: ``(m_rb + m_A) / linear_time_constant`` per axis, with ``m_rb`` the mass and
    the diagonal of ``rigid_inertia``.

    Choices stated. *Shielding* is not modelled: every member sees the free stream, also when it lies
    in the wake of a parallel member (the pairs here are 4 to 7.75 diameters apart, centre to centre,
    where a downstream cylinder's drag is reduced but not removed), so the drag is an upper estimate.
    *Lift* is not modelled for either preset: a circular member in cross-flow has no mean lift (its
    vortex-shedding lift alternates at the Strouhal frequency and averages out over the slow transport),
    and the box of the closed preset moves at zero incidence along its axes of symmetry. The strips run
    to the node centres, so the added mass and drag of the node regions are those of the members (the
    node overlap is subtracted from the mass and volume only, :func:`frame_mass_volume`).
    """
    fn = "frame_coefficients"
    rho = _positive(rho, "rho", fn)
    D = _positive(diameter, "diameter", fn)
    cd = _nonnegative(cd, "cd", fn)
    ca = _nonnegative(ca, "ca", fn)
    tau = _positive(linear_time_constant, "linear_time_constant", fn)
    c, a, L = frame_members(length, breadth, height, D)
    m_line = ca * rho * np.pi * D * D / 4.0
    d_line = 0.5 * rho * cd * D
    added, quad = np.zeros(6), np.zeros(6)
    for n, store in ((4, "added"), (48, "drag")):
        pts, w = _member_strips(c, a, L, n)
        for k in range(3):
            ek = np.eye(3)[k]
            trans = ek[None, None, :] - (a @ ek)[:, None, None] * a[:, None, :]           # P e (M,1,3)
            rot = np.cross(ek[None, None, :], pts)                                          # e x r (M,n,3)
            rot = rot - np.einsum("mnj,mj->mn", rot, a)[:, :, None] * a[:, None, :]
            nt = np.broadcast_to(np.linalg.norm(trans, axis=2), w.shape)
            nr = np.linalg.norm(rot, axis=2)
            if store == "added":
                added[k] = m_line * np.sum(w * nt ** 2)
                added[3 + k] = m_line * np.sum(w * nr ** 2)
            else:
                quad[k] = d_line * np.sum(w * nt ** 3)
                quad[3 + k] = d_line * np.sum(w * nr ** 3)
    rigid = np.concatenate([np.full(3, _positive(mass, "mass", fn)), np.diag(np.asarray(rigid_inertia, float))])
    return HydroCoefficients(added, (rigid + added) / tau, quad)
