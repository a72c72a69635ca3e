"""Tests of the discrete controllers in ``study.vehicle.controllers`` (paper sec. 3.2, Fig. 13-14, eq. 32-37)."""
from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import linprog

from mbs_models.arm import (
    DHTable,
    forward_kinematics,
    geometric_jacobian,
    manipulability,
    manipulability_gradient,
    pose_error,
)
from study.parameters.control import SCHEMA, TABLE_FILE, ControlParameters
from study.vehicle.controllers import (
    PID,
    ArmController,
    ThrusterAllocator,
    VehicleController,
    rotation_to_rpy,
    wrap_angle,
)
from study.world.thrusters import ThrusterDynamics
from study.parameters import read_symbol_table, rpy_to_matrix
from study.paths import PARAMS_DIR

# Design plant of the gains (see the module docstring and params/control.csv).
DESIGN_INERTIA = np.array([400.0, 400.0, 400.0])  # attitude design: per-vehicle share of the welded assembly [kg m^2]
FREE_IAUV_INERTIA = np.array([30.0, 40.0, 30.0])  # one I-AUV alone (hull, arm, added), the lightest case [kg m^2]
DESIGN_MASS = 350.0                              # free I-AUV incl. arm and added mass [kg]
HYDRO_TIME_CONSTANT = 20.0                       # params/hydrodynamics.csv linear_damping_time_constant [s]


@pytest.fixture(scope="module")
def ctrl() -> ControlParameters:
    return ControlParameters.from_values(read_symbol_table(PARAMS_DIR / TABLE_FILE, SCHEMA))


@pytest.fixture(scope="module")
def dh(params) -> DHTable:
    return DHTable.from_parameters(params)


@pytest.fixture(scope="module")
def allocator(params) -> ThrusterAllocator:
    return ThrusterAllocator(params.thrusters.H, params.thrusters.max_thrust)


# ----------------------------------------------------------------------------
# parameter table
# ----------------------------------------------------------------------------
def test_table_sources_and_values(ctrl):
    with open(PARAMS_DIR / TABLE_FILE, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["symbol"] for r in rows] == list(SCHEMA)
    for r in rows:
        assert r["source"] == "paper sec. 2.2" or r["source"].startswith("assumed: "), r
    assert ctrl.dt == 0.1
    np.testing.assert_array_equal(ctrl.kp_att, [ctrl.kp_roll, ctrl.kp_pitch, ctrl.kp_yaw])
    assert ControlParameters.from_table() == ctrl


def test_from_values_rejects_bad_input(ctrl):
    values = dataclasses.asdict(ctrl)
    with pytest.raises(ValueError, match="missing"):
        ControlParameters.from_values({k: v for k, v in values.items() if k != "kp_roll"})
    with pytest.raises(ValueError, match="unknown"):
        ControlParameters.from_values({**values, "kp_surge": 1.0})
    with pytest.raises(ValueError, match="rule"):
        ControlParameters.from_values({**values, "dt": -0.1})


def test_gains_follow_the_stated_design(ctrl):
    """kp = I w^2, kd = 2 I w, ki = kp w / 10 with w = 0.5 rad/s (attitude, I = assembly share), 0.3 rad/s (position)."""
    w = 0.5
    np.testing.assert_allclose(ctrl.kp_att, DESIGN_INERTIA * w**2)
    np.testing.assert_allclose(ctrl.kd_att, 2.0 * DESIGN_INERTIA * w)
    np.testing.assert_allclose(ctrl.ki_att, ctrl.kp_att * w / 10.0)
    wp = 0.3
    assert ctrl.kp_pos == pytest.approx(DESIGN_MASS * wp**2, rel=0.05)     # 31.5 rounded down
    assert ctrl.kd_pos == pytest.approx(2.0 * DESIGN_MASS * wp)
    assert ctrl.ki_pos == pytest.approx(ctrl.kp_pos * wp / 10.0)


