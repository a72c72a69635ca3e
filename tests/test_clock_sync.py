"""Beacon-synchronised TDMA: the guards sized from the clock table, and a clock-offset case on the
half-duplex channel whose sends collide on the own clocks and not on the beacon-corrected ones."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from study.parameters import ParameterError, read_symbol_table
from study.parameters.network import SCHEMA, SURFACE, TABLE_FILE, NetworkParameters
from study.parameters.schedule import Schedule, check_slots
from study.paths import PARAMS_DIR
from study.vehicle.protocol import ScheduleClock
from study.world.channel import AcousticNetwork

TICK = 0.1
DRIFT = 3e-4          # the acceptance case's clock_drift_sigma


@pytest.fixture(scope="module")
def net() -> NetworkParameters:
    return NetworkParameters.from_values(read_symbol_table(PARAMS_DIR / TABLE_FILE, SCHEMA))


def test_guard_is_sized_from_the_clock_table_and_checked_at_load(net):
    p = net
    early, late = Schedule.sync_error(p, DRIFT)
    t_b = p.gd_period + 2 * p.exchange_period
    drift = p.sync_coverage * math.sqrt(2) * DRIFT * t_b
    assert early == pytest.approx(drift + p.stamp_resolution / 2, rel=1e-12)
    assert late == pytest.approx(early + p.max_range / p.sound_speed, rel=1e-12)
    for n in (4, 6, 8):
        s = Schedule(p, n, TICK, drift_sigma=DRIFT)
        assert check_slots(s.slots, s.frame, p.max_range, p.sound_speed) == [], f"{n} vehicles"
        vehicles = [sl for sl in s.slots if sl.kind == "position"]
        assert all(sl.early == pytest.approx(early) and sl.late == pytest.approx(late) for sl in vehicles)
        assert all(sl.early == 0 and sl.late == 0 for sl in s.slots if sl.src == SURFACE), "the reference clock"
    # the same slots without their guard terms would be too short for the error they must absorb
    s = Schedule(p, 4, TICK, drift_sigma=DRIFT)
    tight = dataclasses.replace(p, max_range=0.0, sync_coverage=1e-9, stamp_resolution=0.0)
    packed = Schedule(tight, 4, TICK)
    assert packed.frame < s.frame, "the guards cost slot time"
    stretched = [sl._replace(early=early, late=late) if sl.kind == "position" else sl for sl in packed.slots]
    problems = check_slots(stretched, packed.frame, p.max_range, p.sound_speed)
    assert problems and any("late" in x for x in problems), problems
    # a clock table whose drift the frame cannot hold is rejected at load, naming the table
    with pytest.raises(ParameterError, match="network.csv"):
        Schedule(p, 4, TICK, drift_sigma=0.05)


def _run(p: NetworkParameters, offsets, drifts, beacons: bool, duration=40.0) -> AcousticNetwork:
    """Every node of the schedule on its own clock for ``duration`` s of a fixed geometry (the paper's:
    vehicles 20 m deep at the corners of the object, the surface vehicle above): the surface vehicle sends
    its slots on its clock (ping, G_d or the fix), the USBL modem replies a turnaround after each ping,
    the vehicles send their positions in their slots on their own clock (``beacons=False``) or on the
    surface clock as the last beacon gives it (:class:`ScheduleClock`)."""
    n = len(offsets) - 1
    off = dict(zip(list(range(n)) + [SURFACE], offsets))
    dr = dict(zip(list(range(n)) + [SURFACE], drifts))
    local = lambda node, t: off[node] + (1 + dr[node]) * t              # noqa: E731
    true = lambda node, x: (x - off[node]) / (1 + dr[node])             # noqa: E731
    network = AcousticNetwork(n, p, np.random.default_rng(0), clock=local, true_time=true)
    sched = Schedule(p, n, TICK, drift_sigma=max(drifts))
    positions = np.array([[0.9, 2.5, 20.0], [0.9, -2.5, 20.0], [-0.9, 2.5, 20.0], [-0.9, -2.5, 20.0], [0, 0, 0.0]])
    syncs = [ScheduleClock(p) for _ in range(n)]
    horizon = [None] * n
    h_surface = None
    k = p.usbl_index
    fix_pending = False
    for step in range(int(round(duration / TICK))):
        t = step * TICK
        for m in network.surface_inbox().pop_due(local(SURFACE, t)):
            fix_pending = fix_pending or m.kind == "usbl_reply"
        for m in network.transponder(k).pop_due(local(k, t)):
            network.send(max(t, true(k, m.t_received + sched.turnaround)), k, SURFACE, "usbl_reply", [], positions)
        end = local(SURFACE, t) + TICK
        for ev in sched.due_timed(h_surface, end):
            ts = max(t, true(SURFACE, ev.t))
            if ev.kind == "usbl_ping":
                network.send(ts, SURFACE, k, "usbl_ping", [], positions)
            elif ev.kind == "surface":
                if fix_pending:
                    network.send(ts, SURFACE, k, "usbl_fix", [1.0, 2.0, 3.0, ev.t], positions)
                    fix_pending = False
                else:
                    network.send(ts, SURFACE, None, "gd", np.zeros(6), positions)
        h_surface = end
        network.release(t)
        for i in range(n):
            now = local(i, t)
            for m in network.inbox(i).pop_due(now):
                if m.src == SURFACE:
                    syncs[i].beacon(m, positions[i, 2])
            if beacons and not syncs[i].synchronised:
                continue
            to_sched = syncs[i].schedule_time if beacons else float
            to_local = syncs[i].local_time if beacons else float
            stop = to_sched(now) + TICK
            start = to_sched(now) if horizon[i] is None else horizon[i]
            for slot in sched.times_due("position", i, start, stop):
                network.outbox(i).post("position", [0.0, 0.0, 0.0], at=to_local(slot))
            horizon[i] = stop
        network.flush(t, positions)
    return network


def test_clock_offsets_collide_on_own_clocks_and_not_with_beacon_synchronisation(net):
    """The offsets of the reviewed case (+50, +120, -1, +1 ms on the vehicles) and a surface clock 30 ms
    ahead, drifts of 3e-4 in either direction: on their own clocks the vehicles' sends meet the neighbours'
    slots; with the beacon correction no copy is lost."""
    offsets = [0.050, 0.120, -0.001, 0.001, 0.030]
    drifts = [3e-4, -3e-4, 1e-4, -2e-4, 2e-4]
    own = _run(net, offsets, drifts, beacons=False)
    synced = _run(net, offsets, drifts, beacons=True)
    sends_own = sum(1 for r in own.log if r.event == "send" and r.kind == "position")
    sends = sum(1 for r in synced.log if r.event == "send" and r.kind == "position")
    assert own.collisions() > 0, "the case must collide without the beacon synchronisation"
    assert synced.collisions() == 0, [r for r in synced.log if r.event == "collision"][:3]
    # every vehicle sends once per frame after its first beacon (the first G_d, one frame in)
    frames = 40.0 / Schedule(net, 4, TICK, drift_sigma=3e-4).frame
    assert sends >= 4 * (frames - 2) and sends_own >= 4 * (frames - 1), (sends, sends_own, frames)
    delivered = sum(1 for r in synced.log if r.event == "deliver" and r.kind == "usbl_reply")
    assert delivered >= 40.0 / net.usbl_period - 1, "the USBL replies must reach the surface vehicle"


@pytest.mark.slow
def test_acceptance_clock_offsets_and_drifts_on_the_paper_scenario():
    """clock_offset_sigma = 0.05 s and clock_drift_sigma = 3e-4 (the offset 50 ppm builds in 15 min, reached
    in 150 s), one seed, the first 60 s of the paper scenario: no copy lost to a collision, fixes keep
    arriving, the world-position claim holds."""
    from study import load_parameters
    from study.analysis import claims
    from study.analysis import metrics as metrics_mod
    from study.world.runner import run_scenario
    from study.world.scenario import load_scenario

    p = load_parameters(overrides={("sensors.csv", "clock_offset_sigma"): 0.05,
                                   ("sensors.csv", "clock_drift_sigma"): 3e-4})
    sc = load_scenario("paper", overrides={"seed": 1})
    r = run_scenario(sc, parameters=p, duration=60.0)
    assert r.failure is None, r.failure
    offsets = [abs(c.offset) for c in r.world.clocks.values()]
    assert max(offsets) > 0.02, f"the case must have real clock offsets, got {offsets}"
    log = r.network_log
    collisions = log[log.event == "collision"]
    assert len(collisions) == 0, f"{len(collisions)} copies lost: {collisions.head(3).to_dict('records')}"
    assert r.health["ok"], r.health["reasons"]
    m = metrics_mod.compute(r.timeseries, r.scenario, p, r.network_log)
    (row,) = [x for x in claims.evaluate(m, p) if x.group == "world_estimation"]
    assert row.passed is True, f"{row.metric} = {row.value:.3f} m, required {row.comparison} {row.threshold} m"
