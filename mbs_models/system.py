"""The four-I-AUV multibody in redundant coordinates (paper sec. 3.1, Tables 5-8).

Bodies (world frame NED, z down; body frames x forward, z down, SNAME as the paper):

* vehicles: 6-DOF rigid boxes (Table 5), node at the centre of gravity, vehicle frame at the
  geometric centre of the hull;
* arms: 7 revolute links per vehicle (Table 6 standard DH, Table 7 lengths, diameter, mass),
  mounted at the bow in the lower part (``params/arm_mounting.csv``, the d_V^V of eq. 16);
  link i is rigid with the frame ``T_0^{i-1} Rz(theta_i)``, a cylinder along its z axis
  from joint i to joint i+1 (links 2, 4, 6 have zero DH length and are joint housings centred
  on their joint); every joint is a revolute joint plus a torsional servo (spring-damper whose
  ``offset`` is the DH joint angle reference and whose ``torque`` is a feed-forward torque);
* the object: a rigid body with the Table 8 envelope;
* grippers: every end-effector frame welded (6 axes) to its grasp frame on the object.

Loads: weight at each centre of gravity, buoyancy rho g V at each centre of buoyancy
(constant world forces: all bodies stay submerged), thrust as one body-fixed force and torque
per vehicle at the vehicle frame origin, hydrodynamics through :mod:`mbs_models.hydrodynamics`.

Initial configuration: per grasp, :func:`mbs_models.arm.solve_grasp_configuration` chooses the
joint vector and the level vehicle pose that put the end-effector on the grasp frame, keep the
end-effector to vehicle distance inside [WS_min, WS_max] (Table 2), keep the vehicle outside
the object and at least d_c (Table 1) from its neighbour, and maximise the manipulability
(eq. 36). Every constraint then holds at t = 0 to round-off.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import exudyn as exu
from exudyn.itemInterface import (
    LoadForceVector, LoadTorqueVector, NodeGenericData, MarkerBodyPosition, MarkerBodyRigid, ObjectConnectorTorsionalSpringDamper,
    ObjectJointGeneric, ObjectJointRevoluteZ, VObjectConnectorTorsionalSpringDamper, VObjectJointGeneric,
    VObjectJointRevoluteZ)
from exudyn.utilities import InertiaCuboid, InertiaCylinder, RigidBodyInertia

from mbs_models import arm as arm_kin
from mbs_models.trim import VehicleTrim, trim_vehicle
from mbs_models.rotations import rot_x, rot_y, rot_z, rotation_to_rpy, rpy_to_rotation  # noqa: F401 (re-exported)
from mbs_models.hydro_coefficients import (HydroCoefficients, box_coefficients, cylinder_coefficients,
                                          frame_coefficients, frame_inertia)
from mbs_models.hydrodynamics import HydroLoads
from mbs_models import kernels

_UNTIMED = contextlib.nullcontext()

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def homogeneous(R=None, p=None) -> np.ndarray:
    """4x4 homogeneous transform from a rotation matrix and a translation."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


@dataclass
class VehicleItems:
    """Exudyn item numbers of one vehicle."""
    node: int
    body: int
    frame_marker: int          #: rigid marker at the vehicle frame (hull centre)
    thrust_force_load: int     #: body-fixed force at the vehicle frame [N], set by a controller
    thrust_torque_load: int    #: body-fixed torque about the vehicle frame origin [N m]
    cog_offset: np.ndarray     #: centre of gravity in the vehicle frame [m]


@dataclass
class ArmItems:
    """Exudyn item numbers of one arm (7 links)."""
    nodes: list
    bodies: list
    joints: list               #: ObjectJointRevoluteZ per joint
    servos: list               #: ObjectConnectorTorsionalSpringDamper per joint ('offset' = DH angle reference)
    ee_marker: int             #: rigid marker at the end-effector frame (DH frame 7)
    base_marker: int           #: rigid marker on the vehicle at the arm base frame
    link_local_frames: list    #: 4x4 pose of DH frame i in link i's body frame


