"""The simulated sensors as the world samples them (``study.world.sensors``' compiled models) on hand
values, and the world's compiled geometry (true obstacle vectors, the recorded error columns)
against numpy formulas written in the test.

Tolerances: round-off of a few dozen flops on O(1-100) numbers, 1e-12 relative unless stated.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

RTOL = 1e-12


def _rotation(rng):
    q = rng.normal(size=4)
    from mbs_models.rotations import quat_to_matrix
    return quat_to_matrix(q / np.linalg.norm(q))




















@pytest.mark.parametrize("scanning", [False, True])
def test_row_error_columns_match_their_definitions(rng, scanning):
    from study.world import kernels as wk
    positions = rng.normal(scale=5.0, size=(4, 3))
    centres = np.array([[10.0, 0.0, 0.0], [0.0, 30.0, 0.0]])
    radii = np.array([2.0, 2.0])
    max_range = 20.0
    for i in range(4):
        nb = np.array([j for j in range(4) if j != i], dtype=np.int64)
        d_nb = positions[i] - positions[nb] + rng.normal(scale=0.1, size=(3, 3))
        p_ee = rng.normal(size=3)
        d_ee = positions[i] - p_ee + rng.normal(scale=0.01, size=3)
        ideal = wk.obstacle_vectors(positions[i], centres, radii, max_range)
        d_obs = ideal + rng.normal(scale=0.05, size=ideal.shape)
        if scanning:
            d_obs = np.vstack([d_obs[::-1], np.full((1, 3), np.nan)])     # tracks in another order, one free
        thrust = rng.normal(size=8)
        dnb_err, dnb_rms, dee_err, dobs, tmax = wk.estimation_errors(
            positions, i, nb, d_nb, d_ee, p_ee, d_obs, centres, radii, max_range, scanning, thrust)
        errs = np.linalg.norm(d_nb - (positions[i] - positions[nb]), axis=1)
        assert dnb_err == pytest.approx(errs.max(), rel=RTOL), "dnb_err"
        assert dnb_rms == pytest.approx(np.sqrt(np.mean(errs ** 2)), rel=RTOL), "dnb_rms"
        assert dee_err == pytest.approx(np.linalg.norm(d_ee - (positions[i] - p_ee)), rel=RTOL), "dee_err"
        if scanning:
            e = np.sqrt(np.square(d_obs[None, :, :] - ideal[:, None, :]).sum(axis=2))
            ref = np.where(np.isnan(e), np.inf, e).min(axis=1)
            ref = np.where(np.isinf(ref), np.nan, ref)
        else:
            ref = np.linalg.norm(d_obs - ideal, axis=1)
        np.testing.assert_allclose(dobs, ref, rtol=RTOL, equal_nan=True, err_msg="obstacle vector errors")
        assert tmax == np.abs(thrust).max(), "largest thrust"






def test_swept_sectors_by_hand():
    from study.world.sensors import swept_sectors
    n = 36
    assert list(swept_sectors(True, 0, 0, n)) == [0], "the head starts at sector 0"
    for k0, k1 in [(0, 0), (3, 5), (34, 38), (0, 36), (2, 40), (10, 9)]:
        ref = np.unique(np.arange(k0 + 1, k1 + 1) % n) if k1 - k0 <= n else np.arange(n)
        np.testing.assert_array_equal(swept_sectors(False, k0, k1, n), ref, err_msg=f"sectors ({k0}, {k1}]")


def test_world_samples_the_sensors_as_their_own_measure_methods(params):
    """The world's one compiled call per vehicle gives the readings of Imu, PressureSensor, JointEncoders
    and ScanningSonar.measure, with the same draws from each sensor's generator."""
    from study.world.runner import run_scenario
    r = run_scenario("paper", parameters=params, duration=3.0)
    w = r.world
    truth = w.read_truth()
    g, rho = params.environment.g, params.environment.rho_w
    # obstacles around the swarm, and a whole turn of the head, so that returns are held
    centre = truth["positions"].mean(axis=0)
    w.obstacle_centres = centre + np.array([[9.0, 0.0, 0.0], [0.0, -10.0, 0.5], [-8.0, 3.0, -0.5]])
    w.obstacle_radii = np.array([2.0, 2.0, 1.5])
    t = 3.0 + params.sensors.echo_scan_period + 0.1
    for i in range(w.n):
        ref_sensors = copy.deepcopy((w.imu[i], w.pressure[i], w.encoders[i], w.echo[i]))
        got = w._scanning_sensors(i, t, truth, rho * g)
        imu, ps, enc, sonar = ref_sensors
        T = truth["poses"][i]
        acc, gyro, mag = imu.measure(T[:3, :3], truth["acc"][i], truth["omega"][i])
        # every body that echoes: the obstacles, the carried frame and the neighbours' hulls
        returns, ages = sonar.measure(t, T[:3, 3], T[:3, :3], *w.echo_bodies(i, truth))
        ref = (acc, gyro, mag, ps.measure(T[2, 3], rho, g), enc.measure(truth["q"][i]), returns, ages)
        for name, a, b in zip(("acc", "gyro", "mag", "pressure", "q", "echo returns", "echo ages"), got, ref):
            np.testing.assert_allclose(a, b, rtol=RTOL, atol=1e-12, equal_nan=True, err_msg=f"vehicle {i + 1} {name}")
        assert np.isfinite(got[5]).any(), "the head holds some returns: the comparison is not vacuous"




