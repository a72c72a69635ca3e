"""Measurement models of the on-board and surface sensors (paper sec. 3.3, eq. 38-45).

Every class here is a *pure measurement model*: it is given the true quantities
(positions, rotation matrices, accelerations, depths, joint angles) as arguments of
its ``measure`` method and returns only what the device would report. No class reads
a multibody model; the caller extracts the truth from whatever simulation it runs.
Randomness comes from a :class:`numpy.random.Generator` handed to the constructor by
the caller, so a run is reproducible from its seed. Constant biases (accelerometer,
gyroscope, pressure) are drawn once, in the constructor.

Every sensor figure lives in ``params/sensors.csv`` (see :data:`SCHEMA`) and reaches
the models through :class:`SensorParameters`; nothing here types in a sensor number.
:meth:`SensorParameters.noiseless` gives the same table with every noise, bias and
disturbance figure set to zero (and ``W`` to the identity): with it, every model
returns the exact truth.

Conventions
-----------
* World frame NED (x north, y east, z down); body frame x forward, y starboard,
  z down. ``R_wb`` maps body-frame vectors to the world frame (the paper's
  :math:`R_b^N(\\eta_2)`); roll, pitch, yaw follow the ZYX convention
  ``R = Rz(yaw) Ry(pitch) Rx(roll)`` as in :func:`study.parameters.rpy_to_matrix`.
* Gravity in the world frame is ``g_E = [0, 0, +g]`` (it points down, along +z).
* Quaternions are Hamilton quaternions ``[w, x, y, z]`` of the body-to-world
  rotation.
* Sampling: the internal sensors are read at the control period ``dt`` (the paper
  uses Delta t = 0.1 s, sec. 2.2). A white noise given as a *density* ``N`` (unit
  per sqrt(Hz)) becomes a per-sample standard deviation ``N * sqrt(1/dt)``: the
  sample is the average of the white signal over one period ``dt`` (equivalently,
  the noise is band-limited to the Nyquist frequency ``1/(2 dt)`` of a one-sided
  density). Figures given directly as per-sample standard deviations are used as is.
* Units: SI, except the magnetic field in uT and the angles that the datasheets
  print in degrees (stored with unit ``deg`` and exposed in rad by properties).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from mbs_models._jit import jit
from study.parameters.reader import read_only
from study.parameters.sensors import SensorParameters
from mbs_models.rotations import cross
from study.vehicle.attitude import (
    _positive,
    _rotation,
    _vectors,
    compensate_magnetometer,
)

__all__ = [
    "declination_model",
    "object_disturbance",
    "Usbl",
    "Gps",
    "ModemRanging",
    "Imu",
    "PressureSensor",
    "Echosounder",
    "ScanningSonar",
    "frame_echo_spheres",
    "hull_echo_spheres",
    "Clock",
    "calibration_estimate",
    "JointEncoders",
    "per_sample_sigma",
]


def _norm(v) -> float:
    """Euclidean norm of a vector: ``np.linalg.norm``'s own arithmetic (sqrt of the dot product)
    without its per-call overhead."""
    v = np.asarray(v, dtype=float).ravel()
    return math.sqrt(v.dot(v))


# --------------------------------------------------------------------------- helpers
def per_sample_sigma(density: float, dt: float) -> float:
    """Per-sample standard deviation of a white noise given by its density.

    Parameters
    ----------
    density : float
        Noise density, unit/sqrt(Hz).
    dt : float
        Sampling period, s (> 0).

    Returns
    -------
    float
        ``density * sqrt(1/dt)``: the std of the average of the white signal over
        one sampling period.
    """
    dt = _positive(dt, "dt")
    return float(density) * math.sqrt(1.0 / dt)


def _transpose_apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R^T v`` for one or a batch of rotations and vectors."""
    return np.einsum("...ji,...j->...i", R, v)


def calibration_estimate(params: SensorParameters, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The magnetometer calibration a vehicle carries: truth plus a residual error (eq. 41).

    A real vehicle knows ``W`` and ``H_d`` only from a calibration manoeuvre. The estimate is
    ``W + E_W`` and ``H_d + e_H`` with every element of ``E_W`` drawn from
    ``N(0, mag_cal_soft_iron_sigma^2)`` and every component of ``e_H`` from
    ``N(0, mag_cal_hard_iron_sigma^2)``, once per vehicle.

    Parameters
    ----------
    params : SensorParameters
        True ``W``, ``H_d`` and the residual figures.
    rng : numpy.random.Generator
        Source of the residual, seeded by the caller.

    Returns
    -------
    W_est : (3, 3), H_d_est : (3,)
    """
    W = np.array(params.W) + params.mag_cal_soft_iron_sigma * rng.standard_normal((3, 3))
    H = np.array(params.H_d) + params.mag_cal_hard_iron_sigma * rng.standard_normal(3)
    return read_only(W, (3, 3)), read_only(H, (3,))


def object_disturbance(params: SensorParameters, rng: np.random.Generator) -> np.ndarray:
    """Field of the grasped frame at one vehicle's magnetometer, body frame, uT (eq. 41's ``H_d`` gains it).

    The calibration is made before the grasp, so the steel frame's field is not in it. The grasp is
    rigid and the swarm keeps its heading, so in the body frame the field is nearly constant: an extra
    hard-iron term of norm ``mag_object_disturbance`` in a direction drawn uniformly once per vehicle.

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator
        The vehicle's calibration stream (drawn after its calibration residual).
    """
    v = rng.standard_normal(3)
    return read_only(params.mag_object_disturbance * v / np.linalg.norm(v), (3,))


def declination_model(params: SensorParameters) -> np.ndarray:
    """The Earth field a vehicle assumes: the true ``H^N`` turned about down by ``mag_declination_error``.

    Parameters
    ----------
    params : SensorParameters
        True ``H^N`` and the declination error.
    """
    a = math.radians(params.mag_declination_error)
    c, s = math.cos(a), math.sin(a)
    H = np.asarray(params.H_N, dtype=float)
    return read_only([c * H[0] - s * H[1], s * H[0] + c * H[1], H[2]], (3,))


class Clock:
    """Local clock of one node: ``local(t) = offset + (1 + drift) t``.

    Offset and drift are drawn once per node from ``N(0, clock_offset_sigma^2)`` and
    ``N(0, clock_drift_sigma^2)`` (both zero in the shipped table: synchronised clocks). Every
    time stamp a node writes (message headers, fix times) and every time it compares them with
    (its control loop time) is its own local clock, so an offset between two nodes appears as
    an error of the fix-lag compensation and of the G_d extrapolation.

    Parameters
    ----------
    params : SensorParameters
        ``clock_offset_sigma`` and ``clock_drift_sigma``.
    rng : numpy.random.Generator
        Source of the offset and drift, seeded by the caller.
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator):
        self.offset = float(params.clock_offset_sigma * rng.standard_normal())
        self.drift = float(params.clock_drift_sigma * rng.standard_normal())

    def local(self, t: float) -> float:
        """The node's clock reading at true time ``t`` (s)."""
        return self.offset + (1.0 + self.drift) * float(t)