@dataclass
class Model:
    """The assembled multibody, its item numbers by role, and what built it.

    Attributes
    ----------
    SC, mbs : Exudyn system container and main system (assembled).
    vehicles : list of :class:`VehicleItems`.
    arms : list of :class:`ArmItems`.
    object_node, object_body : the carried object.
    grasp_joints : list of int, the welds (ObjectJointGeneric, 6 locked axes).
    hydro : :class:`mbs_models.hydrodynamics.HydroLoads` or None.
    hydro_bodies : list of (role, index) naming each hydrodynamic body in order.
    initial : list of :class:`mbs_models.arm.GraspSolution`, one per vehicle.
    dh : the arm's DH table.
    base_in_vehicle : 4x4 arm base pose in the vehicle frame.
    """
    SC: object
    mbs: object
    parameters: object
    vehicles: list
    arms: list
    object_node: int
    object_body: int
    grasp_joints: list
    hydro: HydroLoads | None
    hydro_bodies: list
    initial: list
    dh: object
    base_in_vehicle: np.ndarray
    T_world_object0: np.ndarray
    joint_servo_gains: tuple
    volumes: dict              #: displaced volumes, :func:`displaced_volumes`
    trims: list | None = None  #: :class:`mbs_models.trim.VehicleTrim` per vehicle (None: untrimmed)
    prestep_callbacks: list = field(default_factory=list)
    step: float = 0.0          #: solver step of the last :meth:`simulation_settings` (mid-step fluid-load prediction)
    #: ``timer(part)`` -> context manager around the fluid-load update (part ``"fluid"``); the default times
    #: nothing. A benchmark sets it (see ``study.world.timing``).
    timer: Callable[[str], object] = field(default=lambda part: _UNTIMED, repr=False)

    def add_prestep(self, fn: Callable[[object, float], None]) -> None:
        """Register ``fn(mbs, t)``, called once per solver step after the fluid loads update."""
        self.prestep_callbacks.append(fn)

    def _prestep(self, mbs, t):
        if self.hydro is not None:
            with self.timer("fluid"):
                self.hydro.update(mbs, self.step)
        for fn in self.prestep_callbacks:
            fn(mbs, t)
        return True

    # -- convenient state readers (true state: for the runner, tests and sensor models) ----
    def vehicle_pose(self, i: int) -> np.ndarray:
        """4x4 world pose of vehicle i's frame (hull centre)."""
        v = self.vehicles[i]
        R = np.array(self.mbs.GetNodeOutput(v.node, exu.OutputVariableType.RotationMatrix)).reshape(3, 3)
        p = np.array(self.mbs.GetNodeOutput(v.node, exu.OutputVariableType.Position))
        return homogeneous(R, p - R @ v.cog_offset)

    def body_pose(self, body: int) -> np.ndarray:
        """4x4 world pose of a rigid body's reference frame."""
        R = np.array(self.mbs.GetObjectOutputBody(body, exu.OutputVariableType.RotationMatrix, [0, 0, 0])).reshape(3, 3)
        p = np.array(self.mbs.GetObjectOutputBody(body, exu.OutputVariableType.Position, [0, 0, 0]))
        return homogeneous(R, p)

    def end_effector_pose(self, i: int) -> np.ndarray:
        """4x4 world pose of arm i's DH frame 7, from the last link body."""
        a = self.arms[i]
        return self.body_pose(a.bodies[-1]) @ a.link_local_frames[-1]

    def joint_angles(self, i: int) -> np.ndarray:
        """Joint vector q of arm i (DH angle minus the theta offset), from the link bodies."""
        a = self.arms[i]
        q = np.empty(7)
        parent = self.vehicle_pose(i) @ self.base_in_vehicle
        for k in range(7):
            Tk = self.body_pose(a.bodies[k])
            frame_k = Tk @ a.link_local_frames[k]
            # link frame L_k = T_0^{k-1} Rz(theta_k): its x axis expressed in frame k-1
            Rrel = parent[:3, :3].T @ (Tk[:3, :3])
            q[k] = np.arctan2(Rrel[1, 0], Rrel[0, 0]) - self.dh.theta_offset[k]
            parent = frame_k
        return (q + np.pi) % (2 * np.pi) - np.pi

    def _violation_layout(self) -> dict:
        """Coordinate indices and constant link geometry for :meth:`constraint_violation` (built once)."""
        lay = getattr(self, "_vlayout", None)
        if lay is not None:
            return lay
        sd = self.mbs.systemData
        n = len(self.arms)
        nodes = [self.object_node] + [v.node for v in self.vehicles] + [nd for a in self.arms for nd in a.nodes]
        ltg = np.array([sd.GetNodeLTGODE2(nd) for nd in nodes], dtype=int)
        local = np.array([a.link_local_frames for a in self.arms])                       # (n,7,4,4)
        d = np.asarray(self.dh.d, float)
        a_ = np.asarray(self.dh.a, float)
        child = local[:, :, :3, 3] - np.stack([a_, np.zeros(7), d], axis=1)[None]       # joint k in link k's body frame
        frames = grasp_frames(self.parameters, n)
        lay = {"ltg": ltg, "qref": np.asarray(sd.GetODE2Coordinates(configuration=exu.ConfigurationType.Reference)),
               "n": n, "local_R": np.ascontiguousarray(local[:, :, :3, :3]),
               "local_p": np.ascontiguousarray(local[:, :, :3, 3]), "child": child,
               "cog": np.array([v.cog_offset for v in self.vehicles]), "base_R": np.ascontiguousarray(self.base_in_vehicle[:3, :3]),
               "base_p": np.ascontiguousarray(self.base_in_vehicle[:3, 3]),
               "grasp_R": np.ascontiguousarray(frames[:, :3, :3]), "grasp_p": np.ascontiguousarray(frames[:, :3, 3])}
        self._vlayout = lay
        return lay

    def _state_layout(self) -> dict:
        """Coordinate indices for :meth:`kinematic_state` (built once)."""
        lay = getattr(self, "_slayout", None)
        if lay is not None:
            return lay
        sd = self.mbs.systemData
        nodes = [self.object_node] + [v.node for v in self.vehicles] + [a.nodes[-1] for a in self.arms]
        turns = [self.mbs.GetObject(s)["nodeNumber"] for a in self.arms for s in a.servos]
        lay = {"ltg": np.array([sd.GetNodeLTGODE2(nd) for nd in nodes], dtype=int),
               "turns": np.array([sd.GetNodeLTGData(nd)[0] for nd in turns], dtype=int).reshape(len(self.arms), 7),
               "qref": np.asarray(sd.GetODE2Coordinates(configuration=exu.ConfigurationType.Reference)),
               "cog": np.array([v.cog_offset for v in self.vehicles]).reshape(-1, 3),
               "ee_local": np.array([a.link_local_frames[-1] for a in self.arms]).reshape(-1, 4, 4)}
        self._slayout = lay
        return lay

    def kinematic_state(self) -> dict:
        """The true state the world samples each control period, from the coordinate vectors at once.

        The same quantities as :meth:`vehicle_pose`, :meth:`body_pose`, :meth:`end_effector_pose` and
        the node and body outputs (``Velocity``, ``Acceleration``, ``AngularVelocityLocal``), computed
        from ``GetODE2Coordinates`` (and its two derivatives): every rigid body's node is its reference
        point, with Euler parameters. The servo angles (DH angles theta) are the data coordinates in
        which each torsional servo keeps its last angle, continuous over turns. Reading them this way
        costs three vector reads instead of about 60 output calls per period, each of which Exudyn
        counts as a vector allocation (the source of its "large amount of memory allocations" warning).

        Returns a dict of arrays: ``vehicle_T`` (n,4,4), ``vehicle_vel``, ``vehicle_acc``,
        ``vehicle_omega`` (n,3; omega in the body frame), ``ee_T`` (n,4,4), ``object_T`` (4,4) and
        ``theta`` (n,7).
        """
        L = self._state_layout()
        sd = self.mbs.systemData
        q = (L["qref"] + sd.GetODE2Coordinates())[L["ltg"]]
        veh, vel, acc, omega, ee, obj = kernels.kinematic_state(
            q, sd.GetODE2Coordinates_t()[L["ltg"]], sd.GetODE2Coordinates_tt()[L["ltg"]], len(self.vehicles),
            L["cog"], L["ee_local"])
        return {"vehicle_T": veh, "vehicle_vel": vel, "vehicle_acc": acc, "vehicle_omega": omega, "ee_T": ee,
                "object_T": obj, "theta": sd.GetDataCoordinates()[L["turns"]]}

    def grasp_load_norms(self) -> np.ndarray:
        """(n,2) magnitudes of the force [N] and torque [N m] each grasp weld carries.

        The weld's six Lagrange multipliers (its algebraic coordinates) are its reaction force and
        torque in the joint frame; their lengths are those of the ``ForceLocal`` and ``TorqueLocal``
        outputs (equal to round-off, tests/test_model_readouts.py), read here in one call without the
        per-output vector allocations Exudyn counts.
        """
        idx = getattr(self, "_grasp_ae", None)
        if idx is None:
            sd = self.mbs.systemData
            idx = np.array([list(sd.GetObjectLTGAE(w))[:6] for w in self.grasp_joints], dtype=int)
            self._grasp_ae = idx
        return kernels.weld_load_norms(np.asarray(self.mbs.systemData.GetAECoordinates(), dtype=float), idx)

    def constraint_violation(self) -> dict:
        """Largest violation of the revolute joints and of the grasp welds at the current state.

        Returns a dict with ``'joint_position'`` [m], ``'joint_axis'`` [rad] (angle between the
        joint axes of the two sides), ``'grasp_position'`` [m] and ``'grasp_rotation'`` [rad].
        Computed for all bodies at once from the coordinate vector (the node of every rigid body is
        its reference point), the same quantities as reading every body pose one by one.
        """
        L = self._violation_layout()
        q = (L["qref"] + np.asarray(self.mbs.systemData.GetODE2Coordinates()))[L["ltg"]]      # (1+n+7n, 7)
        jp, ja, gp, gr = kernels.constraint_violation(q, L["n"], L["local_R"], L["local_p"], L["child"], L["cog"],
                                                      L["base_R"], L["base_p"], L["grasp_R"], L["grasp_p"])
        return {"joint_position": jp, "joint_axis": ja, "grasp_position": gp, "grasp_rotation": gr}

    def constraint_violation_reference(self) -> dict:
        """:meth:`constraint_violation` computed body by body from the solver's outputs (slow; for tests)."""
        jp = ja = gp = gr = 0.0
        T_obj = self.body_pose(self.object_body)
        frames = grasp_frames(self.parameters, len(self.arms))
        for i, a in enumerate(self.arms):
            parent = self.vehicle_pose(i) @ self.base_in_vehicle
            for k in range(7):
                Tk = self.body_pose(a.bodies[k])
                child = Tk @ homogeneous(p=a.link_local_frames[k][:3, 3] - [0, 0, self.dh.d[k]]
                                         - np.array([self.dh.a[k], 0, 0]))
                jp = max(jp, float(np.linalg.norm(child[:3, 3] - parent[:3, 3])))
                ja = max(ja, float(np.linalg.norm(np.cross(child[:3, 2], parent[:3, 2]))))
                parent = Tk @ a.link_local_frames[k]
            T_ee = parent
            T_g = T_obj @ frames[i]
            gp = max(gp, float(np.linalg.norm(T_ee[:3, 3] - T_g[:3, 3])))
            Rerr = T_g[:3, :3].T @ T_ee[:3, :3]
            skew = np.array([Rerr[2, 1] - Rerr[1, 2], Rerr[0, 2] - Rerr[2, 0], Rerr[1, 0] - Rerr[0, 1]]) / 2
            gr = max(gr, float(np.linalg.norm(skew)))
        return {"joint_position": jp, "joint_axis": ja, "grasp_position": gp, "grasp_rotation": gr}

    def set_joint_references(self, i: int, q_ref, torque=None) -> None:
        """Set arm i's servo references (joint vector q, rad) and optional feed-forward torques [N m]."""
        a = self.arms[i]
        set_param = self.mbs.SetObjectParameter
        offsets = (np.asarray(q_ref, dtype=float) + self.dh.theta_offset).tolist()
        for k, servo in enumerate(a.servos):
            set_param(servo, "offset", offsets[k])
            if torque is not None:
                set_param(servo, "torque", float(torque[k]))

    def set_thrust(self, i: int, force_body, torque_body) -> None:
        """Apply the thrusters' resultant on vehicle i (vehicle frame, about its origin)."""
        v = self.vehicles[i]
        self.mbs.SetLoadParameter(v.thrust_force_load, "loadVector", np.asarray(force_body, float).tolist())
        self.mbs.SetLoadParameter(v.thrust_torque_load, "loadVector", np.asarray(torque_body, float).tolist())

    def settle(self, duration: float, force_world, step: float | None = None) -> dict:
        """Let the model take up its loads for ``duration`` seconds, then start from there at rest.

        ``force_world`` (n, 3) is each vehicle's thrust resultant in the world frame (applied at the
        vehicle origin, no torque), held constant; the servos hold their current references. The
        model is integrated with :meth:`simulation_settings` over ``duration``; the settled
        coordinates, Lagrange multipliers (the weld and joint loads) and data coordinates become the initial state
        and every velocity is set to zero, so a following ``SolveDynamic`` starts, at its own t = 0,
        with the loads already carried instead of applying them as a step. Returns the largest
        body speed [m/s] and coordinate velocity zeroed at the end (the residual motion).
        """
        mbs = self.mbs
        force_world = np.asarray(force_world, float).reshape(len(self.vehicles), 3)
        for i, f in enumerate(force_world):
            R = self.vehicle_pose(i)[:3, :3]
            self.set_thrust(i, R.T @ f, np.zeros(3))
        if duration > 0:
            exu.SolveDynamic(mbs, self.simulation_settings(duration, step))
        sd = mbs.systemData
        cur, ini = exu.ConfigurationType.Current, exu.ConfigurationType.Initial
        q_t = np.asarray(sd.GetODE2Coordinates_t(cur))
        speed = float(np.linalg.norm(self.kinematic_state()["vehicle_vel"], axis=1).max())
        sd.SetODE2Coordinates(sd.GetODE2Coordinates(cur), ini)
        sd.SetODE2Coordinates_t(np.zeros(len(q_t)).tolist(), ini)
        sd.SetAECoordinates(sd.GetAECoordinates(cur), ini)
        sd.SetDataCoordinates(sd.GetDataCoordinates(cur), ini)      # the servos' continuous angles
        for config in (cur, ini, exu.ConfigurationType.StartOfStep):
            sd.SetTime(0.0, config)                                  # the run's clock starts at the settled state
        return {"vehicle_speed": speed, "max_coordinate_rate": float(np.max(np.abs(q_t))) if q_t.size else 0.0}

    def simulation_settings(self, end_time: float, step: float | None = None):
        """Solver settings of the project (generalized-alpha, EigenSparse, modified Newton)."""
        sp = self.parameters.simulation
        h = float(sp.step if step is None else step)
        self.step = h
        s = exu.SimulationSettings()
        s.timeIntegration.numberOfSteps = max(1, int(round(end_time / h)))
        s.timeIntegration.endTime = end_time
        s.timeIntegration.generalizedAlpha.spectralRadius = float(sp.spectral_radius)
        s.timeIntegration.newton.useModifiedNewton = True
        s.timeIntegration.verboseMode = 0
        s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        s.solution.file.write = False
        s.parallel.numberOfThreads = 1
        return s


