"""Schema and typed objects of the fault tables: ``params/faults.csv`` (how large the world's injected
faults are, :mod:`study.world.faults`) and ``params/degradation.csv`` (the thresholds with which a
vehicle's own software degrades gracefully, :mod:`study.vehicle.degradation`).
"""
from __future__ import annotations

from dataclasses import dataclass

from study.parameters.reader import read_symbol_table
from study.paths import PARAMS_DIR

__all__ = ["TABLE_FILE", "SCHEMA", "FaultParameters", "DEGRADATION_FILE", "DEGRADATION_SCHEMA",
           "DegradationParameters"]

#: File name of the fault-size table under ``params/``.
TABLE_FILE = "faults.csv"

#: Schema of ``params/faults.csv``: symbol -> (unit, rule).
SCHEMA: dict[str, tuple[str, str]] = {
    "gyro_bias_step": ("rad/s", "finite"),
}

#: File name of the vehicles' degradation thresholds under ``params/``.
DEGRADATION_FILE = "degradation.csv"

#: Schema of ``params/degradation.csv``: symbol -> (unit, rule).
DEGRADATION_SCHEMA: dict[str, tuple[str, str]] = {
    "neighbour_max_age": ("s", "pos"),
    "gd_max_age": ("s", "pos"),
    "position_sigma_max": ("m", "pos"),
    "thruster_residual": ("N", "pos"),
    "thruster_fault_time": ("s", "pos"),
    "recovery_ramp_time": ("s", "pos"),
    "recovery_swarm_excess": ("m", "pos"),
}


@dataclass(frozen=True)
class FaultParameters:
    """Sizes of the injected faults.

    Attributes
    ----------
    gyro_bias_step : float
        Step added to the gyroscope's z rate by a ``gyro_bias`` fault [rad/s].
    """

    gyro_bias_step: float

    @classmethod
    def from_values(cls, values) -> "FaultParameters":
        return cls(**{sym: float(values[sym]) for sym in SCHEMA})


@dataclass(frozen=True)
class DegradationParameters:
    """Thresholds of the vehicle's graceful degradation (each row's reason is in the table).

    Attributes
    ----------
    neighbour_max_age : float
        A neighbour's position older than this (own clock, since its message arrived) stops driving the
        polygon and collision potentials [s].
    gd_max_age : float
        A G_d broadcast older than this stops driving the swarm potential [s].
    position_sigma_max : float
        Horizontal 1-sigma of the own position estimate above which the vehicle holds position (no swarm
        force from a position it cannot trust) [m].
    thruster_residual : float
        |telemetry - expected thrust| above which a thruster is suspected [N].
    thruster_fault_time : float
        How long the residual must stay above the limit before the thruster is declared failed [s].
    recovery_ramp_time : float
        Time over which a potential the degradation had switched off comes back from zero force [s].
    recovery_swarm_excess : float
        Largest excess beyond the swarm sphere the swarm potential is evaluated at while it recovers [m].
    """

    neighbour_max_age: float
    gd_max_age: float
    position_sigma_max: float
    thruster_residual: float
    thruster_fault_time: float
    recovery_ramp_time: float
    recovery_swarm_excess: float

    @classmethod
    def from_values(cls, values) -> "DegradationParameters":
        return cls(**{sym: float(values[sym]) for sym in DEGRADATION_SCHEMA})


def load_fault_parameters(folder=PARAMS_DIR) -> FaultParameters:
    from pathlib import Path
    return FaultParameters.from_values(read_symbol_table(Path(folder) / TABLE_FILE, SCHEMA))
