"""Thruster geometry of one vehicle: the H matrix of sec. 3.2 (tau = H S) and its capacity.

The allocation itself (a controller's job) lives with the controllers; this module only answers
what the thruster layout can produce, for parameter checks and the model's documentation.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linprog


def max_pure_wrench(H: np.ndarray, max_thrust: np.ndarray, direction) -> float:
    """Largest magnitude of a wrench along ``direction`` that the thrusters can produce alone.

    Solves the linear programme: maximise s subject to ``H S = s * direction`` and
    ``|S_k| <= max_thrust_k`` (thrusters are reversible), i.e. the pure force or torque
    capacity along one axis with every other wrench component held at zero.

    Parameters
    ----------
    H : (6, n) allocation matrix, columns [d_k; r_k x d_k] (vehicle frame).
    max_thrust : (n,) maximum thrust of each thruster [N].
    direction : (6,) wrench direction (normalised here), e.g. [0, 0, -1, 0, 0, 0] for up (NED).

    Returns
    -------
    float
        Capacity along ``direction`` [N or N m]; 0 if the layout cannot produce it.
    """
    H = np.asarray(H, float)
    smax = np.asarray(max_thrust, float)
    d = np.asarray(direction, float)
    if H.ndim != 2 or H.shape[0] != 6 or smax.shape != (H.shape[1],) or d.shape != (6,):
        raise ValueError(f"max_pure_wrench: expected H (6,n), max_thrust (n,), direction (6,); got "
                         f"{H.shape}, {smax.shape}, {d.shape}")
    if np.linalg.norm(d) == 0:
        raise ValueError("max_pure_wrench: argument 'direction' must be non-zero")
    d = d / np.linalg.norm(d)
    n = H.shape[1]
    c = np.zeros(n + 1)
    c[-1] = -1.0                                   # maximise s
    A_eq = np.hstack([H, -d[:, None]])
    bounds = [(-s, s) for s in smax] + [(0, None)]
    res = linprog(c, A_eq=A_eq, b_eq=np.zeros(6), bounds=bounds, method="highs")
    if not res.success:
        raise RuntimeError(f"max_pure_wrench: linear programme failed ({res.message})")
    return float(res.x[-1])
