"""Distance estimation of the paper (sec. 2.2, Fig. 8-9, Table 4, eq. 16-22), as pure functions.

Frames and symbols used here (all rotations map the second-named frame into the first):

* ``R_wv``: vehicle to world, the IMU attitude (the paper's R_IMU);
* ``R_ov``: vehicle to object, from the direct kinematics and the known grasp (the paper's R_DK):
  the end-effector is rigid with the object, so ``T_ov = T_oe inv(T_ve)`` with ``T_oe`` the grasp
  frame in the object frame and ``T_ve = T_vb FK(q)`` the end-effector in the vehicle frame;
* ``p_ee_v``: end-effector position in the vehicle frame, ``d_V^V + R_vb d_DK`` (arm base offset
  plus the direct kinematics, eq. 16 and 21).

Sign readings (the printed equations mix vector directions; the physically meaningful reading is
implemented and the difference noted here):

* eq. 16: the vehicle's position in the object frame is the grasp point minus the (rotated)
  vehicle-to-end-effector vector, ``eta_OV = d_cp - R_ov p_ee_v``; the paper writes a sum, which
  holds with its vectors pointing from the end-effector back to the vehicle;
* eq. 18: ``d_ij^W = R_wv R_ov^T d_ij^obj`` (object to world through the vehicle frame); the
  paper's ``R_IMU^T R_DK^T`` is the same map with its rotations defined the other way round;
* eq. 19: ``eta_j = eta_i - d_ij`` with ``d_ij = eta_i - eta_j`` (Table 4, I); the printed ``+``
  would put vehicle j on the wrong side of vehicle i;
* eq. 21: ``d_ee,v^W = eta_v - eta_ee = -R_wv p_ee_v``; the printed expression is the vector from
  the vehicle to its end-effector, i.e. the opposite direction of the Table 4 definition;
* eq. 22: the echosounder gives the body-frame vector from the vehicle to the nearest obstacle
  surface point, ``s^V``; the distance vector of Table 4, IV (obstacle to vehicle) measured to the
  surface is ``-R_wv s^V``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mbs_models._jit import jit
from mbs_models.arm import N_JOINTS, DHArrays, chain


class ArmGeometry(NamedTuple):
    """What :func:`arm_geometry` needs besides the joints: the arm and where it sits (known a priori)."""

    dh: DHArrays                   #: the DH chain (mbs_models.arm.DHTable.arrays)
    T_vehicle_base: np.ndarray     #: (4,4) arm base in the vehicle frame (d_V^V and its rotation)
    T_object_grasp: np.ndarray     #: (4,4) end-effector (grasp) frame in the object frame (d_cp^obj)


@jit
def arm_geometry(q, geom):
    """Eq. 16 and 21 from the joints ``q``: returns ``(T_base_ee, eta_ov, R_ov, p_ee_v)``.

    ``T_base_ee`` the end-effector in the arm base frame (eq. 28), ``eta_ov`` the vehicle's position in
    the object frame and ``R_ov`` the vehicle to object rotation (eq. 16), ``p_ee_v`` the end-effector
    position in the vehicle frame, ``d_V^V + R_vb d_DK`` (eq. 21 inner term).
    """
    T_be = chain(q, geom.dh)[N_JOINTS].copy()
    T_ve = geom.T_vehicle_base @ T_be
    T_og = geom.T_object_grasp
    R_ov = np.empty((3, 3))              # R_og R_ve^T
    for r in range(3):
        for c in range(3):
            R_ov[r, c] = T_og[r, 0] * T_ve[c, 0] + T_og[r, 1] * T_ve[c, 1] + T_og[r, 2] * T_ve[c, 2]
    p_ee_v = T_ve[:3, 3].copy()
    eta = np.empty(3)
    for r in range(3):
        eta[r] = T_og[r, 3] - (R_ov[r, 0] * p_ee_v[0] + R_ov[r, 1] * p_ee_v[1] + R_ov[r, 2] * p_ee_v[2])
    return T_be, eta, R_ov, p_ee_v


def vehicle_in_object_frame(q, dh, T_vehicle_base, T_object_grasp) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 16: the vehicle's position in the object frame and the rotation R_ov (:func:`arm_geometry`).

    Parameters
    ----------
    q : (7,) measured joint vector [rad].
    dh : mbs_models.arm.DHTable.
    T_vehicle_base : (4,4) arm base in the vehicle frame (d_V^V and its rotation).
    T_object_grasp : (4,4) end-effector (grasp) frame in the object frame (d_cp^obj, known).

    Returns
    -------
    eta_ov : (3,) vehicle frame origin in the object frame [m].
    R_ov : (3,3) vehicle to object rotation.
    """
    _, eta, R_ov, _ = arm_geometry(np.asarray(q, float), _geometry(dh, T_vehicle_base, T_object_grasp))
    return eta, R_ov