# --------------------------------------------------------------------------- USBL, GPS, modem
class Usbl:
    """USBL fix of a modem relative to the transducer (eq. 38).

    The device measures the slant range ``r``, the bearing (azimuth) ``az =
    atan2(y, x)`` and the elevation ``el = atan2(z, sqrt(x^2 + y^2))`` of the
    modem in the transducer frame; Gaussian noise is added to these three spherical
    coordinates and the result is converted back to Cartesian coordinates. The
    Cartesian error is therefore neither white-isotropic nor range-independent
    (as the paper remarks): its std is ``sigma_r`` along the line of sight,
    ``r * sigma_el`` along the elevation direction and ``r cos(el) * sigma_az``
    across it, with ``sigma_r = max(usbl_sigma_range_min, usbl_sigma_range_rel * r)``.

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator
        Source of the noise, seeded by the caller.
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator):
        self.params = params
        self.rng = rng

    def sigma_range(self, r):
        """Std of the slant range at range ``r`` (m): ``max(floor, rel * r)``."""
        p = self.params
        return np.maximum(p.usbl_sigma_range_min, p.usbl_sigma_range_rel * np.asarray(r, float))

    def measure(self, p_rel) -> np.ndarray:
        """Measured position of the modem in the transducer frame (eq. 38).

        Parameters
        ----------
        p_rel : array_like, shape (3,) or (n, 3)
            True position of the modem relative to the transducer, expressed in the
            transducer frame (NED-aligned for a level surface vehicle), m.

        Returns
        -------
        numpy.ndarray, same shape as ``p_rel``
            Measured position, m.
        """
        p_rel = _vectors(p_rel, "p_rel")
        x, y, z = p_rel[..., 0], p_rel[..., 1], p_rel[..., 2]
        r = np.linalg.norm(p_rel, axis=-1)
        az = np.arctan2(y, x)
        el = np.arctan2(z, np.hypot(x, y))
        n = self.rng.standard_normal(p_rel.shape)
        par = self.params
        r_m = r + self.sigma_range(r) * n[..., 0]
        az_m = az + par.usbl_sigma_bearing * n[..., 1]
        el_m = el + par.usbl_sigma_elevation * n[..., 2]
        ce = np.cos(el_m)
        return np.stack([r_m * ce * np.cos(az_m), r_m * ce * np.sin(az_m),
                         r_m * np.sin(el_m)], axis=-1)


class Gps:
    """GPS fix of the surface vehicle (ROSV position entering eq. 20).

    The north and east errors are each a first-order Gauss-Markov process of stationary std
    ``gps_sigma`` and correlation time ``gps_corr_time`` (GNSS position errors from the atmosphere,
    orbits and multipath are correlated over minutes, not white): between two readings ``dt`` apart
    ``e <- phi e + sigma sqrt(1 - phi^2) w`` with ``phi = exp(-dt / tau)``, so that
    ``E[e(t) e(t + s)] = sigma^2 exp(-|s| / tau)`` exactly at the sampled instants. The first error is
    drawn from the stationary distribution. ``gps_corr_time = 0`` gives white noise. The depth
    component is returned unchanged (a surface vehicle floats at a known depth, which is not taken
    from the GPS).

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator):
        self.params = params
        self.rng = rng
        self.error = None            # current north-east error (2,), m
        self._t = None               # time of the last reading, s

    def measure(self, p, t: float | None = None) -> np.ndarray:
        """Measured world position of the surface vehicle.

        Parameters
        ----------
        p : array_like, shape (3,) or (n, 3)
            True position in the world NED frame, m. An ``(n, 3)`` batch gets independent white
            errors (no time order).
        t : float, optional
            True time of the reading, s; readings of a (3,) position must come in time order.
            None: an independent (white) error.

        Returns
        -------
        numpy.ndarray, same shape as ``p``
        """
        p = _vectors(p, "p")
        sigma, tau = self.params.gps_sigma, self.params.gps_corr_time
        w = self.rng.standard_normal(p.shape)
        if p.ndim == 1 and t is not None and tau > 0:
            if self.error is None:
                self.error = sigma * w[:2]
            else:
                dt = float(t) - self._t
                if dt < 0:
                    raise ValueError(f"Gps.measure: time {t} s is before the previous reading at {self._t} s")
                phi = math.exp(-dt / tau)
                self.error = phi * self.error + sigma * math.sqrt(1.0 - phi * phi) * w[:2]
            self._t = float(t)
            noise = np.array([self.error[0], self.error[1], 0.0])
        else:
            noise = sigma * w
            noise[..., 2] = 0.0
        return p + noise