# ----------------------------------------------------------------------------
# angle helpers
# ----------------------------------------------------------------------------
def test_wrap_angle_interval():
    x = np.array([np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 0.1, 2 * np.pi - 0.1, -np.pi + 1e-9])
    y = wrap_angle(x)
    np.testing.assert_allclose(y, [np.pi, np.pi, np.pi, np.pi, 0.1, -0.1, -np.pi + 1e-9], atol=1e-12)
    assert np.all((y > -np.pi) & (y <= np.pi))


def test_rotation_to_rpy_roundtrip(rng):
    for _ in range(20):
        rpy = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        np.testing.assert_allclose(rotation_to_rpy(rpy_to_matrix(rpy)), rpy, atol=1e-12)


# ----------------------------------------------------------------------------
# PID on a rigid body, at the 0.1 s zero-order hold
# ----------------------------------------------------------------------------
def _simulate_axis(pid: PID, inertia: float, damping: float, setpoint: float, t_end: float,
                   disturbance: float = 0.0, tau_thruster: float = 0.15, substeps: int = 20,
                   offset: float = 0.0):
    """One axis ``I x'' + d x' = u_actual + disturbance`` from rest at ``offset`` to
    ``offset + setpoint``; PID output held over dt, first-order thruster lag."""
    dt = pid.dt
    lag = ThrusterDynamics([tau_thruster], dt)
    # exact discretisation of the rigid body over a substep with the force held
    h = dt / substeps
    A = np.array([[0.0, 1.0], [0.0, -damping / inertia]])
    B = np.array([[0.0], [1.0 / inertia]])
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = A * h, B * h
    E = expm(M)
    Ad, Bd = E[:2, :2], E[:2, 2]
    x = np.zeros(2)
    out = []
    for _ in range(int(round(t_end / dt))):
        u = pid.step([offset + setpoint], [offset + x[0]], rate=[x[1]])[0]
        for _ in range(substeps):
            f = lag.step([u], h)[0] + disturbance   # thrust at the end of the substep (close enough)
            x = Ad @ x + Bd * f
        out.append(x[0])
    return offset + np.array(out)


@pytest.mark.parametrize("factor", [0.5, 1.0, 2.0])
def test_position_pid_step_response_settles(ctrl, factor):
    """Mass + added mass with linear damping, PID at the 0.1 s hold, thruster lag; 1 m step."""
    m = DESIGN_MASS * factor
    pid = PID(ctrl.kp_pos, ctrl.ki_pos, ctrl.kd_pos, ctrl.dt, integral_limit=ctrl.pos_integral_limit,
              setpoint_weight=ctrl.setpoint_weight, n=1)
    y = _simulate_axis(pid, m, damping=m / HYDRO_TIME_CONSTANT, setpoint=1.0, t_end=150.0)
    t = ctrl.dt * np.arange(1, y.size + 1)
    assert y.max() < 1.05                                    # small overshoot
    assert np.all(np.abs(y[t >= 60.0] - 1.0) < 0.02)         # inside a 2 % band after 60 s
    assert abs(y[-1] - 1.0) < 1e-3