def end_effector_in_vehicle_frame(q, dh, T_vehicle_base) -> np.ndarray:
    """Eq. 21 inner term: end-effector position in the vehicle frame, d_V^V + R_vb d_DK [m]."""
    return arm_geometry(np.asarray(q, float), _geometry(dh, T_vehicle_base, np.eye(4)))[3]


def _geometry(dh, T_vehicle_base, T_object_grasp) -> ArmGeometry:
    return ArmGeometry(dh.arrays, np.ascontiguousarray(T_vehicle_base, dtype=float),
                       np.ascontiguousarray(T_object_grasp, dtype=float))


@jit
def neighbour_vectors_world(eta_own_obj, eta_others_obj, R_wv, R_ov):
    """Eq. 17-18: d_ij^W = R_wv R_ov^T (eta_i^obj - eta_j^obj) for every neighbour j (rows of ``eta_others_obj``)."""
    d_obj = eta_own_obj.reshape(1, 3) - eta_others_obj
    return d_obj @ (R_wv @ R_ov.T).T


def world_position_from_fix(eta_fix_world, eta_own_obj, eta_fix_obj, R_wv, R_ov) -> np.ndarray:
    """Eq. 19: own world position from a vehicle k's world fix and the object-frame geometry.

    ``eta_own = eta_k + d_ok^W`` with ``d_ok^W = R_wv R_ov^T (eta_own^obj - eta_k^obj)``.
    """
    d = neighbour_vectors_world(np.asarray(eta_own_obj, float), np.asarray(eta_fix_obj, float).reshape(1, 3),
                                np.ascontiguousarray(R_wv, float), np.ascontiguousarray(R_ov, float))[0]
    return np.asarray(eta_fix_world, float) + d


@jit
def vehicle_to_end_effector_world(p_ee_v, R_wv):
    """Eq. 21 with the Table 4 (III) direction: d_ee,v^W = eta_v - eta_ee = -R_wv p_ee_v."""
    d_ee = np.empty(3)
    for r in range(3):
        d_ee[r] = -(R_wv[r, 0] * p_ee_v[0] + R_wv[r, 1] * p_ee_v[1] + R_wv[r, 2] * p_ee_v[2])
    return d_ee


def obstacle_vectors_world(surface_vectors_body, R_wv) -> np.ndarray:
    """Eq. 22 with the Table 4 (IV) direction: rows ``-R_wv s^V`` (surface point to vehicle).

    NaN rows (obstacle not detected) stay NaN.
    """
    s = np.atleast_2d(np.asarray(surface_vectors_body, float))
    return -(s @ R_wv.T)


_NO_ACCEL = np.zeros(2)


def propagator_accel_sigma(sensors, dt: float, g: float) -> float:
    """Std of the error of the world horizontal acceleration a propagator builds from the IMU [m/s^2].

    Three independent parts, all from the sensor table: the accelerometer's white noise over one
    period (``acc_noise_density / sqrt(dt)``), its constant bias (``acc_bias_sigma``) and gravity
    leaking through the roll/pitch error of the attitude filter (``g sin(att_sigma_roll_pitch)``, the
    datasheet's fused-orientation figure), summed in quadrature. With the Xsens MTi-300 figures at
    dt = 0.1 s the leak dominates (about 0.034 of 0.034 m/s^2).
    """
    white = sensors.acc_noise_density / math.sqrt(dt)
    tilt = g * math.sin(math.radians(sensors.att_sigma_roll_pitch))
    return math.sqrt(white ** 2 + sensors.acc_bias_sigma ** 2 + tilt ** 2)


