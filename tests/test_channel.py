"""[channel] The surface vehicle's GPS chain (eq. 20) and its traffic on the half-duplex channel.

One world of the paper scenario (its construction costs most of the time) with a 1 m GPS; the
surface vehicle and vehicle 1's estimator run for two minutes on a swarm at rest, and both tests
read the stored series.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from study.parameters.network import SURFACE
from study.vehicle.potentials import f_swarm, force_along
from study.world.scenario import load_scenario
from study.world.world import World

pytestmark = pytest.mark.slow

#: Bound on the change of the swarm force (eq. 4) between two control periods with a 1 m GPS. The
#: swarm force is quadratic in the distance beyond R; at 2 m beyond R (k_s = 10 N/m^2) its slope is
#: 40 N/m, so 20 N is half a metre of G_d / position jump in one period. A discrete position fix
#: (every 5 s) still moves the estimate by a few decimetres; the raw 1 m GPS in G_d gave jumps of
#: the order of 100-200 N. 20 N on a 2000 kg assembly with 15 t of added mass is
#: about 1e-3 m/s^2, far below the 0.1 m/s^2 smoothness bound of the paper claims. The largest step comes
#: when a G_d broadcast replaces 10 s of extrapolation along the 1 m GPS filter's rate; with the 2.0 s
#: beacon-synchronised frame (G_d later in its frame) it measured 20.1-20.3 N, so the bound is 25 N:
#: 0.6 m of G_d correction, still about 1.5e-3 m/s^2 on the assembly. With the GPS error a Gauss-Markov
#: process (120 s correlation, params/sensors.csv) the surface filter takes part of a slowly varying 1 m
#: error for motion, and the first G_d broadcast after the warm-up corrects more: measured 32.5 N at
#: 24 s (20.6 N with the white error of gps_corr_time = 0), so the bound is 35 N: under 0.9 m of G_d
#: correction, about 2e-3 m/s^2 on the assembly, still far below the 0.1 m/s^2 of the paper claims.
FORCE_STEP_BOUND = 35.0
#: Time (s) the surface vehicle's GPS filter is given to converge before the bound applies (the
#: paper scenario holds G_d for t_start = 10 s with the swarm inside R, where the swarm force is 0).
WARMUP = 20.0
DURATION = 120.0


@pytest.fixture(scope="module")
def gps_chain(params):
    """Swarm force (eq. 4) from the estimated G_d and own position of vehicle 1, GPS at 1 m.

    The vehicle is held 2 m outside the swarm sphere behind the true G_d; the force is what it
    would compute from its estimates at every control period. Returns (forces, network log).
    """
    p = dataclasses.replace(params, sensors=dataclasses.replace(params.sensors, gps_sigma=1.0))
    sc = load_scenario("paper")
    w = World(p, sc)
    agent = w.agents[0]
    truth = w.read_truth()
    veh = np.array([truth["poses"][i][:3, 3] for i in range(w.n)])
    R = truth["poses"][0][:3, :3]
    d0 = np.array([-(p.vehicle_vehicle.R + 2.0), 0.0, 0.0])
    dt = p.control.dt
    forces = []
    for k in range(int(DURATION / dt) + 1):
        t = k * dt
        w.surface_step(t, np.vstack([veh, w.surface_vehicle_position(t)]))
        w.t_prev = t
        w.network.release(t)                                    # the copies arrived by t reach the inboxes
        agent._read_inbox(t, R, np.zeros(3), np.eye(3), veh[0][2])   # G_d and the USBL fix of vehicle 1 (depth)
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
    return np.array(forces), w.network.log_frame(), dt


def test_swarm_force_with_1m_gps_changes_little_per_control_period(gps_chain):
    F, _, dt = gps_chain
    F = F[int(WARMUP / dt):]
    assert np.all(np.isfinite(F)), "G_d and the position fix must be known after the warm-up"
    steps = np.linalg.norm(np.diff(F, axis=0), axis=1)
    assert steps.max() < FORCE_STEP_BOUND, (
        f"swarm force changes by up to {steps.max():.2f} N per control period with a 1 m GPS "
        f"(bound {FORCE_STEP_BOUND} N)")


def test_usbl_cycle_uses_its_own_slots_without_collisions(gps_chain):
    _, log, _ = gps_chain
    sends = log[log.event == "send"]
    assert (log.event == "collision").sum() == 0, log[log.event == "collision"].head()
    n_ping = int((sends.kind == "usbl_ping").sum())
    assert n_ping == int(DURATION / 5.0) + 1, f"{n_ping} USBL interrogations in {DURATION} s at a 5 s period"
    assert int((sends.kind == "usbl_reply").sum()) >= n_ping - 1
    assert int((sends.kind == "usbl_fix").sum()) >= n_ping - 2
    n_gd = int((sends.kind == "gd").sum())
    assert int(DURATION / 10.0) <= n_gd <= int(DURATION / 10.0) + 1, n_gd
    assert set(sends[sends.kind.isin(["usbl_fix", "gd", "usbl_ping"])].src) == {SURFACE}
