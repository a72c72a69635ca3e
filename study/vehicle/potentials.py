"""Potential-field layers of the I-AUV swarm controller (Conti et al., RAS 2015, sec. 2.1).

Each I-AUV is steered by the sum of forces derived from potentials of distance:

* Vehicle-Vehicle layer (sec. 2.1.1, eq. 1-8, Table 1): swarm attraction towards
  the centre ``G_d`` of the swarm sphere, polygon repulsion and collision
  repulsion between vehicles;
* Vehicle-Object layer (sec. 2.1.2, eq. 9-13, Table 2): workspace attraction of
  the vehicle towards its end-effector and arm-collision repulsion from it;
* Vehicle-Environment layer (sec. 2.1.3, eq. 14-15, Table 3): repulsion from
  every obstacle;
* Object-Environment layer (sec. 2.1.4): the paper only says the scheme may be
  extended with such a potential. It is implemented here as an optional extra
  (:func:`object_environment_force`), switched off by default; a scenario turns it
  on with ``object_environment = true``, and each agent then builds its input from
  its own knowledge (:func:`object_environment_from_vehicle`).

Sign convention
---------------
Every characteristic function ``f(d)`` of this module is *signed* and every force
is built the same way, ``F = f(|d|) * d / |d|`` (:func:`force_along`), where the
distance vector ``d`` points from the "other end" (goal, neighbour, end-effector,
obstacle) to the vehicle. Hence

* ``f > 0``: repulsive, the force pushes the vehicle away from the other end;
* ``f < 0``: attractive, the force pulls the vehicle towards the other end;
* ``f = 0``: neutral band, no action.

The paper mixes two conventions. Eq. 1, 3, 5, 7, 10, 12 and 14 all write
``F = grad V``, eq. 3 and eq. 10 put an explicit minus in front of ``f`` while
eq. 5, 7, 12 and 14 do not, and eq. 11 prints ``f^WS`` as a *negative* quantity.
Taken literally, eq. 3 with the non-negative eq. 4 attracts (as the text says),
but eq. 10 with the non-positive eq. 11 gives ``+k_WS (d - WS_max)^2 d/|d|``, a
force *away* from the end-effector, contradicting the description of the
workspace potential as attractive (action "towards the robotic arm workspace",
Figure 6). This module implements the directions described in the text: swarm
and workspace attract; polygon, collisions, arm-collision and obstacles repel.
Concretely :func:`f_swarm` and :func:`f_ws` return non-positive values and no
extra minus sign is applied anywhere.

Frames and units
----------------
All vectors are in the world frame (NED), distances in m, forces in N. No
numerical value of the paper is stored here: gains and bounds are arguments,
collected from the parameter tables by :meth:`PotentialGains.from_parameters`.

Small distances
---------------
The repulsive functions grow like ``1/d^2``. Every one of them takes a keyword
``d_min`` (default :data:`D_MIN`, a numerical guard, not a physical parameter):
distances below it, including negative surface distances of a vehicle that has
penetrated an obstacle, are replaced by ``d_min``, so the function stays finite
and takes its largest value there. A zero distance *vector* has no direction,
so :func:`force_along` returns a zero force for it.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

import math

import numpy as np

from study.parameters.object_environment import ObjectEnvironmentParameters  # noqa: F401 (public name kept)
from mbs_models._jit import jit

__all__ = [
    "D_MIN",
    "FIGURE_CURVES",
    "PotentialGains",
    "PotentialForces",
    "ObjectEnvironmentInput",
    "f_swarm",
    "f_polygon",
    "f_collisions",
    "f_ws",
    "f_racoll",
    "f_ve",
    "force_along",
    "obstacle_surface_distance",
    "obstacle_forces",
    "box_sphere_clearance",
    "object_environment_force",
    "object_environment_from_vehicle",
    "vehicle_forces",
    "characteristic_curves",
]

#: Default lower clip of the distance in the repulsive functions, m (numerical
#: guard against the ``1/d^2`` singularity, not a parameter of the paper).
D_MIN = 1e-6

#: Curves of :func:`characteristic_curves` grouped as in the paper's figures:
#: Figure 5 (Vehicle-Vehicle), Figure 6 (Vehicle-Object), Figure 7
#: (Vehicle-Environment); ``"object_environment"`` is the optional extension.
FIGURE_CURVES: Mapping[str, tuple[str, ...]] = {
    "figure5": ("swarm", "polygon", "collisions"),
    "figure6": ("ws", "racoll"),
    "figure7": ("obstacle",),
    "extension": ("object_environment",),
}


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------
def _positive(name: str, value) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return value


def _as_distance(d) -> np.ndarray:
    return np.asarray(d, dtype=float)


def _attractive_quadratic(d, bound: float, k: float):
    """``-k (d - bound)^2`` for ``d >= bound``, 0 below (shape of eq. 4 and 11), element-wise through the
    compiled :func:`_attract` the agents use, so the curves drawn are the forces applied."""
    d = _as_distance(d)
    out = np.vectorize(_attract, otypes=[float])(d, float(bound), float(k))
    return out[()] if out.ndim == 0 else out


def _repulsive_inverse_square(d, bound: float, k: float, d_min: float):
    """``k (1/d^2 - 1/bound^2)`` for ``d < bound``, 0 beyond (shape of eq. 6, 8, 13, 15), element-wise
    through the compiled :func:`_repulse` the agents use."""
    d = _as_distance(d)
    d_min = _positive("d_min", d_min)
    out = np.vectorize(_repulse, otypes=[float])(d, float(bound), float(k), float(d_min))
    return out[()] if out.ndim == 0 else out


def _rows(x, name: str) -> np.ndarray:
    """Array of 3-vectors as shape (m, 3); an empty input gives shape (0, 3)."""
    a = np.asarray(x, dtype=float)
    if a.size == 0:
        return a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (m, 3), got {a.shape}")
    return a


def _vec3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {a.shape}")
    return a


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ----------------------------------------------------------------------------
# characteristic functions (signed: > 0 repulsive, < 0 attractive)
# ----------------------------------------------------------------------------
def f_swarm(d, R, k_s):
    """Swarm characteristic function, eq. 4, in the signed convention of this module.

    Parameters
    ----------
    d : float or array_like
        Distance ``|eta_i - G_d|`` of the vehicle from the centre of the swarm
        sphere, m (Table 4, II).
    R : float
        Radius of the swarm sphere, m (Table 1).
    k_s : float
        Slope of the swarm potential, N/m^2 (Table 1).

    Returns
    -------
    float or numpy.ndarray
        ``-k_s (d - R)^2`` for ``d >= R`` and 0 inside the sphere, N; same shape
        as ``d``. The value is non-positive: the paper's eq. 4 gives the
        magnitude and eq. 3 the direction towards ``G_d`` (attraction), which in
        this module's convention (``F = f d/|d|``) is a negative ``f``.
    """
    return _attractive_quadratic(d, _positive("R", R), _positive("k_s", k_s))


def f_polygon(d, R, k_p, *, d_min=D_MIN):
    """Polygon characteristic function between two vehicles, eq. 6 (repulsive).

    Parameters
    ----------
    d : float or array_like
        Distance ``|eta_i - eta_j|`` between two vehicles, m (Table 4, I).
    R : float
        Radius of the swarm sphere, m; the function vanishes from ``2R`` on
        (Table 1).
    k_p : float
        Slope of the polygon potential, N m^2 (Table 1).
    d_min : float, optional
        Distances below ``d_min`` are evaluated at ``d_min`` (finite guard of
        the ``1/d^2`` singularity), m. Default :data:`D_MIN`.

    Returns
    -------
    float or numpy.ndarray
        ``k_p (1/d^2 - 1/(4 R^2))`` for ``d < 2R`` and 0 otherwise, N
        (non-negative: pushes the vehicles apart, eq. 5).
    """
    R = _positive("R", R)
    return _repulsive_inverse_square(d, 2.0 * R, _positive("k_p", k_p), d_min)


def f_collisions(d, d_c, k_c, *, d_min=D_MIN):
    """Vehicle-collision characteristic function, eq. 8 (repulsive).

    Parameters
    ----------
    d : float or array_like
        Distance ``|eta_i - eta_j|`` between two vehicles, m (Table 4, I).
    d_c : float
        Collision threshold, m; zero from ``d_c`` on (Table 1).
    k_c : float
        Slope of the collision potential, N m^2 (Table 1).
    d_min : float, optional
        Lower clip of the distance, m. Default :data:`D_MIN`.

    Returns
    -------
    float or numpy.ndarray
        ``k_c (1/d^2 - 1/d_c^2)`` for ``d < d_c`` and 0 otherwise, N
        (non-negative, eq. 7).
    """
    return _repulsive_inverse_square(d, _positive("d_c", d_c), _positive("k_c", k_c), d_min)


def f_ws(d, ws_max, k_ws):
    """Workspace characteristic function, eq. 11, with the direction of the text.

    Parameters
    ----------
    d : float or array_like
        Distance ``|eta_v - eta_ee|`` between the arm base on the vehicle and
        the end-effector, m (Table 4, III).
    ws_max : float
        Outer workspace bound ``WS_max``, m (Table 2).
    k_ws : float
        Slope of the workspace potential, N/m^2 (Table 2).

    Returns
    -------
    float or numpy.ndarray
        ``-k_ws (d - WS_max)^2`` for ``d >= WS_max`` and 0 below, N. The value
        is non-positive, i.e. it pulls the vehicle towards its end-effector.
        Eq. 11 prints the same negative expression but eq. 10 multiplies it by
        a further minus sign, which would push the vehicle away; the text calls
        the potential attractive, and that is what is implemented (see the
        module notes).
    """
    return _attractive_quadratic(d, _positive("ws_max", ws_max), _positive("k_ws", k_ws))


def f_racoll(d, ws_min, k_ra, *, d_min=D_MIN):
    """Arm-collision characteristic function, eq. 13 (repulsive).

    Parameters
    ----------
    d : float or array_like
        Distance ``|eta_v - eta_ee|``, m (Table 4, III).
    ws_min : float
        Inner workspace bound ``WS_min``, m; zero from it on (Table 2).
    k_ra : float
        Slope of the arm-collision potential, N m^2 (Table 2).
    d_min : float, optional
        Lower clip of the distance, m. Default :data:`D_MIN`.

    Returns
    -------
    float or numpy.ndarray
        ``k_ra (1/d^2 - 1/WS_min^2)`` for ``d < WS_min`` and 0 otherwise, N
        (non-negative: pushes the vehicle away from its end-effector, eq. 12).
    """
    return _repulsive_inverse_square(d, _positive("ws_min", ws_min), _positive("k_ra", k_ra), d_min)


def f_ve(d, d_o, k_o, *, d_min=D_MIN):
    """Vehicle-Environment (obstacle) characteristic function, eq. 15 (repulsive).

    Parameters
    ----------
    d : float or array_like
        Distance from the vehicle to the obstacle *surface*, m (see Notes).
        Negative values (vehicle inside the obstacle) are allowed and clipped.
    d_o : float
        Influence distance ``d_O`` of the obstacle, m (Table 3).
    k_o : float
        Slope of the obstacle potential, N m^2 (Table 3).
    d_min : float, optional
        Lower clip of the distance, m. Default :data:`D_MIN`.

    Returns
    -------
    float or numpy.ndarray
        ``k_o (1/d^2 - 1/d_O^2)`` for ``d < d_O`` and 0 otherwise, N
        (non-negative, eq. 14).

    Notes
    -----
    *Bound.* Eq. 15 is printed without a case distinction; read literally it
    would become negative (attractive) beyond ``d_O``, i.e. every obstacle
    would attract vehicles from any distance. The offset ``1/d_O^2`` is where
    the function crosses zero, exactly like ``1/(4R^2)``, ``1/d_c^2`` and
    ``1/WS_min^2`` in eq. 6, 8 and 13, and Figures 15-16 draw a bounded
    influence area around each obstacle; so ``d_O`` (Table 3) is taken as the
    influence distance and the function is zero from ``d_O`` on, which keeps it
    continuous there.

    *Centre or surface.* The distance is measured to the obstacle's surface,
    not its centre. The vehicles sense obstacles with an echosounder (sec.
    3.3.4, Table 4 IV / eq. 22), which returns the range to the reflecting
    surface. More importantly, the ``1/d^2`` term is what makes the potential
    a barrier: measured to the surface it grows without bound as the vehicle
    touches the obstacle. Measured to the centre of the 2 m spheres of sec.
    4.1, the force at contact would be only ``k_O (1/2^2 - 1/d_O^2)``, a finite
    value the other layers (e.g. swarm attraction ``k_s (d - R)^2``) can
    exceed, so a vehicle could be pressed into the obstacle. The distance
    is taken from the vehicle reference point; to account for the vehicle's
    own size, pass an obstacle radius inflated by it to
    :func:`obstacle_forces`.
    """
    return _repulsive_inverse_square(d, _positive("d_o", d_o), _positive("k_o", k_o), d_min)


# ----------------------------------------------------------------------------
# forces
# ----------------------------------------------------------------------------
def force_along(f, dvec) -> np.ndarray:
    """Force of signed magnitude ``f`` along the distance vector, ``f * d / |d|``.

    This is the common form of eq. 3, 5, 7, 10, 12 and 14 in the sign
    convention of this module (positive ``f`` pushes along ``d``).

    Parameters
    ----------
    f : float or array_like, shape (...)
        Signed magnitudes, N.
    dvec : array_like, shape (..., 3)
        Distance vectors (vehicle minus other end), m.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        Forces, N. Rows with ``|d| = 0`` (no direction) give a zero force.
    """
    dvec = np.asarray(dvec, dtype=float)
    if dvec.shape[-1:] != (3,):
        raise ValueError(f"dvec must have shape (..., 3), got {dvec.shape}")
    f = np.asarray(f, dtype=float)
    norm = np.linalg.norm(dvec, axis=-1, keepdims=True)
    unit = np.divide(dvec, norm, out=np.zeros_like(dvec), where=norm > 0.0)
    return f[..., None] * unit


def obstacle_surface_distance(d_obstacles, obstacle_radii) -> np.ndarray:
    """Distance from the vehicle to the surface of each spherical obstacle.

    Parameters
    ----------
    d_obstacles : array_like, shape (m, 3)
        Vectors from each obstacle centre to the vehicle, ``eta_i - eta_o``, m.
    obstacle_radii : float or array_like, shape (m,)
        Radii of the spheres, m (non-negative; 0 treats the obstacle as a point).

    Returns
    -------
    numpy.ndarray, shape (m,)
        ``|eta_i - eta_o| - r``, m; negative inside an obstacle.
    """
    d = _rows(d_obstacles, "d_obstacles")
    r = np.broadcast_to(np.asarray(obstacle_radii, dtype=float), (d.shape[0],))
    if np.any(r < 0.0):
        raise ValueError("obstacle_radii must be non-negative")
    return np.linalg.norm(d, axis=1) - r


def obstacle_forces(d_obstacles, obstacle_radii, d_o, k_o, *, d_min=D_MIN) -> np.ndarray:
    """Repulsive force of every spherical obstacle on one vehicle, eq. 14-15.

    Parameters
    ----------
    d_obstacles : array_like, shape (m, 3)
        Vectors from each obstacle centre to the vehicle, m (Table 4, IV).
    obstacle_radii : float or array_like, shape (m,)
        Sphere radii, m.
    d_o, k_o : float
        Influence distance (m) and slope (N m^2) of eq. 15 (Table 3).
    d_min : float, optional
        Lower clip of the surface distance, m. Default :data:`D_MIN`.

    Returns
    -------
    numpy.ndarray, shape (m, 3)
        One force per obstacle, N, directed radially away from its centre. The
        magnitude is :func:`f_ve` of the *surface* distance (see its Notes).
    """
    d = _rows(d_obstacles, "d_obstacles")
    surface = obstacle_surface_distance(d, obstacle_radii)
    return force_along(f_ve(surface, d_o, k_o, d_min=d_min), d)


def box_sphere_clearance(centre, R, half_sizes, sphere_centre, radius):
    """Clearance between an oriented box and a sphere, and the separating direction.

    Parameters
    ----------
    centre : array_like, shape (3,)
        Box centre in the world frame, m.
    R : array_like, shape (3, 3)
        Rotation of the box: world coordinates are ``centre + R @ local``.
    half_sizes : array_like, shape (3,)
        Half extents of the box along its local axes, m (positive).
    sphere_centre : array_like, shape (3,) or (m, 3)
        Sphere centre(s) in the world frame, m.
    radius : float or array_like, shape () or (m,)
        Sphere radius (radii), m.

    Returns
    -------
    clearance : float or numpy.ndarray, shape () or (m,)
        Signed distance between the box and the sphere surface, m: the distance
        from the sphere centre to the closest point of the box, minus the
        radius. When the sphere centre lies inside the box, the distance to
        the nearest face is counted negative, so the clearance is continuous
        and negative for any overlap.
    direction : numpy.ndarray, shape (3,) or (m, 3)
        Unit vector (world frame) along which moving the box increases the
        clearance. For a separated pair it is the direction from the closest
        point of the sphere to the closest point of the box; for a sphere centre
        inside the box it is the inward normal of the nearest face.

    Notes
    -----
    The closest point of the box to a point is found in box coordinates by
    clipping each coordinate to ``[-h, h]``; ties between equally near faces
    (centre inside the box) pick the first axis.
    """
    centre = _vec3(centre, "centre")
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"R must have shape (3, 3), got {R.shape}")
    h = _vec3(half_sizes, "half_sizes")
    if np.any(h <= 0.0):
        raise ValueError("half_sizes must be positive")
    c = np.asarray(sphere_centre, dtype=float)
    single = c.ndim == 1
    c = np.atleast_2d(c)
    if c.shape[-1] != 3 or c.ndim != 2:
        raise ValueError(f"sphere_centre must have shape (3,) or (m, 3), got {c.shape}")
    r = np.broadcast_to(np.asarray(radius, dtype=float), (c.shape[0],))

    local = (c - centre) @ R                       # rows: R.T @ (c - centre)
    closest = np.clip(local, -h, h)
    delta = closest - local                        # sphere centre -> box, local frame
    dist_out = np.linalg.norm(delta, axis=1)
    outside = dist_out > 0.0

    depth = h - np.abs(local)                      # distances to the faces (inside)
    axis = np.argmin(depth, axis=1)
    rows = np.arange(c.shape[0])
    depth_min = depth[rows, axis]
    sign = np.where(local[rows, axis] >= 0.0, 1.0, -1.0)
    dir_in = np.zeros_like(local)
    dir_in[rows, axis] = -sign

    dir_out = np.divide(delta, dist_out[:, None], out=np.zeros_like(delta),
                        where=outside[:, None])
    direction_local = np.where(outside[:, None], dir_out, dir_in)
    signed = np.where(outside, dist_out, -depth_min)
    clearance = signed - r
    direction = direction_local @ R.T              # rows: R @ direction_local
    if single:
        return float(clearance[0]), direction[0]
    return clearance, direction


@dataclass(frozen=True, eq=False)
class ObjectEnvironmentInput:
    """Pose of the carried object's box and the spherical obstacles (optional layer).

    Parameters
    ----------
    centre : array_like, shape (3,)
        Centre of the object envelope in the world frame, m.
    rotation : array_like, shape (3, 3)
        Orientation of the object frame in the world frame (world = centre +
        rotation @ local); must be orthonormal.
    half_sizes : array_like, shape (3,)
        Half extents of the envelope along object x, y, z, m (Table 8 / 2).
    sphere_centres : array_like, shape (m, 3)
        Obstacle centres in the world frame, m.
    sphere_radii : float or array_like, shape (m,)
        Obstacle radii, m.
    """

    centre: np.ndarray
    rotation: np.ndarray
    half_sizes: np.ndarray
    sphere_centres: np.ndarray
    sphere_radii: np.ndarray

    def __post_init__(self):
        centre = _vec3(self.centre, "centre")
        rot = np.asarray(self.rotation, dtype=float)
        if rot.shape != (3, 3) or not np.allclose(rot.T @ rot, np.eye(3), atol=1e-9):
            raise ValueError("rotation must be an orthonormal (3, 3) matrix")
        h = _vec3(self.half_sizes, "half_sizes")
        if np.any(h <= 0.0):
            raise ValueError("half_sizes must be positive")
        sc = _rows(self.sphere_centres, "sphere_centres")
        sr = np.broadcast_to(np.asarray(self.sphere_radii, dtype=float), (sc.shape[0],))
        if np.any(sr < 0.0):
            raise ValueError("sphere_radii must be non-negative")
        for name, value in (("centre", centre), ("rotation", rot), ("half_sizes", h),
                            ("sphere_centres", sc), ("sphere_radii", sr)):
            object.__setattr__(self, name, _readonly(value))

    @classmethod
    def from_parameters(cls, p: Any, centre, rotation, sphere_centres, sphere_radii
                        ) -> "ObjectEnvironmentInput":
        """Build the input with the box of the object table (Table 8).

        Parameters
        ----------
        p : object
            Anything with ``p.object.length``, ``.breadth`` and ``.height`` (m),
            e.g. :func:`study.load_parameters`'s result.
        centre, rotation, sphere_centres, sphere_radii
            As in the class.
        """
        o = p.object
        half = 0.5 * np.array([o.length, o.breadth, o.height], dtype=float)
        return cls(centre, rotation, half, sphere_centres, sphere_radii)


def object_environment_from_vehicle(half_sizes, eta_obj, R_ov, R_wv, d_obstacles
                                    ) -> ObjectEnvironmentInput:
    """The Object-Environment input as one vehicle knows it (no other body's state).

    The vehicle knows the object's box a priori (``half_sizes``, Table 8 / 2), its own pose in the
    object frame from its joint encoders (eq. 16: ``eta_obj`` = vehicle origin in the object
    frame, ``R_ov`` = vehicle-to-object rotation), its attitude ``R_wv`` and the obstacle vectors of
    its echosounder, the rows ``d_obstacles`` (surface point -> vehicle, world axes, eq. 22 with
    the Table 4 direction; NaN rows are not seen) that its Vehicle-Environment layer uses. All
    positions are taken relative to the vehicle, in world axes: the object centre is
    ``-R_wo eta_obj`` with ``R_wo = R_wv R_ov^T``, each return point is ``-d``. A return is a
    point of an obstacle surface, so it enters :func:`box_sphere_clearance` as a sphere of radius
    0: the clearance is that of the box to the sensed points. With one nearest-point return per
    obstacle (the echosounder model) this is an upper bound of the true box-sphere clearance that
    is close to it when the vehicle sits between the object and the obstacle; more returns over
    the surface (a scanning sonar) tighten it. No obstacle radius or position is needed.

    Parameters
    ----------
    half_sizes : array_like, shape (3,)
    eta_obj : array_like, shape (3,)
    R_ov, R_wv : array_like, shape (3, 3)
    d_obstacles : array_like, shape (m, 3)

    Returns
    -------
    ObjectEnvironmentInput
        In coordinates relative to the vehicle (world axes): forces do not depend on the origin.
    """
    R_wo = np.asarray(R_wv, dtype=float) @ np.asarray(R_ov, dtype=float).T
    d = np.asarray(d_obstacles, dtype=float).reshape(-1, 3)
    seen = d[np.all(np.isfinite(d), axis=1)]
    return ObjectEnvironmentInput(-R_wo @ _vec3(eta_obj, "eta_obj"), R_wo, half_sizes, -seen,
                                  np.zeros(len(seen)))


def object_environment_force(env: ObjectEnvironmentInput, d_oe, k_oe, *,
                             d_min=D_MIN) -> np.ndarray:
    """Optional Object-Environment force on a carrying vehicle (extension of sec. 2.1.4).

    The paper only mentions that a dedicated Object-Environment potential could
    be added. Here it is defined as a repulsion with the characteristic shape of
    eq. 15, evaluated on the clearance between the object's box and each
    obstacle's surface (:func:`box_sphere_clearance`), and applied to the
    vehicle along the separating direction, so that the vehicle (and with it
    the object) moves the box away from the sphere.

    Parameters
    ----------
    env : ObjectEnvironmentInput
        Box pose and obstacles.
    d_oe : float
        Clearance from which the force vanishes, m (defaults to ``d_O`` of
        Table 3 through :class:`PotentialGains`).
    k_oe : float
        Slope, N m^2 (defaults to ``k_O`` of Table 3).
    d_min : float, optional
        Lower clip of the clearance, m. Default :data:`D_MIN`.

    Returns
    -------
    numpy.ndarray, shape (m, 3)
        One force per obstacle, N, world frame. The force is meant for *each*
        vehicle computing it (decentralised), so the object receives the sum
        over the carrying vehicles; ``k_oe`` is a per-vehicle gain.
    """
    if env.sphere_centres.shape[0] == 0:
        return np.zeros((0, 3))
    clearance, direction = box_sphere_clearance(
        env.centre, env.rotation, env.half_sizes, env.sphere_centres, env.sphere_radii)
    f = f_ve(clearance, d_oe, k_oe, d_min=d_min)
    return np.asarray(f)[:, None] * direction


# ----------------------------------------------------------------------------
# gains and results
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class PotentialGains:
    """Bounds and slopes of all characteristic functions (Tables 1-3).

    Parameters
    ----------
    R, k_s : float
        Swarm sphere radius (m) and swarm slope (N/m^2), eq. 4; ``2R`` bounds
        eq. 6.
    k_p : float
        Polygon slope, N m^2, eq. 6.
    d_c, k_c : float
        Collision threshold (m) and slope (N m^2), eq. 8.
    ws_max, k_ws : float
        Outer workspace bound (m) and slope (N/m^2), eq. 11.
    ws_min, k_ra : float
        Inner workspace bound (m) and arm-collision slope (N m^2), eq. 13.
    d_o, k_o : float
        Obstacle influence distance (m) and slope (N m^2), eq. 15.
    d_oe, k_oe : float
        Bound (m) and slope (N m^2) of the optional Object-Environment force
        (:func:`object_environment_force`).
    """

    R: float
    k_s: float
    k_p: float
    d_c: float
    k_c: float
    ws_max: float
    k_ws: float
    ws_min: float
    k_ra: float
    d_o: float
    k_o: float
    d_oe: float
    k_oe: float

    def __post_init__(self):
        for fld in fields(self):
            object.__setattr__(self, fld.name, _positive(fld.name, getattr(self, fld.name)))
        if self.ws_min >= self.ws_max:
            raise ValueError(f"ws_min ({self.ws_min}) must be below ws_max ({self.ws_max})")

    def kernel_array(self) -> np.ndarray:
        """``(R, k_s, k_p, d_c, k_c, WS_max, k_WS, WS_min, k_RA, d_O, k_O)`` as the float array the
        compiled force kernel takes (:func:`vehicle_force_rows`); built once."""
        arr = self.__dict__.get("_kernel_array")
        if arr is None:
            arr = np.array([self.R, self.k_s, self.k_p, self.d_c, self.k_c, self.ws_max, self.k_ws, self.ws_min,
                            self.k_ra, self.d_o, self.k_o], dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, "_kernel_array", arr)
        return arr

    @classmethod
    def from_parameters(cls, p: Any, *, d_oe: float | None = None,
                        k_oe: float | None = None) -> "PotentialGains":
        """Read Tables 1-3 from a parameter object (duck-typed).

        Parameters
        ----------
        p : object
            Anything with ``p.vehicle_vehicle.R, .k_s, .k_p, .d_c, .k_c``,
            ``p.vehicle_object.WS_max, .k_WS, .WS_min, .k_RA`` and
            ``p.vehicle_environment.d_O, .k_O``, e.g.
            ``study.load_parameters()``.
        d_oe, k_oe : float, optional
            Gains of the Object-Environment extension; by default those of
            ``p.object_environment`` (``params/object_environment.csv``) when
            ``p`` has it, else the Table 3 values ``d_O`` and ``k_O``.
        """
        vv, vo, ve = p.vehicle_vehicle, p.vehicle_object, p.vehicle_environment
        oe = getattr(p, "object_environment", None)
        if d_oe is None and oe is not None:
            d_oe = oe.d_OE
        if k_oe is None and oe is not None:
            k_oe = oe.k_OE
        return cls(
            R=vv.R, k_s=vv.k_s, k_p=vv.k_p, d_c=vv.d_c, k_c=vv.k_c,
            ws_max=vo.WS_max, k_ws=vo.k_WS, ws_min=vo.WS_min, k_ra=vo.k_RA,
            d_o=ve.d_O, k_o=ve.k_O,
            d_oe=ve.d_O if d_oe is None else d_oe,
            k_oe=ve.k_O if k_oe is None else k_oe,
        )


#: The read-only zero force of a layer that is off.
_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)


@dataclass(frozen=True, eq=False)
class PotentialForces:
    """Force contributions of every potential on one vehicle (world frame, N).

    Attributes
    ----------
    swarm : numpy.ndarray, shape (3,)
        Swarm attraction, eq. 3-4.
    polygon : numpy.ndarray, shape (3,)
        Polygon repulsion summed over the neighbours, eq. 5-6.
    collisions : numpy.ndarray, shape (3,)
        Collision repulsion summed over the neighbours, eq. 7-8.
    ws : numpy.ndarray, shape (3,)
        Workspace attraction towards the end-effector, eq. 10-11.
    racoll : numpy.ndarray, shape (3,)
        Arm-collision repulsion from the end-effector, eq. 12-13.
    obstacles : numpy.ndarray, shape (m, 3)
        One row per obstacle, eq. 14-15.
    object_environment : numpy.ndarray, shape (3,)
        Optional Object-Environment force summed over the obstacles (zeros when
        the layer is off).
    """

    swarm: np.ndarray
    polygon: np.ndarray
    collisions: np.ndarray
    ws: np.ndarray
    racoll: np.ndarray
    obstacles: np.ndarray
    object_environment: np.ndarray

    def __post_init__(self):
        for fld in fields(self):
            value = getattr(self, fld.name)
            if fld.name == "obstacles":
                value = _rows(value, "obstacles")
            else:
                value = _vec3(value, fld.name)
            object.__setattr__(self, fld.name, _readonly(value))

    @classmethod
    def from_rows(cls, rows: np.ndarray, object_environment: np.ndarray | None) -> "PotentialForces":
        """From the (6 + m, 3) rows of :func:`vehicle_force_rows` (already checked
        shapes; the last row is the sum of the others): read-only views of one array instead of the
        field-by-field checks and copies; ``total`` is that sum plus ``object_environment`` (None: the
        layer is off, zero)."""
        rows = np.asarray(rows, dtype=float)
        rows.setflags(write=False)        # the caller's fresh array becomes the read-only store of the fields
        self = object.__new__(cls)
        oe = _ZERO3 if object_environment is None else _readonly(object_environment)
        total = rows[-1] if oe is _ZERO3 else _readonly(rows[-1] + oe)     # + 0 changes no sum
        self.__dict__.update(swarm=rows[0], polygon=rows[1], collisions=rows[2], ws=rows[3], racoll=rows[4],
                             obstacles=rows[5:-1], object_environment=oe, _total=total)
        return self

    @property
    def vehicle_vehicle(self) -> np.ndarray:
        """Vehicle-Vehicle layer, swarm + polygon + collisions (eq. 1-2), shape (3,)."""
        return self.swarm + self.polygon + self.collisions

    @property
    def vehicle_object(self) -> np.ndarray:
        """Vehicle-Object layer, workspace + arm collision (eq. 9), shape (3,)."""
        return self.ws + self.racoll

    @property
    def vehicle_environment(self) -> np.ndarray:
        """Vehicle-Environment layer, sum over the obstacles (eq. 14), shape (3,)."""
        return self.obstacles.sum(axis=0)

    @property
    def total(self) -> np.ndarray:
        """Sum of all contributions, shape (3,) (computed once: the fields are read-only)."""
        total = self.__dict__.get("_total")
        if total is None:
            total = _readonly(self.vehicle_vehicle + self.vehicle_object + self.vehicle_environment
                              + self.object_environment)
            self.__dict__["_total"] = total
        return total

    def as_dict(self) -> dict[str, np.ndarray]:
        """Every contribution by name, each of shape (3,).

        Returns
        -------
        dict
            Keys ``swarm, polygon, collisions, ws, racoll, obstacle1, ...,
            obstacle<m>, object_environment, total`` in this order (obstacles
            numbered from 1 in the order of the input rows).
        """
        out = {name: getattr(self, name)
               for name in ("swarm", "polygon", "collisions", "ws", "racoll")}
        for i, row in enumerate(self.obstacles, start=1):
            out[f"obstacle{i}"] = row
        out["object_environment"] = self.object_environment
        out["total"] = self.total
        return out


def vehicle_forces(d_swarm, d_neighbours, d_ee, d_obstacles, gains: PotentialGains,
                   obstacle_radii, object_environment: ObjectEnvironmentInput | None = None,
                   *, d_min=D_MIN) -> PotentialForces:
    """All potential-field forces on one vehicle (eq. 1-3, 5, 7, 9-10, 12, 14).

    Parameters
    ----------
    d_swarm : array_like, shape (3,)
        ``eta_i - G_d``: vehicle minus centre of the swarm sphere, m (Table 4, II).
    d_neighbours : array_like, shape (k, 3)
        ``eta_i - eta_j`` for every other vehicle ``j``, m (Table 4, I); ``k``
        may be 0.
    d_ee : array_like, shape (3,)
        ``eta_v - eta_ee``: arm base on the vehicle minus end-effector, m
        (Table 4, III).
    d_obstacles : array_like, shape (m, 3)
        ``eta_i - eta_o``: vector from each obstacle centre to the vehicle, m
        (Table 4, IV); ``m`` may be 0.
    gains : PotentialGains
        Bounds and slopes (Tables 1-3).
    obstacle_radii : float or array_like, shape (m,)
        Radii of the spherical obstacles, m; the obstacle force uses the
        distance to the surface (see :func:`f_ve`).
    object_environment : ObjectEnvironmentInput, optional
        When given, the optional Object-Environment force
        (:func:`object_environment_force` with ``gains.d_oe, gains.k_oe``) is
        added; ``None`` (default) switches the layer off.
    d_min : float, optional
        Lower clip of the distances of the repulsive functions, m.

    Returns
    -------
    PotentialForces
        Each contribution and their sum (``.total``), world frame, N.
    """
    ds = _vec3(d_swarm, "d_swarm")
    dn = _rows(d_neighbours, "d_neighbours")
    de = _vec3(d_ee, "d_ee")
    do = _rows(d_obstacles, "d_obstacles")
    g = gains
    d_min = _positive("d_min", d_min)
    radii = np.asarray(obstacle_radii, dtype=float)
    if radii.shape != (do.shape[0],):
        radii = np.ascontiguousarray(np.broadcast_to(radii, (do.shape[0],)))
    # (negative radii are rejected by the kernel, ValueError "obstacle_radii must be non-negative")
    # the characteristic functions and force_along of one vehicle, compiled (vehicle_force_rows)
    rows = vehicle_force_rows(ds, dn, de, do, radii, g.kernel_array(), d_min)
    if object_environment is None:
        obj_env = None
    else:
        obj_env = object_environment_force(object_environment, g.d_oe, g.k_oe,
                                           d_min=d_min).sum(axis=0)
    return PotentialForces.from_rows(rows, obj_env)

@jit
def _attract(d, bound, k):
    if d != d:
        return math.nan
    excess = d - bound if d >= bound else 0.0
    return -k * (excess * excess) + 0.0

@jit
def _repulse(d, bound, k, d_min):
    if d != d:
        return math.nan
    dc = d if d > d_min else d_min
    return k * (1.0 / (dc * dc) - 1.0 / bound ** 2) if dc < bound else 0.0

@jit
def _along(out, row, f, v0, v1, v2, add):
    """``out[row] (+)= f v / |v|`` (zero times ``f`` for a zero ``v``), as :func:`force_along`."""
    n = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if not n > 0.0:
        f0 = f1 = f2 = f * 0.0
    else:
        f0, f1, f2 = f * (v0 / n), f * (v1 / n), f * (v2 / n)
    if add:
        out[row, 0] += f0
        out[row, 1] += f1
        out[row, 2] += f2
    else:
        out[row, 0], out[row, 1], out[row, 2] = f0, f1, f2

@jit
def vehicle_force_rows(ds, dn, de, do, radii, gains, d_min):
    """The potential forces of :func:`study.vehicle.potentials.vehicle_forces` (eq. 3, 5, 7, 10, 12, 14)
    as rows: swarm, polygon, collisions, ws, racoll, one per obstacle, then their sum
    ``((swarm + polygon + collisions) + (ws + racoll)) + sum of the obstacle rows``; shape (6 + m, 3).
    ``gains``: ``(R, k_s, k_p, d_c, k_c, WS_max, k_WS, WS_min, k_RA, d_O, k_O)``
    (:meth:`PotentialGains.kernel_array`)."""
    R, k_s, k_p, d_c, k_c = gains[0], gains[1], gains[2], gains[3], gains[4]
    ws_max, k_ws, ws_min, k_ra, d_o, k_o = gains[5], gains[6], gains[7], gains[8], gains[9], gains[10]
    m = do.shape[0]
    for j in range(m):
        if radii[j] < 0.0:
            raise ValueError("obstacle_radii must be non-negative")
    out = np.zeros((6 + m, 3))
    _along(out, 0, _attract(math.sqrt(ds[0] * ds[0] + ds[1] * ds[1] + ds[2] * ds[2]), R, k_s),
           ds[0], ds[1], ds[2], False)
    bound_p = 2.0 * R
    for j in range(dn.shape[0]):
        v0, v1, v2 = dn[j, 0], dn[j, 1], dn[j, 2]
        dist = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        _along(out, 1, _repulse(dist, bound_p, k_p, d_min), v0, v1, v2, True)
        _along(out, 2, _repulse(dist, d_c, k_c, d_min), v0, v1, v2, True)
    de_norm = math.sqrt(de[0] * de[0] + de[1] * de[1] + de[2] * de[2])
    _along(out, 3, _attract(de_norm, ws_max, k_ws), de[0], de[1], de[2], False)
    _along(out, 4, _repulse(de_norm, ws_min, k_ra, d_min), de[0], de[1], de[2], False)
    for j in range(m):
        v0, v1, v2 = do[j, 0], do[j, 1], do[j, 2]
        dist = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        _along(out, 5 + j, _repulse(dist - radii[j], d_o, k_o, d_min), v0, v1, v2, False)
    for c in range(3):
        obstacles = 0.0
        for j in range(m):
            obstacles += out[5 + j, c]
        out[5 + m, c] = ((out[0, c] + out[1, c]) + out[2, c]) + (out[3, c] + out[4, c]) + obstacles
    return out


# ----------------------------------------------------------------------------
# curves for the figures
# ----------------------------------------------------------------------------
def characteristic_curves(gains: PotentialGains, d_max: float | Mapping[str, float] | None = None,
                          n: int = 500, *, margin: float = 1.5,
                          d_min=D_MIN) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Sample every characteristic function on a distance grid (Figures 5-7).

    Parameters
    ----------
    gains : PotentialGains
        Bounds and slopes (Tables 1-3).
    d_max : float or mapping or None, optional
        Upper end of the grid, m: one value for every curve, a mapping
        ``name -> value`` (missing names use the default), or ``None``. The
        default is ``margin`` times the largest bound among the curves drawn in
        the same paper figure (:data:`FIGURE_CURVES`), so curves of one figure
        share their grid: Figure 5 uses ``max(2R, d_c)``, Figure 6 ``WS_max``,
        Figure 7 ``d_O``, the extension ``d_oe``.
    n : int, optional
        Number of samples per curve. The grid is ``d_max * (1..n) / n``, i.e. it
        excludes 0 where the repulsive functions are singular.
    margin : float, optional
        Factor applied to the bounds for the default ``d_max``.
    d_min : float, optional
        Lower clip of the repulsive functions, m.

    Returns
    -------
    dict
        ``name -> (d, f)`` for ``swarm, polygon, collisions, ws, racoll,
        obstacle, object_environment``, each a pair of arrays of shape (n,),
        in the signed convention of this module (negative = attractive). For
        ``obstacle`` and ``object_environment`` the abscissa is the distance to
        the obstacle surface (clearance).
    """
    n = int(n)
    if n < 2:
        raise ValueError("n must be at least 2")
    g = gains
    funcs = {
        "swarm": lambda d: f_swarm(d, g.R, g.k_s),
        "polygon": lambda d: f_polygon(d, g.R, g.k_p, d_min=d_min),
        "collisions": lambda d: f_collisions(d, g.d_c, g.k_c, d_min=d_min),
        "ws": lambda d: f_ws(d, g.ws_max, g.k_ws),
        "racoll": lambda d: f_racoll(d, g.ws_min, g.k_ra, d_min=d_min),
        "obstacle": lambda d: f_ve(d, g.d_o, g.k_o, d_min=d_min),
        "object_environment": lambda d: f_ve(d, g.d_oe, g.k_oe, d_min=d_min),
    }
    group_bound = {
        "figure5": max(2.0 * g.R, g.d_c),
        "figure6": g.ws_max,
        "figure7": g.d_o,
        "extension": g.d_oe,
    }
    default = {name: _positive("margin", margin) * group_bound[fig]
               for fig, names in FIGURE_CURVES.items() for name in names}
    if d_max is None:
        limits = default
    elif isinstance(d_max, Mapping):
        unknown = set(d_max) - set(funcs)
        if unknown:
            raise ValueError(f"unknown curve name(s) in d_max: {sorted(unknown)}")
        limits = {**default, **{k: _positive(f"d_max[{k}]", v) for k, v in d_max.items()}}
    else:
        value = _positive("d_max", d_max)
        limits = {name: value for name in funcs}
    out = {}
    for name, fn in funcs.items():
        d = limits[name] * np.arange(1, n + 1) / n
        out[name] = (d, np.asarray(fn(d), dtype=float))
    return out
