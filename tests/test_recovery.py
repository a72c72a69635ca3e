"""A potential the degradation switched off comes back without a step (study.vehicle.degradation.Recovery)."""
from __future__ import annotations

import numpy as np
import pytest

from study.parameters import load_parameters
from study.vehicle.degradation import Recovery
from study.vehicle.potentials import PotentialGains, vehicle_forces

P = load_parameters()
DG = P.degradation
GAINS = PotentialGains.from_parameters(P)
DT = P.control.dt
REACH = max(2.0 * GAINS.R, GAINS.d_c)
#: largest change of the swarm force in one period while it ramps in: k_s L^2 with L rising linearly to the
#: bounded excess over recovery_ramp_time changes by at most 2 k_s excess^2 dt / ramp_time a period
RAMP_STEP = 2.0 * GAINS.k_s * DG.recovery_swarm_excess ** 2 * DT / DG.recovery_ramp_time
BOUND = GAINS.k_s * DG.recovery_swarm_excess ** 2          # the swarm force while it recovers [N]


def forces(d_swarm=None, d_neighbours=()):
    """The potential forces of the agents' kernel on the given vectors (no end-effector or obstacle term)."""
    ds = np.zeros(3) if d_swarm is None else d_swarm
    dn = np.asarray(d_neighbours, float).reshape(-1, 3)
    return vehicle_forces(ds, dn, np.zeros(3), np.zeros((0, 3)), GAINS, np.zeros(0))


def test_the_swarm_force_returns_as_a_ramp_bounded_and_then_plain():
    rec = Recovery(DG.recovery_ramp_time, DG.recovery_swarm_excess, GAINS.R, REACH)
    direction = np.array([0.8, -0.6, 0.0])
    cruise = (GAINS.R + 1.4) * direction                  # acting before the outage
    behind = (GAINS.R + 2.0 * DG.recovery_swarm_excess) * direction   # G_d ran on during the outage
    t, magnitudes = 0.0, []
    for _ in range(50):
        assert rec.swarm(t, cruise) is cruise, "a potential that never stopped must act on the measured vector"
        t += DT
    for _ in range(400):                                  # 40 s without a usable G_d
        assert rec.swarm(t, None) is None
        t += DT
    plain_step = np.linalg.norm(forces(behind).swarm)
    for _ in range(int(round(3 * DG.recovery_ramp_time / DT))):   # back, the vehicle not yet closing
        magnitudes.append(np.linalg.norm(forces(rec.swarm(t, behind)).swarm))
        t += DT
    steps = np.diff(np.concatenate([[0.0], magnitudes]))
    assert plain_step > 20 * RAMP_STEP, f"the test's ungoverned step ({plain_step:.1f} N) must be large"
    assert steps.max() <= RAMP_STEP * (1 + 1e-12), \
        f"swarm force step on recovery {steps.max():.3f} N above the ramp's {RAMP_STEP:.3f} N"
    assert np.all(steps >= -1e-12), "the recovering swarm force must not fall while the excess is unchanged"
    assert max(magnitudes) <= BOUND * (1 + 1e-12) and magnitudes[-1] == pytest.approx(BOUND, rel=1e-12), \
        f"recovering swarm force {max(magnitudes):.2f} N against the bound k_s excess^2 = {BOUND:.2f} N"
    closed = (GAINS.R + 0.5 * DG.recovery_swarm_excess) * direction   # the swarm is back within the bound
    assert rec.swarm(t, closed) is closed and rec.swarm_since is None, "recovery must end once within the bound"
    assert rec.swarm(t + DT, behind) is behind, "after recovery the potential acts on the measured vector again"


