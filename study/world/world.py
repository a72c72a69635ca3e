"""The simulated world around the agents: truth, sensors, acoustic network, surface vehicle, actuators.

The world is the only place that reads the multibody's true state. Once per control period
(Delta t, zero-order hold) it samples each vehicle's own sensors from the truth, hands the
readings to that vehicle's agent, carries the agents' and the surface vehicle's messages through
the acoustic network, and applies the agents' commands: thruster commands through first-order
thruster dynamics (advanced at every solver step, applied as the step's mean thrust) and joint
references to the arm servos.

Surface vehicle and eq. 20. The paper defines ``G_d^W(t) = eta_ROSV^W + G_d-ROSV^W(t)`` with
``eta_ROSV`` "acquired by the GPS": G_d is built from the surface vehicle's measured position,
not from a plan it would send. Sending the planned trajectory instead would bypass eq. 20 (the
swarm would follow the plan even where the surface vehicle is not), so the surface vehicle here
*filters its own GPS* (a constant-velocity Kalman filter per horizontal axis, one GPS reading per
control period, process noise ``gps_filter_accel_sigma``) and uses the filtered position in
eq. 20 and in every USBL fix. The G_d message carries the filtered rate as well, so the agents
extrapolate G_d along it between broadcasts instead of differencing two noisy broadcasts.

USBL cycle. In the frames that hold a USBL due time the surface vehicle pings the USBL vehicle's
modem in the ping slot; the modem replies the schedule's fixed ``turnaround`` after it has received
the ping (on its own clock, so the reply needs no synchronisation); if the reply reaches the surface
vehicle, the USBL measures the reply (eq. 38, relative position at the reply time) and the fix
(filtered GPS + USBL, time stamped by the surface clock) goes out in the next surface slot.

Clocks. Every node has a :class:`study.world.sensors.Clock` and lives in its own clock domain: an
agent's readings carry its own clock, its inbox is keyed and read by it, and it keeps its slots on
it (corrected by the surface beacons, :class:`study.vehicle.protocol.ScheduleClock`); the surface
vehicle keeps the schedule, filters its GPS and reads its inbox on its own clock, the reference of the
schedule; the USBL vehicle's modem times its reply on that vehicle's clock. Each control period the
surface vehicle looks one period ahead on its clock and has its modem send each slot's message at the
true time its clock reads the slot (zero offsets and drifts by default).
"""
from __future__ import annotations


import numpy as np
import exudyn as exu

from mbs_models import build_system
from mbs_models.arm import forward_kinematics
from mbs_models.system import grasp_frames, rotation_to_rpy
from study.vehicle.agent import AgentKnowledge, IdealDistances, SensorReadings, VehicleAgent
from study.world import kernels
from study.world.faults import FaultInjector, check_faults
from study.world.thrusters import ThrusterDynamics
from study.world.timing import NO_TIMER
from study.vehicle import estimation as est
from study.parameters.network import SURFACE
from study.world.channel import AcousticNetwork, check_geometry, scenario_max_distance
from study.parameters.schedule import Schedule
from study.vehicle.potentials import PotentialGains
from study.world.sensors import (
    Clock,
    Echosounder,
    Gps,
    Imu,
    JointEncoders,
    PressureSensor,
    ScanningSonar,
    Usbl,
    calibration_estimate,
    declination_model,
    frame_echo_spheres,
    hull_echo_spheres,
    object_disturbance,
)

#: Kinds of the sources of the scanning head's held returns (the world's own record, never the agent's).
ECHO_SOURCES = ("obstacle", "object", "neighbour", "seabed")

OVT = exu.OutputVariableType


def _true_time(clock: Clock, local: float) -> float:
    """The true time (s) at which ``clock`` reads ``local`` (the inverse of ``Clock.local``)."""
    return (float(local) - clock.offset) / (1.0 + clock.drift)