@dataclass
class PositionPropagator:
    """Own world position between external fixes (the propagation eq. 19 leaves open).

    Choice: depth ``z`` comes from the pressure transmitter at every control period (eq. 45,
    absolute and accurate); the horizontal position is a Kalman filter per axis (position and
    velocity) driven by the IMU: the accelerometer's specific force rotated to the world frame by
    the filter attitude plus gravity (eq. 39 inverted) is the input of the prediction, and every
    position fix of eq. 19 (each Delta T) corrects it. Accelerometer noise and bias and the
    gravity leaking through the attitude error form the process noise ``accel_sigma``
    (:func:`propagator_accel_sigma`, from the sensor table). A constant-velocity model without the accelerometer was tried first:
    with fixes of about 1 m noise every 5 s its velocity estimate was poor, and the swarm force
    (quadratic in the distance to G_d) then jumped by hundreds of newtons between fixes.

    Parameters
    ----------
    fix_sigma : float
        Standard deviation of one horizontal fix [m]; also the initial position std.
    accel_sigma : float
        Process noise: standard deviation of the error of the horizontal acceleration input [m/s^2]
        (:func:`propagator_accel_sigma` computes it from the IMU figures).
    velocity_sigma : float
        Initial velocity std at the first fix [m/s] (``nav_velocity_sigma0`` of the sensor table).
    """

    fix_sigma: float
    accel_sigma: float
    velocity_sigma: float
    x: np.ndarray | None = None          #: (2,2) rows: axis x, y; columns: position, velocity
    P: np.ndarray | None = None          #: (2,2,2) covariance per axis
    z: float = float("nan")
    t: float | None = None

    def predict(self, t: float, accel_xy=None) -> None:
        """Propagate to time ``t`` with the world horizontal acceleration ``accel_xy`` (held since the last
        call); before the first fix this only starts the clock, and a ``t`` not after the last does nothing."""
        if self.x is None or self.t is None:
            self.t = t
            return
        dt = float(t - self.t)
        if dt > 0:
            use = accel_xy is not None
            self.x, self.P = kf_predict(self.x, self.P, dt, float(self.accel_sigma),
                                        np.asarray(accel_xy, float) if use else _NO_ACCEL, use)
            self.t = t

    def fix(self, t: float, xy, t_meas: float | None = None) -> None:
        """Correct with a horizontal position fix taken at ``t_meas`` (default ``t``), received at ``t``.

        An acoustic fix arrives late (travel, processing, relay: about 0.4-0.8 s). It is applied
        to the current state through the measurement model ``p(t_meas) = p(t) - v(t) (t - t_meas)``,
        so a moving vehicle does not take an old position for its present one. The first fix
        initialises the filter (position from the fix, velocity 0).
        """
        xy = np.asarray(xy, float)
        lag = 0.0 if t_meas is None else max(float(t - t_meas), 0.0)
        if self.x is None:
            self.x = np.column_stack([xy, np.zeros(2)])
            self.P = np.array([np.diag([self.fix_sigma ** 2, self.velocity_sigma ** 2])] * 2)
            self.t = t
            return
        self.predict(t)
        self.x, self.P = kf_fix(self.x, self.P, xy, lag, float(self.fix_sigma))

    def depth(self, z: float) -> None:
        self.z = float(z)

    def velocity(self) -> np.ndarray:
        """Current velocity estimate [vx, vy, 0] (zeros until the first fix)."""
        if self.x is None:
            return np.zeros(3)
        return np.array([self.x[0, 1], self.x[1, 1], 0.0])

    def sigma(self) -> float:
        """Horizontal 1-sigma of the position [m]: the larger axis's (NaN until the first fix)."""
        if self.P is None:
            return float("nan")
        return float(np.sqrt(max(self.P[0, 0, 0], self.P[1, 0, 0])))

    def position(self) -> np.ndarray:
        """Current estimate [x, y, z]; NaN until the first fix."""
        if self.x is None:
            return np.array([np.nan, np.nan, self.z])
        return np.array([self.x[0, 0], self.x[1, 0], self.z])


class SonarPriors(NamedTuple):
    """What an agent knows a priori of the bodies its sonar sees besides obstacles (:func:`reject_explained`)."""

    object_half_sizes: np.ndarray  #: (3,) half extents of the grasped object's box (Table 8) [m]
    hull_radius: float             #: bounding-sphere radius of a vehicle's hull (Table 5) [m]
    seabed: float                  #: charted seabed depth, world z [m] (inf: none)
    margin: float                  #: ``echo_reject_margin`` [m]
    half_beam: float               #: half the beam width [rad]


