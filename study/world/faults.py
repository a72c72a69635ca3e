"""Fault injection: the world's side of a scenario's ``[[faults]]`` (:class:`study.world.scenario.Fault`).

The world asks this object, every control period and at every send, what the faults active at the true
time ``t`` change. Every effect is one a real vehicle would see, never a flag handed to its software:

* ``channel_blackout``: no acoustic message is carried (every copy lost, the channel stays silent);
* ``modem_blackout`` of vehicle k: k's modem neither transmits nor receives (its sends are lost at the
  source and occupy no channel time; every copy addressed to it is lost), its USBL transponder included;
* ``usbl_outage``: the surface USBL measures no fix (pings and replies still travel; the G_d broadcasts go on);
* ``thruster_loss`` of thruster j of vehicle k: ``zero`` -- it delivers no force from the onset on (its lag
  state is cleared: a broken propeller stops at once); ``stuck`` -- it holds the command it had at the onset;
* ``gyro_bias``: a step ``gyro_bias_step`` (params/faults.csv) on the gyroscope's z axis (heading rate);
* ``pressure_freeze``: the pressure transmitter keeps returning its reading of the onset;
* ``control_stop``: the vehicle's thrusters are commanded to zero (their lag spins them down) and its arm
  servos keep the references they had; its software and modem keep running, so it is carried by the others.

The thrusters' own telemetry (what the driver reports from the motor's speed: the delivered thrust)
reaches the vehicle as a reading (:attr:`study.vehicle.agent.SensorReadings.thrust_telemetry`); whether a
thruster has failed the vehicle has to infer from it (:mod:`study.vehicle.degradation`).
"""
from __future__ import annotations

import math

import numpy as np

from study.world.scenario import Fault, ScenarioError

__all__ = ["FaultInjector", "check_faults"]


def check_faults(scenario, n_thrusters: int) -> None:
    """Thruster numbers within the columns of H (the scenario cannot know them before the tables are
    read): ScenarioError naming the file and the key, before anything simulates."""
    for k, f in enumerate(scenario.faults):
        if f.thruster is not None and not f.thruster < n_thrusters:
            raise ScenarioError(f"{scenario.path}: 'faults[{k}].thruster': {f.thruster + 1} out of range: the "
                                f"thruster matrix H (params/thrusters.csv) has {n_thrusters} columns; expected "
                                f"1..{n_thrusters}")


class FaultInjector:
    """The active faults of one run, asked by the world (see the module docstring)."""

    def __init__(self, faults: tuple[Fault, ...], n_vehicles: int, gyro_bias_step: float):
        self.faults = tuple(faults)
        self.n = n_vehicles
        self.gyro_bias_step = float(gyro_bias_step)
        self._by_kind: dict[str, list[Fault]] = {}
        for f in self.faults:
            self._by_kind.setdefault(f.kind, []).append(f)
        self._stuck: dict[int, float] = {}          # fault number -> the held command of a stuck thruster
        self._frozen: dict[int, float] = {}         # fault number -> the held pressure reading
        self._held_q: dict[int, np.ndarray] = {}    # vehicle -> joint references held after a control stop

    def __bool__(self) -> bool:
        return bool(self.faults)

    def _active(self, kind: str, t: float, vehicle: int | None = None):
        for f in self._by_kind.get(kind, ()):
            if f.active(t) and (vehicle is None or f.vehicle == vehicle):
                yield f

    # -- acoustics --------------------------------------------------------------------------
    def mute(self, t: float, node: int) -> str | None:
        """Why node ``node`` cannot transmit at ``t`` (None: it can)."""
        for _ in self._active("channel_blackout", t):
            return "fault: channel_blackout"
        if node >= 0:
            for _ in self._active("modem_blackout", t, node):
                return f"fault: modem_blackout of vehicle {node + 1}"
        return None

    def deaf(self, t: float, node: int) -> str | None:
        """Why node ``node`` cannot receive a copy arriving at ``t`` (None: it can)."""
        return self.mute(t, node)

    def usbl_out(self, t: float) -> bool:
        return any(True for _ in self._active("usbl_outage", t))

    # -- actuators ----------------------------------------------------------------------------
    def commands(self, t: float, i: int, command: np.ndarray) -> np.ndarray:
        """The thruster commands vehicle ``i``'s thrusters actually receive at ``t``."""
        if not self.faults:
            return command
        out = np.array(command, dtype=float)
        if any(True for _ in self._active("control_stop", t, i)):
            out[:] = 0.0
        for k, f in enumerate(self.faults):
            if f.kind == "thruster_loss" and f.vehicle == i and f.active(t):
                if f.mode == "stuck":
                    out[f.thruster] = self._stuck.setdefault(k, float(command[f.thruster]))
                else:
                    out[f.thruster] = 0.0
        return out

    def dead_thrusters(self, t: float, i: int) -> list[int]:
        """Thrusters of vehicle ``i`` lost with ``mode = "zero"`` at ``t`` (their lag state is cleared)."""
        return [f.thruster for f in self._active("thruster_loss", t, i) if f.mode == "zero"]

    def control_stopped(self, t: float, i: int) -> bool:
        return any(True for _ in self._active("control_stop", t, i))

    def joint_references(self, t: float, i: int, q_ref: np.ndarray) -> np.ndarray:
        """The joint references vehicle ``i``'s servos hold: after a control stop, those of the stop."""
        if self.control_stopped(t, i):
            return self._held_q.setdefault(i, np.array(q_ref, dtype=float))
        return q_ref

    # -- sensors ----------------------------------------------------------------------------
    def gyro(self, t: float, i: int, gyro: np.ndarray) -> np.ndarray:
        steps = sum(1 for _ in self._active("gyro_bias", t, i))
        if not steps:
            return gyro
        return np.asarray(gyro, float) + np.array([0.0, 0.0, steps * self.gyro_bias_step])

    def pressure(self, t: float, i: int, reading: float) -> float:
        for k, f in enumerate(self.faults):
            if f.kind == "pressure_freeze" and f.vehicle == i and f.active(t):
                return self._frozen.setdefault(k, float(reading))
        return reading

    def summary(self) -> list[dict]:
        """The faults as plain data (summary.json, metrics provenance)."""
        return [{"kind": f.kind, "vehicle": None if f.vehicle is None else f.vehicle + 1,
                 "thruster": None if f.thruster is None else f.thruster + 1,
                 "mode": f.mode if f.kind == "thruster_loss" else None, "start": f.start,
                 "end": None if math.isinf(f.end) else f.end, "label": f.label} for f in self.faults]
