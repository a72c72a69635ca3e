"""Graceful degradation in the vehicle's own software: what it does with stale data and failed thrusters.

The paper leaves open what a vehicle does when its information goes stale or its actuators fail. The
choices here, each threshold a row of ``params/degradation.csv``:

* **stale neighbours**: a neighbour's position (eq. 17-18) older than ``neighbour_max_age`` (own clock, since
  its message arrived) stops driving the polygon and collision potentials. Dropped, not propagated with a
  growing uncertainty: the potentials (eq. 5-8) take a vector, not a distribution, so an uncertainty could
  only enter as an invented gain law; and the position message carries no velocity to propagate with.
  While the object is grasped rigidly the formation is held by the grasps meanwhile.
* **stale G_d**: a G_d broadcast (eq. 20) older than ``gd_max_age`` stops driving the swarm potential (eq. 4):
  extrapolating the surface vehicle's last rate further would send the swarm wherever that rate points.
* **diverged own estimate**: when the horizontal 1-sigma of the own position (the propagator's covariance)
  exceeds ``position_sigma_max`` the vehicle holds position: its swarm force is off (no pursuit of G_d from a
  position it cannot trust), the other potentials, its attitude control and its share of the object's weight
  stay; the water's drag brings it to rest. The next fix brings the sigma down and the swarm force back.
* **failed thrusters**: detected from the thrusters' own telemetry. A real thruster driver reports its motor
  speed (and current), from which it gives the delivered thrust; the vehicle predicts each thruster's thrust
  one control period ahead with its first-order model (``tau`` of params/thrusters.csv) from the last
  report and its own command, and a thruster whose report differs from the prediction by more than
  ``thruster_residual`` for ``thruster_fault_time`` is declared failed for the rest of the run. Telemetry was
  chosen over inferring the failure from the vehicle's motion: a missing thrust of a few newtons on a
  vehicle welded to a 0.8 t object and three other vehicles does not show in its motion. The allocation
  then uses the thrusters that respond (:func:`reduced_allocator`). A thruster stuck at some thrust is left
  out the same way; its force acts as a disturbance the attitude loop and the potentials absorb.
"""
from __future__ import annotations

import numpy as np

from study.vehicle.controllers import ThrusterAllocator

__all__ = ["ThrusterMonitor", "reduced_allocator", "fresh"]

#: Bound standing in for a failed thruster's range in the reduced allocation [N]: the allocator needs
#: positive bounds; this one keeps the failed thruster's share at zero to within rounding.
_FAILED_BOUND = 1e-9


def fresh(t_received: float | None, t: float, max_age: float) -> bool:
    """Whether data received at own time ``t_received`` is still young enough at ``t``."""
    return t_received is not None and t - t_received <= max_age


class ThrusterMonitor:
    """Each thruster's reported thrust against the one-period prediction of the vehicle's own lag model.

    Parameters
    ----------
    tau : (n,) time constants [s]; dt : control period [s]; residual [N], fault_time [s]: the thresholds.
    """

    def __init__(self, tau, dt: float, residual: float, fault_time: float):
        self.a = np.exp(-float(dt) / np.asarray(tau, dtype=float))
        self.dt = float(dt)
        self.residual = float(residual)
        self.fault_time = float(fault_time)
        n = self.a.size
        self._last_report = None
        self._last_command = None
        self._suspect_time = np.zeros(n)
        self.failed = np.zeros(n, dtype=bool)
        #: own time at which each thruster was declared failed (NaN: it responds)
        self.failed_at = np.full(n, np.nan)

    def update(self, t: float, report, command) -> bool:
        """Take this period's report (before the new command) and the command just computed; returns
        True when a thruster was declared failed in this period."""
        report = np.asarray(report, dtype=float)
        new = False
        if self._last_report is not None:
            predicted = self.a * self._last_report + (1.0 - self.a) * self._last_command
            off = np.abs(report - predicted) > self.residual
            self._suspect_time = np.where(off, self._suspect_time + self.dt, 0.0)
            now = (self._suspect_time >= self.fault_time - 1e-9) & ~self.failed
            if now.any():
                self.failed |= now
                self.failed_at[now] = t
                new = True
        self._last_report = report
        self._last_command = np.asarray(command, dtype=float).copy()
        return new


def reduced_allocator(H, max_thrust, failed) -> ThrusterAllocator:
    """The allocator over the thrusters that respond: a failed thruster's column of H is zero and its bound
    :data:`_FAILED_BOUND`, so the minimum-norm and the saturated programmes give it no thrust.

    Raises ValueError when the responding thrusters cannot produce every wrench (H loses rank 6): the
    caller keeps the full allocator then."""
    H = np.array(H, dtype=float)
    smax = np.array(max_thrust, dtype=float)
    H[:, np.asarray(failed, bool)] = 0.0
    smax[np.asarray(failed, bool)] = _FAILED_BOUND
    return ThrusterAllocator(H, smax)
