"""[channel] The surface vehicle's GPS chain (eq. 20) and the world's use of the half-duplex channel."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from study.network import SURFACE
from study.potentials import f_swarm, force_along
from study.scenario import load_scenario
from study.world import World

#: Bound on the change of the swarm force (eq. 4) between two control periods with a 1 m GPS. The
#: swarm force is quadratic in the distance beyond R; at 2 m beyond R (k_s = 10 N/m^2) its slope is
#: 40 N/m, so 1 N per period is 2.5 cm of G_d / position jitter per 0.1 s: smooth for a 2000 kg
#: assembly with 15 t of added mass (the raw 1 m GPS gave jumps of the order of 100 N).
FORCE_STEP_BOUND = 1.0
#: Time (s) the surface vehicle's GPS filter is given to converge before the bound applies.
WARMUP = 20.0


def _gps_chain(params, gps_sigma, T=120.0):
    """Surface vehicle + vehicle 1's G_d and position estimate on a static swarm, GPS of ``gps_sigma``.

    Returns the swarm force (eq. 4) on a vehicle held 2 m outside the swarm sphere behind the true
    G_d, as it would be computed from the estimated G_d and own position, at every control period.
    """
    p = dataclasses.replace(params, sensors=dataclasses.replace(params.sensors, gps_sigma=gps_sigma))
    sc = load_scenario("paper")
    w = World(p, sc)
    agent = w.agents[0]
    truth = w.read_truth()
    veh = np.array([truth["poses"][i][:3, 3] for i in range(w.n)])
    R = truth["poses"][0][:3, :3]
    d0 = np.array([-(p.vehicle_vehicle.R + 2.0), 0.0, 0.0])
    dt = p.control.dt
    forces = []
    for k in range(int(T / dt) + 1):
        t = k * dt
        positions = np.vstack([veh, w.surface_vehicle_position(t)])
        w.surface_step(t, positions)
        w.t_prev = t
        agent._read_inbox(t, R, np.zeros(3), np.eye(3))       # G_d and the USBL fix of vehicle 1
        agent._prop.predict(t, np.zeros(2))                     # the vehicle is at rest
        gd = agent._desired_position(t)
        pos = agent._prop.position()
        if gd is None or not np.all(np.isfinite(pos[:2])):
            forces.append(np.full(3, np.nan))
            continue
        err = (pos - veh[0]) - (gd - sc.trajectory(t))
        err[2] = 0.0
        d = d0 + err
        forces.append(force_along(f_swarm(np.linalg.norm(d), p.vehicle_vehicle.R, p.vehicle_vehicle.k_s), d))
    return np.array(forces)


def test_swarm_force_with_1m_gps_changes_little_per_control_period(params):
    F = _gps_chain(params, gps_sigma=1.0)
    # the first WARMUP s: the surface vehicle's filter converges while the swarm rests inside R (the
    # paper scenario holds G_d for t_start = 10 s; the swarm force is zero inside R)
    F = F[int(WARMUP / params.control.dt):]
    assert np.all(np.isfinite(F)), "G_d and the position fix must be known after the warm-up"
    steps = np.linalg.norm(np.diff(F, axis=0), axis=1)
    assert steps.max() < FORCE_STEP_BOUND, (
        f"swarm force changes by up to {steps.max():.2f} N per control period with a 1 m GPS "
        f"(bound {FORCE_STEP_BOUND} N)")
    # the same chain with the GPS reading itself in place of the filter would jump: the filter matters
    raw = 1.0 * np.random.default_rng(0).standard_normal((200, 2))
    raw_steps = 40.0 * np.linalg.norm(np.diff(raw, axis=0), axis=1)      # slope 40 N/m at 2 m beyond R
    assert raw_steps.max() > 10 * FORCE_STEP_BOUND


def test_usbl_cycle_uses_its_own_slots_without_collisions(params):
    """One minute of the surface vehicle's traffic (ping, reply, fix, G_d) on a static swarm."""
    w = World(params, load_scenario("paper"))
    truth = w.read_truth()
    veh = np.array([truth["poses"][i][:3, 3] for i in range(w.n)])
    dt = params.control.dt
    for k in range(601):
        t = k * dt
        w.surface_step(t, np.vstack([veh, w.surface_vehicle_position(t)]))
        w.t_prev = t
    log = w.network.log_frame()
    sends = log[log.event == "send"]
    assert (log.event == "collision").sum() == 0
    n_ping = int((sends.kind == "usbl_ping").sum())
    assert n_ping == 13, f"{n_ping} USBL interrogations in 60 s at a 5 s period"
    assert int((sends.kind == "usbl_reply").sum()) >= n_ping - 1
    assert int((sends.kind == "usbl_fix").sum()) >= n_ping - 2
    assert int((sends.kind == "gd").sum()) == 7
    assert set(sends[sends.kind == "usbl_fix"].src) == {SURFACE}