def test_setpoint_weight_removes_overshoot_and_is_origin_free(ctrl):
    def run(b, start):
        pid = PID(ctrl.kp_pos, ctrl.ki_pos, ctrl.kd_pos, ctrl.dt, setpoint_weight=b, n=1)
        pid.step([start], [start], rate=[0.0])               # prefilter state starts here
        return _simulate_axis(pid, DESIGN_MASS, DESIGN_MASS / HYDRO_TIME_CONSTANT, 1.0, 100.0, offset=start)
    plain, weighted = run(1.0, 0.0), run(ctrl.setpoint_weight, 0.0)
    assert plain.max() > 1.1 and weighted.max() < 1.02
    np.testing.assert_allclose(run(ctrl.setpoint_weight, 100.0) - 100.0, weighted, atol=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_attitude_pid_step_and_disturbance(ctrl, axis):
    inertia = DESIGN_INERTIA[axis]
    pid = PID(ctrl.kp_att[axis], ctrl.ki_att[axis], ctrl.kd_att[axis], ctrl.dt,
              integral_limit=ctrl.att_integral_limit, wrap=True, setpoint_weight=ctrl.setpoint_weight, n=1)
    y = _simulate_axis(pid, inertia, damping=0.0, setpoint=0.2, t_end=60.0)
    t = ctrl.dt * np.arange(1, y.size + 1)
    assert y.max() < 0.2 * 1.03
    assert np.all(np.abs(y[t >= 25.0] - 0.2) < 0.2 * 0.02)
    # a constant 5 N m disturbance is removed by the integrator, which stays inside its limit
    pid.reset()
    y = _simulate_axis(pid, inertia, damping=0.0, setpoint=0.0, t_end=200.0, disturbance=5.0)
    assert abs(y[-1]) < 2e-3
    assert abs(pid.i_term[0] + 5.0) < 0.05


def _closed_loop_matrix(pid: PID, inertia: float, damping: float, tau_thruster: float):
    """One-period map of (angle, rate, thrust, integral) through the PID object, built by columns."""
    dt = pid.dt
    A = np.array([[0.0, 1.0, 0.0], [0.0, -damping / inertia, 1.0 / inertia], [0.0, 0.0, -1.0 / tau_thruster]])
    B = np.array([[0.0], [0.0], [1.0 / tau_thruster]])
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3:] = A * dt, B * dt
    E = expm(M)
    Ad, Bd = E[:3, :3], E[:3, 3]
    F = np.empty((4, 4))
    for j in range(4):
        s = np.zeros(4)
        s[j] = 1.0
        pid.reset(integral=[s[3]])
        u = pid.step([0.0], [s[0]], rate=[s[1]])[0]
        F[:3, j] = Ad @ s[:3] + Bd * u
        F[3, j] = pid.integral[0]
    return F


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_attitude_loop_discrete_stability_over_inertia_range(ctrl, params, axis):
    """Spectral radius < 1 at dt with ZOH and thruster lag: from a free I-AUV (the lightest case)
    undamped up to 15 I_d, and up to 300 I_d with the linear hydrodynamic damping."""
    # no set-point weight here: the prefilter acts on the set-point only, the feedback map is the same
    pid = PID(ctrl.kp_att[axis], ctrl.ki_att[axis], ctrl.kd_att[axis], ctrl.dt, n=1)
    tau = float(np.max(params.thrusters.time_constant))
    for factor in (FREE_IAUV_INERTIA[axis] / DESIGN_INERTIA[axis], 0.25, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0):
        F = _closed_loop_matrix(pid, DESIGN_INERTIA[axis] * factor, 0.0, tau)
        assert np.max(np.abs(np.linalg.eigvals(F))) < 1.0 - 1e-5, factor
    for factor in (FREE_IAUV_INERTIA[axis] / DESIGN_INERTIA[axis], 0.25, 1.0, 10.0, 50.0, 100.0, 300.0):
        inertia = DESIGN_INERTIA[axis] * factor
        F = _closed_loop_matrix(pid, inertia, inertia / HYDRO_TIME_CONSTANT, tau)
        assert np.max(np.abs(np.linalg.eigvals(F))) < 1.0, factor
    # at the design inertia the poles are where the continuous design puts them: the slow
    # integral pole at 0.133 omega (omega = 0.5 rad/s), every other one faster than 0.5 omega
    F = _closed_loop_matrix(pid, DESIGN_INERTIA[axis], 0.0, tau)
    rates = np.sort(-np.log(np.abs(np.linalg.eigvals(F))) / ctrl.dt)
    assert rates[0] == pytest.approx(0.133 * 0.5, rel=0.05)
    assert rates[1] > 0.25


def test_position_loop_discrete_stability(ctrl, params):
    pid = PID(ctrl.kp_pos, ctrl.ki_pos, ctrl.kd_pos, ctrl.dt, n=1)
    tau = float(np.max(params.thrusters.time_constant))
    for factor in (0.3, 0.5, 1.0, 2.0, 5.0, 10.0):
        F = _closed_loop_matrix(pid, DESIGN_MASS * factor, 0.0, tau)
        assert np.max(np.abs(np.linalg.eigvals(F))) < 1.0 - 1e-5, factor