class OwnGeometry(NamedTuple):
    """What the agent has estimated this period that explains clutter (:func:`reject_explained`)."""

    eta_obj: np.ndarray            #: (3,) own position in the object frame (eq. 16)
    R_ov: np.ndarray               #: (3,3) vehicle to object rotation (eq. 16)
    neighbours: np.ndarray         #: (k,3) neighbour positions relative to the own one, world (-d_ij, eq. 18)
    depth: float                   #: own depth from the pressure transmitter (eq. 45) [m]


@jit
def reject_explained(returns_body, rows, R_wv, own, priors):
    """The world-frame return ``rows`` (:func:`echo_rows`) with those the agent can explain set to NaN.

    A return at range ``rho`` (the held body vector's norm) can have come from anywhere in the beam's
    footprint there, a disc of radius about ``rho sin(half_beam)`` about the reported point. It is taken
    for a known body, and dropped, when that body lies within the footprint plus ``priors.margin``:

    * the grasped object: the point in the object frame, ``eta_obj + R_ov R_wv^T row`` (eq. 16), is
      within that distance of the box of ``object_half_sizes`` (or inside it);
    * a neighbour: the point is within that distance plus ``hull_radius`` of the neighbour's
      estimated position (the own estimate of eq. 17-18, never its true position);
    * the charted seabed: the steepest ray of the beam, at the estimated attitude, reaches within
      ``margin`` of the seabed's depth below the own depth at that range (the seabed echoes first
      where that ray meets it).

    The object and the neighbours move with the vehicle (rigid grasp, kept formation), so they are
    looked for at the held return as heard, ``R_wv s``: the own motion since the ping, which
    :func:`echo_rows` removes for a fixed obstacle, would move a held echo of a body that moved along
    off that body (0.5 m for a 5 s old return at 0.1 m/s).

    Returns ``(rows, n_rejected)``; rows already NaN stay NaN and are not counted.
    """
    out = rows.copy()
    n_rej = 0
    h = priors.object_half_sizes
    for k in range(rows.shape[0]):
        q = rows[k]
        if not (np.isfinite(q[0]) and np.isfinite(q[1]) and np.isfinite(q[2])):
            continue
        b = returns_body[k]
        rho = math.sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])
        reach = rho * math.sin(priors.half_beam) + priors.margin
        explained = False
        # the grasped object's box, in the object frame (the held body vector b as heard, eq. 16)
        d2 = 0.0
        for r in range(3):
            x = own.eta_obj[r] + own.R_ov[r, 0] * b[0] + own.R_ov[r, 1] * b[1] + own.R_ov[r, 2] * b[2]
            e = max(abs(x) - h[r], 0.0)
            d2 += e * e
        if math.sqrt(d2) <= reach:
            explained = True
        # a neighbour's hull at its estimated position (world frame, the return as heard)
        heard = np.empty(3)
        for c in range(3):
            heard[c] = R_wv[c, 0] * b[0] + R_wv[c, 1] * b[1] + R_wv[c, 2] * b[2]
        for j in range(own.neighbours.shape[0]):
            if explained:
                break
            w = heard - own.neighbours[j]
            if math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) <= reach + priors.hull_radius:
                explained = True
        # the charted seabed, reached by the beam's steepest ray
        if not explained and math.isfinite(priors.seabed) and rho > 0.0:
            u2 = (R_wv[2, 0] * b[0] + R_wv[2, 1] * b[1] + R_wv[2, 2] * b[2]) / rho
            down = math.asin(max(-1.0, min(1.0, u2))) + priors.half_beam
            if down > 0.0 and own.depth + rho * math.sin(min(down, 0.5 * math.pi)) + priors.margin >= priors.seabed:
                explained = True
        if explained:
            out[k] = np.nan
            n_rej += 1
    return out, n_rej


