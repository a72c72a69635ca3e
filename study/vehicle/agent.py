"""One I-AUV as a decentralized agent (paper sec. 2, 3.2, 3.3).

An agent is built from :class:`AgentKnowledge` (what the vehicle knows a priori: its own grasp
point, the arm, the message protocol, its gains), its own :class:`study.vehicle.protocol.Inbox` and
:class:`study.vehicle.protocol.Outbox`. Each control period it receives one :class:`SensorReadings`
(its own sensors only) and returns an :class:`AgentOutput` (thruster commands and joint
references). It holds no reference to the multibody model, the network or any other vehicle:
the only ways in are the readings and the inbox, the only way out is the outbox and the output.
This is what makes the estimation decentralized by construction rather than by convention.

Pipeline per period (Fig. 8, 13, 14): inbox -> attitude (Mahony, eq. 39-42) and depth (eq. 43-45)
-> own position in the object frame (eq. 16) -> neighbour vectors (eq. 17-18) -> world position
(eq. 19 at each relayed fix, propagated in between) and G_d (eq. 20, with the surface position of
the last fix instant) -> end-effector and obstacle
vectors (eq. 21-22) -> potential forces (eq. 1-15) -> vehicle controller (Fig. 13) -> allocation
(tau = H S) and arm CLIK (Fig. 14).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import NamedTuple

import numpy as np

from mbs_models._jit import jit
from study.vehicle import estimation as est
from study.vehicle.attitude import MahonyFilter, compensate, compensate_magnetometer, mahony_step
from study.vehicle.controllers import (
    ArmController,
    ThrusterAllocator,
    VehicleController,
    allocate_direct,
    attitude_wrench,
    clik_step,
)
from study.vehicle.degradation import Recovery, ThrusterMonitor, fresh, reduced_allocator
from study.vehicle.protocol import Inbox, Outbox, ScheduleClock
from study.parameters.schedule import Schedule
from study.vehicle.potentials import (
    D_MIN,
    PotentialForces,
    PotentialGains,
    object_environment_force,
    object_environment_from_vehicle,
    vehicle_force_rows,
)

#: Stand-in distance vector for an obstacle the echosounder does not see: beyond any influence.
_FAR = np.array([1e9, 0.0, 0.0])
#: Values of a USBL fix as the surface vehicle sends it and a vehicle relays it: world position (3), the
#: surface clock's fix time, G_d of the fix instant (3) (network.csv usbl_message_bytes)
_FIX_VALUES = 7


@dataclass(frozen=True)
class AgentKnowledge:
    """What vehicle ``index`` knows before the mission (never anything measured on the way).

    Attributes
    ----------
    index, n_vehicles : int
    dh : mbs_models.arm.DHTable
    T_vehicle_base : (4,4) arm base in the vehicle frame (d_V^V of eq. 16).
    T_object_grasp : (4,4) own grasp frame in the object frame (d_cp^obj of eq. 16).
    rpy_setpoint : (3,) attitude set-point [rad], consistent with the rigid grasp.
    gains : study.vehicle.potentials.PotentialGains (Tables 1-3).
    control : study.parameters.control.ControlParameters.
    sensors : study.parameters.sensors.SensorParameters (filter gains, noise figures); its ``W`` and ``H_d``
        are the vehicle's calibration estimate, never the true disturbance (the world passes
        :meth:`~study.parameters.sensors.SensorParameters.with_calibration`).
    network : study.parameters.network.NetworkParameters (the protocol's schedule).
    H, max_thrust : thruster allocation matrix (6,8) and limits (8,).
    weight_feedforward : float
        Vertical world force this vehicle adds to carry its share of the object [N] (up < 0 in NED).
    rho, g : water density and gravity for the depth conversion.
    n_obstacles : int, number of rows of eq. 22 vectors: the labelled field-of-view echosounder's obstacle
        count, or, with a scanning head, the tracker's capacity (``echo_max_tracks``, never the true count).
    mode : 'decentralized' or 'ideal'.
    object_half_sizes : (3,) half extents of the object box (Table 8), known a priori, or None:
        with it the agent adds the Object-Environment layer (sec. 2.1.4, scenario option
        ``object_environment``); None leaves the layer off.
    mag_W, mag_H_d : the vehicle's magnetometer calibration *estimate* (eq. 41; truth plus a residual
        error, :func:`study.world.sensors.calibration_estimate`); None = ``sensors.W`` and ``sensors.H_d``.
    degradation : study.parameters.faults.DegradationParameters or None
        Thresholds of the graceful degradation (:mod:`study.vehicle.degradation`); None: no degradation
        (stale data is used however old, every thruster is trusted).
    thruster_tau : (8,) the thrusters' time constants [s] (the vehicle's own model of its thrusters), for
        the thruster monitor; None: no monitor.
    q_start, T_base_ee_start : the joint references the arm's servos hold at the start (the grasp
        configuration the arm was commanded to, (7,) rad) and the end-effector pose they give in the
        arm base frame (4,4): the CLIK's initial reference and its predefined pose. None = the first
        encoder reading and the pose it gives (the servos then start from the measured, already
        loaded, joints and give up the deflection that carries the object).
    sonar_priors : study.vehicle.estimation.SonarPriors or None
        What the vehicle knows a priori of the bodies its scanning head hears besides obstacles (the
        grasped object's box, the hull size of its neighbours, the chart's seabed depth): the returns
        they explain are dropped before the tracker (:func:`study.vehicle.estimation.reject_explained`).
        None: none is dropped.
    Every array field is stored as a read-only copy.
    """
    index: int
    n_vehicles: int
    dh: object
    T_vehicle_base: np.ndarray
    T_object_grasp: np.ndarray
    rpy_setpoint: np.ndarray
    gains: PotentialGains
    control: object
    sensors: object
    network: object
    H: np.ndarray
    max_thrust: np.ndarray
    weight_feedforward: float
    rho: float
    g: float
    n_obstacles: int
    mode: str = "decentralized"
    object_half_sizes: np.ndarray | None = None
    mag_W: np.ndarray | None = None
    mag_H_d: np.ndarray | None = None
    q_start: np.ndarray | None = None
    T_base_ee_start: np.ndarray | None = None
    sonar_priors: est.SonarPriors | None = None
    degradation: object = None
    thruster_tau: np.ndarray | None = None

    def __post_init__(self):
        # Every array is the agent's own read-only copy: a caller's array (the model's arm base, which the
        # world also uses for the true end-effector poses) can neither be changed through the knowledge
        # nor change it afterwards.
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                copy = np.array(value, dtype=float)
                copy.setflags(write=False)
                object.__setattr__(self, f.name, copy)
        if self.sonar_priors is not None:
            box = np.array(self.sonar_priors.object_half_sizes, dtype=float)
            box.setflags(write=False)
            object.__setattr__(self, "sonar_priors", self.sonar_priors._replace(object_half_sizes=box))


@dataclass(frozen=True)
class IdealDistances:
    """True distance vectors (world frame) handed to an agent in ``estimation='ideal'`` mode."""
    R_wv: np.ndarray
    d_swarm: np.ndarray | None
    d_neighbours: np.ndarray
    d_ee: np.ndarray
    d_obstacles: np.ndarray          #: rows obstacle surface point -> vehicle (NaN: not in range)
    position: np.ndarray | None = None   #: true world position of the vehicle
    neighbours: tuple = ()           #: vehicle indices of the rows of ``d_neighbours``


@dataclass(frozen=True)
class SensorReadings:
    """One control period of one vehicle's own sensors."""
    t: float                         #: the vehicle's own clock [s] (study.world.sensors.Clock)
    acc: np.ndarray
    gyro: np.ndarray
    mag: np.ndarray
    pressure: float                  #: pressure transmitter [Pa] (eq. 43)
    echo: np.ndarray                 #: (m,3) body vectors to obstacle surface points, NaN rows = not seen
    q: np.ndarray                    #: joint encoders
    pressure_startup: float | None = None   #: atmospheric reading taken at the surface before the dive (eq. 44)
    ideal: IdealDistances | None = None
    echo_returns: np.ndarray | None = None   #: scanning head: (sectors,3) unlabelled held returns, body frame
    echo_ages: np.ndarray | None = None      #: age of each held return [s]
    #: the thruster drivers' telemetry: each thruster's delivered thrust from its motor speed [N] (None: none)
    thrust_telemetry: np.ndarray | None = None


