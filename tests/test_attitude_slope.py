"""How much horizontal acceleration the Mahony filter takes for tilt, and why the table's gain is kept.

A filter that levels on the accelerometer tilts its estimate of down by -a_h/g under a horizontal
acceleration a_h. Linearised, the tilt estimate follows the apparent tilt through
``H(s) = (k_P s + k_I) / (s^2 + k_P s + k_I)``, so the tilt error's regression on ``-a_h/g`` at angular
frequency w is ``Re H(jw)``: the slope cannot drop below about one half for accelerations slower than
``k_P`` without a gain below their frequency, which lets the gyroscope's noise in.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from study.analysis.metrics import tilt_acceleration_slope
from study.vehicle.attitude import MahonyFilter
from study.world.sensors import Imu

DT = 0.1


def _slope(sp, g, kp, w, amplitude, periods, imu=None):
    """Level vehicle, heading north, horizontal acceleration ``amplitude sin(w t)`` along north; returns the
    slope of the tilt error on -a/g over the second half, and the rms tilt error there."""
    f = MahonyFilter.from_parameters(dataclasses.replace(sp, mahony_kp=kp), mag_reference="heading", g=g)
    T = periods * 2 * math.pi / w
    xs, ys = [], []
    for k in range(int(T / DT)):
        t = k * DT
        a = amplitude * math.sin(w * t)
        if imu is None:
            acc, gyro, mag = np.array([a, 0.0, -g]), np.zeros(3), np.array(sp.H_N)
        else:
            acc, gyro, mag = imu.measure(np.eye(3), np.array([a, 0.0, 0.0]), np.zeros(3))
        R = f.update(gyro, acc, mag, DT).R
        if t > T / 2:
            xs.append(-a / g)
            ys.append(R[2, 0])                      # north component of the estimated down (R_true = I)
    x, y = np.array(xs), np.array(ys)
    return float(x @ y / (x @ x)), float(np.sqrt(np.mean(y ** 2)))


@pytest.mark.parametrize("kp", [3.0, 0.3])
@pytest.mark.parametrize("w", [0.05, 0.3])
def test_tilt_follows_the_apparent_vertical_as_the_closed_form_says(params, kp, w):
    """Noiseless: the slope of the discrete filter against Re H(jw) of the continuous one (an independent
    closed form); tolerance 0.03 for the 10 Hz discretisation (w dt and k_P dt of 0.03-0.3)."""
    sp = params.sensors.noiseless()
    slope, _ = _slope(sp, params.environment.g, kp, w, 0.02, 40)
    ki = sp.mahony_ki
    s = 1j * w
    closed = ((kp * s + ki) / (s * s + kp * s + ki)).real
    assert slope == pytest.approx(closed, abs=0.03), f"k_P {kp}, w {w}: slope {slope:.4f}, Re H {closed:.4f}"


def test_the_table_gain_is_the_minimum_variance_crossover_of_the_imu(params):
    """k_P of the table is where the gyroscope's angle random walk and the accelerometer's white noise give
    equal tilt error, g N_gyro / N_acc (a first-order complementary filter's minimum-variance crossover)."""
    sp = params.sensors
    crossover = params.environment.g * sp.gyro_noise_density / sp.acc_noise_density
    assert sp.mahony_kp == pytest.approx(crossover, rel=0.05), f"k_P {sp.mahony_kp} vs {crossover:.3f} rad/s"


def test_a_lower_gain_lowers_the_slope_but_raises_the_tilt_error(params):
    """With the MTi-300 noise and a slow acceleration of the paper run's size (0.002 m/s^2 at 0.3 rad/s):
    the table's gain leaves a slope near 1; a tenth of it halves the slope but its tilt error is larger,
    and three times it gains nothing either. The accelerometer cannot tell 0.2 mg of acceleration from
    tilt with this gyroscope, so the table keeps the gain of the least tilt error."""
    sp, g = params.sensors, params.environment.g
    amp, w = 0.002, 0.3
    out = {}
    for kp in (0.1 * sp.mahony_kp, sp.mahony_kp, 3.0 * sp.mahony_kp):
        imu = Imu(dataclasses.replace(sp, acc_bias_sigma=0.0, gyro_bias_sigma=0.0), np.random.default_rng(5), DT, g)
        out[kp] = _slope(sp, g, kp, w, amp, 60, imu=imu)
    lo, mid, hi = (out[k] for k in sorted(out))
    assert mid[0] > 0.9 and lo[0] < 0.6, f"slopes {lo[0]:.2f} (k_P/10), {mid[0]:.2f} (k_P)"
    assert mid[1] < lo[1] and mid[1] < hi[1], (f"tilt rms {lo[1]:.2e} (k_P/10), {mid[1]:.2e} (k_P), "
                                               f"{hi[1]:.2e} (3 k_P) rad")


def test_the_slope_metric_reads_a_full_follower_as_one(params):
    """The stored-run metric on a synthetic table: an estimate that levels on the apparent vertical exactly."""
    import pandas as pd
    g = params.environment.g
    t = np.arange(0.0, 200.0, DT)
    a = 0.01 * np.sin(0.2 * t)
    x = 0.01 / 0.2 ** 2 * -np.sin(0.2 * t)            # position whose second derivative is a
    pitch = np.arctan2(a, g)                           # nose up by a/g: the apparent vertical leans back
    cols = {"t": t}
    cols.update({"v1_x": x, "v1_y": 0 * t, "v1_z": 0 * t, "v1_roll": 0 * t, "v1_pitch": 0 * t, "v1_yaw": 0 * t,
                 "v1_est_roll": 0 * t, "v1_est_pitch": pitch, "v1_est_yaw": 0 * t})
    m = tilt_acceleration_slope(pd.DataFrame(cols), g)
    assert m["slope"] == pytest.approx(1.0, abs=0.01) and m["correlation"] > 0.99, m
