"""Closed loop: four I-AUVs hold a fixed G_d for 60 s with sensors and estimation on."""
from __future__ import annotations

import numpy as np
import pytest

from study.world.runner import run_scenario


@pytest.fixture(scope="module")
def hold_run(params):
    return run_scenario("hold", parameters=params)


@pytest.mark.slow
def test_hold_for_60_s_with_sensors_and_decentralized_estimation(hold_run, params):
    r = hold_run
    df = r.timeseries
    assert r.failure is None, r.failure
    assert df.t.iloc[-1] == pytest.approx(60.0, abs=1e-6), "the run must cover 60 s"
    R = params.vehicle_vehicle.R
    gd = df[["gd_x", "gd_y", "gd_z"]].to_numpy()
    for i in range(1, 5):
        p = df[[f"v{i}_x", f"v{i}_y", f"v{i}_z"]].to_numpy()
        dist = np.linalg.norm(p - gd, axis=1).max()
        # the swarm potential holds the vehicles inside the sphere of radius R (Table 1)
        assert dist < R, f"vehicle {i} left the swarm sphere: {dist:.2f} m from G_d (R = {R} m)"
        tilt = df[[f"v{i}_roll", f"v{i}_pitch"]].abs().to_numpy().max()
        # 0.05 rad: the static arm load tilts the vehicles by ~0.03 rad; an unstable loop grows past it
        assert tilt < 0.05, f"vehicle {i} roll/pitch reached {tilt:.3f} rad"
    drift = np.linalg.norm(df[["obj_x", "obj_y", "obj_z"]].to_numpy()[-1] - df[["obj_x", "obj_y", "obj_z"]].to_numpy()[0])
    # inside the dead band of the swarm potential nothing pins the object; 1 m over 60 s is a slow drift
    assert drift < 1.0, f"object drifted {drift:.2f} m in 60 s"
    assert df.grasp_violation.max() < 1e-8, f"grasp welds violated by {df.grasp_violation.max():.2e} m"


@pytest.mark.slow
def test_estimation_errors_bounded_with_noise(hold_run):
    df = hold_run.timeseries
    for i in range(1, 5):
        # neighbour vectors: heading error times 3-5 m plus encoder quantisation. [channel] the
        # magnetometer is compensated with a calibration estimate (residual 0.3 uT, 0.5 %), so the
        # heading error is of the datasheet's 1 deg RMS, not the 0.15 deg of a perfect calibration:
        # 3 deg (0.052 rad) x 5 m = 0.26 m at most, about 1 deg x 5 m = 0.09 m typically
        e = df[f"v{i}_dnb_err"].dropna()
        assert e.max() < 0.3 and e.median() < 0.15, \
            f"vehicle {i}: neighbour-vector error max {e.max():.3f} m, median {e.median():.3f} m"
        # attitude estimate (Mahony, heading-only magnetometer correction) against truth: within three
        # times the datasheet's 1 deg RMS heading accuracy (params/sensors.csv att_sigma_yaw)
        att = np.abs(((df[f"v{i}_est_yaw"] - df[f"v{i}_yaw"] + np.pi) % (2 * np.pi)) - np.pi).iloc[50:].max()
        assert att < np.radians(3.0), f"vehicle {i}: yaw estimate error {att:.4f} rad after 5 s"
        # world position: USBL fixes through a GPS of 1 m (params/sensors.csv), so errors of a few sigma
        pos = np.hypot(df[f"v{i}_est_x"] - df[f"v{i}_x"], df[f"v{i}_est_y"] - df[f"v{i}_y"]).dropna()
        assert pos.max() < 4.0, f"vehicle {i}: horizontal position error {pos.max():.2f} m"
        z = (df[f"v{i}_est_z"] - df[f"v{i}_z"]).abs().max()
        assert z < 0.2, f"vehicle {i}: depth error {z:.3f} m (pressure noise 300 Pa ~ 0.03 m)"


def test_diverging_run_stops_with_time_and_cause_and_keeps_partial_results(params, monkeypatch):
    import study.world.runner as runner
    monkeypatch.setattr(runner, "MAX_SPEED", 1e-9)           # any motion now counts as divergence
    r = runner.run_scenario("hold", parameters=params, duration=5.0)
    assert r.failure is not None and "t = " in r.failure and "speed" in r.failure, f"failure message: {r.failure}"
    assert 1 <= len(r.timeseries) < 50, f"partial results: {len(r.timeseries)} rows"
    assert r.simulated_time < 1.0, "the run must stop at the first unhealthy control period"
    with pytest.raises(runner.SimulationDiverged) as info:
        runner.run_scenario("hold", parameters=params, duration=5.0, raise_on_failure=True)
    assert len(info.value.result.timeseries) >= 1, "the exception carries the partial results"


def test_ideal_estimation_mode_runs_on_true_distance_vectors(params):
    import dataclasses
    from study.world.scenario import load_scenario
    sc = dataclasses.replace(load_scenario("hold"), estimation="ideal")
    r = run_scenario(sc, parameters=params, duration=3.0)
    assert r.failure is None, r.failure
    agent = r.world.agents[0]
    assert agent.k.mode == "ideal", "scenario estimation mode must reach the agents"
    assert r.timeseries.grasp_violation.max() < 1e-8
    # the recorded estimates are what the controller used, the true vectors: their errors vanish
    # (to rounding), instead of showing the decentralized estimator that ran beside them unused
    ts = r.timeseries
    for i in range(1, r.world.n + 1):
        for col in (f"v{i}_dnb_err", f"v{i}_dee_err"):
            assert ts[col].abs().max() < 1e-9, f"ideal mode: {col} must be zero, got {ts[col].abs().max():.3g} m"
        perr = np.hypot(np.hypot(ts[f"v{i}_est_x"] - ts[f"v{i}_x"], ts[f"v{i}_est_y"] - ts[f"v{i}_y"]),
                        ts[f"v{i}_est_z"] - ts[f"v{i}_z"]).max()
        assert perr < 1e-9, f"ideal mode: world-position error of vehicle {i} must be zero, got {perr:.3g} m"