def _servo_gains(parameters):
    js = parameters.joint_servo
    return float(js.stiffness), float(js.damping)


#: Sources of the object presets' coefficients (``params/object_mass_properties.csv``).
OBJECT_PRESET_SOURCES = {
    1: "closed box: mass = box_density_ratio * rho_w * envelope volume, uniform cuboid inertia; added mass of the "
       "envelope from DNV-RP-H103 (2011) App. A Table A-2 (square prism / rectangular plate rows, sec. 4.6.2 "
       "thickness factor); drag 1/2 rho Cd A on the envelope areas (DNV-RP-H103 App. B Table B-2, hydrodynamics.csv)",
    2: "open frame: 12 sealed steel tubes on the envelope edges; mass and displaced volume of the members; strip "
       "added mass C_A rho pi D^2/4 per length normal to each member (DNV-RP-H103 App. A Table A-1, C_A = 1) and "
       "cross-flow drag 1/2 rho Cd D |u_n| u_n (DNV-RP-H103 App. B, sec. 4.6); no entrained water",
}


@dataclass(frozen=True, eq=False)
class ObjectModel:
    """Mass properties and hydrodynamics of the carried object, from one construction preset."""
    construction: int
    name: str                  #: 'closed box' or 'open frame'
    mass: float                #: mass in air [kg]
    volume: float              #: displaced volume [m^3]
    inertia: np.ndarray        #: (3,3) about the object centre, object frame [kg m^2]
    coefficients: HydroCoefficients
    source: str

    def weight_in_water(self, rho_w: float, g: float) -> float:
        """Weight minus buoyancy [N]."""
        return (self.mass - rho_w * self.volume) * g