class ObstacleTracker:
    """Association of unlabelled echosounder returns with obstacle tracks (input of eq. 22).

    The scanning head (:class:`study.world.sensors.ScanningSonar`) gives one held return per sector,
    without saying which obstacle it came from. Each control period the agent turns the held
    returns into world-frame vectors vehicle -> echo point (attitude from the IMU, own motion
    since each ping removed) and calls :meth:`update`:

    1. *gating*: a return joins the track whose current vector is nearest to it, if closer than
       ``gate`` (nearest-neighbour association; a 2 m sphere spans up to 4 m across beams);
    2. *new tracks*: returns that fit no track are grouped greedily (a return within ``gate`` of
       a new group's first return joins it) and each group opens a track in a free row;
    3. *estimate*: a track's vector is its nearest associated return (eq. 22 wants the nearest
       surface point); a track that received no return is dropped (its sectors hold no echo any
       more: the obstacle is out of range), its row freed.

    Rows keep their track from period to period (row k is the k-th track opened), so the force
    of row k acts continuously while the obstacle stays in view. At most ``n_tracks`` tracks
    are kept (a capacity of the software, ``echo_max_tracks``, not the number of obstacles, which
    the agent does not know); when more new groups appear than rows are free, the nearest groups
    take them and the rest are ignored.

    Clutter. The head also hears the grasped object, the neighbours and the seabed. Before the
    association, :meth:`update_from_echoes` drops every return the agent can explain from its own
    knowledge (:func:`reject_explained` with ``priors``); what it cannot explain is tracked like an
    obstacle.

    Parameters
    ----------
    n_tracks : int
    gate : float (m)
    priors : SonarPriors, optional
        None: no return is rejected.
    """

    def __init__(self, n_tracks: int, gate: float, priors: SonarPriors | None = None):
        self.gate = float(gate)
        self.tracks = np.full((int(n_tracks), 3), np.nan)
        self.priors = priors
        self.rejected = 0            #: returns dropped as known bodies in the last update

    def update(self, returns_world) -> np.ndarray:
        """Associate this period's returns (rows vehicle -> echo point, world frame; NaN = none).

        Returns
        -------
        (n_tracks, 3) vehicle -> nearest echo point of each track, NaN for a free row.
        """
        self.tracks = track_update(self.tracks, np.asarray(returns_world, float).reshape(-1, 3), self.gate)
        return self.tracks.copy()

    def update_from_echoes(self, returns_body, ages, R_wv, velocity, own: OwnGeometry | None = None) -> np.ndarray:
        """:meth:`update` with held returns in the body frame: each rotated to the world frame and moved
        back by the own motion since its ping (``velocity`` times its age, eq. 22), those explained by
        the known bodies dropped (with ``own``, the period's own estimates, and :attr:`priors`); returns
        the tracks."""
        rows = echo_rows(returns_body, ages, R_wv, velocity)
        self.rejected = 0
        if own is not None and self.priors is not None:
            rows, self.rejected = reject_explained(returns_body, rows, R_wv, own, self.priors)
        self.tracks = track_update(self.tracks, rows, self.gate)
        return self.tracks


@jit
def kf_predict(x, P, dt, accel_sigma, accel, use_accel):
    """Kalman prediction of :class:`PositionPropagator` over ``dt`` > 0, per horizontal axis (rows of ``x``:
    position, velocity; ``P`` (2, 2, 2)), with the acceleration input ``accel`` if ``use_accel``.

    ``F = [[1, dt], [0, 1]]``, ``B = [dt^2 / 2, dt]``, ``Q = s^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]``
    (white acceleration of standard deviation ``accel_sigma``); the products written out (those by
    0 and 1 are exact). Returns the new ``(x, P)``.
    """
    s2 = accel_sigma ** 2
    q00, q01, q11 = s2 * (dt ** 4 / 4), s2 * (dt ** 3 / 2), s2 * dt ** 2
    x2 = np.empty_like(x)
    P2 = np.empty_like(P)
    for k in range(x.shape[0]):
        x2[k, 0] = x[k, 0] + x[k, 1] * dt
        x2[k, 1] = x[k, 1]
        if use_accel:
            x2[k, 0] += 0.5 * dt * dt * accel[k]
            x2[k, 1] += dt * accel[k]
        m00 = P[k, 0, 0] + dt * P[k, 1, 0]            # F P
        m01 = P[k, 0, 1] + dt * P[k, 1, 1]
        m10, m11 = P[k, 1, 0], P[k, 1, 1]
        P2[k, 0, 0] = (m00 + m01 * dt) + q00          # (F P) F^T + Q
        P2[k, 0, 1] = m01 + q01
        P2[k, 1, 0] = (m10 + m11 * dt) + q01
        P2[k, 1, 1] = m11 + q11
    return x2, P2