def test_pid_anti_windup_and_freeze(ctrl):
    pid = PID(ctrl.kp_pos, ctrl.ki_pos, ctrl.kd_pos, ctrl.dt, integral_limit=ctrl.pos_integral_limit, n=3)
    for _ in range(5000):                                   # plant stuck: persistent error of 1 m
        u = pid.step([1.0, -1.0, 0.0], [0.0, 0.0, 0.0], rate=[0.0, 0.0, 0.0])
    np.testing.assert_allclose(pid.i_term, [ctrl.pos_integral_limit, -ctrl.pos_integral_limit, 0.0])
    np.testing.assert_allclose(u, pid.p_term + pid.i_term)
    # once the error changes sign the integral unwinds at once (no stored excess)
    pid.step([0.0, 0.0, 0.0], [1.0, -1.0, 0.0], rate=[0.0, 0.0, 0.0])
    assert abs(pid.i_term[0]) < ctrl.pos_integral_limit
    z = pid.integral.copy()
    pid.step([5.0, 5.0, 5.0], [0.0, 0.0, 0.0], integrate=False)
    np.testing.assert_array_equal(pid.integral, z)


def test_pid_derivative_on_measurement_and_wrap():
    pid = PID(1.0, 0.0, 2.0, 0.1, wrap=True, n=1)
    pid.step([0.0], [np.pi - 0.01])
    u = pid.step([0.0], [-np.pi + 0.01])                   # crossed +-pi by 0.02 rad in 0.1 s
    assert pid.d_term[0] == pytest.approx(-2.0 * 0.2)
    assert pid.p_term[0] == pytest.approx(np.pi - 0.01)    # error wrapped into (-pi, pi]
    assert u == pytest.approx(pid.p_term + pid.d_term)
    # a set-point step gives no derivative kick
    pid = PID(1.0, 0.0, 2.0, 0.1, n=1)
    pid.step([0.0], [0.0])
    pid.step([1.0], [0.0])
    assert pid.d_term[0] == 0.0


# ----------------------------------------------------------------------------
# vehicle controller (Fig. 13)
# ----------------------------------------------------------------------------
def test_transport_mode_rotates_potential_force(ctrl):
    vc = VehicleController(ctrl)
    rpy = np.array([0.1, -0.2, 2.5])
    R = rpy_to_matrix(rpy)
    f = np.array([10.0, -20.0, 5.0])
    w = vc.step("transport", R, np.zeros(3), rpy_setpoint=rpy, force_world=f)
    np.testing.assert_allclose(w[:3], R.T @ f, atol=1e-12)
    np.testing.assert_allclose(w[3:], 0.0, atol=1e-12)
    np.testing.assert_allclose(R @ w[:3], f, atol=1e-12)


def test_attitude_moment_signs_and_yaw_wrap(ctrl):
    vc = VehicleController(ctrl)
    w = vc.step("transport", np.eye(3), np.zeros(3), rpy_setpoint=[0.1, 0.0, 0.0], force_world=np.zeros(3))
    b = ctrl.setpoint_weight                            # first error weighted by the prefilter
    assert w[3] == pytest.approx((ctrl.kp_roll + ctrl.ki_roll * ctrl.dt) * b * 0.1)
    np.testing.assert_allclose(w[4:], 0.0, atol=1e-12)
    vc.reset()
    w = vc.step("transport", rpy_to_matrix([0, 0, -np.pi + 0.01]), np.zeros(3),
                rpy_setpoint=[0, 0, np.pi - 0.01], force_world=np.zeros(3))
    assert w[5] == pytest.approx(-(ctrl.kp_yaw + ctrl.ki_yaw * ctrl.dt) * b * 0.02)   # short way round
    vc.reset()
    w = vc.step("transport", np.eye(3), np.array([0.0, 0.0, 0.1]), rpy_setpoint=[0, 0, 0],
                force_world=np.zeros(3))
    assert w[5] == pytest.approx(-ctrl.kd_yaw * 0.1)                               # gyro damping


