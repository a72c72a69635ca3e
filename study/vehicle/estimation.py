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

import numpy as np

from mbs_models import arm as arm_kin
from study.vehicle import kernels


def vehicle_in_object_frame(q, dh, T_vehicle_base, T_object_grasp, T_base_ee=None) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 16: the vehicle's position in the object frame and the rotation R_ov.

    Parameters
    ----------
    q : (7,) measured joint vector [rad].
    dh : mbs_models.arm.DHTable.
    T_vehicle_base : (4,4) arm base in the vehicle frame (d_V^V and its rotation).
    T_object_grasp : (4,4) end-effector (grasp) frame in the object frame (d_cp^obj, known).
    T_base_ee : (4,4), optional; ``forward_kinematics(q, dh)`` if the caller already has it.

    Returns
    -------
    eta_ov : (3,) vehicle frame origin in the object frame [m].
    R_ov : (3,3) vehicle to object rotation.
    """
    if T_base_ee is None:
        T_base_ee = arm_kin.forward_kinematics(np.asarray(q, float), dh)
    T_ve = T_vehicle_base @ T_base_ee
    R_ov = T_object_grasp[:3, :3] @ T_ve[:3, :3].T
    eta_ov = T_object_grasp[:3, 3] - R_ov @ T_ve[:3, 3]
    return eta_ov, R_ov


def end_effector_in_vehicle_frame(q, dh, T_vehicle_base, T_base_ee=None) -> np.ndarray:
    """Eq. 21 inner term: end-effector position in the vehicle frame, d_V^V + R_vb d_DK [m].

    ``T_base_ee``: ``forward_kinematics(q, dh)`` if the caller already has it."""
    if T_base_ee is None:
        T_base_ee = arm_kin.forward_kinematics(np.asarray(q, float), dh)
    T_ve = T_vehicle_base @ T_base_ee
    return T_ve[:3, 3].copy()


def neighbour_vectors_world(eta_own_obj, eta_others_obj, R_wv, R_ov) -> np.ndarray:
    """Eq. 17-18: d_ij^W = R_wv R_ov^T (eta_i^obj - eta_j^obj) for every neighbour j (rows)."""
    d_obj = np.asarray(eta_own_obj, float)[None, :] - np.atleast_2d(np.asarray(eta_others_obj, float))
    return d_obj @ (R_wv @ R_ov.T).T


def world_position_from_fix(eta_fix_world, eta_own_obj, eta_fix_obj, R_wv, R_ov) -> np.ndarray:
    """Eq. 19: own world position from a vehicle k's world fix and the object-frame geometry.

    ``eta_own = eta_k + d_ok^W`` with ``d_ok^W = R_wv R_ov^T (eta_own^obj - eta_k^obj)``.
    """
    d = neighbour_vectors_world(eta_own_obj, np.asarray(eta_fix_obj, float)[None, :], R_wv, R_ov)[0]
    return np.asarray(eta_fix_world, float) + d


def vehicle_to_end_effector_world(p_ee_v, R_wv) -> np.ndarray:
    """Eq. 21 with the Table 4 (III) direction: d_ee,v^W = eta_v - eta_ee = -R_wv p_ee_v."""
    return -(R_wv @ np.asarray(p_ee_v, float))


def obstacle_vectors_world(surface_vectors_body, R_wv) -> np.ndarray:
    """Eq. 22 with the Table 4 (IV) direction: rows ``-R_wv s^V`` (surface point to vehicle).

    NaN rows (obstacle not detected) stay NaN.
    """
    s = np.atleast_2d(np.asarray(surface_vectors_body, float))
    return -(s @ R_wv.T)


_NO_ACCEL = np.zeros(2)


@dataclass
class PositionPropagator:
    """Own world position between external fixes (the propagation eq. 19 leaves open).

    Choice: depth ``z`` comes from the pressure transmitter at every control period (eq. 45,
    absolute and accurate); the horizontal position is a Kalman filter per axis (position and
    velocity) driven by the IMU: the accelerometer's specific force rotated to the world frame by
    the filter attitude plus gravity (eq. 39 inverted) is the input of the prediction, and every
    position fix of eq. 19 (each Delta T) corrects it. Accelerometer noise and bias and the
    gravity leaking through the attitude error (about 1e-3 rad -> 0.01 m/s^2) form the process
    noise ``accel_sigma``. A constant-velocity model without the accelerometer was tried first:
    with fixes of about 1 m noise every 5 s its velocity estimate was poor, and the swarm force
    (quadratic in the distance to G_d) then jumped by hundreds of newtons between fixes.

    Parameters
    ----------
    fix_sigma : float
        Standard deviation of one horizontal fix [m].
    accel_sigma : float
        Process noise: standard deviation of the unmodelled horizontal acceleration [m/s^2].
    """

    fix_sigma: float
    accel_sigma: float
    x: np.ndarray | None = None          #: (2,2) rows: axis x, y; columns: position, velocity
    P: np.ndarray | None = None          #: (2,2,2) covariance per axis
    z: float = float("nan")
    t: float | None = None

    def predict(self, t: float, accel_xy=None) -> None:
        """Propagate to time ``t`` with the world horizontal acceleration ``accel_xy`` (held since the last call)."""
        dt = self._interval(t)
        if dt > 0:
            use = accel_xy is not None
            self._take(t, *kernels.kf_predict(self.x, self.P, dt, float(self.accel_sigma),
                                              np.asarray(accel_xy, float) if use else _NO_ACCEL, use))

    def _interval(self, t: float) -> float:
        """Time to predict over, up to ``t``; 0 (nothing to do) before the first fix, where the clock is
        started, and for a ``t`` not after the last."""
        if self.x is None or self.t is None:
            self.t = t
            return 0.0
        return float(t - self.t)

    def _take(self, t: float, x: np.ndarray, P: np.ndarray) -> None:
        """Keep a prediction to ``t`` (from :func:`study.vehicle.kernels.kf_predict`)."""
        self.x, self.P, self.t = x, P, t

    def _predict_python(self, t: float, accel_xy=None) -> None:
        """:meth:`predict` in numpy: the reference of its compiled kernel (tests/test_kernels.py)."""
        if self.x is None or self.t is None:
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Qn = self.accel_sigma ** 2 * np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]])
        self.x = self.x @ F.T
        if accel_xy is not None:
            a = np.asarray(accel_xy, float)
            self.x[:, 0] += 0.5 * dt * dt * a
            self.x[:, 1] += dt * a
        self.P = F @ self.P @ F.T + Qn
        self.t = t

    def fix(self, t: float, xy, t_meas: float | None = None) -> None:
        """Correct with a horizontal position fix taken at ``t_meas`` (default ``t``), received at ``t``.

        An acoustic fix arrives late (travel, processing, relay: about 0.4-0.8 s). It is applied
        to the current state through the measurement model ``p(t_meas) = p(t) - v(t) (t - t_meas)``,
        so a moving vehicle does not take an old position for its present one.
        """
        xy, lag = self._start(t, xy, t_meas)
        if lag is None:
            return
        self.predict(t)
        self.x, self.P = kernels.kf_fix(self.x, self.P, xy, lag, float(self.fix_sigma))

    def _start(self, t, xy, t_meas):
        """The fix as floats and its age; the first fix initialises the filter (age None: nothing more to do)."""
        xy = np.asarray(xy, float)
        lag = 0.0 if t_meas is None else max(float(t - t_meas), 0.0)
        if self.x is None:
            self.x = np.column_stack([xy, np.zeros(2)])
            self.P = np.array([np.diag([self.fix_sigma ** 2, 1.0])] * 2)
            self.t = t
            return xy, None
        return xy, lag

    def _fix_python(self, t: float, xy, t_meas: float | None = None) -> None:
        """:meth:`fix` in numpy: the reference of its compiled kernel (tests/test_kernels.py)."""
        xy, lag = self._start(t, xy, t_meas)
        if lag is None:
            return
        self._predict_python(t)
        Hm = np.array([1.0, -lag])
        for k in range(2):
            S = Hm @ self.P[k] @ Hm + self.fix_sigma ** 2
            K = self.P[k] @ Hm / S
            self.x[k] = self.x[k] + K * (xy[k] - Hm @ self.x[k])
            self.P[k] = self.P[k] - np.outer(K, Hm @ self.P[k])

    def depth(self, z: float) -> None:
        self.z = float(z)

    def velocity(self) -> np.ndarray:
        """Current velocity estimate [vx, vy, 0] (zeros until the first fix)."""
        if self.x is None:
            return np.zeros(3)
        return np.array([self.x[0, 1], self.x[1, 1], 0.0])

    def position(self) -> np.ndarray:
        """Current estimate [x, y, z]; NaN until the first fix."""
        if self.x is None:
            return np.array([np.nan, np.nan, self.z])
        return np.array([self.x[0, 0], self.x[1, 0], self.z])


def _dist(a, b) -> float:
    """Distance of two 3-vectors of floats."""
    x, y, z = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return math.sqrt(x * x + y * y + z * z)


def _nearest(points):
    """The point (3 floats) nearest to the origin, the first of equal ones."""
    return min(points, key=lambda p: p[0] * p[0] + p[1] * p[1] + p[2] * p[2])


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
    are kept; surplus returns are ignored.

    Parameters
    ----------
    n_tracks : int
    gate : float (m)
    """

    def __init__(self, n_tracks: int, gate: float):
        self.gate = float(gate)
        self.tracks = np.full((int(n_tracks), 3), np.nan)

    def update(self, returns_world) -> np.ndarray:
        """Associate this period's returns (rows vehicle -> echo point, world frame; NaN = none).

        Returns
        -------
        (n_tracks, 3) vehicle -> nearest echo point of each track, NaN for a free row.
        """
        self.tracks = kernels.track_update(self.tracks, np.asarray(returns_world, float).reshape(-1, 3), self.gate)
        return self.tracks.copy()

    def _update_python(self, returns_world) -> np.ndarray:
        """:meth:`update` in plain Python: the reference of the compiled kernel (tests/test_kernels.py)."""
        pts = np.asarray(returns_world, float).reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(axis=1)].tolist()
        n = len(self.tracks)
        gate = self.gate
        tracks = self.tracks.tolist()
        live = [k for k in range(n) if all(math.isfinite(x) for x in tracks[k])]
        groups: list[list[list[float]]] = [[] for _ in range(n)]
        fresh: list[list[list[float]]] = []
        for q in pts:               # plain floats: a few dozen returns and tracks per period
            if live:
                d = [_dist(q, tracks[k]) for k in live]
                j = min(range(len(d)), key=d.__getitem__)      # first of equal minima, as argmin
                if d[j] < gate:
                    groups[live[j]].append(q)
                    continue
            for g in fresh:
                if _dist(q, g[0]) < gate:
                    g.append(q)
                    break
            else:
                fresh.append([q])
        new = np.full_like(self.tracks, np.nan)
        for k in range(n):
            if groups[k]:
                new[k] = _nearest(groups[k])
        free = [k for k in range(n) if not np.all(np.isfinite(new[k]))]
        for g, k in zip(fresh, free):
            new[k] = _nearest(g)
        self.tracks = new
        return new.copy()