@jit
def kf_fix(x, P, xy, lag, fix_sigma):
    """Kalman correction of :meth:`PositionPropagator.fix` with a fix ``xy`` taken ``lag`` ago
    (measurement model ``H = [1, -lag]`` per axis, noise ``fix_sigma``); returns the new ``(x, P)``."""
    x = x.copy()
    P = P.copy()
    H0, H1 = 1.0, -lag
    for k in range(2):
        Pk = P[k]
        HP0 = H0 * Pk[0, 0] + H1 * Pk[1, 0]          # H^T P (row)
        HP1 = H0 * Pk[0, 1] + H1 * Pk[1, 1]
        PH0 = Pk[0, 0] * H0 + Pk[0, 1] * H1          # P H (column)
        PH1 = Pk[1, 0] * H0 + Pk[1, 1] * H1
        S = (HP0 * H0 + HP1 * H1) + fix_sigma ** 2
        K0, K1 = PH0 / S, PH1 / S
        innov = xy[k] - (H0 * x[k, 0] + H1 * x[k, 1])
        x[k, 0] += K0 * innov
        x[k, 1] += K1 * innov
        P[k, 0, 0] = Pk[0, 0] - K0 * HP0
        P[k, 0, 1] = Pk[0, 1] - K0 * HP1
        P[k, 1, 0] = Pk[1, 0] - K1 * HP0
        P[k, 1, 1] = Pk[1, 1] - K1 * HP1
    return x, P


@jit
def echo_rows(returns_body, ages, R_wv, velocity):
    """Held sonar returns (body frame) in the world frame with the own motion since each ping removed
    (``R_wv s - age v``, the input of eq. 22)."""
    rel = np.empty_like(returns_body)
    for k in range(rel.shape[0]):
        b0, b1, b2 = returns_body[k, 0], returns_body[k, 1], returns_body[k, 2]
        for c in range(3):
            rel[k, c] = (R_wv[c, 0] * b0 + R_wv[c, 1] * b1 + R_wv[c, 2] * b2) - ages[k] * velocity[c]
    return rel


@jit
def track_update(tracks, returns, gate):
    """One period of :class:`ObstacleTracker`: returns the new tracks.

    ``returns`` rows with a non-finite entry are skipped. A return joins the nearest live track
    (first of equal distances) closer than ``gate``, else the first new group whose first return
    is closer than ``gate``, else opens a group; each track and group keeps its return nearest to
    the vehicle (first of equal ones); new groups fill the free rows in order, and when there are more
    groups than free rows, only the nearest groups (their nearest returns) do.
    """
    n = tracks.shape[0]
    m = returns.shape[0]
    live = np.empty(n, dtype=np.bool_)
    for k in range(n):
        live[k] = np.isfinite(tracks[k, 0]) and np.isfinite(tracks[k, 1]) and np.isfinite(tracks[k, 2])
    new = np.full((n, 3), np.nan)
    best = np.full(n, np.inf)
    first = np.empty((m, 3))                 # each new group's first return
    gbest = np.empty((m, 3))                 # and its return nearest to the vehicle
    gnorm = np.empty(m)
    n_groups = 0
    for i in range(m):
        q = returns[i]
        if not (np.isfinite(q[0]) and np.isfinite(q[1]) and np.isfinite(q[2])):
            continue
        qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2]
        j = -1
        dj = np.inf
        for k in range(n):
            if live[k]:
                v = q - tracks[k]
                d = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                if j < 0 or d < dj:
                    j, dj = k, d
        if j >= 0 and dj < gate:
            if qq < best[j]:
                best[j] = qq
                new[j] = q
            continue
        placed = False
        for g in range(n_groups):
            v = q - first[g]
            if math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) < gate:
                if qq < gnorm[g]:
                    gnorm[g] = qq
                    gbest[g] = q
                placed = True
                break
        if not placed:
            first[n_groups] = q
            gbest[n_groups] = q
            gnorm[n_groups] = qq
            n_groups += 1
    n_free = 0
    for k in range(n):
        if not (np.isfinite(new[k, 0]) and np.isfinite(new[k, 1]) and np.isfinite(new[k, 2])):
            n_free += 1
    keep = np.ones(n_groups, dtype=np.bool_)
    if n_groups > n_free:                    # surplus: the nearest groups take the free rows
        order = np.argsort(gnorm[:n_groups], kind="mergesort")
        for r in range(n_free, n_groups):
            keep[order[r]] = False
    g = 0
    for k in range(n):
        while g < n_groups and not keep[g]:
            g += 1
        if g >= n_groups:
            break
        if not (np.isfinite(new[k, 0]) and np.isfinite(new[k, 1]) and np.isfinite(new[k, 2])):
            new[k] = gbest[g]
            g += 1
    return new