def test_a_returning_neighbour_pushes_from_zero_up_to_its_force_without_overshoot():
    rec = Recovery(DG.recovery_ramp_time, DG.recovery_swarm_excess, GAINS.R, REACH)
    near = np.array([[0.5 * GAINS.d_c, 0.0, 0.0]])          # inside the collision threshold: both terms act
    far = np.array([[0.0, 3.0, 0.0]])
    rows = np.vstack([near, far])
    t = 0.0
    for _ in range(20):
        assert rec.neighbours(t, [1, 2], rows) is rows
        t += DT
    for _ in range(150):                                    # vehicle 1 stale, vehicle 2 heard throughout
        out = rec.neighbours(t, [2], far)
        assert out is far, "a neighbour that never went stale must not be governed"
        t += DT
    full = forces(None, near)
    seen = []
    for _ in range(int(round(DG.recovery_ramp_time / DT)) + 5):
        out = rec.neighbours(t, [1, 2], rows)
        np.testing.assert_array_equal(out[1], far[0], err_msg="the other neighbour's row must stay measured")
        f = forces(None, out[:1])
        seen.append((np.linalg.norm(f.polygon), np.linalg.norm(f.collisions)))
        t += DT
    seen = np.array(seen)
    assert seen[0, 0] == 0.0 and seen[0, 1] == 0.0, f"a returning neighbour must start from no force, got {seen[0]}"
    assert np.all(np.diff(seen, axis=0) >= -1e-12), "polygon and collision forces must rise monotonically"
    np.testing.assert_allclose(seen[-1], [np.linalg.norm(full.polygon), np.linalg.norm(full.collisions)],
                               rtol=1e-12, err_msg="after recovery_ramp_time the neighbour acts at its distance")
    assert np.all(seen <= seen[-1] * (1 + 1e-12)), "no overshoot above the force at the measured distance"


# ----------------------------------------------------------------------------------- a short blackout
BLACKOUT = (12.0, 70.0)    # every acoustic message lost: G_d (last at 10 s) stale past gd_max_age, 30 s


@pytest.fixture(scope="module")
def blackout_run():
    from study.world.runner import run_scenario
    from study.world.scenario import load_scenario
    sc = load_scenario("paper", {"faults": [
        {"kind": "channel_blackout", "start": BLACKOUT[0], "duration": BLACKOUT[1] - BLACKOUT[0]}]})
    r = run_scenario(sc, duration=95.0)
    assert r.failure is None, r.failure
    return r


@pytest.mark.slow
def test_after_a_blackout_the_swarm_force_comes_back_without_a_step(blackout_run):
    ts = blackout_run.timeseries
    t = ts.t.to_numpy()
    # the vector turns as the vehicle and G_d move: at most |F| (22.5 N) times the angle of a period's relative
    # motion (about 0.02 m over 7 m, 0.003 rad), 0.07 N; 0.3 N allows for it with room, far below the steps of
    # ten to a hundred newtons an ungoverned return gives at this excess
    turn = 0.3
    excesses = []
    for i in range(1, 5):
        used = ts[f"v{i}_gd_used"].to_numpy()
        back = np.flatnonzero((used[1:] == 1) & (used[:-1] == 0) & (t[1:] > BLACKOUT[0])) + 1
        assert back.size == 1, f"vehicle {i}: the swarm potential must stop once and come back once, got {back}"
        k = back[0]
        F = ts[[f"v{i}_f_swarm_{c}" for c in "xyz"]].to_numpy()
        pos = ts[[f"v{i}_{c}" for c in "xyz"]].to_numpy()
        gd = ts[["gd_x", "gd_y", "gd_z"]].to_numpy()
        excesses.append(np.linalg.norm(pos[k] - gd[k]) - GAINS.R)
        # governed periods: the force is that of the limited excess, k_s L(t)^2 (to 0.1 % of the bound: the
        # own clock's offset cancels in t - t_back); recovery ends when the true excess is within L, after
        # which the plain potential's own changes (a fix moving the estimate) are nominal behaviour
        limit = DG.recovery_swarm_excess * np.minimum(1.0, (t[k:] - t[k]) / DG.recovery_ramp_time)
        governed = np.abs(np.linalg.norm(F[k:], axis=1) - GAINS.k_s * limit ** 2) <= 1e-3 * BOUND
        n = int(np.argmin(governed)) if not governed.all() else governed.size
        assert n >= int(round(1.0 / DT)), f"vehicle {i}: the return was governed for only {n} periods"
        window = slice(k - 1, k + n)
        step = np.linalg.norm(np.diff(F[window], axis=0), axis=1).max()
        assert step <= RAMP_STEP + turn, \
            f"vehicle {i}: swarm force step {step:.2f} N after the blackout, ramp allows {RAMP_STEP:.2f} N"
        peak = np.linalg.norm(F[window], axis=1).max()
        assert peak <= BOUND * (1 + 1e-9), f"vehicle {i}: recovering swarm force {peak:.1f} N above {BOUND:.1f} N"
    assert max(excesses) > DG.recovery_swarm_excess, \
        f"largest true excess at the return {max(excesses):.2f} m must exceed the bound for the test to bite"
