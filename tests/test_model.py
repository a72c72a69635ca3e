"""Tests that prove the multibody model: structure, kinematics, physics."""
from __future__ import annotations

import numpy as np
import pytest
import exudyn as exu

from mbs_models import arm as arm_kin
from mbs_models import build_system
from mbs_models.system import (ArmItems, add_arm, build_single_body, grasp_frames, homogeneous,
                               rot_x, rot_z)
from exudyn.itemInterface import MarkerBodyRigid, ObjectGround

OVT = exu.OutputVariableType


@pytest.fixture(scope="module")
def model(params):
    return build_system(params)


def test_four_vehicle_system_has_34_dof_and_no_redundant_constraints(model):
    info = model.mbs.ComputeSystemDegreeOfFreedom()
    assert info["degreeOfFreedom"] == 34, f"degrees of freedom: expected 34, got {info}"
    assert info["redundantConstraints"] == 0, f"redundant constraints: expected 0, got {info}"
    assert len(model.arms) == 4 and all(len(a.bodies) == 7 for a in model.arms), "4 arms of 7 links expected"
    assert model.hydro is not None and len(model.hydro.nodes) == 33, "hydrodynamics must act on all 33 bodies"


def test_every_joint_and_grasp_satisfied_at_t0(model):
    v = model.constraint_violation()
    for key, val in v.items():
        assert val < 1e-10, f"constraint '{key}' violated at t=0 by {val:.3e} (tolerance 1e-10)"


def test_initial_configuration_respects_workspace_and_separation(model, params):
    ws_min, ws_max = params.vehicle_object.WS_min, params.vehicle_object.WS_max
    for i, sol in enumerate(model.initial):
        T_ee = model.end_effector_pose(i)
        d = np.linalg.norm(T_ee[:3, 3] - model.vehicle_pose(i)[:3, 3])
        assert ws_min < d < ws_max, f"vehicle {i+1}: end-effector distance {d:.3f} m outside [{ws_min}, {ws_max}] (Table 2)"
        assert sol.manipulability > 1e-3, f"vehicle {i+1}: manipulability {sol.manipulability:.2e} near a singularity (eq. 36)"
        R = model.vehicle_pose(i)[:3, :3]
        assert abs(R[2, 2] - 1) < 1e-10, f"vehicle {i+1} not level at t=0"
    pos = np.array([model.vehicle_pose(i)[:3, 3] for i in range(4)])
    dmin = min(np.linalg.norm(pos[i] - pos[j]) for i in range(4) for j in range(i + 1, 4))
    assert dmin >= params.vehicle_vehicle.d_c, f"closest vehicles {dmin:.3f} m apart, d_c = {params.vehicle_vehicle.d_c} m (Table 1)"


def _fixed_arm(params, q, gravity=(0, 0, 0)):
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    dh = arm_kin.DHTable.from_parameters(params)
    T_wb = homogeneous(rot_z(0.3) @ rot_x(0.2), [1.0, -0.5, 3.0])
    ground = mbs.AddObject(ObjectGround())
    base = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localHT=T_wb))
    kp, kd = params.joint_servo.stiffness, params.joint_servo.damping
    arm = add_arm(mbs, params, dh, q, T_wb, base, list(gravity), (kp, kd))
    mbs.Assemble()
    return SC, mbs, dh, T_wb, arm


def _last_link_frame(mbs, arm: ArmItems):
    b = arm.bodies[-1]
    R = np.array(mbs.GetObjectOutputBody(b, OVT.RotationMatrix, [0, 0, 0])).reshape(3, 3)
    p = np.array(mbs.GetObjectOutputBody(b, OVT.Position, [0, 0, 0]))
    return homogeneous(R, p) @ arm.link_local_frames[-1]


