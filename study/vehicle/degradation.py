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
* **recovery**: a potential switched off by one of the above comes back without a step when its data is
  usable again (:class:`Recovery`): ramped in over ``recovery_ramp_time`` and, for the swarm potential, bounded
  by its force at ``recovery_swarm_excess`` beyond the sphere until the swarm has closed on G_d. Without it a
  60 s acoustic outage returned the swarm force as a step of 100-400 N a vehicle (the quadratic of eq. 4 at
  the 3-6 m the swarm had fallen behind G_d), saturating the thrusters.
"""
from __future__ import annotations

import numpy as np

from mbs_models._jit import jit
from study.vehicle.controllers import ThrusterAllocator

__all__ = ["ThrusterMonitor", "reduced_allocator", "fresh", "Recovery", "thruster_residuals"]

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
        self._primed = False                   # a report and a command of an earlier period are held
        self._last_report = np.zeros(n)
        self._last_command = np.zeros(n)
        self._suspect_time = np.zeros(n)
        self.failed = np.zeros(n, dtype=bool)
        #: own time at which each thruster was declared failed (NaN: it responds)
        self.failed_at = np.full(n, np.nan)
        #: how many thrusters are declared failed
        self.n_failed = 0

    def update(self, t: float, report, command) -> bool:
        """Take this period's report (before the new command) and the command just computed; returns
        True when a thruster was declared failed in this period (:func:`thruster_residuals`, compiled)."""
        new = thruster_residuals((self.a, self._last_report, self._last_command, self._suspect_time, self.failed,
                                  self.failed_at), np.asarray(report, dtype=float), np.asarray(command, dtype=float),
                                 float(t), (self.dt, self.residual, self.fault_time), self._primed)
        self._primed = True
        if new:
            self.n_failed = int(self.failed.sum())
        return new


@jit
def thruster_residuals(state, report, command, t, limits, primed):
    """The thruster monitor's step, in place on ``state`` = ``(a, last_report, last_command, suspect_time,
    failed, failed_at)``: with an earlier period held (``primed``), the one-period prediction
    ``a * last_report + (1 - a) * last_command`` against ``report``; a thruster off by more than the
    residual adds ``dt`` to its suspect time (else it is reset), and one suspect for ``fault_time`` is
    declared failed at ``t``. Then ``report`` and ``command`` are held for the next period.
    ``limits`` = ``(dt, residual, fault_time)``; returns whether a thruster was declared failed now."""
    a, last_report, last_command, suspect, failed, failed_at = state
    dt, residual, fault_time = limits
    new = False
    if primed:
        for k in range(a.shape[0]):
            predicted = a[k] * last_report[k] + (1.0 - a[k]) * last_command[k]
            if abs(report[k] - predicted) > residual:
                suspect[k] = suspect[k] + dt
            else:
                suspect[k] = 0.0
            if suspect[k] >= fault_time - 1e-9 and not failed[k]:
                failed[k] = True
                failed_at[k] = t
                new = True
    last_report[:] = report
    last_command[:] = command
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


class Recovery:
    """Bumpless re-entry of the potentials the degradation switched off, through the distance vectors.

    A potential that comes back is governed, never its kernel (:func:`study.vehicle.potentials.vehicle_force_rows`
    stays the one implementation of eq. 4-8): the vector it is evaluated at is shortened so that the force starts
    from zero and grows without a step.

    * **swarm** (eq. 3-4): the excess of ``|d_swarm|`` beyond the sphere radius ``R`` is limited to
      ``L(t) = excess_max * min(1, (t - t_back) / ramp_time)``, ``t_back`` the own time the potential became
      usable again; the vector keeps its direction. The force thus rises from zero as ``k_s L^2`` over the ramp
      and is then bounded by ``k_s excess_max^2`` until the swarm has closed on G_d: recovery ends (for good, until
      the next outage) in the first period in which the true excess is within the limit, and the potential then
      acts unchanged. While the limit is inactive the vector is the measured one, bit for bit.
    * **neighbours** (polygon eq. 5-6 and collision eq. 7-8): a neighbour that had driven them, was dropped as
      stale and is heard again is placed, over ``ramp_time``, from ``reach`` (the outer bound of the two
      potentials, 2R of Table 1, where both give no force) linearly down to its measured distance, along the
      measured direction; both forces rise from zero to their value at the measured distance, monotonically
      (they grow as the distance shrinks), so neither overshoots.

    Why both a ramp and a bound: on the paper's assembly a step of the swarm force is filtered only by the
    thrusters' lag (0.15 s), and the excess that builds up in an outage (the swarm falls behind a G_d that moves
    on) makes the quadratic force several times its cruise value: a ramp alone removes the step but not the
    catch-up acceleration, which grows with the excess; a bound alone leaves a step of up to the bound. The ramp
    is sized to the least-damped mode of the grasped assembly a step excites, the bound to the cruise force
    (``params/degradation.csv``, rows ``recovery_ramp_time`` and ``recovery_swarm_excess``). The bound also
    bounds the speed at which a recovering swarm runs after G_d, and with it the speed at which it passes an
    obstacle: the weak obstacle potential (Table 3) lets a fast swarm reach the sphere. A bound at about the
    cruise force was chosen over a faster catch-up for that reason: with a 60 s channel blackout at 250 s (seed
    2015) the least hull clearance of obstacle 2 was 0.136 m with it, -0.104 m without recovery and -0.145 m
    with twice the excess (3 m, four times the force). The price is time: after the blackout at 150 s the swarm
    centre trailed G_d by up to 10.1 m and was back within 5.3 m only once G_d stopped (417 s, against 242 s
    without recovery), while the peak acceleration fell from 0.27 to 0.031 m/s^2 and the peak roll/pitch from
    0.27 to 0.025 rad.

    A potential seen for the first time (the first G_d, a neighbour's first message) is not governed: the
    start of the mission is the nominal behaviour and stays as it was.
    """

    def __init__(self, ramp_time: float, excess_max: float, R: float, reach: float):
        self.ramp_time = float(ramp_time)
        self.excess_max = float(excess_max)
        self.R = float(R)
        self.reach = float(reach)
        self._swarm_acted = False        # the swarm potential acted at least once
        self._swarm_off = False          # it was switched off after having acted
        self.swarm_since = None          # own time it came back (None: not recovering)
        self._nb_acted: set = set()      # neighbours that drove the potentials at least once
        self._nb_last: set = set()       # neighbours used in the last period
        self.neighbour_since: dict = {}  # neighbour -> own time it came back

    def _weight(self, t: float, since: float) -> float:
        return min(1.0, (t - since) / self.ramp_time)

    def swarm(self, t: float, d):
        """The vector the swarm potential is evaluated at this period (None: the potential does not act)."""
        if d is None:
            self._swarm_off = self._swarm_acted
            self.swarm_since = None
            return None
        if self._swarm_off:
            self._swarm_off = False
            self.swarm_since = t
        self._swarm_acted = True
        if self.swarm_since is None:
            return d
        d = np.asarray(d, dtype=float)
        norm = float(np.linalg.norm(d))
        limit = self.excess_max * self._weight(t, self.swarm_since)
        if norm - self.R <= limit:
            self.swarm_since = None           # caught up: the plain potential from now on
            return d
        return d * ((self.R + limit) / norm)

    def neighbours(self, t: float, ids, rows):
        """The neighbour rows (``ids`` their vehicles, in order) the polygon and collision potentials use."""
        ids = list(ids)
        used = set(ids)
        for j in used - self._nb_last:
            if j in self._nb_acted:
                self.neighbour_since[j] = t
        for j in set(self.neighbour_since) - used:
            del self.neighbour_since[j]       # dropped again: restarts from reach when it is back
        self._nb_last = used
        self._nb_acted |= used
        if not self.neighbour_since:
            return rows
        rows = np.array(rows, dtype=float)
        for k, j in enumerate(ids):
            since = self.neighbour_since.get(j)
            if since is None:
                continue
            w = self._weight(t, since)
            if w >= 1.0:
                del self.neighbour_since[j]
                continue
            norm = float(np.linalg.norm(rows[k]))
            if norm > 0.0:
                rows[k] *= (norm + (1.0 - w) * max(self.reach - norm, 0.0)) / norm
        return rows