class World:
    """Truth, sensors, network and actuators of one scenario run.

    Parameters
    ----------
    parameters : study.parameters.Parameters
    scenario : study.world.scenario.Scenario
    n_vehicles : int
    """

    def __init__(self, parameters, scenario, n_vehicles: int = 4):
        p = parameters
        self.p = p
        #: ``timer(part)`` -> context manager around each agent's step (part ``"vehicles"``,
        #: :mod:`study.world.timing`); the runner sets it when it is given a timer, the default times nothing
        self.timer = NO_TIMER
        self.scenario = scenario
        self.n = n_vehicles
        self.sensor_params = p.sensors if scenario.noise else p.sensors.noiseless()
        self.model = build_system(p, n_vehicles=n_vehicles, object_position=scenario.object_position,
                                  object_yaw=scenario.object_yaw)
        self.dt = p.control.dt
        rng = np.random.default_rng(scenario.seed)
        streams = rng.spawn(5 * n_vehicles + 3)
        sp = self.sensor_params
        g, rho = p.environment.g, p.environment.rho_w
        self.pressure = [PressureSensor(sp, streams[5 * i + 1]) for i in range(n_vehicles)]
        self.echo = [Echosounder(sp, streams[5 * i + 2]) for i in range(n_vehicles)]
        self.encoders = [JointEncoders(sp, streams[5 * i + 3]) for i in range(n_vehicles)]
        self.gps = Gps(sp, streams[5 * n_vehicles])
        self.usbl = Usbl(sp, streams[5 * n_vehicles + 1])
        extra = rng.spawn(3 * n_vehicles + 2)            # later streams: the first ones stay as they were
        self.clocks = {i: Clock(sp, extra[i]) for i in range(n_vehicles)}
        self.clocks[SURFACE] = Clock(sp, extra[n_vehicles])
        calibrations = [calibration_estimate(sp, extra[n_vehicles + 1 + i]) for i in range(n_vehicles)]
        # the grasped frame's field, which no calibration made before the grasp removes (drawn after it)
        self.object_fields = [object_disturbance(sp, extra[n_vehicles + 1 + i]) for i in range(n_vehicles)]
        self.imu = [Imu(sp.with_calibration(sp.W, sp.H_d + self.object_fields[i]), streams[5 * i], self.dt, g)
                    for i in range(n_vehicles)]
        H_N_model = declination_model(sp)                  # the vehicles' Earth-field model
        self.scanning = sp.echo_scan_period > 0
        self._no_echo = np.full((len(scenario.obstacles), 3), np.nan)
        self._no_echo.setflags(write=False)
        seabed = np.inf if scenario.seabed_depth is None else float(scenario.seabed_depth)
        if self.scanning:
            self.echo = [ScanningSonar(sp, extra[2 * n_vehicles + 1 + i], seabed=seabed) for i in range(n_vehicles)]
        check_faults(scenario, p.thrusters.H.shape[1])
        #: the scenario's injected faults (study.world.faults); empty: the nominal world
        self.faults = FaultInjector(scenario.faults, n_vehicles, p.faults.gyro_bias_step)
        self.network = AcousticNetwork(n_vehicles, p.network, streams[5 * n_vehicles + 2],
                                       clock=lambda node, t: self.clocks[node].local(t),
                                       true_time=lambda node, local: _true_time(self.clocks[node], local),
                                       faults=self.faults if self.faults else None)
        self.schedule = Schedule(p.network, n_vehicles, self.dt,         # one slot per vehicle of the model
                                 drift_sigma=sp.clock_drift_sigma)
        self._surface_horizon = None     # surface clock up to which the schedule's events have been handled
        self.gps_filter = est.PositionPropagator(fix_sigma=max(sp.gps_sigma, 1e-6),
                                                 accel_sigma=sp.gps_filter_accel_sigma,
                                                 velocity_sigma=sp.nav_velocity_sigma0)
        self._usbl_pending = {}          # reply msg_id -> (fix, time stamp) measured when the reply was sent
        self._fix_ready = None           # a USBL fix waiting for the next surface slot
        self._gd_next = p.network.gd_offset
        self.obstacle_centres = np.array([o.centre for o in scenario.obstacles]).reshape(-1, 3)
        self.obstacle_radii = np.array([o.radius for o in scenario.obstacles])
        self._clutter_bodies(p)
        self.thrusters = [ThrusterDynamics(p.thrusters.time_constant, self.dt) for _ in range(n_vehicles)]
        self.commands = [np.zeros(p.thrusters.H.shape[1]) for _ in range(n_vehicles)]
        self._H = p.thrusters.H              # a computed property: read once, not at every solver step

        w_obj = p.object_mass.weight_in_water(rho, g)
        frames = grasp_frames(p, n_vehicles)
        gains = PotentialGains.from_parameters(p)
        # with a scanning head the agents track what they hear: a tracker of a stated capacity (they do not
        # know how many obstacles there are), and what they know a priori of the bodies that are no obstacle
        n_rows = sp.echo_max_tracks if self.scanning else len(self.obstacle_radii)
        self.n_tracks = n_rows             #: rows of each agent's eq. 22 vectors (the recorder's track columns)
        priors = (est.SonarPriors(0.5 * p.object.dimensions, float(p.vehicle.bounding_radius), seabed,
                                  float(sp.echo_reject_margin), 0.5 * float(sp.echo_beam_width_rad))
                  if self.scanning else None)
        self.agents = []
        for i in range(n_vehicles):
            sol = self.model.initial[i]
            knowledge = AgentKnowledge(
                index=i, n_vehicles=n_vehicles, dh=self.model.dh, T_vehicle_base=self.model.base_in_vehicle,
                T_object_grasp=frames[i], rpy_setpoint=rotation_to_rpy(sol.T_world_vehicle[:3, :3]),
                gains=gains, control=p.control, sensors=sp.with_calibration(*calibrations[i], H_N=H_N_model),   # never the true W, H_d
                network=p.network, H=p.thrusters.H,
                max_thrust=p.thrusters.max_thrust,
                weight_feedforward=-p.control.weight_compensation * w_obj / n_vehicles,
                rho=rho, g=g, n_obstacles=n_rows, mode=scenario.estimation, sonar_priors=priors,
                object_half_sizes=0.5 * p.object.dimensions if scenario.object_environment else None,
                mag_W=calibrations[i][0], mag_H_d=calibrations[i][1],
                q_start=sol.q, T_base_ee_start=forward_kinematics(sol.q, self.model.dh),
                degradation=p.degradation, thruster_tau=p.thrusters.time_constant)
            self.agents.append(VehicleAgent(knowledge, self.network.inbox(i), self.network.outbox(i)))
        self.t_prev = None
        self._pressure_constants = None
        self.outputs = [None] * n_vehicles
        self.truth = None
        # every geometry the scenario allows must lie within the range the slots are guarded for
        centre = np.asarray(scenario.object_position, float)
        offsets = np.array([self.model.initial[i].T_world_vehicle[:3, 3] - centre for i in range(n_vehicles)])
        self.max_distance = scenario_max_distance(p.network, offsets, scenario.surface_offset)
        check_geometry(p.network, self.max_distance, where=f"scenario '{scenario.name}'")

    def settle(self) -> dict:
        """Start from static equilibrium: the swarm carries the object's weight before t = 0.

        Holds each vehicle's share of the weight feed-forward (the agents' own, ``weight_compensation``
        of the object's weight in water, a world vertical force at the vehicle origin) and the servos
        at their initial references for ``settle_time`` (``params/simulation.csv``), then starts the
        model from the settled configuration at rest (:meth:`mbs_models.system.Model.settle`). The
        first control period then finds the weld and servo loads in place instead of taking them up as
        a step, which excites the overdamped servo modes the integrator maps to sign-alternating
        ringing. Returns the residual motion the start discarded.
        """
        p = self.p
        f = -p.control.weight_compensation * p.object_mass.weight_in_water(p.environment.rho_w, p.environment.g)
        force = np.tile([0.0, 0.0, f / self.n], (self.n, 1))
        return self.model.settle(p.simulation.settle_time, force)

    def _clutter_bodies(self, p) -> None:
        """The sphere stand-ins of the bodies that echo in the scanning head besides the obstacles: the
        carried object (the open frame's members, or the closed box) in its frame and a hull in the vehicle
        frame (:func:`study.world.sensors.frame_echo_spheres`, :func:`~study.world.sensors.hull_echo_spheres`)."""
        l, b, h = (float(x) for x in p.object.dimensions)
        if p.object_mass.construction == 2:          # open frame: its tubes, finer than half the range noise
            self._object_spheres = frame_echo_spheres(l, b, h, p.object_mass.frame_member_diameter,
                                                      0.5 * self.sensor_params.echo_sigma)
        else:                                         # closed box
            self._object_spheres = hull_echo_spheres(l, b, h)
        self._hull_spheres = hull_echo_spheres(*(float(x) for x in p.vehicle.dimensions))
        self.seabed = np.inf if self.scenario.seabed_depth is None else float(self.scenario.seabed_depth)
        m, k_obj, k_hull = len(self.obstacle_radii), len(self._object_spheres[1]), len(self._hull_spheres[1])
        self._echo_cache = None
        self._echo_rows_kept = None
        # kind (index into ECHO_SOURCES) of each source of a held return, shifted by 2: the seabed (-2), no
        # echo (-1, never held; 4, counted nowhere), then each sphere index of :meth:`echo_bodies` (the
        # neighbours follow the object)
        self._source_kind = np.concatenate([[3, 4], np.zeros(m, int), np.ones(k_obj, int),
                                            np.full(k_hull * (self.n - 1), 2, int)])

    def echo_bodies(self, i: int, truth: dict) -> tuple[np.ndarray, np.ndarray]:
        """Every sphere that echoes in vehicle ``i``'s scanning head, world frame: the obstacles, the carried
        object at its true pose and the other vehicles' hulls at theirs (``(centres, radii)``).

        The spheres of every body are placed once per truth sample (the sensors and the recorded row
        both ask for them); vehicle ``i`` takes them all but its own hull."""
        cache = self._echo_cache
        if cache is None or cache[0] is not truth or cache[1] is not self.obstacle_centres:
            oc, _ = self._object_spheres
            hc, _ = self._hull_spheres
            To = truth["object"]
            parts = [self.obstacle_centres, oc @ To[:3, :3].T + To[:3, 3]]
            for j in range(self.n):
                Tj = truth["poses"][j]
                parts.append(hc @ Tj[:3, :3].T + Tj[:3, 3])
            cache = self._echo_cache = (truth, self.obstacle_centres, np.vstack(parts), self._echo_rows(), {})
        _truth, _obstacles, centres, rows, per_vehicle = cache
        if i not in per_vehicle:
            keep, radii = rows[i]
            per_vehicle[i] = (centres[keep], radii)
        return per_vehicle[i]

    def _echo_rows(self) -> list:
        """Per vehicle, the rows of every sphere of :meth:`echo_bodies` its head hears (all but its own hull's)
        and their radii; they change only with the obstacles, so they are kept until those are replaced."""
        kept = self._echo_rows_kept
        if kept is not None and kept[0] is self.obstacle_centres and kept[1] is self.obstacle_radii:
            return kept[2]
        hrad = self._hull_spheres[1]
        radii = np.concatenate([self.obstacle_radii, self._object_spheres[1]] + [hrad] * self.n)
        rows = []
        for i in range(self.n):
            own = len(radii) - len(hrad) * (self.n - i)          # vehicle i's hull rows: [own, own + k_hull)
            keep = np.r_[0:own, own + len(hrad):len(radii)]
            rows.append((keep, radii[keep]))
        self._echo_rows_kept = (self.obstacle_centres, self.obstacle_radii, rows)
        return rows

    def echo_source_counts(self, i: int) -> np.ndarray:
        """How many of vehicle ``i``'s held returns came from each kind of :data:`ECHO_SOURCES` (world side)."""
        if not self.scanning:
            return np.zeros(len(ECHO_SOURCES))
        return kernels.echo_source_counts(self.echo[i].sources, self.echo[i].stamps, self._source_kind,
                                          len(ECHO_SOURCES))

    # -- truth ------------------------------------------------------------------------
    def surface_vehicle_position(self, t: float) -> np.ndarray:
        """True ROSV position: it keeps station relative to G_d(t) (eq. 20)."""
        return self.scenario.trajectory(t) + self.scenario.surface_offset

    def read_truth(self) -> dict:
        """True state of every vehicle and of the object at the current solver state."""
        m = self.model
        s = m.kinematic_state()          # one read of the coordinates (Model.kinematic_state)
        q = s["theta"] - m.dh.theta_offset
        return {"poses": list(s["vehicle_T"]), "positions": s["vehicle_T"][:, :3, 3],
                "acc": list(s["vehicle_acc"]), "vel": list(s["vehicle_vel"]),
                "omega": list(s["vehicle_omega"]), "q": list(q), "ee": list(s["ee_T"]), "object": s["object_T"]}

    def ideal_distances(self, truth, i, t) -> IdealDistances:
        """True distance vectors of Table 4 for vehicle i (the ``estimation='ideal'`` input)."""
        p_i = truth["poses"][i][:3, 3]
        idx = tuple(j for j in range(self.n) if j != i)
        others = np.array([truth["poses"][j][:3, 3] for j in idx]).reshape(-1, 3)
        d_obs = self.ideal_obstacle_vectors(p_i)
        return IdealDistances(R_wv=truth["poses"][i][:3, :3], d_swarm=p_i - self.scenario.trajectory(t),
                              d_neighbours=p_i[None, :] - others, d_ee=p_i - truth["ee"][i][:3, 3],
                              d_obstacles=d_obs, position=p_i.copy(), neighbours=idx)

    def ideal_obstacle_vectors(self, p_i) -> np.ndarray:
        """True vectors obstacle surface point -> vehicle at position ``p_i`` (rows; NaN beyond the
        echosounder's range), the ``d_obstacles`` of :meth:`ideal_distances`."""
        return kernels.obstacle_vectors(np.asarray(p_i, float), self.obstacle_centres, self.obstacle_radii,
                                        self.sensor_params.echo_max_range)

    # -- one control period -------------------------------------------------------------
    def control_step(self, t: float, truth: dict) -> None:
        """Sensors -> agents -> network -> commands, at time t (zero-order hold until the next)."""
        p = self.p
        g, rho = p.environment.g, p.environment.rho_w
        first = self.t_prev is None
        self.network.release(t)               # the copies arrived by now reach the inboxes; the rest stay in flight
        for i, agent in enumerate(self.agents):
            T = truth["poses"][i]
            R, pos = T[:3, :3], T[:3, 3]
            if self.scanning:
                acc, gyro, mag, pressure, q_meas, returns, ages = self._scanning_sensors(i, t, truth, rho * g)
                echo = self._no_echo              # the beam vectors of the plain echosounder: none
            else:
                acc, gyro, mag = self.imu[i].measure(R, truth["acc"][i], truth["omega"][i])
                returns = ages = None
                echo = (self.echo[i].measure(pos, R, self.obstacle_centres, self.obstacle_radii)
                        if len(self.obstacle_radii) else np.zeros((0, 3)))
                pressure = self.pressure[i].measure(pos[2], rho, g)
                q_meas = self.encoders[i].measure(truth["q"][i])
            faults = self.faults
            if faults:                          # what a faulty sensor returns (study.world.faults)
                gyro = faults.gyro(t, i, gyro)
                pressure = faults.pressure(t, i, pressure)
            readings = SensorReadings(
                t=self.clocks[i].local(t), echo_returns=returns, echo_ages=ages, acc=acc, gyro=gyro, mag=mag,
                pressure=pressure, echo=echo, q=q_meas, thrust_telemetry=self.thrusters[i].thrust.copy(),
                pressure_startup=self.pressure[i].initialise(rho, g, 0.0) if first else None,
                ideal=self.ideal_distances(truth, i, t) if self.scenario.estimation == "ideal" else None)
            with self.timer("vehicles"):        # the vehicle's own software, apart from the world around it
                out = agent.step(readings)
            self.outputs[i] = out
            if faults:                          # the actuators of a faulty vehicle (study.world.faults)
                self.commands[i] = faults.commands(t, i, out.thrust)
                self.model.set_joint_references(i, faults.joint_references(t, i, out.q_ref))
            else:
                self.commands[i] = out.thrust
                self.model.set_joint_references(i, out.q_ref)

        positions = np.vstack([truth["positions"], self.surface_vehicle_position(t)])
        self.surface_step(t, positions, truth["vel"])
        self.network.flush(t, positions)
        self.t_prev = t
        self.truth = truth

    def _scanning_sensors(self, i: int, t: float, truth: dict, rho_g: float):
        """Vehicle ``i``'s IMU, pressure, encoder and scanning-head readings in one compiled call
        (:func:`study.world.kernels.vehicle_sensors`), each sensor drawing from its own generator as its
        ``measure`` does."""
        imu, ps, sonar = self.imu[i], self.pressure[i], self.echo[i]
        T = truth["poses"][i]
        imu_noise = imu.rng.standard_normal((3, 3))
        p_noise = ps.rng.standard_normal()
        sectors, echo_noise = sonar.advance(t)
        bodies = self.echo_bodies(i, truth) if len(sectors) else (self.obstacle_centres, self.obstacle_radii)
        if self._pressure_constants is None:
            self._pressure_constants = [s.constants(self.p.environment.rho_w, self.p.environment.g)
                                        for s in self.pressure]
        truth_i = (np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]), truth["acc"][i],
                   truth["omega"][i], truth["q"][i])
        return kernels.vehicle_sensors(truth_i, imu.constants, imu_noise, self._pressure_constants[i], p_noise,
                                       float(self.sensor_params.encoder_resolution), sectors, echo_noise,
                                       bodies, sonar.beam, float(t), sonar.held)

    def rosv_estimate(self):
        """The surface vehicle's filtered GPS position and velocity (world frame)."""
        pos = self.gps_filter.position()
        return np.array([pos[0], pos[1], self._rosv_depth]), self.gps_filter.velocity()

    def surface_step(self, t: float, positions, velocities=None) -> None:
        """The surface vehicle and the modems' own signals for one control period (see the module notes).

        ``positions`` are the true node positions at ``t`` (vehicles, then the surface vehicle);
        ``velocities`` the vehicles' true world velocities, with which the USBL measures the replying
        modem at the reply's send time (at most a turnaround after ``t``)."""
        p = self.p.network
        k = p.usbl_index
        clock = self.clocks[SURFACE]
        local = clock.local(t)
        meas = self.gps.measure(positions[-1], t)
        self._rosv_depth = float(meas[2])
        self.gps_filter.predict(local)                      # the surface vehicle's own clock
        self.gps_filter.fix(local, meas[:2])
        for m in self.network.surface_inbox().pop_due(local):       # USBL replies that arrived
            if m.kind == "usbl_reply" and m.msg_id in self._usbl_pending:
                self._fix_ready = self._usbl_pending.pop(m.msg_id)
        # the USBL vehicle's modem: a reply a fixed turnaround after each ping, on that vehicle's clock
        vclock = self.clocks[k]
        for m in self.network.transponder(k).pop_due(vclock.local(t)):
            if m.kind == "usbl_ping":
                t_rep = max(t, _true_time(vclock, m.t_received + self.schedule.turnaround))
                sent = self.network.send(t_rep, k, SURFACE, "usbl_reply", [], positions)
                if not sent:                    # the reply copy was lost at once (random loss or collision)
                    continue
                if self.faults and self.faults.usbl_out(t_rep):     # the USBL head measures nothing
                    continue
                p_k = positions[k] + (0.0 if velocities is None else np.asarray(velocities[k]) * (t_rep - t))
                rosv, vel = self.rosv_estimate()
                rosv = rosv + vel * (clock.local(t_rep) - local)         # its own estimate at the reply instant
                fix = rosv + self.usbl.measure(p_k - self.surface_vehicle_position(t_rep))   # eq. 38 + filtered GPS
                # G_d of the same instant (eq. 20): fix and G_d share one GPS error, which then cancels
                # in the vehicle's eta - G_d
                gd_fix = rosv - self.scenario.surface_offset
                self._usbl_pending[sent[0].msg_id] = np.concatenate([fix, [clock.local(t_rep)], gd_fix])
        # the slots of the coming control period on the surface clock, each sent when that clock reads it
        horizon = local + self.dt
        for ev in self.schedule.due_timed(self._surface_horizon, horizon):
            t_send = max(t, _true_time(clock, ev.t))
            if ev.kind == "usbl_ping":
                self.network.send(t_send, SURFACE, k, "usbl_ping", [], positions)
            elif ev.kind == "surface":
                if self._fix_ready is not None:
                    self.network.send(t_send, SURFACE, k, "usbl_fix", self._fix_ready, positions)
                    self._fix_ready = None
                elif ev.t + 1e-9 >= self._gd_next:
                    rosv, vel = self.rosv_estimate()
                    rosv = rosv + vel * (ev.t - local)        # its own estimate at the send instant, the stamp's
                    gd = rosv - self.scenario.surface_offset                                 # eq. 20
                    self.network.send(t_send, SURFACE, None, "gd", np.concatenate([gd, vel]), positions)
                    while self._gd_next <= ev.t + 1e-9:
                        self._gd_next += p.gd_period
        self._surface_horizon = horizon

    def advance_thrusters(self, h: float) -> None:
        """Advance the first-order thruster dynamics over one solver step and apply, held over the
        step, the wrench of the step-average thrust (:meth:`ThrusterDynamics.step_average`): the
        delivered impulse is the continuous lag's at any solver step."""
        H = self._H
        faults, t = getattr(self, "faults", None), getattr(self, "t_prev", None)
        for i, dyn in enumerate(self.thrusters):
            if faults and t is not None:
                for j in faults.dead_thrusters(t, i):    # a lost thruster stops at once: no force at all
                    dyn.thrust[j] = 0.0
            S = dyn.step_average(self.commands[i], h)
            w = H @ S
            self.model.set_thrust(i, w[:3], w[3:])
