"""The implemented fluid-load form in a current.

mbs_models.hydrodynamics writes added mass, its Coriolis-centripetal terms and the damping in the
velocity relative to the water (Fossen 2011, sec. 10.3); the paper's eq. 31 damps the absolute
velocity instead. A body released at rest in a uniform current along one of its principal axes
has the one-dimensional law (m + m_A) du/dt = -(d_lin + d_quad |u - c|)(u - c) in the relative
form, and stays at rest in the absolute form. The multibody run is checked against an
independent integration of that law.
"""
from __future__ import annotations

import numpy as np
import exudyn as exu
import pytest
from scipy.integrate import solve_ivp

from mbs_models.system import build_single_body

pytestmark = pytest.mark.slow


def test_body_in_a_current_follows_the_relative_velocity_law(params):
    c = 0.4                                          # m/s along world x = body x
    T = 20.0
    sb = build_single_body(params, kind="object", hydrostatics=False, current=(c, 0.0, 0.0))
    exu.SolveDynamic(sb.mbs, sb.simulation_settings(T))
    x = np.array(sb.mbs.GetNodeOutput(sb.node, exu.OutputVariableType.Position))
    v = np.array(sb.mbs.GetNodeOutput(sb.node, exu.OutputVariableType.Velocity))

    co = sb.coefficients
    m = sb.mass + co.added_mass[0]
    dl, dq = co.linear_damping[0], co.quadratic_damping[0]

    def rhs(t, y):
        u_r = y[1] - c
        return [y[1], -(dl + dq * abs(u_r)) * u_r / m]

    ref = solve_ivp(rhs, (0.0, T), [0.0, 0.0], rtol=1e-11, atol=1e-12).y[:, -1]
    # the absolute-velocity damping of eq. 31 would keep the body at rest: x = 0, v = 0
    assert ref[0] > 1.0, f"the reference drift {ref[0]:.3f} m is too small to separate the two forms"
    assert abs(x[0] - ref[0]) < 1e-3 * ref[0], f"drift along the current {x[0]:.6f} m, independent integration {ref[0]:.6f} m"
    assert abs(v[0] - ref[1]) < 1e-3 * c, f"velocity {v[0]:.6f} m/s, independent integration {ref[1]:.6f} m/s"
    assert np.all(np.abs(x[1:]) < 1e-9) and np.all(np.abs(v[1:]) < 1e-9), f"motion across the current: x {x}, v {v}"
