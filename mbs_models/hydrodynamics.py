"""Fluid loads on every rigid body of the model, in Fossen's form (paper eq. 26-27, 30-31).

How the loads enter Exudyn
--------------------------
All hydrodynamic bodies share one ``ObjectGenericODE2`` attached to their Euler-parameter
nodes. Per body it contributes, in the body's generalized coordinates
``q_t = [v (world), ep_t]``,

* a mass matrix ``L^T M_A L``: the anisotropic added mass ``M_A`` (body frame, about the
  hydrodynamic centre) mapped through ``L``, the 6x7 map from ``q_t`` to the body-frame twist
  ``nu = [A^T v + omega x r_h ; omega]`` at the hydrodynamic centre ``r_h`` (``omega = G ep_t``);
* a damping matrix ``L^T D(nu_r) L`` with ``D = D_lin + D_quad |nu_r|`` (eq. 27, last term);
* a force vector ``L^T f`` with the remaining, explicit, terms
  ``f = [M_A11 (omega x v_rn) ; 0] - C_A(nu_r) nu_r + D nu_c``.

Here ``v_rn = A^T (v - v_c) = v_r - omega x r_h`` is the velocity of the *node* (the body's
reference point) relative to the water, in the body frame, and ``v_r`` the linear part of
``nu_r``, the relative velocity at the hydrodynamic centre. The first term of ``f`` appears
because ``M_A`` acts on the body-frame derivative of the relative twist,
``d(nu_r)/dt = L q_tt - [omega x v_rn ; 0]`` (the derivative of ``A^T (v - v_c)`` for a current
constant in the world frame, plus ``omega_dot x r_h``, which ``L q_tt`` already holds), while
Exudyn integrates ``q_tt``; ``nu_c = [A^T v_c ; 0]`` is the water current, so
``-D (nu - nu_c) = -D L q_t + D nu_c``.

Reading of eq. 27 and 31
------------------------
What is implemented is Fossen's relative-velocity form (Fossen 2011, sec. 10.3, irrotational
current constant in the world frame): the rigid-body dynamics in the absolute velocity (Exudyn's
own rigid-body equations), and added mass, its Coriolis-centripetal terms and the damping in the
relative velocity ``nu_r = nu - nu_c``:

    tau_H = - M_A d(nu_r)/dt - C_A(nu_r) nu_r - D(nu_r) nu_r.

The paper's eq. 27 (vehicle) and eq. 31 (links) are not this form when there is a current.
Both put the added mass on the *absolute* acceleration, ``- M_A d(nu)/dt`` (the relative form's
``- M_A d(nu_r)/dt`` differs by ``M_A d(nu_c)/dt``, the body-frame rate of a current constant in
the world frame, ``[-omega x A^T v_c ; 0]``), and both damp the absolute velocity, ``- D(nu) nu``;
eq. 27 writes the Coriolis-centripetal added-mass term as ``- C_A(nu) nu_r`` and eq. 31 as
``- C_Al(nu) nu``. Both add rigid-body terms in the current: eq. 27
``C_RB(nu) nu_c + C_RB(nu_c) nu_r + C_RB(nu_c) nu_c``, eq. 31 ``C_l(nu) nu_c + C_l(nu_c) nu +
C_l(nu_c) nu_c`` (its middle term acts on the absolute ``nu``, not on ``nu_r``). The implemented
damping differs from theirs by exactly

    [- D(nu_r) nu_r] - [- D(nu) nu] = D(nu) nu - D(nu_r) nu_r,

and the Coriolis-centripetal term by ``C_A(nu) nu_r - C_A(nu_r) nu_r`` (eq. 27) or
``C_A(nu) nu - C_A(nu_r) nu_r`` (eq. 31). All of these vanish for ``nu_c = 0`` and only then.
With a current, eq. 31 puts no drag on a body at rest in the world frame (``nu = 0``) however
fast the water flows past it, and drags a body that drifts with the water (``nu = nu_c``) by
``- D(nu_c) nu_c``; the relative form does the opposite: drag ``D(nu_c) nu_c`` along the current
on the body at rest, none on the drifting body. The relative form is the physically meaningful
reading (drag depends on the motion through the water), and it is what the code does;
``tests/test_hydro_current.py`` checks it against an independent integration with a current.
In still water (the paper scenario) the two forms coincide.

Matrices and force are refreshed once per solver step by :meth:`HydroLoads.update` (called
from the model's pre-step hook) at the state predicted for the end of the step: rotation and
``|nu_r|`` are held over one solver step (``params/simulation.csv``, ``step``), while the damping
and added mass themselves act implicitly through the solver. Where that hold matters: an
undamped body tumbling freely (no drag, no servo) was measured to gain 0.07-0.20 % of its kinetic
energy over 20 s at a 0.1 s step, since the Munk and Coriolis terms of the added mass are explicit
over the step; with the drag of the tables that gain is dissipated many times over, so it only
matters for energy-conservation checks of the bare added-mass model, not for the scenarios. A Python load
user function per body would be evaluated at every Newton iteration (about 8 per step) and was
measured 3.5x slower than the bare model (Exudyn 1.13.6, measured on this model).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import exudyn as exu
from exudyn.itemInterface import ObjectGenericODE2, VObjectGenericODE2

from mbs_models import kernels


def euler_parameters_to_rotation(ep: np.ndarray) -> np.ndarray:
    """Rotation matrices (N,3,3), body to world, from Euler parameters (N,4) = [e0, e1, e2, e3]."""
    e0, e1, e2, e3 = ep[:, 0], ep[:, 1], ep[:, 2], ep[:, 3]
    A = np.empty((ep.shape[0], 3, 3))
    A[:, 0, 0] = 1 - 2 * (e2 * e2 + e3 * e3)
    A[:, 0, 1] = 2 * (e1 * e2 - e0 * e3)
    A[:, 0, 2] = 2 * (e1 * e3 + e0 * e2)
    A[:, 1, 0] = 2 * (e1 * e2 + e0 * e3)
    A[:, 1, 1] = 1 - 2 * (e1 * e1 + e3 * e3)
    A[:, 1, 2] = 2 * (e2 * e3 - e0 * e1)
    A[:, 2, 0] = 2 * (e1 * e3 - e0 * e2)
    A[:, 2, 1] = 2 * (e2 * e3 + e0 * e1)
    A[:, 2, 2] = 1 - 2 * (e1 * e1 + e2 * e2)
    return A


def local_angular_velocity_matrix(ep: np.ndarray) -> np.ndarray:
    """Matrices G (N,3,4) with omega_body = G ep_t for Euler parameters (N,4)."""
    e0, e1, e2, e3 = ep[:, 0], ep[:, 1], ep[:, 2], ep[:, 3]
    G = np.empty((ep.shape[0], 3, 4))
    G[:, 0] = np.stack([-e1, e0, e3, -e2], axis=1)
    G[:, 1] = np.stack([-e2, -e3, e0, e1], axis=1)
    G[:, 2] = np.stack([-e3, e2, -e1, e0], axis=1)
    return 2.0 * G


def _quadratic_maps():
    """Constant tensors with A = (ep ep^T).ravel() @ _EP_TO_A and G = ep @ _EP_TO_G (reshaped).

    A(ep) is written as a homogeneous quadratic form (its constant 1 replaced by ep.ep, equal for
    unit Euler parameters) whose coefficients are recovered by polarisation; G is linear in ep.
    """
    def homogeneous_a(e):
        return euler_parameters_to_rotation(e[None])[0] + (e @ e - 1.0) * np.eye(3)

    basis = np.eye(4)
    to_a = np.zeros((16, 9))
    for k in range(4):
        for l in range(4):
            to_a[4 * k + l] = (0.25 * (homogeneous_a(basis[k] + basis[l])
                                       - homogeneous_a(basis[k] - basis[l]))).ravel()
    to_g = np.array([local_angular_velocity_matrix(basis[k][None])[0].ravel() for k in range(4)])
    return to_a, to_g


def _skew(r: np.ndarray) -> np.ndarray:
    """Skew matrices (N,3,3) of vectors (N,3): skew(r) x = r x x."""
    S = np.zeros((r.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -r[:, 2], r[:, 1]
    S[:, 1, 0], S[:, 1, 2] = r[:, 2], -r[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -r[:, 1], r[:, 0]
    return S


_EP_TO_A, _EP_TO_G = _quadratic_maps()


@dataclass(frozen=True)
class HydroState:
    """Kinematics of the hydrodynamic bodies at one instant (all arrays over N bodies).

    Attributes
    ----------
    A : (N,3,3) rotation body to world.
    L : (N,6,7) map from node velocity coordinates to the body-frame twist at the hydrodynamic centre.
    nu : (N,6) body-frame twist at the hydrodynamic centre [m/s, rad/s].
    nu_r : (N,6) twist relative to the water [m/s, rad/s].
    """

    A: np.ndarray
    L: np.ndarray
    nu: np.ndarray
    nu_r: np.ndarray


class HydroLoads:
    """Added mass, its Coriolis-centripetal terms and damping of N rigid bodies in a current.

    Parameters
    ----------
    mbs : exudyn MainSystem
    nodes : sequence of int
        Euler-parameter rigid-body node numbers (node = body reference point).
    added_mass, linear_damping, quadratic_damping : array (N,6)
        Diagonals in the body frame about the hydrodynamic centre [kg, kg m^2; N s/m, N m s;
        N s^2/m^2, N m s^2].
    centre_offsets : array (N,3)
        Hydrodynamic centre (centre of buoyancy) relative to the node, body frame [m].
    current : array (3,)
        Water velocity in the world frame [m/s].
    """

    def __init__(self, mbs, nodes, added_mass, linear_damping, quadratic_damping,
                 centre_offsets, current):
        self.nodes = [int(n) for n in nodes]
        n = len(self.nodes)
        self.added_mass = self._check(added_mass, (n, 6), "added_mass", nonneg=True)
        self.linear_damping = self._check(linear_damping, (n, 6), "linear_damping", nonneg=True)
        self.quadratic_damping = self._check(quadratic_damping, (n, 6), "quadratic_damping", nonneg=True)
        self.centre_offsets = self._check(centre_offsets, (n, 3), "centre_offsets")
        self.current = self._check(current, (3,), "current")
        self._minus_skew_r = -_skew(self.centre_offsets)
        self._ndof = 7 * n
        blk = np.arange(7)
        rows = (7 * np.arange(n))[:, None, None] + blk[None, :, None] + 0 * blk[None, None, :]
        cols = (7 * np.arange(n))[:, None, None] + 0 * blk[None, :, None] + blk[None, None, :]
        self._triplets = np.column_stack([rows.ravel(), cols.ravel(), np.zeros(rows.size)]).astype(float)
        self._ltg = None
        self._qref = None
        self.object_number = mbs.AddObject(ObjectGenericODE2(
            nodeNumbers=self.nodes,
            massMatrix=self._container(np.zeros((n, 7, 7))),
            dampingMatrix=self._container(np.zeros((n, 7, 7))),
            forceVector=[0.0] * self._ndof,
            visualization=VObjectGenericODE2(show=False)))

    @staticmethod
    def _check(x, shape, name, nonneg=False):
        a = np.array(x, dtype=float)
        if a.shape != shape:
            raise ValueError(f"HydroLoads: argument '{name}' must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"HydroLoads: argument '{name}' contains non-finite values")
        if nonneg and np.any(a < 0):
            raise ValueError(f"HydroLoads: argument '{name}' must be >= 0")
        return a

    def _container(self, blocks: np.ndarray):
        """Sparse (block-diagonal) matrix container from per-body 7x7 blocks."""
        self._triplets[:, 2] = blocks.ravel()
        mc = exu.MatrixContainer()
        mc.SetWithSparseMatrix(self._triplets, self._ndof, self._ndof)
        return mc

    def bind(self, mbs):
        """Read coordinate indices after ``mbs.Assemble()``; then write the initial matrices."""
        self._ltg = np.array([mbs.systemData.GetNodeLTGODE2(nd) for nd in self.nodes], dtype=int)
        self._qref = np.array(mbs.systemData.GetODE2Coordinates(
            configuration=exu.ConfigurationType.Reference))
        self.update(mbs)

    def state(self, q: np.ndarray, q_t: np.ndarray) -> HydroState:
        """Kinematics from the full ODE2 coordinate vectors (total coordinates and velocities)."""
        qn = q[self._ltg]            # (N,7)
        vn = q_t[self._ltg]
        ep = qn[:, 3:7]
        n = ep.shape[0]
        # A and G are quadratic / linear in the Euler parameters: one product each
        A = ((ep[:, :, None] * ep[:, None, :]).reshape(n, 16) @ _EP_TO_A).reshape(n, 3, 3)
        G = (ep @ _EP_TO_G).reshape(n, 3, 4)
        L = np.zeros((n, 6, 7))
        L[:, :3, :3] = np.transpose(A, (0, 2, 1))
        L[:, :3, 3:] = self._minus_skew_r @ G
        L[:, 3:, 3:] = G
        nu = (L @ vn[:, :, None])[:, :, 0]
        nu_r = nu.copy()
        nu_r[:, :3] -= self.current @ A          # A^T v_c
        return HydroState(A=A, L=L, nu=nu, nu_r=nu_r)

    def generalized_terms(self, q: np.ndarray, q_t: np.ndarray):
        """Per-body mass (N,7,7), damping (N,7,7) and force (N,7) blocks at this state (compiled:
        :func:`mbs_models.kernels.hydro_terms`; checked against Fossen's body-frame equations in
        ``tests/test_fluid_loads.py``)."""
        return kernels.hydro_terms(q[self._ltg], q_t[self._ltg], _EP_TO_A, _EP_TO_G, self._minus_skew_r,
                                   self.current, self.added_mass, self.linear_damping, self.quadratic_damping,
                                   self.centre_offsets)

    def update(self, mbs, step: float = 0.0):
        """Refresh mass, damping and force of the generic object (once per solver step).

        With ``step`` > 0 the terms are evaluated at the state predicted for the end of the coming
        step (``q + h q_t + h^2/2 q_tt``, ``q_t + h q_tt``): generalized-alpha enforces the
        equations of motion at t + h, so this keeps the hold of the fluid terms over one step
        second-order accurate (measured: the Kirchhoff impulse drift of an undamped tumbling body
        drops about 150x at h = 10 ms against holding the start-of-step state).
        """
        q = self._qref + np.asarray(mbs.systemData.GetODE2Coordinates())
        q_t = np.asarray(mbs.systemData.GetODE2Coordinates_t())
        if step > 0.0:
            q_tt = np.asarray(mbs.systemData.GetODE2Coordinates_tt())
            q = q + step * q_t + (0.5 * step * step) * q_tt
            q_t = q_t + step * q_tt
        M, D, Q = self.generalized_terms(q, q_t)
        mbs.SetObjectParameter(self.object_number, "massMatrix", self._container(M))
        mbs.SetObjectParameter(self.object_number, "dampingMatrix", self._container(D))
        mbs.SetObjectParameter(self.object_number, "forceVector", Q.ravel())