def test_position_mode_pushes_towards_setpoint(ctrl):
    vc = VehicleController(ctrl)
    R = rpy_to_matrix([0.0, 0.0, np.pi / 2])               # heading east
    w = vc.step("position", R, np.zeros(3), rpy_setpoint=[0, 0, np.pi / 2],
                position_est=[0.0, 0.0, 0.0], position_setpoint=[1.0, 0.0, 0.0], velocity_est=np.zeros(3))
    f_world = R @ w[:3]
    b = ctrl.setpoint_weight
    assert f_world[0] == pytest.approx((ctrl.kp_pos + ctrl.ki_pos * ctrl.dt) * b)   # north, i.e. body -y
    assert w[1] < 0 and abs(w[0]) < 1e-12
    with pytest.raises(ValueError):
        vc.step("transport", R, np.zeros(3), rpy_setpoint=[0, 0, 0])
    with pytest.raises(ValueError):
        vc.step("hover", R, np.zeros(3), rpy_setpoint=[0, 0, 0], force_world=np.zeros(3))


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def test_vehicle_chain_on_rigid_body_converges(ctrl, params, allocator):
    """Controller -> allocator -> thruster lag -> free rigid body: 6-DOF approach from a large error."""
    H = params.thrusters.H
    inertia = np.diag(DESIGN_INERTIA)
    mass = DESIGN_MASS
    vc = VehicleController(ctrl)
    lag = ThrusterDynamics(params.thrusters.time_constant, ctrl.dt, H=H)
    R = rpy_to_matrix([0.4, -0.3, 1.0])
    p, v, om = np.array([2.0, -1.5, 1.0]), np.zeros(3), np.zeros(3)
    target_rpy = np.array([0.0, 0.0, -0.5])
    sub = 10
    h = ctrl.dt / sub
    for _ in range(1500):
        wrench = vc.step("position", R, om, rpy_setpoint=target_rpy, position_est=p,
                         position_setpoint=np.zeros(3), velocity_est=v)
        S, achieved = allocator(wrench)
        assert np.all(np.abs(S) <= params.thrusters.max_thrust + 1e-9)
        for _ in range(sub):
            lag.step(S, h)
            tau = lag.wrench()
            v = v + h * (R @ tau[:3] - v * mass / HYDRO_TIME_CONSTANT) / mass
            p = p + h * v
            om = om + h * np.linalg.solve(inertia, tau[3:] - np.cross(om, inertia @ om)
                                          - om * DESIGN_INERTIA / HYDRO_TIME_CONSTANT)
            R = R @ expm(_skew(om * h))
    assert np.linalg.norm(p) < 0.02
    assert np.max(np.abs(wrap_angle(rotation_to_rpy(R) - target_rpy))) < 0.01


# ----------------------------------------------------------------------------
# thruster allocation (tau = H S)
# ----------------------------------------------------------------------------
def _producible(H, smax, tau) -> bool:
    res = linprog(np.zeros(H.shape[1]), A_eq=H, b_eq=tau, bounds=[(-m, m) for m in smax], method="highs")
    return res.status == 0


def test_feasible_demand_reproduced(allocator, params, rng):
    H, smax = params.thrusters.H, params.thrusters.max_thrust
    for _ in range(200):
        tau = rng.normal(size=6) * [40, 40, 40, 8, 10, 15]
        S, achieved = allocator(tau)
        if np.all(np.abs(allocator.H_pinv @ tau) <= smax):
            np.testing.assert_allclose(H @ S, tau, atol=1e-9)
            assert not allocator.saturated
        np.testing.assert_allclose(achieved, H @ S, atol=1e-12)


