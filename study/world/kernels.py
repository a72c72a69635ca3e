"""Compiled geometry of the world's truth and of the recorded estimation errors.

The obstacles' true distance vectors (:func:`obstacle_vectors`, the ideal input of eq. 22) and the
error columns of the recorded row (:func:`estimation_errors`); the sensors' compiled models live
with their classes in :mod:`study.world.sensors`.
"""
from __future__ import annotations

import math

import numpy as np

from mbs_models._jit import jit
from study.world.sensors import imu_sample, pressure_reading, quantise, sonar_sweep












@jit
def echo_source_counts(sources, stamps, kind_of, n_kinds):
    """How many held returns (finite ``stamps``) came from each of ``n_kinds`` kinds: return ``k``'s kind is
    ``kind_of[sources[k] + 2]`` (sources: sphere index, -2 seabed, -1 none; a kind >= ``n_kinds`` counts
    nowhere), as floats (see :meth:`study.world.world.World.echo_source_counts`)."""
    out = np.zeros(n_kinds)
    for k in range(sources.shape[0]):
        if np.isfinite(stamps[k]):
            kind = kind_of[sources[k] + 2]
            if kind < n_kinds:
                out[kind] += 1.0
    return out


@jit
def track_labels(position, rows, centres, radii, n_obstacles, seabed):
    """Label of each track row by the body whose surface is nearest to its point ``position - row``
    (1-based obstacle among the first ``n_obstacles`` spheres, 0 for any other sphere or the seabed,
    NaN for a row without a track); of equal gaps the first body (see
    :func:`study.world.runner.track_obstacles`)."""
    k = rows.shape[0]
    out = np.full(k, np.nan)
    for r in range(k):
        if not (np.isfinite(rows[r, 0]) and np.isfinite(rows[r, 1]) and np.isfinite(rows[r, 2])):
            continue
        q0, q1, q2 = position[0] - rows[r, 0], position[1] - rows[r, 1], position[2] - rows[r, 2]
        best = np.inf
        arg = -1
        for s in range(centres.shape[0]):
            d0, d1, d2 = q0 - centres[s, 0], q1 - centres[s, 1], q2 - centres[s, 2]
            gap = abs(math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radii[s])
            if gap < best:
                best, arg = gap, s
        if np.isfinite(seabed) and abs(q2 - seabed) < best:
            arg = centres.shape[0]
        if arg >= 0:
            out[r] = arg + 1.0 if arg < n_obstacles else 0.0
    return out


@jit
def forces_by_obstacle(labels, track_forces, rows, n_obstacles):
    """Per obstacle the summed force of its tracks (m, 3) and its first track's row (m, 3; NaN if none),
    and the summed force of the clutter tracks (3,) (see :func:`study.world.runner.by_obstacle`)."""
    f = np.zeros((n_obstacles, 3))
    d = np.full((n_obstacles, 3), np.nan)
    clutter = np.zeros(3)
    for r in range(labels.shape[0]):
        lab = labels[r]
        if lab >= 1.0:                                  # an obstacle (NaN compares false)
            o = int(lab) - 1
            for c in range(3):
                f[o, c] += track_forces[r, c]
            if not np.isfinite(d[o, 0]):
                for c in range(3):
                    d[o, c] = rows[r, c]
        elif lab == 0.0:
            for c in range(3):
                clutter[c] += track_forces[r, c]
    return f, d, clutter


@jit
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


@jit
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


@jit
def vehicle_sensors(truth, imu, imu_noise, pressure, p_noise, resolution, sectors, echo_noise, obstacles, beam, t,
                    held):
    """One period of one vehicle's own sensors with a scanning head, in one call: the IMU
    (:func:`study.world.sensors.imu_sample`), the pressure transmitter (``pressure_reading`` at the depth
    ``pos[2]``), the joint encoders (``quantise``) and the head (``sonar_sweep`` of ``sectors``, the held
    returns ``held`` updated in place). ``truth`` = ``(R, pos, accel_world, omega_body, q)``,
    ``obstacles`` = ``(centres, radii)``; the draws are the sensors' own.

    Returns ``(acc, gyro, mag, pressure, q_meas, returns, ages)``.
    """
    R, pos, accel_world, omega_body, q = truth
    centres, radii = obstacles
    acc, gyro, mag = imu_sample(R, accel_world, omega_body, imu, imu_noise)
    p = pressure_reading(pos[2], pressure, p_noise)
    q_meas = quantise(q, resolution)
    sonar_sweep(sectors, pos, R, centres, radii, beam, echo_noise, t, held)
    returns, stamps = held[0], held[1]
    return acc, gyro, mag, p, q_meas, returns.copy(), t - stamps