class ModemRanging:
    """Inter-vehicle range from the acoustic modem's time of flight (sec. 3.3.1).

    ``d_meas = max(0, d + delta)``, ``delta ~ N(0, modem_sigma_range^2)``; the clip
    at zero only matters for distances of the order of the noise. Packet losses
    and delays are not modelled (the paper leaves them out as well).

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator):
        self.params = params
        self.rng = rng

    def measure(self, distance):
        """Measured range.

        Parameters
        ----------
        distance : float or array_like
            True distance(s) between the two modems, m (>= 0).

        Returns
        -------
        float or numpy.ndarray
            Measured range(s), m; a float for a scalar input.
        """
        d = np.asarray(distance, dtype=float)
        if np.any(d < 0):
            raise ValueError("distance must be >= 0")
        out = np.maximum(0.0, d + self.params.modem_sigma_range * self.rng.standard_normal(d.shape))
        return float(out) if out.ndim == 0 else out


# --------------------------------------------------------------------------- IMU
class Imu:
    """Three-axis accelerometer, gyroscope and magnetometer (eq. 39-41).

    * accelerometer (eq. 39): ``a = R^T (a_world - g_E) + b_a + delta_a`` with
      ``g_E = [0, 0, +g]`` (NED, gravity points down). At rest ``a_world = 0`` and
      the reading is ``R^T [0, 0, -g]``: a level vehicle reads ``-g`` along its z
      (down) axis, i.e. the specific force of the support points up.
    * gyroscope (eq. 40): ``w = omega_body + b_w + delta_w``.
    * magnetometer (eq. 41): ``m = W R^T H^N + H_d + delta_m``.

    The biases ``b_a`` and ``b_w`` are drawn once here, each axis from a zero-mean
    Gaussian of std ``acc_bias_sigma`` / ``gyro_bias_sigma``. The white noises are
    per sample: ``density * sqrt(1/dt)`` for the accelerometer and gyroscope,
    ``mag_noise_sigma`` for the magnetometer.

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator
    dt : float
        Sampling period, s (the control period, 0.1 s in the paper).
    g : float
        Norm of the gravitational acceleration, m/s^2 (from the environment table).

    Attributes
    ----------
    acc_bias, gyro_bias : numpy.ndarray, shape (3,)
        The constant biases drawn for this unit, m/s^2 and rad/s.
    sigma_acc, sigma_gyro, sigma_mag : float
        Per-sample noise std of each axis.
    g_E : numpy.ndarray, shape (3,)
        Gravity in the world frame, ``[0, 0, g]``.
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator, dt: float,
                 g: float):
        self.params = params
        self.rng = rng
        self.dt = _positive(dt, "dt")
        self.g_E = np.array([0.0, 0.0, _positive(g, "g")])
        self.acc_bias = params.acc_bias_sigma * rng.standard_normal(3)
        self.gyro_bias = params.gyro_bias_sigma * rng.standard_normal(3)
        self.sigma_acc = per_sample_sigma(params.acc_noise_density, self.dt)
        self.sigma_gyro = per_sample_sigma(params.gyro_noise_density, self.dt)
        self.sigma_mag = float(params.mag_noise_sigma)
        #: the unit's constants as the record :func:`imu_sample` takes
        self.constants = ImuConstants(self.g_E, self.acc_bias, self.gyro_bias, self.sigma_acc, self.sigma_gyro,
                                      self.sigma_mag, *(np.array(x, dtype=float) for x in (params.H_N, params.W,
                                                                                           params.H_d)))

    def measure(self, R_wb, accel_world, omega_body):
        """One IMU sample (eq. 39-41).

        Parameters
        ----------
        R_wb : array_like, shape (3, 3) or (n, 3, 3)
            True body-to-world rotation.
        accel_world : array_like, shape (3,) or (n, 3)
            True acceleration of the sensor in the world frame (``ddot eta_1``), m/s^2.
        omega_body : array_like, shape (3,) or (n, 3)
            True angular velocity in the body frame (``nu_2``), rad/s.

        Returns
        -------
        acc : numpy.ndarray
            Accelerometer reading, body frame, m/s^2.
        gyro : numpy.ndarray
            Gyroscope reading, body frame, rad/s.
        mag : numpy.ndarray
            Raw magnetometer reading, body frame, uT (compensate with
            :meth:`compensate` before use).
        """
        R = _rotation(R_wb, "R_wb")
        a_w = _vectors(accel_world, "accel_world")
        w_b = _vectors(omega_body, "omega_body")
        if R.shape == (3, 3) and a_w.shape == (3,) and w_b.shape == (3,):
            return imu_sample(np.ascontiguousarray(R), a_w, w_b, self.constants, self.rng.standard_normal((3, 3)))
        shape = np.broadcast_shapes(R.shape[:-2], a_w.shape[:-1], w_b.shape[:-1])
        n = self.rng.standard_normal((3,) + shape + (3,))      # the same draws as one (3, 3) per sample
        Rb = np.broadcast_to(R, shape + (3, 3)).reshape(-1, 3, 3)
        ab = np.broadcast_to(a_w, shape + (3,)).reshape(-1, 3)
        wb = np.broadcast_to(w_b, shape + (3,)).reshape(-1, 3)
        nb = n.reshape(3, -1, 3)
        out = np.empty((3, Rb.shape[0], 3))
        for k in range(Rb.shape[0]):
            out[:, k] = imu_sample(np.ascontiguousarray(Rb[k]), ab[k], wb[k], self.constants,
                                   np.ascontiguousarray(nb[:, k]))
        acc, gyro, mag = (x.reshape(shape + (3,)) for x in out)
        return acc, gyro, mag

    def compensate(self, m) -> np.ndarray:
        """Hard/soft-iron compensation with this unit's calibration (eq. 41).

        Parameters
        ----------
        m : array_like, shape (3,) or (n, 3)
            Raw magnetometer readings, uT.

        Returns
        -------
        numpy.ndarray
            ``W^{-1} (m - H_d)``, an estimate of ``R^T H^N``, uT.
        """
        return compensate_magnetometer(m, self.params.W, self.params.H_d)