def test_nullspace_extends_the_feasible_set(allocator, params):
    """[Fz, Mx, My] = [200, -40, 50] needs S_5..8 = (-100, 100, 100, 100): the minimum-norm
    solution exceeds 100 N, the allocator finds the exact one through the null space of H."""
    H, smax = params.thrusters.H, params.thrusters.max_thrust
    tau = np.array([0.0, 0.0, 200.0, -40.0, 50.0, 0.0])
    assert np.max(np.abs(allocator.H_pinv @ tau)) > 100.0
    S, achieved = allocator(tau)
    np.testing.assert_allclose(achieved, tau, atol=1e-9)
    assert np.all(np.abs(S) <= smax) and not allocator.saturated
    # continuity across the boundary of the minimum-norm region
    base = tau * (100.0 / np.max(np.abs(allocator.H_pinv @ tau)))
    S_in, _ = allocator(base * (1 - 1e-7))
    S_out, _ = allocator(base * (1 + 1e-7))
    np.testing.assert_allclose(S_in, S_out, atol=1e-4)


def test_saturation_and_torque_priority(allocator, params, rng):
    H, smax = params.thrusters.H, params.thrusters.max_thrust
    n_force_scaled = n_torque_scaled = 0
    for _ in range(300):
        tau = rng.normal(size=6) * [250, 250, 300, 40, 50, 80]
        S, achieved = allocator(tau)
        assert np.all(np.abs(S) <= smax)                                   # (a) saturation
        np.testing.assert_allclose(achieved, H @ S, atol=1e-12)
        torque_alone = np.concatenate([np.zeros(3), tau[3:]])
        if _producible(H, smax, tau):
            np.testing.assert_allclose(achieved, tau, atol=1e-7)
        elif _producible(H, smax, torque_alone):                           # (b) torque kept exactly
            n_force_scaled += 1
            np.testing.assert_allclose(achieved[3:], tau[3:], atol=1e-7)
            s = allocator.force_scale
            assert 0.0 <= s < 1.0
            np.testing.assert_allclose(achieved[:3], s * tau[:3], atol=1e-7)  # force keeps its direction
            more = np.concatenate([(s + 1e-3) * tau[:3], tau[3:]])
            assert not _producible(H, smax, more)                          # and is as large as possible
        else:                                                              # torque alone infeasible
            n_torque_scaled += 1
            c = allocator.torque_scale
            np.testing.assert_allclose(achieved, np.concatenate([np.zeros(3), c * tau[3:]]), atol=1e-7)
            assert not _producible(H, smax, (c + 1e-3) * torque_alone)
    assert n_force_scaled > 20 and n_torque_scaled > 5                     # both branches exercised


def test_allocator_rejects_bad_input(params):
    with pytest.raises(ValueError):
        ThrusterAllocator(params.thrusters.H[:5], params.thrusters.max_thrust)
    with pytest.raises(ValueError):
        ThrusterAllocator(params.thrusters.H, -params.thrusters.max_thrust)


# ----------------------------------------------------------------------------
# thruster dynamics
# ----------------------------------------------------------------------------
def test_thruster_lag_step_response(ctrl, params):
    tc = params.thrusters.time_constant
    H = params.thrusters.H
    lag = ThrusterDynamics(tc, ctrl.dt, H=H)
    cmd = np.full(tc.size, 50.0)
    history = np.array([lag.step(cmd) for _ in range(30)])
    t = ctrl.dt * np.arange(1, 31)
    np.testing.assert_allclose(history, 50.0 * (1 - np.exp(-t[:, None] / tc)), rtol=1e-12)
    first = t[np.argmax(history[:, 0] >= 50.0 * (1 - np.exp(-1.0)))]
    assert abs(first - tc[0]) <= ctrl.dt                                   # 63 % at tau, within one dt
    np.testing.assert_allclose(lag.wrench(), H @ lag.thrust)
    # sub-stepping gives the same exact result
    a, b = ThrusterDynamics(tc, ctrl.dt), ThrusterDynamics(tc, ctrl.dt)
    a.step(cmd)
    for _ in range(10):
        b.step(cmd, ctrl.dt / 10)
    np.testing.assert_allclose(a.thrust, b.thrust, rtol=1e-12)


# ----------------------------------------------------------------------------
# arm controller (CLIK, Fig. 14, eq. 32-37)
# ----------------------------------------------------------------------------
Q_GRASP = np.array([-2.32, 0.11, 0.69, -2.85, -2.55, 1.46, -0.78])   # near the initial grasp of vehicle 1