@dataclass(frozen=True)
class AgentOutput:
    """Commands and what the agent believed when it computed them."""
    thrust: np.ndarray               #: thruster commands S (8,) [N]
    q_ref: np.ndarray                #: joint references (7,) [rad]
    wrench: np.ndarray               #: achieved body wrench H S (6,)
    saturated: bool
    forces: PotentialForces          #: world frame [N]
    R_est: np.ndarray
    position_est: np.ndarray         #: own world position estimate (NaN until the first fix)
    eta_obj: np.ndarray              #: own position in the object frame (eq. 16)
    d_neighbours: dict = field(default_factory=dict)   #: j -> estimated d_ij^W
    d_ee: np.ndarray | None = None       #: estimated eta_v - eta_ee (eq. 21), world frame
    d_obstacles: np.ndarray | None = None   #: estimated surface point -> vehicle rows (eq. 22), NaN = not seen
    status: "DegradationStatus | None" = None   #: what the graceful degradation left in use this period
    d_swarm: np.ndarray | None = None    #: estimated eta - G_d the swarm potential used (None: it did not act)


class DegradationStatus(NamedTuple):
    """What drove this period's commands (:mod:`study.vehicle.degradation`)."""

    neighbours_used: int           #: neighbours whose position is young enough to drive the potentials
    gd_used: bool                  #: the swarm potential acted (fresh G_d and a trusted own position)
    holding: bool                  #: the own position estimate is beyond position_sigma_max: holding
    position_sigma: float          #: horizontal 1-sigma of the own position [m] (NaN before the first fix)
    failed_thrusters: int          #: thrusters declared failed and left out of the allocation


