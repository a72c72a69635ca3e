"""The compiled fluid loads of the model against Fossen's body-frame equations, mapped by virtual power.

The oracle shares no code with :func:`mbs_models.kernels.hydro_terms`: the rotation comes from scipy,
the body angular velocity from the quaternion product ``2 conj(e) (x) e_t``, the Coriolis-centripetal
matrix of the added mass is built as the matrix of Fossen (2011) eq. 6.43-6.44, the time derivative of
the relative twist is a central finite difference along the motion, and the body-frame load is mapped
to the node coordinates through the Jacobian of the twist (linear in the velocities, so taken column by
column). The model's load is what Exudyn's generic object applies, ``Q - M q_tt - D q_t``.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _fossen_ca(ma, nu):
    """C_A(nu) of a diagonal added mass, Fossen (2011) eq. 6.43-6.44."""
    a, b = ma[:3] * nu[:3], ma[3:] * nu[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = -_skew(a)
    C[3:, :3] = -_skew(a)
    C[3:, 3:] = -_skew(b)
    return C


def _quat_mul(p, q):
    """Hamilton product of scalar-first quaternions."""
    p0, pv, q0, qv = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[p0 * q0 - pv @ qv], p0 * qv + q0 * pv + np.cross(pv, qv)])


def _relative_twist(qn, vn, offset, current):
    """Body-frame twist of the hydrodynamic centre relative to the water, from node coordinates
    (position, Euler parameters scalar first) and their rates."""
    e = qn[3:7] / np.linalg.norm(qn[3:7])
    A = Rotation.from_quat([e[1], e[2], e[3], e[0]]).as_matrix()        # body -> world
    omega = 2.0 * _quat_mul(e * np.array([1.0, -1.0, -1.0, -1.0]), vn[3:7])[1:]
    v = A.T @ (vn[:3] - current) + np.cross(omega, offset)
    return np.concatenate([v, omega])


def _oracle_load(qn, vn, an, ma, dl, dq, offset, current, h=1e-6):
    """Generalized load (7,) of Fossen's tau = -(M_A nu_r' + C_A(nu_r) nu_r + D(nu_r) nu_r)."""
    nu_r = _relative_twist(qn, vn, offset, current)
    ahead = _relative_twist(qn + h * vn + 0.5 * h * h * an, vn + h * an, offset, current)
    behind = _relative_twist(qn - h * vn + 0.5 * h * h * an, vn - h * an, offset, current)
    nu_r_dot = (ahead - behind) / (2.0 * h)
    tau = -(ma * nu_r_dot + _fossen_ca(ma, nu_r) @ nu_r + (dl + dq * np.abs(nu_r)) * nu_r)
    # virtual power: Q . dq_t = tau . dnu, with nu linear in the rates (the current is a constant shift)
    base = _relative_twist(qn, np.zeros(7), offset, np.zeros(3))
    J = np.column_stack([_relative_twist(qn, np.eye(7)[k], offset, np.zeros(3)) - base for k in range(7)])
    return J.T @ tau


def test_fluid_loads_equal_fossen_body_frame_loads_mapped_by_virtual_power(params):
    from mbs_models import build_system
    from mbs_models.hydrodynamics import HydroLoads
    m = build_system(params, n_vehicles=4)
    hydro = next(v for v in vars(m).values() if isinstance(v, HydroLoads))
    hydro.current = np.array([0.3, -0.2, 0.05])
    rng = np.random.default_rng(12)
    q0 = hydro._qref + np.asarray(m.mbs.systemData.GetODE2Coordinates())
    bodies = range(len(hydro.nodes))
    worst = 0.0
    for case in range(4):
        q = q0.copy()
        for b in bodies:                              # a random attitude of every body
            idx = hydro._ltg[b]
            e = rng.normal(size=4)
            q[idx[3:7]] = e / np.linalg.norm(e)
        q_t = rng.normal(scale=0.3, size=q.shape)
        q_tt = rng.normal(scale=0.5, size=q.shape)
        for b in bodies:                              # rates that keep |e| = 1: e.e_t = 0, e.e_tt = -|e_t|^2
            idx = hydro._ltg[b][3:7]
            e = q[idx]
            q_t[idx] -= (e @ q_t[idx]) * e
            q_tt[idx] -= (e @ q_tt[idx] + q_t[idx] @ q_t[idx]) * e
        M, D, Q = hydro.generalized_terms(q, q_t)
        for b in bodies:
            idx = hydro._ltg[b]
            model = Q[b] - M[b] @ q_tt[idx] - D[b] @ q_t[idx]
            ref = _oracle_load(q[idx], q_t[idx], q_tt[idx], hydro.added_mass[b], hydro.linear_damping[b],
                               hydro.quadratic_damping[b], hydro.centre_offsets[b], hydro.current)
            scale = max(1.0, np.abs(ref).max())
            # the finite difference of the twist rate carries about 1e-9 of the load scale
            np.testing.assert_allclose(model, ref, rtol=0, atol=1e-6 * scale,
                                       err_msg=f"generalized fluid load of body {b}, case {case}")
            worst = max(worst, np.abs(ref).max())
    assert worst > 10.0, f"loads of at most {worst:.3g} make the comparison vacuous"