def object_model(parameters) -> ObjectModel:
    """The object of ``params/object_mass_properties.csv``: mass, volume, inertia, added mass, drag."""
    p = parameters
    om, ob, hd = p.object_mass, p.object, p.hydrodynamics
    rho = p.environment.rho_w
    sides = (ob.length, ob.breadth, ob.height)
    if om.construction == 1:
        inertia = np.array(InertiaCuboid(om.mass / np.prod(sides), list(sides)).Inertia())
        coef = box_coefficients(*sides, rho, cd=(hd.object_Cd_x, hd.object_Cd_y, hd.object_Cd_z),
                                cd_rot=hd.object_Cd_rot, mass=om.mass,
                                linear_time_constant=hd.linear_damping_time_constant)
    elif om.construction == 2:
        inertia = frame_inertia(*sides, om.frame_member_diameter, om.frame_member_wall, om.frame_material_density)
        coef = frame_coefficients(*sides, om.frame_member_diameter, rho, cd=om.frame_member_Cd,
                                  ca=om.frame_member_CA, mass=om.mass, rigid_inertia=inertia,
                                  linear_time_constant=hd.linear_damping_time_constant)
    else:
        raise ValueError(f"object_model: construction {om.construction!r} is not 1 (closed box) or 2 (open frame)")
    return ObjectModel(om.construction, om.construction_name, float(om.mass), float(om.volume), inertia, coef,
                       OBJECT_PRESET_SOURCES[om.construction])


def hydro_coefficients_for_bodies(parameters, link_lengths) -> dict:
    """Hydrodynamic coefficients of the vehicle, each link and the object, with overrides applied.

    Returns a dict with keys ``'vehicle'``, ``'link1'``..``'link7'``, ``'object'``.
    """
    p = parameters
    hd = p.hydrodynamics
    rho = p.environment.rho_w
    out = {
        "vehicle": box_coefficients(
            p.vehicle.length, p.vehicle.breadth, p.vehicle.height, rho,
            cd=(hd.vehicle_Cd_x, hd.vehicle_Cd_y, hd.vehicle_Cd_z), cd_rot=hd.vehicle_Cd_rot,
            mass=p.vehicle.mass, linear_time_constant=hd.linear_damping_time_constant),
        "object": object_model(p).coefficients,
    }
    for k, length in enumerate(link_lengths):
        out[f"link{k + 1}"] = cylinder_coefficients(
            length, p.arm.d_l, rho, cd_cross=hd.link_Cd_cross, cd_axial=hd.link_Cd_axial,
            mass=p.arm.m_l, linear_time_constant=hd.linear_damping_time_constant)
    overrides: dict[str, dict] = {}
    for rec in p.hydro_overrides:
        overrides.setdefault(rec.body, {})[DOF_NAMES.index(rec.dof)] = (
            rec.added_mass, rec.linear_damping, rec.quadratic_damping)
    for body, mapping in overrides.items():
        out[body] = out[body].with_overrides(mapping)
    return out


def link_geometry(parameters, dh) -> tuple[np.ndarray, np.ndarray]:
    """Cylinder length of each link and its centre's offset along the link z axis [m].

    Links with a DH length d_i > 0 span joint i to joint i+1 (centre at d_i/2); links with
    d_i = 0 (2, 4, 6) are housings of the assumed length ``even_link_length`` centred on their joint.
    """
    if np.any(np.abs(dh.a) > 0):
        raise ValueError("link_geometry: links with a DH offset a_i != 0 are not modelled (Table 6 has a_i = 0)")
    lengths = np.where(dh.d > 0, dh.d, parameters.link_mass.even_link_length)
    centres = np.where(dh.d > 0, dh.d / 2.0, 0.0) + parameters.link_mass.link_cg_offset
    return lengths, centres