class Calibration(NamedTuple):
    """The vehicle's magnetometer calibration estimate (eq. 41)."""

    W: np.ndarray                  #: (3,3) soft-iron matrix
    H_d: np.ndarray                #: (3,) hard-iron offset [uT]


class Distances(NamedTuple):
    """The distance vectors of Table 4 one period's commands are computed from (world frame)."""

    d_swarm: np.ndarray            #: (3,) eta - G_d (zeros: not known)
    d_neighbours: np.ndarray       #: (k,3) eta_i - eta_j
    d_ee: np.ndarray               #: (3,) eta_v - eta_ee
    d_obstacles: np.ndarray        #: (m,3) surface point -> vehicle, NaN rows not seen


class PotentialSetup(NamedTuple):
    """Constants of the potential forces in :func:`period_commands`."""

    radii: np.ndarray              #: (m,) zeros: the obstacle rows already end at the surface
    gains: np.ndarray              #: PotentialGains.kernel_array()
    d_min: float                   #: lower clip of the repulsive distances [m]
    far: np.ndarray                #: (3,) stand-in for an obstacle row not seen


class VehicleSetup(NamedTuple):
    """Constants of the vehicle controller in :func:`period_commands` (Fig. 13)."""

    pid: object                    #: the attitude PID's PIDGains
    rpy_setpoint: np.ndarray       #: (3,) [rad]
    feedforward: np.ndarray        #: (3,) world force carrying the object's share of weight [N]


@jit
def attitude_and_geometry(mag_raw, calibration, gyro, acc, q_att, bias, gains, dt, q, geometry, gravity):
    """The first half of an agent's period, before its inbox: magnetometer compensation (eq. 41),
    one Mahony step, eq. 16 and 21 (:func:`study.vehicle.estimation.arm_geometry`) and the world
    acceleration of eq. 39 inverted, ``R acc + [0, 0, g]``.

    Returns ``(q_att, bias, R, T_base_ee, eta_obj, R_ov, accel_world, d_ee)`` with ``d_ee`` eq. 21 in
    the world frame (:func:`study.vehicle.estimation.vehicle_to_end_effector_world`).
    """
    mag = compensate(mag_raw, calibration.W, calibration.H_d)
    q_att, bias, R, _ = mahony_step(q_att, bias, gyro, acc, mag, True, gains, dt)
    T_be, eta, R_ov, p_ee_v = est.arm_geometry(q, geometry)
    accel = np.empty(3)
    for r in range(3):
        accel[r] = (R[r, 0] * acc[0] + R[r, 1] * acc[1] + R[r, 2] * acc[2]) + gravity[r]
    return q_att, bias, R, T_be, eta, R_ov, accel, est.vehicle_to_end_effector_world(p_ee_v, R)


@jit
def _finite_or(rows, far):
    """``rows`` with every row holding a non-finite entry replaced, entry by entry, by ``far``."""
    out = rows.copy()
    for k in range(rows.shape[0]):
        for c in range(3):
            if not np.isfinite(rows[k, c]):
                out[k, c] = far[c]
    return out


