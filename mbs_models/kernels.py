"""Compiled kernels of the model's per-period read-outs (issue [speed]).

The same arithmetic as the array methods of :class:`mbs_models.system.Model` that call them,
compiled with numba (``njit``, cached on disk next to this file). ``tests/test_kernels.py``
compares them with the body-by-body references.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _rotation(e0, e1, e2, e3):
    """Body-to-world rotation of Euler parameters (as ``hydrodynamics.euler_parameters_to_rotation``)."""
    A = np.empty((3, 3))
    A[0, 0] = 1 - 2 * (e2 * e2 + e3 * e3)
    A[0, 1] = 2 * (e1 * e2 - e0 * e3)
    A[0, 2] = 2 * (e1 * e3 + e0 * e2)
    A[1, 0] = 2 * (e1 * e2 + e0 * e3)
    A[1, 1] = 1 - 2 * (e1 * e1 + e3 * e3)
    A[1, 2] = 2 * (e2 * e3 - e0 * e1)
    A[2, 0] = 2 * (e1 * e3 - e0 * e2)
    A[2, 1] = 2 * (e2 * e3 + e0 * e1)
    A[2, 2] = 1 - 2 * (e1 * e1 + e2 * e2)
    return A


@njit(cache=True)
def _norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@njit(cache=True)
def constraint_violation(q, n, local_R, local_p, child, cog, base_R, base_p, grasp_R, grasp_p):
    """Largest violations ``(joint position, joint axis, grasp position, grasp rotation)``.

    ``q`` (1 + n + 7n, 7): position and Euler parameters of the object, the n vehicles and their
    links, in that order (as :meth:`mbs_models.system.Model.constraint_violation` reads them).
    """
    R_obj = _rotation(q[0, 3], q[0, 4], q[0, 5], q[0, 6])
    p_obj = q[0, :3]
    jp = ja = gp = gr = 0.0
    for i in range(n):
        r = q[1 + i]
        R_v = _rotation(r[3], r[4], r[5], r[6])
        p_v = r[:3] - R_v @ cog[i]
        R_par = R_v @ base_R
        p_par = R_v @ base_p + p_v
        for k in range(7):
            s = q[1 + n + 7 * i + k]
            R_l = _rotation(s[3], s[4], s[5], s[6])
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


@njit(cache=True)
def kinematic_state(q, q_t, q_tt, n, cog, ee_local):
    """The true state of :meth:`mbs_models.system.Model.kinematic_state` from the node rows.

    ``q``, ``q_t``, ``q_tt`` (1 + 2n, 7): object, the n vehicles, the n last arm links. Returns
    ``(vehicle_T (n,4,4), vehicle_vel (n,3), vehicle_acc (n,3), vehicle_omega (n,3), ee_T (n,4,4),
    object_T (4,4))``; ``omega`` is in the body frame (``G(ep) ep_t``).
    """
    T = np.zeros((q.shape[0], 4, 4))
    for b in range(q.shape[0]):
        T[b, :3, :3] = _rotation(q[b, 3], q[b, 4], q[b, 5], q[b, 6])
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