def test_forward_kinematics_equals_last_link_body_pose(params, rng):
    """At random joint vectors (placement), and after Exudyn moved the joints (dynamics)."""
    for _ in range(3):
        q0 = rng.uniform(-2.5, 2.5, 7)
        SC, mbs, dh, T_wb, arm = _fixed_arm(params, q0)
        err = np.abs(_last_link_frame(mbs, arm) - T_wb @ arm_kin.forward_kinematics(q0, dh)).max()
        assert err < 1e-9, f"FK vs Exudyn last link at placement: {err:.2e} (tolerance 1e-9)"
        # drive the servos to another joint vector and compare FK of Exudyn's own joint angles
        q1 = q0 + rng.uniform(-0.5, 0.5, 7)
        for k, s in enumerate(arm.servos):
            mbs.SetObjectParameter(s, "offset", float(q1[k] + dh.theta_offset[k]))
        sim = exu.SimulationSettings()
        sim.timeIntegration.endTime = 0.5
        sim.timeIntegration.numberOfSteps = 250
        sim.solution.file.write = False
        sim.timeIntegration.verboseMode = 0
        sim.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        exu.SolveDynamic(mbs, sim)
        theta = np.array([mbs.GetObjectOutput(j, OVT.Rotation)[2] for j in arm.joints])
        q_exu = theta - dh.theta_offset
        moved = np.abs(q_exu - q0).max()
        assert moved > 0.05, f"joints did not move (max {moved:.3f} rad): the test would be vacuous"
        err = np.abs(_last_link_frame(mbs, arm) - T_wb @ arm_kin.forward_kinematics(q_exu, dh)).max()
        assert err < 1e-9, f"FK(joint angles from Exudyn) vs last link pose after motion: {err:.2e} (tolerance 1e-9)"


def _momentum_and_com(model):
    mbs = model.mbs
    bodies = [model.object_body] + [v.body for v in model.vehicles] + [b for a in model.arms for b in a.bodies]
    m = []
    P = np.zeros(3)
    C = np.zeros(3)
    for b in bodies:
        mass = mbs.GetObjectParameter(b, "mass")
        v = np.array(mbs.GetObjectOutputBody(b, OVT.Velocity, [0, 0, 0]))
        x = np.array(mbs.GetObjectOutputBody(b, OVT.Position, [0, 0, 0]))
        P += mass * v
        C += mass * x
        m.append(mass)
    return P, C / sum(m), sum(m)


@pytest.mark.slow
def test_free_floating_momentum_and_centre_of_mass_constant_under_joint_torques(params):
    """Gravity, buoyancy and fluid off: only internal forces (joint servos, thrust off)."""
    model = build_system(params, hydrodynamics=False, hydrostatics=False)
    P0, C0, M = _momentum_and_com(model)
    rng = np.random.default_rng(7)
    for i in range(4):
        q = model.initial[i].q + rng.uniform(-0.3, 0.3, 7)
        model.set_joint_references(i, q, torque=rng.uniform(-20, 20, 7))
    # At 10 ms: a step of up to 0.3 rad in every servo reference with no fluid damping is far harsher
    # than the mission; at the project's 0.1 s the Newton iteration fails in the first step (measured
    # with Exudyn 1.13.6; 0.05 s and 0.02 s complete), so this conservation check keeps its own step.
    exu.SolveDynamic(model.mbs, model.simulation_settings(2.0, 0.01))
    P1, C1, _ = _momentum_and_com(model)
    moved = max(np.linalg.norm(model.vehicle_pose(i)[:3, 3] - model.initial[i].T_world_vehicle[:3, 3]) for i in range(4))
    assert moved > 1e-3, f"vehicles moved only {moved:.2e} m: internal torques had no effect, test vacuous"
    assert np.linalg.norm(P1 - P0) < 1e-6 * M, f"linear momentum changed by {np.linalg.norm(P1 - P0):.2e} kg m/s"
    assert np.linalg.norm(C1 - C0) < 1e-8, f"centre of mass moved by {np.linalg.norm(C1 - C0):.2e} m"


def _run(sb, end_time, step=None):
    exu.SolveDynamic(sb.mbs, sb.simulation_settings(end_time, step))


def _velocity(sb):
    return np.array(sb.mbs.GetObjectOutputBody(sb.body, OVT.Velocity, [0, 0, 0]))


def test_neutral_body_stays_at_rest(params):
    """Buoyancy equal to weight, CoB above CoG: the vehicle stays put."""
    sb = build_single_body(params, kind="vehicle", volume=params.vehicle.mass / params.environment.rho_w)
    _run(sb, 10.0)
    v = np.linalg.norm(_velocity(sb))
    assert v < 1e-9, f"neutral vehicle drifted at {v:.2e} m/s after 10 s"