def test_clik_tracks_target(ctrl, dh, rng):
    T_des = forward_kinematics(Q_GRASP, dh)
    arm = ArmController(dh, ctrl)
    q = Q_GRASP + rng.normal(scale=0.05, size=7)
    n_steps = 0
    for n_steps in range(1, 101):
        q_ref, qdot = arm.step(q, T_des)
        np.testing.assert_allclose(q_ref, q + qdot * ctrl.dt)              # q_ref started at q
        q = q_ref                                                          # ideal servo
        e = pose_error(forward_kinematics(q, dh), T_des)
        if np.max(np.abs(e[:3])) < 1e-6 and np.max(np.abs(e[3:])) < 1e-6:
            break
    assert n_steps <= 80


def test_clik_rate_limit(ctrl, dh):
    T_des = forward_kinematics(Q_GRASP, dh)
    arm = ArmController(dh, ctrl)
    q = Q_GRASP + 0.5
    raw = dataclasses.replace(ctrl, joint_rate_limit=1e9)
    unlimited = ArmController(dh, raw).joint_rates(q, T_des)
    q_ref, qdot = arm.step(q, T_des)
    assert np.max(np.abs(qdot)) == pytest.approx(ctrl.joint_rate_limit)
    np.testing.assert_allclose(qdot / np.linalg.norm(qdot), unlimited / np.linalg.norm(unlimited))


def test_clik_damped_inverse_form(ctrl, dh, rng):
    """Without the null-space term, qdot = J^T (J J^T + k^2 I)^-1 K e (eq. 37)."""
    T_des = forward_kinematics(Q_GRASP, dh)
    q = Q_GRASP + rng.normal(scale=0.01, size=7)
    arm = ArmController(dh, dataclasses.replace(ctrl, clik_k0=0.0))
    qdot = arm.joint_rates(q, T_des)
    J = geometric_jacobian(q, dh)
    e = pose_error(forward_kinematics(q, dh), T_des)
    k = ctrl.clik_damping
    expected = J.T @ np.linalg.solve(J @ J.T + k**2 * np.eye(6), ctrl.clik_gain * e)
    np.testing.assert_allclose(qdot, expected, rtol=1e-10, atol=1e-14)


def _low_manipulability_start(dh, rng):
    """A seeded configuration whose projected manipulability gradient is not negligible."""
    while True:
        q = rng.uniform(-np.pi, np.pi, 7)
        J = geometric_jacobian(q, dh)
        N = np.linalg.svd(J)[2][6:].T
        if np.linalg.norm(N.T @ manipulability_gradient(q, dh)) > 2e-3:
            return q


@pytest.mark.parametrize("nullspace, damping", [("exact", None), ("damped", 1e-3)])
def test_nullspace_raises_manipulability_keeping_the_pose(ctrl, dh, rng, nullspace, damping):
    q = _low_manipulability_start(dh, rng)
    T_des = forward_kinematics(q, dh)                      # target already met
    c = ctrl if damping is None else dataclasses.replace(ctrl, clik_damping=damping)
    arm = ArmController(dh, c, nullspace=nullspace)
    w = [manipulability(q, dh)]
    for _ in range(300):
        q, _ = arm.step(q, T_des)
        e = pose_error(forward_kinematics(q, dh), T_des)
        assert np.max(np.abs(e)) < 1e-6
        w.append(manipulability(q, dh))
    w = np.array(w)
    assert np.all(np.diff(w) > -1e-12)
    assert w[-1] > w[0] * 1.02


def test_arm_controller_max_lead_and_reset(ctrl, dh):
    T_des = forward_kinematics(Q_GRASP, dh)
    arm = ArmController(dh, ctrl, max_lead=0.01)
    q = Q_GRASP + 0.2                                      # welded: the measurement does not follow
    for _ in range(50):
        q_ref, _ = arm.step(q, T_des)
    assert np.max(np.abs(q_ref - q)) <= 0.01 + 1e-15
    arm.reset(q_ref=Q_GRASP)
    np.testing.assert_array_equal(arm.q_ref, Q_GRASP)