@jit
def period_commands(dist, object_environment, pot, R, gyro, integrate, vehicle, pid_state, alloc, clik, arm_state):
    """The commands of one period from the distance vectors: the potential forces
    (:func:`study.vehicle.potentials.vehicle_force_rows`, plus the Object-Environment force when not
    None), the transport wrench (:func:`study.vehicle.controllers.attitude_wrench`), the direct
    allocation (:func:`~study.vehicle.controllers.allocate_direct`) and one CLIK step
    (:func:`~study.vehicle.controllers.clik_step`; ``arm_state`` = ``(q_meas, q_ref, T_des)``).

    Returns ``(rows, wrench, pid terms (p, i, d), pid_state, S, achieved, feasible, finite, q_ref,
    error, w)``.
    """
    rows = vehicle_force_rows(dist.d_swarm, dist.d_neighbours, dist.d_ee, _finite_or(dist.d_obstacles, pot.far),
                              pot.radii, pot.gains, pot.d_min)
    total = rows[rows.shape[0] - 1]
    if object_environment is not None:
        total = total + object_environment
    wrench, _, p, i, d, pid_state = attitude_wrench(R, total + vehicle.feedforward, gyro, vehicle.rpy_setpoint,
                                                    integrate, vehicle.pid, pid_state)
    S, achieved, feasible, finite = allocate_direct(alloc, wrench)
    q_meas, q_ref, T_des = arm_state
    q_ref, _, err, w = clik_step(q_meas, q_ref, T_des, None, clik)
    return rows, wrench, p, i, d, pid_state, S, achieved, feasible, finite, q_ref, err, w


