"""Compiled kernels of the simulated sensors' per-period arithmetic (issue [speed]).

The same equations as the Python methods that call them, compiled with numba (``njit``, cached
on disk next to this file); the random draws stay in the calling method (the same generator
calls, so the same numbers for a seed). ``tests/test_kernels.py`` compares each kernel with the
array formula it replaces.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _transpose_apply(R, v):
    out = np.empty(3)
    for i in range(3):
        out[i] = R[0, i] * v[0] + R[1, i] * v[1] + R[2, i] * v[2]
    return out


@njit(cache=True)
def imu_sample(R, accel_world, omega_body, g_E, acc_bias, gyro_bias, sigma_acc, sigma_gyro, sigma_mag,
               H_N, W, H_d, noise):
    """One IMU sample of one vehicle (eq. 39-41, as :meth:`study.world.sensors.Imu.measure`):
    ``noise`` (3, 3) holds the standard normal draws of the accelerometer, gyroscope and magnetometer."""
    acc = _transpose_apply(R, accel_world - g_E) + acc_bias + sigma_acc * noise[0]
    gyro = omega_body + gyro_bias + sigma_gyro * noise[1]
    h_b = _transpose_apply(R, H_N)
    mag = np.empty(3)
    for r in range(3):
        mag[r] = (W[r, 0] * h_b[0] + W[r, 1] * h_b[1] + W[r, 2] * h_b[2]) + H_d[r] + sigma_mag * noise[2, r]
    return acc, gyro, mag


@njit(cache=True)
def sonar_ping(p, R, u_body, centres, radii, half, min_range, max_range):
    """Range of the first echo of one beam (as ``study.world.sensors.ScanningSonar._ping``); NaN = none."""
    u = np.empty(3)
    for r in range(3):
        u[r] = R[r, 0] * u_body[0] + R[r, 1] * u_body[1] + R[r, 2] * u_body[2]
    best = math.inf
    for k in range(centres.shape[0]):
        v = centres[k] - p
        r = radii[k]
        dist = math.sqrt(v @ v)
        if dist <= r:
            return math.nan
        psi = math.acos(max(-1.0, min(1.0, (v @ u) / dist)))
        alpha = math.asin(r / dist)
        if psi > alpha + half:
            continue
        phi = max(psi - half, 0.0)
        s = dist * math.sin(phi)
        if s > r:
            continue
        rng_hit = dist * math.cos(phi) - math.sqrt(max(r * r - s * s, 0.0))
        best = min(best, rng_hit)
    if not (min_range <= best <= max_range):
        return math.nan
    return best


@njit(cache=True)
def swept_sectors(first, k0, k1, n):
    """Sectors the head passed: sector 0 at the start, else ``k0+1 .. k1`` modulo ``n`` (every sector
    once after a full turn), as unique indices (``ScanningSonar.measure``)."""
    if first:
        return np.zeros(1, dtype=np.int64)
    if k1 - k0 >= n:
        return np.arange(n)
    hit = np.zeros(n, dtype=np.bool_)
    for k in range(k0 + 1, k1 + 1):
        hit[k % n] = True
    return np.nonzero(hit)[0]            # in increasing order, each once (as np.unique)


@njit(cache=True)
def sonar_sweep(sectors, angles, p, R, centres, radii, half, min_range, max_range, sigma, noise, t,
                returns, stamps):
    """Ping ``sectors`` (unique indices) and update the held ``returns`` and ``stamps`` in place."""
    for k in sectors:
        a = angles[k]
        u_b = np.array([math.cos(a), math.sin(a), 0.0])
        rho = sonar_ping(p, R, u_b, centres, radii, half, min_range, max_range)
        if math.isfinite(rho):
            returns[k] = (rho + sigma * noise[k]) * u_b
            stamps[k] = t
        else:
            returns[k] = np.nan
            stamps[k] = np.nan


@njit(cache=True)
def obstacle_vectors(p, centres, radii, max_range):
    """True rows obstacle surface point -> vehicle at ``p``, NaN beyond ``max_range`` (as
    :meth:`study.world.world.World.ideal_obstacle_vectors`)."""
    m = centres.shape[0]
    out = np.full((m, 3), np.nan)
    for k in range(m):
        v = p - centres[k]
        dist = math.sqrt(v @ v)
        if dist - radii[k] <= max_range:
            out[k] = v * (1.0 - radii[k] / dist)
    return out


@njit(cache=True)
def estimation_errors(positions, i, neighbours, d_neighbours, d_ee, p_ee, d_obstacles, centres, radii,
                      max_range, scanning, thrust):
    """The error columns of one vehicle's time-series row (:func:`study.world.runner._row`).

    Returns ``(dnb_err, dnb_rms, dee_err, dobs_err (m,), thrust_max)``: the largest and rms error of
    the neighbour vectors against the true ``p_i - p_j``, the error of ``d_ee`` against
    ``p_i - p_ee``, the error of each obstacle row against the true vector (with a scanning head,
    of the nearest track to each obstacle, NaN if none), and the largest thrust magnitude.
    """
    p = positions[i]
    k = neighbours.shape[0]
    dnb_err = dnb_rms = np.nan
    if k:
        big = -np.inf
        ss = 0.0
        for r in range(k):
            j = neighbours[r]
            e0 = d_neighbours[r, 0] - (p[0] - positions[j, 0])
            e1 = d_neighbours[r, 1] - (p[1] - positions[j, 1])
            e2 = d_neighbours[r, 2] - (p[2] - positions[j, 2])
            e = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            big = max(big, e)
            ss += e * e
        dnb_err, dnb_rms = big, math.sqrt(ss / k)
    v = d_ee - (p - p_ee)
    dee_err = math.sqrt(v @ v)
    ideal = obstacle_vectors(p, centres, radii, max_range)
    m = ideal.shape[0]
    dobs = np.full(m, np.nan)
    for o in range(m):
        if scanning:
            best = np.inf
            for r in range(d_obstacles.shape[0]):
                w = d_obstacles[r] - ideal[o]
                e = math.sqrt(w @ w)
                if e < best:            # NaN rows never win: nanmin over the tracks
                    best = e
            if best < np.inf:
                dobs[o] = best
        else:
            w = d_obstacles[o] - ideal[o]
            dobs[o] = math.sqrt(w @ w)
    return dnb_err, dnb_rms, dee_err, dobs, np.abs(thrust).max()


@njit(cache=True)
def vehicle_sensors(R, pos, accel_world, omega_body, g_E, acc_bias, gyro_bias, sigma_acc, sigma_gyro, sigma_mag,
                    H_N, W, H_d, imu_noise, p_atm, rho_g, p_bias, p_sigma, p_noise, q, resolution,
                    sectors, angles, centres, radii, half, min_range, max_range, echo_sigma, echo_noise, t,
                    returns, stamps):
    """One period of one vehicle's own sensors with a scanning head, in one call:
    :meth:`study.world.sensors.Imu.measure` (:func:`imu_sample`), ``PressureSensor.measure`` (eq. 43
    at the depth ``pos[2]``), ``JointEncoders.measure`` (quantisation, half to even) and
    ``ScanningSonar.measure`` (:func:`sonar_sweep` of ``sectors``, held returns updated in place).
    The draws are the sensors' own (``imu_noise`` (3,3), ``p_noise``, ``echo_noise``).

    Returns ``(acc, gyro, mag, pressure, q_meas, returns, ages)``.
    """
    acc, gyro, mag = imu_sample(R, accel_world, omega_body, g_E, acc_bias, gyro_bias, sigma_acc, sigma_gyro,
                                sigma_mag, H_N, W, H_d, imu_noise)
    pressure = p_atm + rho_g * max(pos[2], 0.0) + p_bias + p_sigma * p_noise
    q_meas = q.copy() if resolution == 0 else resolution * np.rint(q / resolution)
    sonar_sweep(sectors, angles, pos, R, centres, radii, half, min_range, max_range, echo_sigma, echo_noise, t,
                returns, stamps)
    return acc, gyro, mag, pressure, q_meas, returns.copy(), t - stamps
