"""Schema and typed object of ``params/sensors.csv`` (sec. 3.3 devices), shared by the world's sensor
models and the vehicle's filters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Mapping

import numpy as np

from study.parameters.reader import ParameterError, read_only

__all__ = [
    "TABLE_FILE",
    "SCHEMA",
    "SensorParameters",
]


#: File name of the sensor table inside ``params/``.
TABLE_FILE = "sensors.csv"


_XYZ = "xyz"


_W_NAMES = tuple(f"W_{i}{j}" for i in range(1, 4) for j in range(1, 4))


#: symbol -> (unit, rule) of every row of ``params/sensors.csv``; rules as in
#: :func:`study.parameters.read_symbol_table`.
SCHEMA: Mapping[str, tuple[str, str]] = {
    # USBL on the surface vehicle (eq. 38)
    "usbl_sigma_range_rel": ("1", "nonneg"),
    "usbl_sigma_range_min": ("m", "nonneg"),
    "usbl_sigma_bearing": ("rad", "nonneg"),
    "usbl_sigma_elevation": ("rad", "nonneg"),
    # GPS of the surface vehicle (eq. 20)
    "gps_sigma": ("m", "nonneg"),
    # acoustic modem ranging (sec. 3.3.1)
    "modem_sigma_range": ("m", "nonneg"),
    # IMU (eq. 39-41)
    "acc_noise_density": ("m/s^2/sqrt(Hz)", "nonneg"),
    "acc_bias_sigma": ("m/s^2", "nonneg"),
    "gyro_noise_density": ("rad/s/sqrt(Hz)", "nonneg"),
    "gyro_bias_sigma": ("rad/s", "nonneg"),
    "mag_noise_sigma": ("uT", "nonneg"),
    **{f"H_d_{c}": ("uT", "finite") for c in _XYZ},
    **{name: ("1", "finite") for name in _W_NAMES},
    **{f"H_N_{c}": ("uT", "finite") for c in _XYZ},
    # attitude filter (ref. [41]) and its output model (eq. 42)
    "mahony_kp": ("rad/s", "pos"),
    "mahony_ki": ("rad/s^2", "nonneg"),
    "mahony_w_acc": ("1", "nonneg"),
    "mahony_w_mag": ("1", "nonneg"),
    "mahony_acc_gate_low": ("1", "nonneg"),
    "mahony_acc_gate_high": ("1", "nonneg"),
    "att_sigma_roll_pitch": ("deg", "nonneg"),
    "att_sigma_yaw": ("deg", "nonneg"),
    # pressure transmitter (eq. 43-45)
    "pressure_bias_sigma": ("Pa", "nonneg"),
    "pressure_noise_sigma": ("Pa", "nonneg"),
    "p_atm": ("Pa", "pos"),
    "pressure_init_samples": ("1", "pos_int"),
    # echosounder (sec. 3.3.4, eq. 22)
    "echo_max_range": ("m", "pos"),
    "echo_min_range": ("m", "nonneg"),
    "echo_beam_width": ("deg", "nonneg"),
    "echo_sigma": ("m", "nonneg"),
    "echo_fov_half_angle": ("deg", "pos"),
    # joint encoders
    "encoder_resolution": ("rad", "nonneg"),
    # scanning echosounder and association
    "echo_scan_period": ("s", "nonneg"),
    "echo_gate": ("m", "pos"),
    "echo_max_tracks": ("1", "pos_int"),
    "echo_reject_margin": ("m", "nonneg"),
    # magnetometer calibration residual (eq. 41 compensated with an estimate)
    "mag_cal_hard_iron_sigma": ("uT", "nonneg"),
    "mag_cal_soft_iron_sigma": ("1", "nonneg"),
    # clocks of the nodes
    "clock_offset_sigma": ("s", "nonneg"),
    "clock_drift_sigma": ("1", "nonneg"),
    # surface vehicle GPS filter (eq. 20)
    "gps_filter_accel_sigma": ("m/s^2", "pos"),
    "gps_corr_time": ("s", "nonneg"),
    # position propagators (vehicles, surface vehicle)
    "nav_velocity_sigma0": ("m/s", "pos"),
    # magnetic disturbances no calibration removes
    "mag_object_disturbance": ("uT", "nonneg"),
    "mag_declination_error": ("deg", "finite"),
}


#: Symbols set to zero by :meth:`SensorParameters.noiseless` (``W`` becomes the identity).
_NOISE_SYMBOLS = (
    "usbl_sigma_range_rel", "usbl_sigma_range_min", "usbl_sigma_bearing",
    "usbl_sigma_elevation", "gps_sigma", "modem_sigma_range", "acc_noise_density",
    "acc_bias_sigma", "gyro_noise_density", "gyro_bias_sigma", "mag_noise_sigma",
    "H_d_x", "H_d_y", "H_d_z", "att_sigma_roll_pitch", "att_sigma_yaw",
    "pressure_bias_sigma", "pressure_noise_sigma", "echo_beam_width", "echo_sigma",
    "encoder_resolution", "mag_cal_hard_iron_sigma", "mag_cal_soft_iron_sigma",
    "clock_offset_sigma", "clock_drift_sigma", "mag_object_disturbance", "mag_declination_error",
)


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True, eq=False)
class SensorParameters:
    """Figures of every sensor model, one field per row of ``params/sensors.csv``.

    The fields carry the symbols of :data:`SCHEMA` with the units stored in the
    table (see the ``note`` and ``source`` columns there for the meaning and origin
    of each figure). Properties give the assembled vectors and matrices and the
    angles in rad.

    Attributes
    ----------
    usbl_sigma_range_rel : float
        Slant-range std as a fraction of the range (eq. 38), 1.
    usbl_sigma_range_min : float
        Floor of the slant-range std, m.
    usbl_sigma_bearing, usbl_sigma_elevation : float
        Std of the azimuth and elevation angles of a USBL fix, rad.
    gps_sigma : float
        Per-axis horizontal std of the surface vehicle's GPS fix (eq. 20), m (stationary std of the
        Gauss-Markov error).
    nav_velocity_sigma0 : float
        Initial velocity std of the position propagators at their first fix, m/s.
    mag_object_disturbance : float
        Field of the grasped steel frame at each magnetometer, not in its calibration, uT.
    mag_declination_error : float
        Error of the declination of the vehicles' Earth-field model, deg.
    gps_corr_time : float
        Correlation time of the first-order Gauss-Markov GPS error, s; 0 = white noise.
    modem_sigma_range : float
        Std of a modem time-of-flight range, m.
    acc_noise_density : float
        Accelerometer white-noise density (eq. 39), m/s^2/sqrt(Hz).
    acc_bias_sigma : float
        Std of the constant accelerometer bias, m/s^2.
    gyro_noise_density : float
        Gyroscope white-noise density (eq. 40), rad/s/sqrt(Hz).
    gyro_bias_sigma : float
        Std of the constant gyroscope bias, rad/s.
    mag_noise_sigma : float
        Per-sample std of each magnetometer axis (eq. 41), uT.
    H_d_x, H_d_y, H_d_z : float
        Hard-iron offset ``H_d`` of eq. 41 in the body frame, uT.
    W_11, W_12, W_13, W_21, W_22, W_23, W_31, W_32, W_33 : float
        Soft-iron, scale and misalignment matrix ``W`` of eq. 41 (row, column), 1.
    H_N_x, H_N_y, H_N_z : float
        Earth magnetic field ``H^N`` in the world NED frame, uT.
    mahony_kp : float
        Proportional gain of the complementary filter, rad/s.
    mahony_ki : float
        Integral (gyro-bias) gain of the complementary filter, rad/s^2.
    mahony_w_acc, mahony_w_mag : float
        Weights of the gravity and magnetic directions in the filter's correction.
    mahony_acc_gate_low, mahony_acc_gate_high : float
        Accelerometer gate of the filter on | |a| - g | / g: full gravity weight up to low, none
        from high, linear between, 1.
    att_sigma_roll_pitch, att_sigma_yaw : float
        Datasheet accuracy of the fused attitude (the eq. 42 figures), deg: the acceptance figures
        of the filter in the tests (the eq. 42 output model itself was removed).
    pressure_bias_sigma : float
        Std of the constant pressure bias ``b_p`` of eq. 43, Pa.
    pressure_noise_sigma : float
        Per-sample std of the pressure noise of eq. 43, Pa.
    p_atm : float
        True atmospheric pressure at the surface, Pa.
    pressure_init_samples : int
        Readings averaged at start-up to measure the atmospheric pressure (eq. 44).
    echo_max_range, echo_min_range : float
        Detection range limits of the echosounder, m.
    echo_beam_width : float
        Full beam width of the echosounder, deg.
    echo_sigma : float
        Std of the echosounder range, m.
    echo_fov_half_angle : float
        Half-angle of the echosounder's detection cone about body x, deg.
    encoder_resolution : float
        Quantisation step of the joint encoders, rad (0: no quantisation).
    echo_scan_period : float
        Time of one revolution of the scanning head, s (0: the idealised field of view of the
        first version, every obstacle seen at every period, labelled).
    echo_gate : float
        Association gate of the agent's obstacle tracks, m.
    echo_max_tracks : int
        Capacity of the agent's obstacle tracker: the most tracks it keeps (not the number of obstacles,
        which no agent knows).
    echo_reject_margin : float
        Margin, m, beyond the beam's footprint within which the agent takes a return for a body it knows
        (the grasped object, a neighbour, the charted seabed) and drops it.
    mag_cal_hard_iron_sigma, mag_cal_soft_iron_sigma : float
        Std of the residual error of the magnetometer calibration (hard iron per axis, uT; each
        element of W, 1): the agent compensates with truth plus this error.
    clock_offset_sigma, clock_drift_sigma : float
        Std of each node's clock offset (s) and drift (1), drawn once per node.
    gps_filter_accel_sigma : float
        Process noise of the surface vehicle's GPS filter, m/s^2.
    """

    usbl_sigma_range_rel: float
    usbl_sigma_range_min: float
    usbl_sigma_bearing: float
    usbl_sigma_elevation: float
    gps_sigma: float
    modem_sigma_range: float
    acc_noise_density: float
    acc_bias_sigma: float
    gyro_noise_density: float
    gyro_bias_sigma: float
    mag_noise_sigma: float
    H_d_x: float
    H_d_y: float
    H_d_z: float
    W_11: float
    W_12: float
    W_13: float
    W_21: float
    W_22: float
    W_23: float
    W_31: float
    W_32: float
    W_33: float
    H_N_x: float
    H_N_y: float
    H_N_z: float
    mahony_kp: float
    mahony_ki: float
    mahony_w_acc: float
    mahony_w_mag: float
    mahony_acc_gate_low: float
    mahony_acc_gate_high: float
    att_sigma_roll_pitch: float
    att_sigma_yaw: float
    pressure_bias_sigma: float
    pressure_noise_sigma: float
    p_atm: float
    pressure_init_samples: int
    echo_max_range: float
    echo_min_range: float
    echo_beam_width: float
    echo_sigma: float
    echo_fov_half_angle: float
    encoder_resolution: float
    echo_scan_period: float = 0.0
    echo_gate: float = 5.0
    echo_max_tracks: int = 8
    echo_reject_margin: float = 0.3
    mag_cal_hard_iron_sigma: float = 0.0
    mag_cal_soft_iron_sigma: float = 0.0
    clock_offset_sigma: float = 0.0
    clock_drift_sigma: float = 0.0
    gps_filter_accel_sigma: float = 0.01
    gps_corr_time: float = 0.0
    nav_velocity_sigma0: float = 0.05
    mag_object_disturbance: float = 0.0
    mag_declination_error: float = 0.0

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_values(cls, values: Mapping[str, float]) -> "SensorParameters":
        """Build the parameters from a ``symbol -> value`` mapping.

        Parameters
        ----------
        values : mapping str -> float
            Typically ``read_symbol_table(PARAMS_DIR / TABLE_FILE, SCHEMA)``, which
            has already checked units and ranges row by row.

        Returns
        -------
        SensorParameters

        Raises
        ------
        ParameterError
            If a symbol of :data:`SCHEMA` is missing or an unknown one is given,
            or a relation between rows fails: ``W`` singular, ``H^N`` zero,
            ``echo_min_range >= echo_max_range`` or a field of view wider than a
            sphere.
        """
        missing = [s for s in SCHEMA if s not in values]
        unknown = [s for s in values if s not in SCHEMA]
        if missing or unknown:
            raise ParameterError(TABLE_FILE, None,
                                 f"symbols missing {missing} / unknown {unknown}: expected "
                                 f"exactly {list(SCHEMA)}")
        kw = {s: float(values[s]) for s in SCHEMA}
        kw["pressure_init_samples"] = int(round(kw["pressure_init_samples"]))
        kw["echo_max_tracks"] = int(round(kw["echo_max_tracks"]))
        params = cls(**kw)
        params._check()
        return params

    def _check(self) -> None:
        if self.mahony_acc_gate_low > self.mahony_acc_gate_high:
            raise ParameterError(TABLE_FILE, "mahony_acc_gate_low",
                                 f"{self.mahony_acc_gate_low} is above mahony_acc_gate_high = "
                                 f"{self.mahony_acc_gate_high}: the gate must open below where it closes")
        W = self.W
        if not np.linalg.cond(W) < 1e12:
            raise ParameterError(TABLE_FILE, "W_11",
                                 f"soft-iron matrix W = {W.tolist()} is singular: the "
                                 "magnetometer could not be compensated (eq. 41)")
        if not np.linalg.norm(self.H_N) > 0:
            raise ParameterError(TABLE_FILE, "H_N_x", "Earth field H_N is a zero vector: "
                                 "expected a non-zero field for the heading reference")
        if not self.echo_min_range < self.echo_max_range:
            raise ParameterError(TABLE_FILE, "echo_min_range",
                                 f"echo_min_range = {self.echo_min_range} m must be smaller "
                                 f"than echo_max_range = {self.echo_max_range} m")
        if not self.echo_fov_half_angle <= 180.0:
            raise ParameterError(TABLE_FILE, "echo_fov_half_angle",
                                 f"echo_fov_half_angle = {self.echo_fov_half_angle} deg: "
                                 "expected at most 180 deg")
        if not self.echo_beam_width <= 360.0:
            raise ParameterError(TABLE_FILE, "echo_beam_width",
                                 f"echo_beam_width = {self.echo_beam_width} deg: expected "
                                 "at most 360 deg")

    def noiseless(self) -> "SensorParameters":
        """Copy with every noise, bias and disturbance figure zero.

        Returns
        -------
        SensorParameters
            Same table with all standard deviations, noise densities, the hard-iron
            offset ``H_d``, the echosounder beam width (direction error) and the
            encoder resolution set to 0 and ``W`` set to the identity. Ranges, field
            of view, ``H^N``, ``p_atm`` and the filter gains are kept. With it every
            model of this module returns the exact truth.
        """
        kw = {s: 0.0 for s in _NOISE_SYMBOLS}
        kw.update({name: float(name[2] == name[3]) for name in _W_NAMES})
        return replace(self, **kw)

    def with_calibration(self, W, H_d, H_N=None) -> "SensorParameters":
        """The table with ``W``, ``H_d`` (and ``H^N`` when given) replaced, every other row unchanged.

        The world hands each vehicle the table as it knows it: its calibration estimate (truth plus a
        residual error) and its model of the Earth field; the world's own magnetometer of a vehicle
        uses the true disturbance, the grasped frame's field included.

        Parameters
        ----------
        W : array_like, shape (3, 3)
            Soft-iron estimate, 1.
        H_d : array_like, shape (3,)
            Hard-iron estimate in the body frame, uT.
        H_N : array_like, shape (3,), optional
            Earth field in the world NED frame, uT.
        """
        W = np.asarray(W, dtype=float).reshape(3, 3)
        H_d = np.asarray(H_d, dtype=float).reshape(3)
        kw = {name: float(W[int(name[2]) - 1, int(name[3]) - 1]) for name in _W_NAMES}
        kw.update({f"H_d_{c}": float(H_d[k]) for k, c in enumerate(_XYZ)})
        if H_N is not None:
            H_N = np.asarray(H_N, dtype=float).reshape(3)
            kw.update({f"H_N_{c}": float(H_N[k]) for k, c in enumerate(_XYZ)})
        return replace(self, **kw)

    def as_dict(self) -> dict[str, float]:
        """Return ``symbol -> value`` for every field (the inverse of :meth:`from_values`)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    # ------------------------------------------------------------------ assembled views
    @property
    def H_d(self) -> np.ndarray:
        """Hard-iron offset of eq. 41 in the body frame, uT, shape (3,)."""
        return read_only([self.H_d_x, self.H_d_y, self.H_d_z], (3,))

    @property
    def W(self) -> np.ndarray:
        """Soft-iron matrix of eq. 41, shape (3, 3)."""
        return read_only([getattr(self, name) for name in _W_NAMES], (3, 3))

    @property
    def H_N(self) -> np.ndarray:
        """Earth magnetic field in the world NED frame, uT, shape (3,)."""
        return read_only([self.H_N_x, self.H_N_y, self.H_N_z], (3,))

    @property
    def att_sigma_rpy(self) -> np.ndarray:
        """Std of roll, pitch, yaw of the eq. 42 output model, rad, shape (3,)."""
        return read_only(np.radians([self.att_sigma_roll_pitch, self.att_sigma_roll_pitch,
                               self.att_sigma_yaw]), (3,))

    @property
    def echo_beam_width_rad(self) -> float:
        """Full beam width of the echosounder, rad."""
        return math.radians(self.echo_beam_width)

    @property
    def echo_fov_half_angle_rad(self) -> float:
        """Half-angle of the echosounder detection cone, rad."""
        return math.radians(self.echo_fov_half_angle)
