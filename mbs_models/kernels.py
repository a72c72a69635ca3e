"""Compiled read-outs of the model's coordinates and the fluid loads' per-body terms.

:meth:`mbs_models.system.Model.kinematic_state`, ``constraint_violation`` and ``grasp_load_norms`` read the true state
from one coordinate read (checked against Exudyn's own output calls in
tests/test_model_readouts.py); :func:`hydro_terms` is the body-by-body form of
:meth:`mbs_models.hydrodynamics.HydroLoads.generalized_terms`.
"""
from __future__ import annotations

import math

import numpy as np

from mbs_models._jit import jit
from mbs_models.rotations import rotation_of_euler_parameters


@jit
def _norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@jit
def weld_load_norms(lam, rows):
    """(n, 2) lengths of each weld's reaction force and torque: of ``lam[rows[i, :3]]`` and ``lam[rows[i, 3:6]]``,
    ``lam`` the algebraic coordinates and ``rows[i]`` weld i's six Lagrange multipliers (force, then torque)."""
    n = rows.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        for h in range(2):
            a, b, c = lam[rows[i, 3 * h]], lam[rows[i, 3 * h + 1]], lam[rows[i, 3 * h + 2]]
            out[i, h] = math.sqrt(a * a + b * b + c * c)
    return out


@jit
def constraint_violation(q, n, local_R, local_p, child, cog, base_R, base_p, grasp_R, grasp_p):
    """Largest violations ``(joint position, joint axis, grasp position, grasp rotation)``.

    ``q`` (1 + n + 7n, 7): position and Euler parameters of the object, the n vehicles and their
    links, in that order (as :meth:`mbs_models.system.Model.constraint_violation` reads them).
    """
    R_obj = rotation_of_euler_parameters(q[0, 3], q[0, 4], q[0, 5], q[0, 6])
    p_obj = q[0, :3]
    jp = ja = gp = gr = 0.0
    for i in range(n):
        r = q[1 + i]
        R_v = rotation_of_euler_parameters(r[3], r[4], r[5], r[6])
        p_v = r[:3] - R_v @ cog[i]
        R_par = R_v @ base_R
        p_par = R_v @ base_p + p_v
        for k in range(7):
            s = q[1 + n + 7 * i + k]
            R_l = rotation_of_euler_parameters(s[3], s[4], s[5], s[6])
            p_l = s[:3]
            p_child = R_l @ child[i, k] + p_l
            jp = max(jp, _norm3(p_child[0] - p_par[0], p_child[1] - p_par[1], p_child[2] - p_par[2]))
            a, b = R_l[:, 2], R_par[:, 2]
            ja = max(ja, _norm3(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))
            R_par = R_l @ local_R[i, k]
            p_par = R_l @ local_p[i, k] + p_l
        R_g = R_obj @ grasp_R[i]
        p_g = R_obj @ grasp_p[i] + p_obj
        gp = max(gp, _norm3(p_par[0] - p_g[0], p_par[1] - p_g[1], p_par[2] - p_g[2]))
        E = R_g.T @ R_par
        gr = max(gr, _norm3(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]) / 2)
    return jp, ja, gp, gr


@jit
def kinematic_state(q, q_t, q_tt, n, cog, ee_local):
    """The true state of :meth:`mbs_models.system.Model.kinematic_state` from the node rows.

    ``q``, ``q_t``, ``q_tt`` (1 + 2n, 7): object, the n vehicles, the n last arm links. Returns
    ``(vehicle_T (n,4,4), vehicle_vel (n,3), vehicle_acc (n,3), vehicle_omega (n,3), ee_T (n,4,4),
    object_T (4,4))``; ``omega`` is in the body frame (``G(ep) ep_t``).
    """
    T = np.zeros((q.shape[0], 4, 4))
    for b in range(q.shape[0]):
        T[b, :3, :3] = rotation_of_euler_parameters(q[b, 3], q[b, 4], q[b, 5], q[b, 6])
        T[b, :3, 3] = q[b, :3]
        T[b, 3, 3] = 1.0
    veh = T[1:1 + n].copy()
    vel = np.empty((n, 3))
    acc = np.empty((n, 3))
    omega = np.empty((n, 3))
    ee = np.empty((n, 4, 4))
    for i in range(n):
        for r in range(3):
            veh[i, r, 3] -= T[1 + i, r, 0] * cog[i, 0] + T[1 + i, r, 1] * cog[i, 1] + T[1 + i, r, 2] * cog[i, 2]
        e0, e1, e2, e3 = q[1 + i, 3], q[1 + i, 4], q[1 + i, 5], q[1 + i, 6]
        d0, d1, d2, d3 = q_t[1 + i, 3], q_t[1 + i, 4], q_t[1 + i, 5], q_t[1 + i, 6]
        omega[i, 0] = 2.0 * (-e1 * d0 + e0 * d1 + e3 * d2 - e2 * d3)
        omega[i, 1] = 2.0 * (-e2 * d0 - e3 * d1 + e0 * d2 + e1 * d3)
        omega[i, 2] = 2.0 * (-e3 * d0 + e2 * d1 - e1 * d2 + e0 * d3)
        vel[i] = q_t[1 + i, :3]
        acc[i] = q_tt[1 + i, :3]
        ee[i] = T[1 + n + i] @ ee_local[i]
    return veh, vel, acc, omega, ee, T[0].copy()