# --------------------------------------------------------------------------- pressure
class PressureSensor:
    """Digital pressure transmitter and depth estimate (eq. 43-45).

    The reading is ``p = p_atm + rho g max(z, 0) + b_p + delta_p`` (eq. 43; above
    the surface the sensor reads the atmospheric pressure). The bias ``b_p`` is
    drawn once here. Before depths can be computed, :meth:`initialise` averages
    ``pressure_init_samples`` readings taken at start-up at a known depth
    ``z_known`` (at the surface, ``z_known = 0``, in the usual case) and stores the
    atmospheric pressure as the sensor sees it, ``p_atm_hat = mean(p) - rho g
    z_known``, which contains ``b_p``; the depth ``(p - p_atm_hat) / (rho g)``
    (eq. 44) is then free of the bias (eq. 45), and its error is the reading noise
    ``delta_p / (rho g)`` plus a constant start-up error of std
    ``pressure_noise_sigma / sqrt(pressure_init_samples) / (rho g)``.

    ``rho`` and ``g`` are arguments of the methods, to be taken from the project's
    environment table.

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator

    Attributes
    ----------
    bias : float
        The constant bias ``b_p`` drawn for this unit, Pa.
    p_atm_hat : float or None
        Atmospheric pressure measured at start-up (None before :meth:`initialise`), Pa.
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator):
        self.params = params
        self.rng = rng
        self.bias = float(params.pressure_bias_sigma * rng.standard_normal())
        self.p_atm_hat: float | None = None

    def measure(self, z, rho: float, g: float):
        """Pressure reading at depth ``z`` (eq. 43).

        Parameters
        ----------
        z : float or array_like
            True depth of the sensor (world z, positive down), m.
        rho : float
            Water density, kg/m^3.
        g : float
            Gravitational acceleration, m/s^2.

        Returns
        -------
        float or numpy.ndarray
            Pressure, Pa.
        """
        c = self.constants(rho, g)
        if isinstance(z, float):          # one reading
            return pressure_reading(z, c, self.rng.standard_normal())
        z = np.asarray(z, dtype=float)
        noise = self.rng.standard_normal(z.shape)
        p = np.array([pressure_reading(float(zk), c, float(nk)) for zk, nk in zip(z.ravel(), noise.ravel())])
        p = p.reshape(z.shape)
        return float(p) if p.ndim == 0 else p

    def constants(self, rho: float, g: float) -> "PressureConstants":
        """The unit's constants as the record :func:`pressure_reading` takes, for water ``rho`` and gravity ``g``."""
        rg = _positive(rho, "rho") * _positive(g, "g")
        return PressureConstants(float(self.params.p_atm), rg, self.bias, float(self.params.pressure_noise_sigma))

    def initialise(self, rho: float, g: float, z_known: float = 0.0) -> float:
        """Measure the atmospheric pressure at start-up (eq. 44).

        Parameters
        ----------
        rho : float
            Water density, kg/m^3.
        g : float
            Gravitational acceleration, m/s^2.
        z_known : float, default 0.0
            Known depth of the sensor during the start-up readings, m (0: at the
            surface).

        Returns
        -------
        float
            ``p_atm_hat``, Pa.
        """
        n = self.params.pressure_init_samples
        readings = self.measure(np.full(n, float(z_known)), rho, g)
        self.p_atm_hat = float(np.mean(readings) - rho * g * max(float(z_known), 0.0))
        return self.p_atm_hat

    def depth(self, p, rho: float, g: float):
        """Depth from a pressure reading (eq. 44).

        Parameters
        ----------
        p : float or array_like
            Pressure reading(s), Pa.
        rho : float
            Water density, kg/m^3.
        g : float
            Gravitational acceleration, m/s^2.

        Returns
        -------
        float or numpy.ndarray
            ``(p - p_atm_hat) / (rho g)``, m.
        """
        if self.p_atm_hat is None:
            raise RuntimeError("PressureSensor.initialise must be called before depth()")
        z = (np.asarray(p, dtype=float) - self.p_atm_hat) / (_positive(rho, "rho") * _positive(g, "g"))
        return float(z) if z.ndim == 0 else z

    def measure_depth(self, z, rho: float, g: float):
        """Measured depth ``z + delta_z`` (eq. 45): :meth:`measure` then :meth:`depth`.

        Parameters
        ----------
        z : float or array_like
            True depth, m.
        rho : float
            Water density, kg/m^3.
        g : float
            Gravitational acceleration, m/s^2.

        Returns
        -------
        float or numpy.ndarray
            Measured depth, m.
        """
        return self.depth(self.measure(z, rho, g), rho, g)


