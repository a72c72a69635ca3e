"""Time stamps of the runner's control instants.

Exudyn 1.13.6 calls the pre-step function with t = t_start + h while the state is still at
t_start. The runner must label what it samples with the state's own time.
"""
from __future__ import annotations

import numpy as np
import exudyn as exu

from mbs_models.system import build_single_body
from study.world.runner import control_instant


def test_free_fall_sampled_at_the_control_rate_matches_the_analytic_trajectory(params):
    p = params
    z0 = 3.0
    sb = build_single_body(p, kind="object", volume=0.0, hydrodynamics=False, position=(0.0, 0.0, z0))
    dt = p.control.dt
    state = {"k": 0, "next": 0.0}
    samples = []

    def sample(mbs):
        t = control_instant(mbs, state, dt)
        if t is not None:
            samples.append((t, mbs.GetNodeOutput(sb.node, exu.OutputVariableType.Position)[2]))

    def prestep(mbs, t):
        sb._prestep(mbs, t)
        sample(mbs)
        return True

    sb.mbs.SetPreStepUserFunction(prestep)
    T = 1.0
    sample(sb.mbs)                                   # the initial state, as the runner does
    exu.SolveDynamic(sb.mbs, sb.simulation_settings(T))
    t = np.array([s[0] for s in samples])
    z = np.array([s[1] for s in samples])
    assert len(t) == int(round(T / dt)), f"expected {int(round(T / dt))} control instants before t = {T} s, got {len(t)}"
    np.testing.assert_allclose(t, dt * np.arange(len(t)), atol=1e-9, err_msg="labelled control instants")
    err = np.abs(z - (z0 + 0.5 * p.environment.g * t ** 2))
    assert err.max() < 1e-9, f"free-fall depth at the labelled times off by up to {err.max():.3g} m (> 1e-9 m)"