@pytest.mark.slow
def test_negatively_buoyant_object_reaches_analytic_terminal_velocity(params):
    sb = build_single_body(params, kind="object")
    p = params
    w = (p.object_mass.mass - p.environment.rho_w * p.object_mass.volume) * p.environment.g
    dl, dq = sb.coefficients.linear_damping[2], sb.coefficients.quadratic_damping[2]
    v_term = (-dl + np.sqrt(dl ** 2 + 4 * dq * w)) / (2 * dq)       # w = dl v + dq v^2
    _run(sb, 120.0)
    vz = _velocity(sb)[2]
    assert abs(vz - v_term) < 0.02 * v_term, f"terminal sink velocity {vz:.4f} m/s vs analytic {v_term:.4f} m/s (2 %)"


@pytest.mark.parametrize("kind", ["vehicle", "link1", "object"])
def test_constant_body_force_gives_initial_acceleration_with_added_mass(params, kind):
    R0 = rot_z(0.6) @ rot_x(0.4)
    for axis in range(3):
        sb = build_single_body(params, kind=kind, hydrostatics=False, rotation=R0)
        F = np.zeros(3)
        F[axis] = 100.0
        from exudyn.itemInterface import LoadForceVector
        sb.mbs.AddLoad(LoadForceVector(markerNumber=sb.marker, loadVector=list(F), bodyFixed=True))
        sb.mbs.Assemble()
        sb.hydro.bind(sb.mbs)
        h = 1e-4
        _run(sb, 10 * h, step=h)
        a_body = (R0.T @ _velocity(sb)) / (10 * h)
        expected = 100.0 / (sb.mass + sb.coefficients.added_mass[axis])
        assert abs(a_body[axis] - expected) < 0.01 * expected, (
            f"{kind}: acceleration along body axis {axis}: {a_body[axis]:.5f} vs F/(m+m_A) = {expected:.5f} m/s^2 (1 %)")


@pytest.mark.slow
def test_free_neutral_body_drifts_with_the_current(params):
    current = np.array([0.3, -0.2, 0.05])
    sb = build_single_body(params, kind="link1", hydrostatics=False, current=current)
    _run(sb, 200.0)
    v = _velocity(sb)
    assert np.linalg.norm(v - current) < 0.02 * np.linalg.norm(current), (
        f"body velocity {v} did not reach the current {current} (2 %) after 200 s")


@pytest.mark.parametrize("kind", ["object", "link1"])
def test_kirchhoff_impulse_conserved_without_damping(params, kind):
    """Damping off, no current, no hydrostatics: the body-plus-fluid impulse is constant (Kirchhoff).

    World linear impulse P = A (m + M_A11) v_b and angular impulse H = A (I + M_A22) w_b + x x P.
    An oblique translation of an anisotropic body makes the Munk moment turn it, so this checks
    the signs of C_A(nu) and of the added-mass frame term, not just their power.
    """
    sb = build_single_body(params, kind=kind, hydrostatics=False, rotation=rot_z(0.3) @ rot_x(0.5),
                           velocity=(0.4, -0.3, 0.2), angular_velocity=(0.05, -0.1, 0.08))
    sb.hydro.linear_damping = np.zeros_like(sb.hydro.linear_damping)
    sb.hydro.quadratic_damping = np.zeros_like(sb.hydro.quadratic_damping)
    sb.hydro.update(sb.mbs)
    m1 = sb.mass + sb.coefficients.added_mass[:3]
    I_tot = sb.inertia + np.diag(sb.coefficients.added_mass[3:])

    def impulses():
        A = np.array(sb.mbs.GetObjectOutputBody(sb.body, OVT.RotationMatrix, [0, 0, 0])).reshape(3, 3)
        x = np.array(sb.mbs.GetObjectOutputBody(sb.body, OVT.Position, [0, 0, 0]))
        vb = A.T @ np.array(sb.mbs.GetObjectOutputBody(sb.body, OVT.Velocity, [0, 0, 0]))
        wb = np.array(sb.mbs.GetObjectOutputBody(sb.body, OVT.AngularVelocityLocal, [0, 0, 0]))
        P = A @ (m1 * vb)
        return P, A @ (I_tot @ wb) + np.cross(x, P), wb

    P0, H0, w0 = impulses()
    # At 10 ms, not the project's step: this checks the signs of the fluid terms, and a body tumbling
    # freely without damping is far faster than anything of the mission. Measured at h = 0.1 s (the
    # step the paper scenario is proven at, params/simulation.csv): drift 2.0e-3 (link1) of P over 5 s.
    _run(sb, 5.0, step=0.01)
    P1, H1, w1 = impulses()
    x1 = np.array(sb.mbs.GetObjectOutputBody(sb.body, OVT.Position, [0, 0, 0]))
    scale_H = np.linalg.norm(I_tot @ w1) + np.linalg.norm(I_tot @ w0) + np.linalg.norm(x1) * np.linalg.norm(P0)
    assert np.linalg.norm(w1 - w0) > 0.1 * np.linalg.norm(w0), "angular velocity barely changed: test vacuous"
    # tolerance: the fluid terms are held over a step; measured drift 2e-5 (link) to 4e-5 (object) at 10 ms
    assert np.linalg.norm(P1 - P0) < 1e-3 * np.linalg.norm(P0), f"{kind}: linear impulse drifted {P0} -> {P1}"
    assert np.linalg.norm(H1 - H0) < 1e-3 * scale_H, f"{kind}: angular impulse drifted {H0} -> {H1}"