def grasp_frames(parameters, n_vehicles: int | None = None) -> np.ndarray:
    """Grasp frames (m,4,4) of the end-effector in the object frame (``params/grasps.csv``).

    With ``n_vehicles`` given: the frames of that layout, row k for vehicle k+1 (corners first,
    then the long-face grasps of 6 or 8 vehicles); without: every grasp row of the table.
    """
    g = parameters.grasps
    rows = range(len(g.position)) if n_vehicles is None else g.rows(n_vehicles)
    return np.array([homogeneous(rpy_to_rotation(g.rpy[k]), g.position[k]) for k in rows])


def vehicle_half_spaces(parameters, T_world_object, T_obj_grasp):
    """Half-spaces (n, c) in the world frame, n . p_vehicle >= c, for one grasp.

    The vehicle centre must lie outside the grasped face by the hull's half diagonal in the
    horizontal plane (so no yaw puts the hull into the object), and beyond the object's mid-plane
    normal to the face by d_c/2 (so two vehicles on one face are at least d_c apart, Table 1).
    """
    p = parameters
    R = T_world_object[:3, :3]
    p_g = T_obj_grasp[:3, 3]
    approach = T_obj_grasp[:3, 2]                 # end-effector z, points into the object
    n_out = -approach / np.linalg.norm(approach)
    half_diag = 0.5 * np.hypot(p.vehicle.length, p.vehicle.breadth)
    tangent = p_g - np.dot(p_g, n_out) * n_out
    tangent[2] = 0.0
    hs = []
    n_w = R @ n_out
    hs.append((n_w, float(n_w @ (T_world_object[:3, :3] @ p_g + T_world_object[:3, 3])) + half_diag))
    if np.linalg.norm(tangent) > 1e-9:
        t_w = R @ (tangent / np.linalg.norm(tangent))
        hs.append((t_w, float(t_w @ T_world_object[:3, 3]) + 0.5 * p.vehicle_vehicle.d_c * (1.0 + p.initial.separation_margin)))
    return hs


def displaced_volumes(parameters) -> dict:
    """Displaced volumes [m^3]: each link's cylinder, and the hull's, derived from the trim.

    The hull volume makes the whole I-AUV (vehicle plus arm) have buoyancy/weight equal to
    ``trim_ratio`` (``params/vehicle_mass_properties.csv``): V_v = trim (m_v + 7 m_l) / rho - sum V_links.
    """
    p = parameters
    dh = arm_kin.DHTable.from_parameters(p)
    lengths, _ = link_geometry(p, dh)
    links = np.pi * (p.arm.d_l / 2.0) ** 2 * lengths
    vehicle = p.vehicle_mass.trim_ratio * (p.vehicle.mass + 7 * p.arm.m_l) / p.environment.rho_w - links.sum()
    if vehicle <= 0 or vehicle > p.vehicle.length * p.vehicle.breadth * p.vehicle.height:
        raise ValueError(f"displaced_volumes: derived vehicle displaced volume {vehicle:.4f} m^3 is outside "
                         "(0, hull box volume]: check trim_ratio and the masses")
    return {"vehicle": float(vehicle), "links": links, "object": float(p.object_mass.volume)}


def link_centres_in_vehicle(parameters, dh, q, base_in_vehicle) -> np.ndarray:
    """(7,3) centres of the link cylinders (CoG = CoB) in the vehicle frame at joint vector ``q``."""
    _, centres = link_geometry(parameters, dh)
    Ts = arm_kin.link_transforms(np.asarray(q, float), dh)
    out = np.empty((7, 3))
    for i in range(7):
        T = base_in_vehicle @ Ts[i]                     # Rz(theta_i) leaves the link axis (z) unchanged
        out[i] = T[:3, 3] + T[:3, 2] * centres[i]
    return out


def vehicle_trim(parameters, q, dh=None, base_in_vehicle=None) -> VehicleTrim:
    """Foam and lead of an I-AUV for its arm at joint vector ``q`` (:mod:`mbs_models.trim`)."""
    p = parameters
    dh = arm_kin.DHTable.from_parameters(p) if dh is None else dh
    if base_in_vehicle is None:
        base_in_vehicle = homogeneous(rpy_to_rotation(p.arm_mounting.base_rpy), p.arm_mounting.base_position)
    lengths, _ = link_geometry(p, dh)
    return trim_vehicle(
        p.trim, mass=p.vehicle.mass, sides=(p.vehicle.length, p.vehicle.breadth, p.vehicle.height),
        r_G0=p.vehicle_mass.r_G, r_B0=p.vehicle_mass.r_B, trim_ratio=p.vehicle_mass.trim_ratio,
        link_positions=link_centres_in_vehicle(p, dh, q, base_in_vehicle), link_mass=p.arm.m_l,
        link_volumes=np.pi * (p.arm.d_l / 2.0) ** 2 * lengths, rho=p.environment.rho_w, g=p.environment.g)