@jit
def hydro_terms(qn, vn, ep_to_a, ep_to_g, minus_skew_r, current, added_mass, linear_damping, quadratic_damping,
                centre_offsets):
    """Per-body mass (N,7,7), damping (N,7,7) and force (N,7) blocks of the fluid loads (as
    :meth:`mbs_models.hydrodynamics.HydroLoads.generalized_terms`, body by body).

    ``qn``, ``vn`` (N,7): node coordinates and velocities; ``ep_to_a`` (16,9) and ``ep_to_g`` (4,12)
    the maps of the rotation's homogeneous quadratic form and of G (``hydrodynamics._quadratic_maps``).
    """
    n = qn.shape[0]
    M = np.zeros((n, 7, 7))
    D = np.zeros((n, 7, 7))
    Q = np.zeros((n, 7))
    A = np.empty((3, 3))
    G = np.empty((3, 4))
    L = np.zeros((6, 7))
    nu = np.empty(6)
    nu_r = np.empty(6)
    d = np.empty(6)
    f = np.empty(6)
    for b in range(n):
        for r in range(3):                    # A and G from the quadratic and linear maps of ep
            for c in range(3):
                acc = 0.0
                for k in range(4):
                    for m in range(4):
                        acc += (qn[b, 3 + k] * qn[b, 3 + m]) * ep_to_a[4 * k + m, 3 * r + c]
                A[r, c] = acc
            for c in range(4):
                acc = 0.0
                for k in range(4):
                    acc += qn[b, 3 + k] * ep_to_g[k, 4 * r + c]
                G[r, c] = acc
        S = minus_skew_r[b]
        for r in range(3):
            for c in range(3):
                L[r, c] = A[c, r]
            for c in range(4):
                L[r, 3 + c] = S[r, 0] * G[0, c] + S[r, 1] * G[1, c] + S[r, 2] * G[2, c]
                L[3 + r, 3 + c] = G[r, c]
        for r in range(6):
            acc = 0.0
            for c in range(7):
                acc += L[r, c] * vn[b, c]
            nu[r] = acc
            nu_r[r] = acc
        for c in range(3):
            nu_r[c] -= current[0] * A[0, c] + current[1] * A[1, c] + current[2] * A[2, c]     # A^T v_c
        ma = added_mass[b]
        v0, v1, v2, w0, w1, w2 = nu_r[0], nu_r[1], nu_r[2], nu_r[3], nu_r[4], nu_r[5]
        o0, o1, o2 = centre_offsets[b, 0], centre_offsets[b, 1], centre_offsets[b, 2]
        r0 = v0 - (w1 * o2 - w2 * o1)                          # v_r - omega x offset
        r1 = v1 - (w2 * o0 - w0 * o2)
        r2 = v2 - (w0 * o1 - w1 * o0)
        a0, a1, a2 = ma[0] * v0, ma[1] * v1, ma[2] * v2
        b0, b1, b2 = ma[3] * w0, ma[4] * w1, ma[5] * w2
        for k in range(6):
            d[k] = linear_damping[b, k] + quadratic_damping[b, k] * abs(nu_r[k])
            f[k] = d[k] * (nu[k] - nu_r[k])
        f[0] += ma[0] * (w1 * r2 - w2 * r1) - (w1 * a2 - w2 * a1)
        f[1] += ma[1] * (w2 * r0 - w0 * r2) - (w2 * a0 - w0 * a2)
        f[2] += ma[2] * (w0 * r1 - w1 * r0) - (w0 * a1 - w1 * a0)
        f[3] -= (v1 * a2 - v2 * a1) + (w1 * b2 - w2 * b1)
        f[4] -= (v2 * a0 - v0 * a2) + (w2 * b0 - w0 * b2)
        f[5] -= (v0 * a1 - v1 * a0) + (w0 * b1 - w1 * b0)
        for r in range(7):                    # L^T diag(ma) L, L^T diag(d) L, L^T f
            for c in range(7):
                sm = sd = 0.0
                for k in range(6):
                    lk = L[k, r] * L[k, c]
                    sm += ma[k] * lk
                    sd += d[k] * lk
                M[b, r, c] = sm
                D[b, r, c] = sd
            sq = 0.0
            for k in range(6):
                sq += L[k, r] * f[k]
            Q[b, r] = sq
    return M, D, Q