def test_object_weight_in_water_within_swarm_vertical_thrust_capacity(params):
    """The object sinks (Table 8) and four vehicles can carry it with a margin of at least 2."""
    from mbs_models.thrusters import max_pure_wrench
    p = params
    w = p.object_mass.weight_in_water(p.environment.rho_w, p.environment.g)
    up = max_pure_wrench(p.thrusters.H, p.thrusters.max_thrust, [0, 0, -1, 0, 0, 0])
    assert w > 0, f"object weight in water {w:.1f} N: not negatively buoyant (Table 8)"
    # the pure-heave capacity of the layout equals the sum of the vertical thrusters here
    vertical = p.thrusters.max_thrust[np.abs(p.thrusters.direction[:, 2]) > 0.99].sum()
    assert abs(up - vertical) < 1e-6 * vertical, f"heave capacity {up:.1f} N vs vertical thrusters {vertical:.1f} N"
    assert 4 * up >= 2 * w, f"swarm heave capacity {4 * up:.0f} N is less than twice the object weight {w:.0f} N"


def test_build_system_rejects_bad_arguments(params):
    for kwargs, word in [({"n_vehicles": 0}, "n_vehicles"), ({"n_vehicles": 5}, "n_vehicles"),
                         ({"object_position": (0, 0)}, "object_position"),
                         ({"object_position": (0, 0, np.nan)}, "object_position"),
                         ({"object_yaw": np.inf}, "object_yaw")]:
        with pytest.raises(ValueError, match=word):
            build_system(params, **kwargs)


def test_hydro_override_table_replaces_derived_coefficients(params, tmp_path):
    import shutil
    import study
    from mbs_models.system import hydro_coefficients_for_bodies, link_geometry
    folder = tmp_path / "params"
    shutil.copytree(study.paths.PARAMS_DIR, folder, ignore=shutil.ignore_patterns("scenarios"))
    with open(folder / "hydro_overrides.csv", "a") as f:
        f.write("object,heave,1234.5,,99.0,SI,test: CFD look-up stand-in\n")
    p2 = study.load_parameters(folder)
    lengths, _ = link_geometry(params, arm_kin.DHTable.from_parameters(params))
    base = hydro_coefficients_for_bodies(params, lengths)["object"]
    over = hydro_coefficients_for_bodies(p2, lengths)["object"]
    assert over.added_mass[2] == 1234.5 and over.quadratic_damping[2] == 99.0, "override not applied"
    assert over.linear_damping[2] == base.linear_damping[2], "empty override field must keep the derived value"
    assert np.array_equal(np.delete(over.added_mass, 2), np.delete(base.added_mass, 2)), "other entries changed"
    model = build_system(p2, n_vehicles=1)
    k = model.hydro_bodies.index(("object", 0))
    assert model.hydro.added_mass[k, 2] == 1234.5, "override did not reach the multibody"


def test_vectorised_constraint_violation_equals_body_by_body(params):
    """constraint_violation (all bodies at once from the coordinates) equals the per-body reading."""
    import exudyn as exu
    from mbs_models import build_system
    m = build_system(params, n_vehicles=2)
    exu.SolveDynamic(m.mbs, m.simulation_settings(0.2))
    a, b = m.constraint_violation(), m.constraint_violation_reference()
    for key in b:
        assert abs(a[key] - b[key]) <= 1e-14 + 1e-9 * abs(b[key]), f"constraint_violation[{key!r}]: {a[key]} vs {b[key]}"