def add_arm(mbs, parameters, dh, q, T_world_base, base_marker, gravity, servo_gains,
            add_buoyancy=None, add_hydro=None) -> ArmItems:
    """Add the 7 links of one arm at joint vector ``q`` on ``base_marker`` (pose ``T_world_base``).

    Link i's body frame is ``T_0^{i-1} Rz(theta_i) Tz(c_i)`` (c_i: centre of the cylinder along
    the joint axis, :func:`link_geometry`); joint i is a revolute joint about z of frame i-1 plus
    a torsional servo whose angle is the DH angle theta_i (its ``offset`` is set to theta_i(q)).
    ``add_buoyancy(body, local_position, volume)`` and ``add_hydro(node, link_index)`` attach loads.
    """
    p = parameters
    lengths, centres = link_geometry(p, dh)
    r_link = p.arm.d_l / 2.0
    link_volumes = np.pi * r_link ** 2 * lengths
    kp, kd = servo_gains
    Ts = arm_kin.link_transforms(np.asarray(q, float), dh)          # (8,4,4): T_0^0..T_0^7
    theta = np.asarray(q, float) + dh.theta_offset
    parent_marker = base_marker
    nodes, bodies, joints, servos, local_frames = [], [], [], [], []
    for i in range(7):
        T_link = T_world_base @ Ts[i] @ homogeneous(rot_z(theta[i]))          # L_i = T_0^{i-1} Rz(theta_i)
        T_body = T_link @ homogeneous(p=[0, 0, centres[i]])
        ld = mbs.CreateRigidBody(
            inertia=InertiaCylinder(p.arm.m_l / link_volumes[i], lengths[i], r_link, axis=2),
            referencePosition=list(T_body[:3, 3]), referenceRotationMatrix=T_body[:3, :3], gravity=gravity,
            nodeType=exu.NodeType.RotationEulerParameters, returnDict=True)
        lnode, lbody = ld["nodeNumber"], ld["bodyNumber"]
        child_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=lbody, localPosition=[0.0, 0.0, -centres[i]]))
        joints.append(mbs.AddObject(ObjectJointRevoluteZ(
            markerNumbers=[parent_marker, child_marker], visualization=VObjectJointRevoluteZ(show=False))))
        # a data node holds the last measured angle, so the servo angle is continuous (no 2 pi jump)
        turns = mbs.AddNode(NodeGenericData(initialCoordinates=[float(theta[i])],
                                            numberOfDataCoordinates=1))
        servos.append(mbs.AddObject(ObjectConnectorTorsionalSpringDamper(
            markerNumbers=[parent_marker, child_marker], nodeNumber=turns, stiffness=kp, damping=kd,
            offset=float(theta[i]), visualization=VObjectConnectorTorsionalSpringDamper(show=False))))
        # DH frame i in the body frame: Tz(-c) Tz(d) Tx(a) Rx(alpha)
        local_i = homogeneous(p=[0, 0, dh.d[i] - centres[i]]) @ homogeneous(p=[dh.a[i], 0, 0]) @ \
            homogeneous(rot_x(dh.alpha[i]))
        local_frames.append(local_i)
        if add_buoyancy is not None:
            add_buoyancy(lbody, [0, 0, 0], link_volumes[i])
        if add_hydro is not None:
            add_hydro(lnode, i)
        nodes.append(lnode)
        bodies.append(lbody)
        if i < 6:
            parent_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=lbody, localHT=local_i))
    ee_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=bodies[-1], localHT=local_frames[-1]))
    return ArmItems(nodes, bodies, joints, servos, ee_marker, base_marker, local_frames)


@dataclass
class SingleBody:
    """One free rigid body of the model's kinds, with its loads (for physics tests and studies)."""
    SC: object
    mbs: object
    parameters: object
    node: int
    body: int
    marker: int                #: rigid marker at the body reference point (centre of gravity)
    mass: float
    inertia: np.ndarray        #: 3x3 about the centre of gravity, body frame [kg m^2]
    volume: float
    coefficients: HydroCoefficients | None
    hydro: HydroLoads | None
    step: float = 0.0

    def _prestep(self, mbs, t):
        if self.hydro is not None:
            self.hydro.update(mbs, self.step)
        return True

    def simulation_settings(self, end_time, step=None):
        return Model.simulation_settings(self, end_time, step)


def build_single_body(parameters, kind: str = "object", volume: float | None = None, hydrodynamics: bool = True,
                      hydrostatics: bool = True, position=(0.0, 0.0, 0.0), rotation=None, current=None,
                      velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0)) -> SingleBody:
    """A single free body with the same inertia, hydrostatics and hydrodynamics as in :func:`build_system`.

    Parameters
    ----------
    kind : 'vehicle', 'object' or 'link1'..'link7'.
    volume : displaced volume [m^3]; default the body's own (vehicle: derived from the trim).
    rotation : 3x3 initial rotation body to world (default identity).
    current : (3,) water velocity in the world frame, default ``params/environment.csv``.
    velocity, angular_velocity : (3,) initial velocity of the reference point and angular velocity, world frame.
    """
    p = parameters
    dh = arm_kin.DHTable.from_parameters(p)
    lengths, centres = link_geometry(p, dh)
    coeffs = hydro_coefficients_for_bodies(p, lengths)
    rho, g = p.environment.rho_w, p.environment.g
    if kind == "vehicle":
        sides = [p.vehicle.length, p.vehicle.breadth, p.vehicle.height]
        mass = p.vehicle.mass
        inertia = InertiaCuboid(mass / np.prod(sides), sides)
        own_volume = displaced_volumes(p)["vehicle"]
        offset = np.asarray(p.vehicle_mass.r_B, float) - np.asarray(p.vehicle_mass.r_G, float)
    elif kind == "object":
        obj = object_model(p)
        mass = obj.mass
        inertia = RigidBodyInertia(mass=mass, inertiaTensor=obj.inertia)
        own_volume = obj.volume
        offset = np.zeros(3)
    elif kind in [f"link{i}" for i in range(1, 8)]:
        i = int(kind[4:]) - 1
        r_link = p.arm.d_l / 2.0
        own_volume = np.pi * r_link ** 2 * lengths[i]
        mass = p.arm.m_l
        inertia = InertiaCylinder(mass / own_volume, lengths[i], r_link, axis=2)
        offset = np.zeros(3)
    else:
        raise ValueError(f"build_single_body: argument 'kind' must be 'vehicle', 'object' or 'link1'..'link7', got {kind!r}")
    vol = float(own_volume if volume is None else volume)
    R = np.eye(3) if rotation is None else np.asarray(rotation, float)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    d = mbs.CreateRigidBody(inertia=inertia, referencePosition=list(position), referenceRotationMatrix=R,
                            initialVelocity=list(velocity), initialAngularVelocity=list(angular_velocity),
                            gravity=[0.0, 0.0, g] if hydrostatics else [0.0, 0.0, 0.0],
                            nodeType=exu.NodeType.RotationEulerParameters, returnDict=True)
    node, body = d["nodeNumber"], d["bodyNumber"]
    marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    if hydrostatics:
        mk = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=[float(x) for x in offset]))
        mbs.AddLoad(LoadForceVector(markerNumber=mk, loadVector=[0.0, 0.0, -rho * g * vol], bodyFixed=False))
    coef = coeffs[kind if kind.startswith("link") else kind]
    hydro = None
    if hydrodynamics:
        hydro = HydroLoads(mbs, [node], [coef.added_mass], [coef.linear_damping], [coef.quadratic_damping],
                           [offset], p.environment.current if current is None else current)
    sb = SingleBody(SC, mbs, p, node, body, marker, mass, np.array(inertia.Inertia()), vol, coef, hydro)
    mbs.SetPreStepUserFunction(sb._prestep)
    mbs.Assemble()
    if hydro is not None:
        hydro.bind(mbs)
    return sb