# --------------------------------------------------------------------------- echosounder
class Echosounder:
    """Obstacle distance vectors in the body frame, ``d_obs^V`` of eq. 22 (sec. 3.3.4).

    Geometry. The paper's device is a single-beam Imagenex 852 (10 deg beam, 50 m),
    but eq. 22 needs a full vector to each obstacle, which a fixed single beam cannot
    give. The model is therefore an idealised scanning / multibeam head at the
    vehicle origin looking along body x: obstacles are spheres, and an obstacle is
    detected when the nearest point of its surface (on the line from the vehicle to
    the centre) lies

    * between ``echo_min_range`` and ``echo_max_range`` from the vehicle, and
    * within the cone of half-angle ``echo_fov_half_angle`` about body x.

    The detection decision uses the true geometry. A sphere whose nearest point is
    outside the cone is not reported even if part of it lies inside; occlusion of
    one obstacle by another is ignored. Setting ``echo_fov_half_angle`` to
    ``echo_beam_width / 2`` models the bare single beam along body x.

    Noise. The range gets Gaussian noise of std ``echo_sigma``. The reported
    direction is the axis of the beam that returned the echo, and any beam whose
    cone contains the true direction may be that one: the reported direction is
    drawn uniformly on the spherical cap of half-angle ``echo_beam_width / 2``
    about the true direction (uniform in solid angle, so the cosine of the angular
    error is uniform on ``[cos(beam/2), 1]``). The angular error never exceeds half
    the beam width; its mean is about a third of the beam width.

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator):
        self.params = params
        self.rng = rng

    def ideal(self, p_vehicle, R_wb, sphere_centres, radii):
        """Noise-free body-frame vectors to the nearest surface points and detection flags.

        Parameters
        ----------
        p_vehicle : array_like, shape (3,)
            Vehicle (sensor) position in the world frame, m.
        R_wb : array_like, shape (3, 3)
            Body-to-world rotation of the vehicle.
        sphere_centres : array_like, shape (m, 3)
            Obstacle centres in the world frame, m.
        radii : array_like, shape (m,)
            Obstacle radii, m.

        Returns
        -------
        vectors : numpy.ndarray, shape (m, 3)
            ``R^T (s - p)`` with ``s`` the nearest surface point of each sphere, m.
        detected : numpy.ndarray of bool, shape (m,)
        """
        p = np.asarray(p_vehicle, dtype=float).reshape(3)
        R = _rotation(R_wb, "R_wb").reshape(3, 3)
        c = np.asarray(sphere_centres, dtype=float).reshape(-1, 3)
        r = np.asarray(radii, dtype=float).reshape(-1)
        if r.shape[0] != c.shape[0]:
            raise ValueError(f"{c.shape[0]} sphere centres but {r.shape[0]} radii")
        if np.any(r < 0):
            raise ValueError("radii must be >= 0")
        d_centre = (c - p) @ R  # rows R^T (c - p)
        dist = np.linalg.norm(d_centre, axis=1)
        safe = np.where(dist > 0, dist, 1.0)
        u = d_centre / safe[:, None]
        rng_surface = dist - r
        par = self.params
        detected = ((dist > 0) & (rng_surface >= par.echo_min_range)
                    & (rng_surface <= par.echo_max_range)
                    & (u[:, 0] >= math.cos(par.echo_fov_half_angle_rad)))
        return rng_surface[:, None] * u, detected

    def measure(self, p_vehicle, R_wb, sphere_centres, radii) -> np.ndarray:
        """Measured body-frame vectors to the detected obstacles (eq. 22's ``d_obs^V``).

        Parameters
        ----------
        p_vehicle : array_like, shape (3,)
            Vehicle (sensor) position in the world frame, m.
        R_wb : array_like, shape (3, 3)
            Body-to-world rotation of the vehicle.
        sphere_centres : array_like, shape (m, 3)
            Obstacle centres in the world frame, m.
        radii : array_like, shape (m,)
            Obstacle radii, m.

        Returns
        -------
        numpy.ndarray, shape (m, 3)
            One row per obstacle: the measured vector from the vehicle to the
            nearest surface point in the body frame, m, or NaN where the obstacle
            is not detected.
        """
        vec, detected = self.ideal(p_vehicle, R_wb, sphere_centres, radii)
        m = vec.shape[0]
        out = np.full((m, 3), np.nan)
        par = self.params
        n_range = self.rng.standard_normal(m)
        u_cos = self.rng.random(m)
        u_phi = self.rng.random(m)
        cos_half = math.cos(0.5 * par.echo_beam_width_rad)
        for k in np.flatnonzero(detected):
            rho = _norm(vec[k])
            u = vec[k] / rho
            rho_m = rho + par.echo_sigma * n_range[k]
            if par.echo_beam_width > 0:
                cos_t = 1.0 - u_cos[k] * (1.0 - cos_half)
                sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
                e1, e2 = _perpendicular_basis(u)
                phi = 2.0 * math.pi * u_phi[k]
                u = cos_t * u + sin_t * (math.cos(phi) * e1 + math.sin(phi) * e2)
            out[k] = rho_m * u
        return out


class ScanningSonar:
    """Mechanically scanned head: one beam, rotating in the vehicle's x-y plane (sec. 3.3.4).

    The head turns through 360 deg about body z in ``echo_scan_period`` and pings once per
    sector of ``echo_beam_width`` (36 sectors at 10 deg). A ping looks along the sector's axis
    ``u = (cos a, sin a, 0)`` (body frame) and returns the range of the *first* echo inside its
    cone of half-angle ``echo_beam_width / 2``: the nearest sphere surface along the cone ray
    closest to each sphere, so a nearer obstacle hides a farther one in the same beam. Ranges
    outside ``[echo_min_range, echo_max_range]`` give no echo. The reported vector is the
    measured range (noise ``echo_sigma``) along the beam axis: the direction error is up to half
    the beam width, as for the real device.

    Clutter. Everything in the water echoes, not only the obstacles: the caller hands in the spheres
    of every body around the head (the obstacles, and the sphere stand-ins of the carried frame and
    of the other vehicles' hulls, :func:`frame_echo_spheres`, :func:`hull_echo_spheres`), and a flat
    seabed at depth ``seabed`` reflects the steepest ray of the cone where that ray meets it
    (:func:`sonar_echo`). The head's own vehicle and arm do not echo: the head is mounted clear of
    the hull, and the arm is not modelled as a reflector.

    Between sweeps the head holds the last return of every sector (a ping without echo clears
    its sector). Returns carry no label: which obstacle an echo came from is for the agent to
    work out (:class:`study.vehicle.estimation.ObstacleTracker`). Each held return has an age (time
    since its ping) so that the agent can compensate its own motion since. The world keeps the source
    of each held return (:attr:`sources`: sphere index, -2 seabed, -1 none), which it never hands on.

    Parameters
    ----------
    params : SensorParameters (``echo_scan_period`` > 0)
    rng : numpy.random.Generator
    phase : float, default 0.0
        Head angle at t = 0 (rad).
    seabed : float, default inf
        Depth of a flat seabed, world z [m] (the scenario's ``seabed_depth``); inf: none.
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator, phase: float = 0.0,
                 seabed: float = math.inf):
        if not params.echo_scan_period > 0:
            raise ValueError("ScanningSonar needs echo_scan_period > 0")
        if not params.echo_beam_width > 0:
            raise ValueError("ScanningSonar needs echo_beam_width > 0")
        self.params = params
        self.rng = rng
        self.n_sectors = max(1, int(round(360.0 / params.echo_beam_width)))
        self.angles = phase + 2.0 * math.pi * np.arange(self.n_sectors) / self.n_sectors
        self.returns = np.full((self.n_sectors, 3), np.nan)
        self.stamps = np.full(self.n_sectors, np.nan)
        self.sources = np.full(self.n_sectors, -1, dtype=np.int64)
        #: the held returns, their ping times and sources, which :func:`sonar_sweep` updates in place
        self.held = (self.returns, self.stamps, self.sources)
        #: the head's constants as the record :func:`sonar_ping` and :func:`sonar_sweep` take
        self.beam = SonarBeam(self.angles, 0.5 * params.echo_beam_width_rad, float(params.echo_min_range),
                              float(params.echo_max_range), float(params.echo_sigma), float(seabed))
        self._t_prev = None

    def advance(self, t: float):
        """Turn the head to ``t``: the sectors passed in ``(t_prev, t]`` (sector 0 at the start) and this
        period's draws of the range noise, one per sector (drawn every period, used for the swept ones)."""
        T, n = self.params.echo_scan_period, self.n_sectors
        t = float(t)
        first = self._t_prev is None                 # the head starts at sector 0
        k0 = 0 if first else math.floor(self._t_prev / T * n + 1e-9)
        k1 = 0 if first else math.floor(t / T * n + 1e-9)
        self._t_prev = t
        return swept_sectors(first, k0, k1, n), self.rng.standard_normal(n)

    def measure(self, t: float, p_vehicle, R_wb, sphere_centres, radii) -> tuple[np.ndarray, np.ndarray]:
        """Ping the sectors the head passed in ``(t_prev, t]``; return the held returns.

        Parameters
        ----------
        t : float
            Current time (s).
        p_vehicle : array_like, shape (3,)
            Vehicle (head) position in the world frame, m.
        R_wb : array_like, shape (3, 3)
            Body-to-world rotation.
        sphere_centres : array_like, shape (m, 3)
            Centres of the echoing spheres (obstacles, then any clutter stand-ins), world frame, m.
        radii : array_like, shape (m,)
            Their radii, m.

        Returns
        -------
        returns : (n_sectors, 3) body-frame vectors vehicle -> echo point, NaN rows = no echo held
        ages : (n_sectors,) time since each held return's ping, s (NaN = none)
        """
        p = np.asarray(p_vehicle, float).reshape(3)
        R = _rotation(R_wb, "R_wb").reshape(3, 3)
        c = np.asarray(sphere_centres, float).reshape(-1, 3)
        r = np.asarray(radii, float).reshape(-1)
        t = float(t)
        sectors, noise = self.advance(t)
        sonar_sweep(sectors, p, np.ascontiguousarray(R), c, r, self.beam, noise, t, self.held)
        return self.returns.copy(), t - self.stamps


def _sphere_spacing(radius: float, depth: float) -> float:
    """Largest spacing of equal spheres of ``radius`` along a line whose union dips at most ``depth``
    below the swept tube's surface between two centres: ``2 sqrt(r^2 - (r - depth)^2)``."""
    depth = min(max(float(depth), 0.0), float(radius))
    return 2.0 * math.sqrt(radius ** 2 - (radius - depth) ** 2)


def frame_echo_spheres(length, breadth, height, diameter, depth) -> tuple[np.ndarray, np.ndarray]:
    """Spheres standing in for the open frame's 12 tubular members as a sonar sees them, object frame.

    Each member (:func:`mbs_models.hydro_coefficients.frame_members`) becomes equal spheres of the
    tube's radius on its centre line, end to end, spaced so that their union dips at most ``depth``
    below the tube's surface between two centres (the caller gives half the range noise: the stand-in
    is then finer than the range the head reports). The spheres at a member's ends sit on the corner
    nodes, which the welded tubes fill alike.

    Parameters
    ----------
    length, breadth, height : float
        The frame's envelope (Table 8) [m].
    diameter : float
        Outer diameter of the members (``frame_member_diameter``) [m].
    depth : float
        Largest dip of the stand-in's surface below the tube's between two spheres [m].

    Returns
    -------
    centres : (k, 3) object frame [m]; radii : (k,) [m]
    """
    from mbs_models.hydro_coefficients import frame_members

    centres, axes, lengths = frame_members(length, breadth, height, diameter)
    r = 0.5 * float(diameter)
    step = _sphere_spacing(r, depth)
    out = []
    for c, a, L in zip(centres, axes, lengths):
        n = max(1, int(math.ceil(L / step)))
        s = np.linspace(-0.5 * L, 0.5 * L, n + 1)
        out.append(c[None, :] + s[:, None] * a[None, :])
    pts = np.unique(np.round(np.vstack(out), 12), axis=0)      # the corner nodes once
    return pts, np.full(len(pts), r)


def hull_echo_spheres(length, breadth, height) -> tuple[np.ndarray, np.ndarray]:
    """Spheres standing in for a vehicle's hull box (Table 5) as a sonar sees it, vehicle frame.

    Spheres of radius half the smallest side, centred on a grid over the box shrunk by that radius,
    at most one radius apart along each axis: their union spans the box's length, breadth and height
    (its edges and corners rounded, within the radius). The hull's fins and thrusters are not modelled.

    Parameters
    ----------
    length, breadth, height : float
        The box [m] (Table 5 for a hull; the closed-box object's envelope, Table 8).

    Returns
    -------
    centres : (k, 3) vehicle frame [m]; radii : (k,) [m]
    """
    half = 0.5 * np.array([length, breadth, height], dtype=float)
    r = float(half.min())
    axes = []
    for h in half - r:
        n = max(1, int(math.ceil(2.0 * h / r)))
        axes.append(np.linspace(-h, h, n + 1) if h > 0 else np.zeros(1))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid, np.full(len(grid), r)


def _perpendicular_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing the unit vector ``u`` to an orthonormal basis."""
    helper = np.zeros(3)
    helper[int(np.argmin(np.abs(u)))] = 1.0
    e1 = cross(u, helper)
    e1 /= math.sqrt(float(e1 @ e1))
    return e1, cross(u, e1)


# --------------------------------------------------------------------------- encoders
class JointEncoders:
    """Joint angle encoders: quantisation to ``encoder_resolution``.

    ``q_meas = res * round(q / res)`` (error uniform on ``[-res/2, res/2]``, std
    ``res / sqrt(12)``); a resolution of 0 returns the angles unchanged.

    Parameters
    ----------
    params : SensorParameters
    rng : numpy.random.Generator, optional
        Unused (the model is deterministic); accepted for a uniform interface.
    """

    def __init__(self, params: SensorParameters, rng: np.random.Generator | None = None):
        self.params = params
        self.rng = rng

    def measure(self, q) -> np.ndarray:
        """Measured joint angles.

        Parameters
        ----------
        q : array_like, shape (7,) or (n, 7)
            True joint angles, rad.

        Returns
        -------
        numpy.ndarray, same shape
        """
        return quantise(np.asarray(q, dtype=float), float(self.params.encoder_resolution))


# --------------------------------------------------------------------------- compiled models
class ImuConstants(NamedTuple):
    """One IMU unit's constants (:attr:`Imu.constants`)."""

    g_E: np.ndarray                #: gravity in the world frame [0, 0, g]
    acc_bias: np.ndarray
    gyro_bias: np.ndarray
    sigma_acc: float
    sigma_gyro: float
    sigma_mag: float
    H_N: np.ndarray                #: Earth field, world NED [uT]
    W: np.ndarray                  #: soft-iron matrix
    H_d: np.ndarray                #: hard-iron offset [uT]


class PressureConstants(NamedTuple):
    """One pressure transmitter's constants (:meth:`PressureSensor.constants`)."""

    p_atm: float                   #: atmospheric pressure [Pa]
    rho_g: float                   #: rho g [Pa/m]
    bias: float                    #: b_p [Pa]
    sigma: float                   #: reading noise [Pa]


class SonarBeam(NamedTuple):
    """The scanning head's constants (:attr:`ScanningSonar.beam`)."""

    angles: np.ndarray             #: sector axes, body x-y plane [rad]
    half: float                    #: half beam width [rad]
    min_range: float
    max_range: float
    sigma: float                   #: range noise [m]
    seabed: float = math.inf       #: depth of a flat seabed, world z [m] (inf: none within reach)


@jit
def _transpose_apply3(R, v):
    out = np.empty(3)
    for i in range(3):
        out[i] = R[0, i] * v[0] + R[1, i] * v[1] + R[2, i] * v[2]
    return out


@jit
def imu_sample(R, accel_world, omega_body, c, noise):
    """One IMU sample (eq. 39-41): ``(acc, gyro, mag)`` of a unit with constants ``c`` (:class:`ImuConstants`);
    ``noise`` (3, 3) holds the standard normal draws of the accelerometer, gyroscope and magnetometer."""
    acc = _transpose_apply3(R, accel_world - c.g_E) + c.acc_bias + c.sigma_acc * noise[0]
    gyro = omega_body + c.gyro_bias + c.sigma_gyro * noise[1]
    h_b = _transpose_apply3(R, c.H_N)
    mag = np.empty(3)
    for r in range(3):
        mag[r] = (c.W[r, 0] * h_b[0] + c.W[r, 1] * h_b[1] + c.W[r, 2] * h_b[2]) + c.H_d[r] + c.sigma_mag * noise[2, r]
    return acc, gyro, mag


@jit
def pressure_reading(z, c, noise):
    """Pressure at depth ``z`` (eq. 43): ``p_atm + rho g max(z, 0) + b_p + sigma noise`` (:class:`PressureConstants`)."""
    return c.p_atm + c.rho_g * max(z, 0.0) + c.bias + c.sigma * noise


@jit
def quantise(q, resolution):
    """Encoder readings: ``q`` rounded (half to even) to a multiple of ``resolution`` (0: unchanged)."""
    if resolution == 0:
        return q.copy()
    return resolution * np.rint(q / resolution)


@jit
def sonar_echo(p, R, u_body, centres, radii, beam):
    """First echo of the beam along ``u_body`` (head at ``p``, attitude ``R``): ``(range, source)``.

    Every echoing body is a union of spheres (``centres``, ``radii``: the obstacles, and the stand-ins of
    the carried frame and of the neighbours' hulls, :func:`frame_echo_spheres`, :func:`hull_echo_spheres`);
    for each sphere, the nearest surface point along the cone ray closest to its centre (cone
    half-angle ``beam.half``), and for the seabed (the plane ``z = beam.seabed``, world NED) the cone ray
    pointing most steeply down. The nearest of them is the echo (a nearer body occludes a farther one in
    the same beam). ``source`` is the index of the sphere, ``-2`` for the seabed, ``-1`` for no echo
    (range NaN): nothing in the cone within ``[min_range, max_range]``, or the head inside a sphere.
    """
    u = np.empty(3)
    for r in range(3):
        u[r] = R[r, 0] * u_body[0] + R[r, 1] * u_body[1] + R[r, 2] * u_body[2]
    best = math.inf
    src = -1
    for k in range(centres.shape[0]):
        v = centres[k] - p
        r = radii[k]
        dist = math.sqrt(v @ v)
        if dist <= r:
            return math.nan, -1                  # inside a body: no sensible echo
        psi = math.acos(max(-1.0, min(1.0, (v @ u) / dist)))
        alpha = math.asin(r / dist)
        if psi > alpha + beam.half:
            continue
        phi = max(psi - beam.half, 0.0)          # cone ray closest to the sphere centre
        s = dist * math.sin(phi)
        if s > r:
            continue
        rng_hit = dist * math.cos(phi) - math.sqrt(max(r * r - s * s, 0.0))
        if rng_hit < best:
            best, src = rng_hit, k
    if math.isfinite(beam.seabed):
        # the steepest ray of the cone: elevation below the horizontal of the axis plus the half beam
        down = math.asin(max(-1.0, min(1.0, u[2]))) + beam.half
        height = beam.seabed - p[2]
        if height <= 0.0:
            return math.nan, -1                  # at or below the seabed: no sensible echo
        if down > 0.0:
            rng_hit = height / math.sin(min(down, 0.5 * math.pi))
            if rng_hit < best:
                best, src = rng_hit, -2
    if not (beam.min_range <= best <= beam.max_range):
        return math.nan, -1
    return best, src


@jit
def sonar_ping(p, R, u_body, centres, radii, beam):
    """Range of the first echo of the beam along ``u_body`` (:func:`sonar_echo`); NaN = none."""
    return sonar_echo(p, R, u_body, centres, radii, beam)[0]


@jit
def swept_sectors(first, k0, k1, n):
    """Sectors the head passed: sector 0 at the start, else ``k0+1 .. k1`` modulo ``n`` (every sector
    once after a full turn), as unique indices in increasing order."""
    if first:
        return np.zeros(1, dtype=np.int64)
    if k1 - k0 >= n:
        return np.arange(n)
    hit = np.zeros(n, dtype=np.bool_)
    for k in range(k0 + 1, k1 + 1):
        hit[k % n] = True
    return np.nonzero(hit)[0]


@jit
def sonar_sweep(sectors, p, R, centres, radii, beam, noise, t, held):
    """Ping ``sectors`` (unique indices) and update, in place, the held returns, their stamps and their
    sources (:func:`sonar_echo`; what the world knows of each echo, never handed to the agent) ``held``."""
    returns, stamps, sources = held
    for k in sectors:
        a = beam.angles[k]
        u_b = np.array([math.cos(a), math.sin(a), 0.0])
        rho, src = sonar_echo(p, R, u_b, centres, radii, beam)
        sources[k] = src
        if math.isfinite(rho):
            returns[k] = (rho + beam.sigma * noise[k]) * u_b
            stamps[k] = t
        else:
            returns[k] = np.nan
            stamps[k] = np.nan