def _level(yaw):
    c, s_ = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])


def test_imu_sample_by_hand(params):
    """Eq. 39-41 on a vehicle yawed by 90 deg: the accelerometer reads R^T (a - g_E) plus its bias and
    noise, the gyroscope omega plus bias and noise, the magnetometer W R^T H^N + H_d plus noise."""
    from study.world.sensors import ImuConstants, imu_sample
    c = ImuConstants(np.array([0.0, 0.0, 9.81]), np.array([0.01, 0.0, 0.0]), np.array([0.0, 0.002, 0.0]), 0.5,
                     0.25, 2.0, np.array([20.0, 0.0, 40.0]), np.diag([1.0, 2.0, 1.0]), np.array([1.0, -1.0, 0.0]))
    noise = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    R = _level(np.pi / 2)                              # body x = world y (east)
    acc, gyro, mag = imu_sample(R, np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.1]), c, noise)
    # world accel north 1 m/s^2 -> body -y; minus gravity -> -9.81 on body z
    np.testing.assert_allclose(acc, [0.01 + 0.5, -1.0, -9.81], atol=1e-12)
    np.testing.assert_allclose(gyro, [0.0, 0.002, 0.1 - 0.25], atol=1e-15)
    # H^N north 20 -> body -y 20; W doubles y; + H_d; + noise 2 on y
    np.testing.assert_allclose(mag, [1.0, -40.0 - 1.0 + 2.0, 40.0], atol=1e-12)


def test_pressure_and_encoder_readings_by_hand():
    from study.world.sensors import PressureConstants, pressure_reading, quantise
    c = PressureConstants(101325.0, 1025.0 * 9.81, 50.0, 10.0)
    assert pressure_reading(20.0, c, -1.0) == pytest.approx(101325.0 + 1025.0 * 9.81 * 20.0 + 50.0 - 10.0, rel=1e-15)
    assert pressure_reading(-1.0, c, 0.0) == pytest.approx(101325.0 + 50.0, rel=1e-15), "above the surface: p_atm"
    np.testing.assert_array_equal(quantise(np.array([0.26, -0.26, 0.25, 0.75]), 0.5), [0.5, -0.5, 0.0, 1.0])
    np.testing.assert_array_equal(quantise(np.array([0.1234]), 0.0), [0.1234])


def test_sonar_ping_by_hand():
    """A sphere of radius 2 centred 10 m ahead of a level head: the beam along it echoes at 8 m; a beam
    whose cone (5 deg half-width) just misses it, the inside of a sphere and a range beyond the
    maximum give no echo; a nearer sphere in the same beam hides a farther one."""
    from study.world.sensors import SonarBeam, sonar_ping
    beam = SonarBeam(np.zeros(1), np.radians(5.0), 0.5, 50.0, 0.0)
    centres = np.array([[10.0, 0.0, 0.0]])
    radii = np.array([2.0])
    p = np.zeros(3)
    assert sonar_ping(p, np.eye(3), np.array([1.0, 0.0, 0.0]), centres, radii, beam) == pytest.approx(8.0, rel=1e-14)
    # off-axis by psi: the cone ray closest to the centre is at phi = psi - half; hit at d cos phi - sqrt(r^2 - s^2)
    psi = np.radians(12.0)
    u = np.array([np.cos(psi), np.sin(psi), 0.0])
    phi = psi - beam.half
    s_ = 10.0 * np.sin(phi)
    expect = 10.0 * np.cos(phi) - np.sqrt(4.0 - s_ * s_)
    assert sonar_ping(p, np.eye(3), u, centres, radii, beam) == pytest.approx(expect, rel=1e-13)
    psi_miss = np.arcsin(0.2) + beam.half + 1e-3                     # beyond the sphere's half-angle + cone
    u_miss = np.array([np.cos(psi_miss), np.sin(psi_miss), 0.0])
    assert np.isnan(sonar_ping(p, np.eye(3), u_miss, centres, radii, beam))
    assert np.isnan(sonar_ping(np.array([9.5, 0.0, 0.0]), np.eye(3), u, centres, radii, beam)), "inside"
    far = SonarBeam(np.zeros(1), beam.half, 0.5, 7.0, 0.0)
    assert np.isnan(sonar_ping(p, np.eye(3), np.array([1.0, 0.0, 0.0]), centres, radii, far)), "beyond max range"
    two = np.array([[20.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    assert sonar_ping(p, np.eye(3), np.array([1.0, 0.0, 0.0]), two, np.array([2.0, 1.0]), beam) == pytest.approx(4.0)
    # the head's attitude turns the beam: yawed by 90 deg, body x looks east
    assert sonar_ping(p, _level(np.pi / 2), np.array([1.0, 0.0, 0.0]), np.array([[0.0, 10.0, 0.0]]), radii,
                      beam) == pytest.approx(8.0, rel=1e-14)