class VehicleAgent:
    """Decentralized agent of one I-AUV (see the module docstring)."""

    def __init__(self, knowledge: AgentKnowledge, inbox: Inbox, outbox: Outbox):
        k = knowledge
        self.k = k
        self._inbox = inbox
        self._outbox = outbox
        self._schedule = Schedule(k.network, k.n_vehicles, k.control.dt, drift_sigma=k.sensors.clock_drift_sigma)
        self._sync = ScheduleClock(k.network)     # the surface clock the slots are kept on (beacon-synchronised)
        self._horizon = None                      # surface clock up to which the own slots have been posted
        self._relay = None                 # a USBL fix waiting to ride in the next own position message
        self._tracker = est.ObstacleTracker(k.n_obstacles, k.sensors.echo_gate, k.sonar_priors)
        self._mag_W = np.array(k.sensors.W if k.mag_W is None else k.mag_W, dtype=float)
        self._mag_H_d = np.array(k.sensors.H_d if k.mag_H_d is None else k.mag_H_d, dtype=float)
        self._mahony = None
        self._p_atm = None
        self._others_obj: dict[int, np.ndarray] = {}
        self._others_seen: dict[int, float] = {}   # neighbour -> own time its last position arrived
        self._gd_seen = None                       # own time the last G_d arrived
        self._gd = None
        self._gd_prev = None
        self._prop = est.PositionPropagator(
            fix_sigma=max(float(np.hypot(k.sensors.gps_sigma, k.sensors.usbl_sigma_range_min)), 1e-3),
            accel_sigma=est.propagator_accel_sigma(k.sensors, k.control.dt, k.g),
            velocity_sigma=k.sensors.nav_velocity_sigma0)
        self._gd_fix = None                # (own time, G_d) at the last fix instant, see _use_fix
        self._vehicle_ctrl = VehicleController(k.control)
        self._alloc = ThrusterAllocator(k.H, k.max_thrust)
        dg = k.degradation
        self._monitor = (ThrusterMonitor(k.thruster_tau, k.control.dt, dg.thruster_residual, dg.thruster_fault_time)
                         if dg is not None and k.thruster_tau is not None else None)
        # bumpless re-entry of the potentials the degradation switched off (reach: where eq. 6 and 8 end)
        self._recovery = (Recovery(dg.recovery_ramp_time, dg.recovery_swarm_excess, k.gains.R,
                                   max(2.0 * k.gains.R, k.gains.d_c)) if dg is not None else None)
        self._arm_ctrl = ArmController(k.dh, k.control)
        self._T_des = None
        if k.q_start is not None:             # the servos start at their commanded references
            self._arm_ctrl.reset(k.q_start)
            self._T_des = np.array(k.T_base_ee_start, dtype=float)
        self._saturated = False
        self._calibration = Calibration(self._mag_W, self._mag_H_d)
        self._geometry = est.ArmGeometry(k.dh.arrays, np.array(k.T_vehicle_base, dtype=float),
                                         np.array(k.T_object_grasp, dtype=float))
        self._gravity = np.array([0.0, 0.0, k.g])
        # d_obs rows already end at the obstacle surface: zero radii
        self._potential = PotentialSetup(np.zeros(k.n_obstacles), k.gains.kernel_array(), D_MIN, _FAR)
        self._vehicle = VehicleSetup(self._vehicle_ctrl.attitude_pid.gains, np.array(k.rpy_setpoint, dtype=float),
                                     np.array([0.0, 0.0, k.weight_feedforward]))

    # -- messages ------------------------------------------------------------------
    def _surface_to_own(self, t_surface):
        """A time of the surface clock (a G_d stamp, a fix time) on the own clock, through the beacon
        correction (unchanged before the first beacon)."""
        return self._sync.local_time(t_surface) if self._sync.synchronised else float(t_surface)

    def _read_inbox(self, t, R_wv, eta_obj, R_ov, depth):
        """Messages due by the own clock ``t``. Every message of the surface vehicle renews the
        correction to its clock (a beacon, over the own ``depth`` as the known part of the range);
        the surface clock's times (G_d stamp, fix times) are turned into the own clock with it."""
        for m in self._inbox.pop_due(t):
            if m.src < 0:                          # from the surface vehicle: a synchronisation beacon
                self._sync.beacon(m, depth)
            if m.kind == "position":
                self._others_obj[m.src] = np.array(m.payload[:3])
                self._others_seen[m.src] = t
                if len(m.payload) >= 3 + _FIX_VALUES:    # a relayed USBL fix rides in this message (eq. 19)
                    self._use_relay(t, m.payload[3:3 + _FIX_VALUES], eta_obj, self._others_obj[m.src], R_wv, R_ov)
            elif m.kind == "gd":
                # G_d and its rate from the surface vehicle's GPS filter (eq. 20), stamped by its clock;
                # between the low-rate broadcasts G_d is extrapolated along the rate
                self._gd = (self._surface_to_own(m.stamp), np.array(m.payload[:3]), np.array(m.payload[3:6]))
                self._gd_seen = t
            elif m.kind == "usbl_fix":
                # own fix from the surface vehicle [x, y, z, t_fix, G_d(t_fix)]: use it, and relay it
                # in the next own position message (eq. 19)
                fix = np.array(m.payload[:_FIX_VALUES])
                self._use_fix(t, fix[:3], fix[4:7], float(fix[3]))
                self._relay = fix                  # relayed with the surface clock's fix time
            elif m.kind == "relay_fix" and m.src in self._others_obj:
                self._use_relay(t, m.payload[:_FIX_VALUES], eta_obj, self._others_obj[m.src], R_wv, R_ov)

    def _use_relay(self, t, fix, eta_obj, eta_src_obj, R_wv, R_ov):
        """Eq. 19 applied to a neighbour's relayed fix; G_d of the fix instant is the same for all."""
        own = est.world_position_from_fix(np.array(fix[:3]), eta_obj, eta_src_obj, R_wv, R_ov)
        self._use_fix(t, own, fix[4:7], float(fix[3]))

    def _use_fix(self, t, world, gd_fix, t_fix):
        """Correct the world position with one fix taken at the surface clock's ``t_fix``, and keep
        ``gd_fix``, G_d of that instant.

        Eq. 19 (the fix) and eq. 20 (G_d) both contain the surface vehicle's GPS position. A G_d
        broadcast is formed with it at another instant (up to the G_d period apart), so that GPS error
        would not cancel in ``eta_i - G_d`` (Table 4, II). The surface vehicle therefore sends with
        each fix G_d formed with its position of the fix instant; :meth:`_desired_position` starts
        from it instead of the broadcast's position (the broadcast still gives the rate and the
        freshness). The world filter blends several fixes, so only the GPS error they share cancels:
        with the 5 cm RTK GPS of sensors.csv the swarm vector's error falls, while with a 1 m GPS,
        whose fix weight spreads the blend over minutes of a drifting error, it does not."""
        t_meas = self._surface_to_own(t_fix)
        self._prop.fix(t, world[:2], t_meas=t_meas)
        self._gd_fix = (t_meas, np.array(gd_fix, float))

    def _desired_position(self, t):
        """G_d(t) from the last broadcast (eq. 20) extrapolated along its rate; None before the first."""
        if self._gd is None:
            return None
        dg = self.k.degradation
        if dg is not None and not fresh(self._gd_seen, t, dg.gd_max_age):
            return None                    # stale: no longer drives the swarm potential
        t1, g1, v1 = self._gd
        if self._gd_fix is not None:       # G_d of the last fix instant (see _use_fix), along the same rate
            t1, g1 = self._gd_fix
        return g1 + v1 * (t - t1)

    # -- one control period --------------------------------------------------------------
    def step(self, r: SensorReadings) -> AgentOutput:
        """Process one control period's readings; return the commands."""
        k = self.k
        dt = k.control.dt
        t = r.t
        if r.pressure_startup is not None:
            self._p_atm = float(r.pressure_startup)
        if self._p_atm is None:
            raise RuntimeError(f"vehicle {k.index + 1}: no start-up pressure reading (eq. 44) before the first period")
        f = self._mahony
        if f is None:                       # start-up: two-vector attitude
            mag = compensate_magnetometer(r.mag, self._mag_W, self._mag_H_d)   # calibration estimate (eq. 41)
            R0 = MahonyFilter.attitude_from_vectors(r.acc, mag, k.sensors.H_N)
            f = self._mahony = MahonyFilter.from_parameters(k.sensors, R0=R0, mag_reference="heading", g=k.g)
        # compensate_magnetometer (eq. 41), MahonyFilter.update, eq. 16 and 21 and eq. 39 inverted, compiled
        f.q, f.bias, R_wv, T_base_ee, eta_obj, R_ov, accel_world, d_ee_est = attitude_and_geometry(
            np.asarray(r.mag, float), self._calibration, np.asarray(r.gyro, float), np.asarray(r.acc, float), f.q,
            f.bias, f.gains, dt, np.asarray(r.q, float), self._geometry, self._gravity)
        if self._T_des is None:             # the predefined end-effector pose: the grasp seen at t = 0
            self._T_des = T_base_ee.copy()

        depth = (r.pressure - self._p_atm) / (k.rho * k.g)                 # eq. 44-45
        self._read_inbox(t, R_wv, eta_obj, R_ov, depth)
        if self._sync.synchronised:          # silent until the first beacon; then the own slots of the coming period
            sync = self._sync
            end = sync.schedule_time(t) + dt
            start = sync.schedule_time(t) if self._horizon is None else self._horizon
            for slot in self._schedule.times_due("position", k.index, start, end):
                if self._relay is not None:      # the relayed fix rides in the own position message
                    self._outbox.post("position", np.concatenate([eta_obj, self._relay]), at=sync.local_time(slot))
                    self._relay = None
                else:
                    self._outbox.post("position", eta_obj, at=sync.local_time(slot))
            self._horizon = end

        self._prop.depth(depth)
        dg = k.degradation
        others = self._others_obj                                    # eq. 17-18, every neighbour at once
        if dg is not None:                                           # only those heard from recently
            others = {j: v for j, v in others.items() if fresh(self._others_seen.get(j), t, dg.neighbour_max_age)}
        nb_rows = (est.neighbour_vectors_world(eta_obj, np.array(list(others.values())), R_wv, R_ov) if others
                   else np.zeros((0, 3)))
        d_nb = dict(zip(others, nb_rows))

        # world position: horizontal propagator + depth from pressure (eq. 45)
        self._prop.predict(t, accel_world[:2])
        position = self._prop.position()
        sigma = self._prop.sigma()          # the own position's horizontal 1-sigma, fixed until the next period
        ideal = r.ideal if k.mode == "ideal" else None
        if ideal is not None:
            R_use, d_neighbours, d_ee, d_obs = ideal.R_wv, ideal.d_neighbours, ideal.d_ee, ideal.d_obstacles
            d_swarm = ideal.d_swarm
        else:
            R_use = R_wv
            gd = self._desired_position(t)
            d_swarm = None if (gd is None or not all(map(math.isfinite, position.tolist()))) else position - gd
            if d_swarm is not None and dg is not None and sigma > dg.position_sigma_max:
                d_swarm = None             # own estimate diverged: hold position (no pursuit of G_d)
            d_neighbours = nb_rows
            d_ee = d_ee_est
            if not k.n_obstacles:
                d_obs = np.zeros((0, 3))
            elif r.echo_returns is not None:
                # unlabelled held returns -> world frame, own motion since each ping removed (velocity of the
                # propagator times the return's age), those of the known bodies dropped (own object box,
                # neighbours at the estimated vectors, charted seabed), the rest associated with the tracks
                own = est.OwnGeometry(eta_obj, R_ov, -nb_rows, float(depth))
                d_obs = -self._tracker.update_from_echoes(np.asarray(r.echo_returns, float),
                                                          np.asarray(r.echo_ages, float), R_wv,
                                                          self._prop.velocity(), own)   # eq. 22: surface point -> vehicle
            else:
                d_obs = est.obstacle_vectors_world(r.echo, R_wv).reshape(-1, 3)
        d_obs = np.asarray(d_obs, float)
        # Object-Environment layer: box known a priori, own pose in the object frame (eq. 16), own echoes
        obj_env = None
        if k.object_half_sizes is not None:
            env = object_environment_from_vehicle(k.object_half_sizes, eta_obj, R_ov, R_use, d_obs)
            obj_env = object_environment_force(env, k.gains.d_oe, k.gains.k_oe, d_min=D_MIN).sum(axis=0)

        # recovery hook (study.vehicle.degradation): the potentials act on the governed vectors, the outputs
        # keep the estimated ones (their estimation error is judged against the truth)
        d_swarm_pot, d_nb_pot = d_swarm, d_neighbours
        if ideal is None and self._recovery is not None:
            d_swarm_pot = self._recovery.swarm(t, d_swarm)
            d_nb_pot = self._recovery.neighbours(t, others, d_neighbours)
        dist = Distances(np.zeros(3) if d_swarm_pot is None else np.asarray(d_swarm_pot, float),
                         np.asarray(d_nb_pot, float).reshape(-1, 3), np.asarray(d_ee, float), d_obs)
        pid, alloc, arm = self._vehicle_ctrl.attitude_pid, self._alloc, self._arm_ctrl
        q_meas = np.asarray(r.q, float)
        q_ref = q_meas.copy() if arm.q_ref is None else arm.q_ref
        (rows, wrench, p_term, i_term, d_term, pid_state, S, achieved, feasible, finite, q_ref, err,
         w) = period_commands(dist, obj_env, self._potential, np.ascontiguousarray(R_use, dtype=float),
                              np.asarray(r.gyro, float), not self._saturated, self._vehicle, pid.state, alloc.arrays,
                              arm.gains, (q_meas, q_ref, self._T_des))
        # each component keeps its results
        self._vehicle_ctrl.keep_transport(p_term, i_term, d_term, pid_state)
        S, achieved = alloc.resolve(wrench, S, achieved, feasible, finite)     # saturated: its own programme
        self._saturated = bool(alloc.saturated)
        if self._monitor is not None and r.thrust_telemetry is not None:
            if self._monitor.update(t, r.thrust_telemetry, S):
                try:                       # from the next period on: the thrusters that respond
                    self._alloc = reduced_allocator(k.H, k.max_thrust, self._monitor.failed)
                except ValueError:         # the rest cannot produce every wrench: keep the full allocation
                    pass
        arm.keep(q_ref, err, w)
        forces = PotentialForces.from_rows(rows, obj_env)
        if ideal is not None:
            # report what the controller used, the true vectors, not the estimator that ran beside it
            # unused: the estimation errors of an ideal run are then zero, as ideal estimation means
            d_nb = dict(zip(ideal.neighbours, d_neighbours))
            R_wv = R_use
            if ideal.position is not None:
                position = np.asarray(ideal.position, float)
        return AgentOutput(thrust=S, q_ref=q_ref.copy(), wrench=achieved, saturated=self._saturated, forces=forces,
                           R_est=R_wv, position_est=position, eta_obj=eta_obj, d_neighbours=d_nb,
                           d_ee=np.asarray(d_ee, float), d_obstacles=d_obs,
                           d_swarm=None if d_swarm is None else np.asarray(d_swarm, float),
                           status=DegradationStatus(
                               neighbours_used=len(d_nb), gd_used=bool(ideal is not None or d_swarm is not None),
                               holding=bool(dg is not None and sigma > dg.position_sigma_max),
                               position_sigma=sigma,
                               failed_thrusters=0 if self._monitor is None else self._monitor.n_failed))