def grasp_configurations(parameters, n_vehicles: int | None = 4, T_world_object=None) -> list:
    """Initial configuration (:class:`mbs_models.arm.GraspSolution`) of each vehicle of the layout of
    ``n_vehicles`` (the same grasp rows as :func:`grasp_frames`, so vehicle k starts at the grasp it
    is welded to); ``n_vehicles=None``: one per grasp row of the table."""
    p = parameters
    frames = grasp_frames(p, n_vehicles)
    dh = arm_kin.DHTable.from_parameters(p)
    base_in_vehicle = homogeneous(rpy_to_rotation(p.arm_mounting.base_rpy), p.arm_mounting.base_position)
    T_wo = np.eye(4) if T_world_object is None else np.asarray(T_world_object, float)
    return [arm_kin.solve_grasp_configuration(
        T_wo @ frames[k], base_in_vehicle, dh, p.vehicle_object.WS_min, p.vehicle_object.WS_max,
        half_spaces=vehicle_half_spaces(p, T_wo, frames[k]), margin=p.initial.ws_margin)
        for k in range(len(frames))]


def fidelity_summary(parameters, n_vehicles: int = 4) -> list[str]:
    """Lines for ``python -m study params``: the working-pose trim of each I-AUV and the object preset.

    The swarm's heave thrust is that of ``n_vehicles`` vehicles (the model's own count, the scenario's
    ``vehicles``), not of every row of ``params/grasps.csv``.

    Solves the initial grasp configurations (inverse kinematics, some seconds) and derives the trim
    of each I-AUV from them (:func:`vehicle_trim`).
    """
    from mbs_models.thrusters import max_pure_wrench
    p = parameters
    rho, g = p.environment.rho_w, p.environment.g
    lines = ["working-pose trim (each I-AUV in its initial grasp configuration, vehicle level; params/trim.csv):"]
    for k, sol in enumerate(grasp_configurations(p, None)):
        tr = vehicle_trim(p, sol.q)
        lines.append(
            f"  I-AUV {k + 1}: foam {1e3 * tr.foam_volume.sum():6.2f} L, lead {tr.lead_mass.sum():5.2f} kg; residual trim moment "
            f"roll {tr.residual_moment[0]:+.1e} pitch {tr.residual_moment[1]:+.1e} N m, free-trim angle "
            f"{np.degrees(tr.free_trim_angle):.2e} deg (untrimmed: moment {tr.untrimmed_moment[0]:+.1f} / "
            f"{tr.untrimmed_moment[1]:+.1f} N m, angle {np.degrees(tr.untrimmed_angle):.1f} deg), BG {100 * tr.metacentric_height:.2f} cm"
            f" (blocks centred on the sites; at most {1e3 * tr.foam_capacity.max():.2f} L of foam and "
            f"{tr.lead_capacity.max():.1f} kg of lead fit at a site)")
    obj = object_model(p)
    w = obj.weight_in_water(rho, g)
    up = max_pure_wrench(p.thrusters.H, p.thrusters.max_thrust, [0, 0, -1, 0, 0, 0])
    n = int(n_vehicles)
    lines.append(f"object preset: {obj.name} (construction {obj.construction}, params/object_mass_properties.csv)")
    lines.append(f"  mass {obj.mass:.1f} kg, displaced volume {obj.volume:.4f} m^3, net weight in water {w:.1f} N; "
                 f"heave thrust of {n} vehicles {n * up:.0f} N = {n * up / w:.2f} x net weight")
    lines.append("  added mass [surge, sway, heave] " + ", ".join(f"{x:.1f}" for x in obj.coefficients.added_mass[:3])
                 + " kg; [roll, pitch, yaw] " + ", ".join(f"{x:.1f}" for x in obj.coefficients.added_mass[3:]) + " kg m^2")
    if obj.construction == 2:                     # the open frame: how its net weight hangs on the wall
        from mbs_models.hydro_coefficients import frame_wall_sensitivity
        om = p.object_mass
        dm_dt, t_neutral = frame_wall_sensitivity(p.object.length, p.object.breadth, p.object.height,
                                                  om.frame_member_diameter, om.frame_member_wall,
                                                  om.frame_material_density, rho)
        lines.append(f"  wall-thickness sensitivity: {dm_dt * g * 1e-3:.0f} N of net weight per mm of wall "
                     f"(wall {om.frame_member_wall * 1e3:g} mm); neutrally buoyant at {t_neutral * 1e3:.3f} mm")
    lines.append(f"  source: {obj.source}")
    return lines


def build_system(parameters, n_vehicles: int = 4, hydrodynamics: bool = True, hydrostatics: bool = True,
                 object_position=(0.0, 0.0, 0.0), object_yaw: float = 0.0, trim: bool = True,
                 grasp: bool = True) -> Model:
    """Build and assemble the Exudyn model of ``n_vehicles`` I-AUVs carrying the object.

    Parameters
    ----------
    parameters : study.parameters.Parameters
        Validated parameter tables (``study.load_parameters()``).
    n_vehicles : int
        1 to 4 (vehicle k grips corner grasp k of ``params/grasps.csv``), 6 or 8 (the corners and
        the long-face grasps of that layout, :meth:`study.parameters.Grasps.rows`).
    hydrodynamics : bool
        False turns added mass, Coriolis-centripetal added-mass terms and damping off.
    hydrostatics : bool
        False turns weight and buoyancy off (free-floating physics tests).
    object_position : (3,) world position of the object centre [m] (NED).
    object_yaw : float, object heading [rad].
    trim : bool
        True (default): each I-AUV carries the foam and lead derived for its grasp configuration
        (:func:`vehicle_trim`, ``params/trim.csv``); False: the bare hull of
        ``params/vehicle_mass_properties.csv`` (for comparisons).
    grasp : bool
        False leaves the object out and the end-effectors free: released I-AUVs, each in its
        grasp configuration (trim tests).

    Returns
    -------
    Model
    """
    p = parameters
    counts = p.grasps.vehicle_counts
    if not (isinstance(n_vehicles, (int, np.integer)) and int(n_vehicles) in counts):
        raise ValueError(f"build_system: argument 'n_vehicles' must be one of {list(counts)} (the vehicle counts "
                         f"with a grasp layout in params/grasps.csv), got {n_vehicles!r}")
    n_vehicles = int(n_vehicles)
    frames = grasp_frames(p, n_vehicles)
    obj_pos = np.asarray(object_position, dtype=float)
    if obj_pos.shape != (3,) or not np.all(np.isfinite(obj_pos)):
        raise ValueError(f"build_system: argument 'object_position' must be 3 finite numbers, got {object_position!r}")
    if not np.isfinite(object_yaw):
        raise ValueError("build_system: argument 'object_yaw' must be finite")

    g = p.environment.g
    rho = p.environment.rho_w
    gravity = [0.0, 0.0, g] if hydrostatics else [0.0, 0.0, 0.0]
    dh = arm_kin.DHTable.from_parameters(p)
    base_in_vehicle = homogeneous(rpy_to_rotation(p.arm_mounting.base_rpy), p.arm_mounting.base_position)
    T_wo = homogeneous(rot_z(object_yaw), obj_pos)
    lengths, centres = link_geometry(p, dh)
    volumes = displaced_volumes(p)
    vehicle_volume = volumes["vehicle"]
    coeffs = hydro_coefficients_for_bodies(p, lengths)
    kp, kd = _servo_gains(p)

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()

    solutions = grasp_configurations(p, n_vehicles, T_wo)

    hydro_nodes, hydro_sets, hydro_offsets, hydro_names = [], [], [], []

    def add_hydro(node, coef: HydroCoefficients, offset, name):
        hydro_nodes.append(node)
        hydro_sets.append(coef)
        hydro_offsets.append(np.asarray(offset, float))
        hydro_names.append(name)

    def add_buoyancy(body, local_pos, volume):
        if not hydrostatics:
            return None
        mk = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=[float(x) for x in local_pos]))
        return mbs.AddLoad(LoadForceVector(markerNumber=mk, loadVector=[0.0, 0.0, -rho * g * volume], bodyFixed=False))

    # -- object -----------------------------------------------------------------------
    obj_node = obj_body = None
    if grasp:
        obj = object_model(p)
        obj_dict = mbs.CreateRigidBody(
            inertia=RigidBodyInertia(mass=obj.mass, inertiaTensor=obj.inertia),
            referencePosition=list(T_wo[:3, 3]), referenceRotationMatrix=T_wo[:3, :3], gravity=gravity,
            nodeType=exu.NodeType.RotationEulerParameters, returnDict=True)
        obj_node, obj_body = obj_dict["nodeNumber"], obj_dict["bodyNumber"]
        add_buoyancy(obj_body, [0, 0, 0], obj.volume)
        add_hydro(obj_node, coeffs["object"], [0, 0, 0], ("object", 0))

    vehicles, arms, welds = [], [], []
    r_G0 = np.asarray(p.vehicle_mass.r_G, float)
    r_B0 = np.asarray(p.vehicle_mass.r_B, float)          # bare hull: its centre of buoyancy is the hydrodynamic centre
    trims = [vehicle_trim(p, sol.q, dh, base_in_vehicle) for sol in solutions] if trim else None
    for k, sol in enumerate(solutions):
        T_wv = sol.T_world_vehicle
        Rv = T_wv[:3, :3]
        if trims is None:
            r_G, r_B, vol_k = r_G0, r_B0, vehicle_volume
            inertia_k = InertiaCuboid(p.vehicle.mass / (p.vehicle.length * p.vehicle.breadth * p.vehicle.height),
                                      [p.vehicle.length, p.vehicle.breadth, p.vehicle.height])
        else:
            tr = trims[k]
            r_G, r_B, vol_k = tr.r_G, tr.r_B, tr.volume
            inertia_k = RigidBodyInertia(mass=tr.mass, inertiaTensor=tr.inertia)
        vd = mbs.CreateRigidBody(
            inertia=inertia_k,
            referencePosition=list(T_wv[:3, 3] + Rv @ r_G), referenceRotationMatrix=Rv, gravity=gravity,
            nodeType=exu.NodeType.RotationEulerParameters, returnDict=True)
        vnode, vbody = vd["nodeNumber"], vd["bodyNumber"]
        frame_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=vbody, localPosition=list(-r_G)))
        f_load = mbs.AddLoad(LoadForceVector(markerNumber=frame_marker, loadVector=[0.0, 0.0, 0.0], bodyFixed=True))
        t_load = mbs.AddLoad(LoadTorqueVector(markerNumber=frame_marker, loadVector=[0.0, 0.0, 0.0], bodyFixed=True))
        add_buoyancy(vbody, r_B - r_G, vol_k)
        add_hydro(vnode, coeffs["vehicle"], r_B0 - r_G, ("vehicle", k))
        vehicles.append(VehicleItems(vnode, vbody, frame_marker, f_load, t_load, r_G.copy()))

        base_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=vbody, localHT=homogeneous(
            base_in_vehicle[:3, :3], base_in_vehicle[:3, 3] - r_G)))
        arm_items = add_arm(mbs, p, dh, sol.q, T_wv @ base_in_vehicle, base_marker, gravity, (kp, kd),
                            add_buoyancy, lambda node, i, k=k: add_hydro(node, coeffs[f"link{i + 1}"], [0, 0, 0], ("link", k, i)))
        if grasp:
            grasp_marker = mbs.AddMarker(MarkerBodyRigid(bodyNumber=obj_body, localHT=frames[k]))
            welds.append(mbs.AddObject(ObjectJointGeneric(
                markerNumbers=[arm_items.ee_marker, grasp_marker], constrainedAxes=[1, 1, 1, 1, 1, 1],
                visualization=VObjectJointGeneric(show=False))))
        arms.append(arm_items)

    hydro = None
    if hydrodynamics:
        hydro = HydroLoads(
            mbs, hydro_nodes,
            added_mass=[c.added_mass for c in hydro_sets],
            linear_damping=[c.linear_damping for c in hydro_sets],
            quadratic_damping=[c.quadratic_damping for c in hydro_sets],
            centre_offsets=hydro_offsets, current=p.environment.current)

    model = Model(SC=SC, mbs=mbs, parameters=p, vehicles=vehicles, arms=arms, object_node=obj_node,
                  object_body=obj_body, grasp_joints=welds, hydro=hydro, hydro_bodies=hydro_names,
                  initial=solutions, dh=dh, base_in_vehicle=base_in_vehicle, T_world_object0=T_wo,
                  joint_servo_gains=(kp, kd),
                  volumes=volumes, trims=trims)
    mbs.SetPreStepUserFunction(model._prestep)
    mbs.Assemble()
    if hydro is not None:
        hydro.bind(mbs)
    return model
