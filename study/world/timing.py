"""The runner's timing hook: wall-clock time by part of a run, measured where the parts are called.

:func:`study.world.runner.run_scenario` takes ``timer=PartTimer()`` and hands it to the model
(``Model.timer``, the fluid loads). Each part is timed as ``with timer("agents"): ...``; the seconds add
up in :attr:`PartTimer.seconds`. Without a timer the runner uses :data:`NO_TIMER`, which times nothing.

Parts of a scenario run (the names the runner and the model use):

* ``solve``: the ``exudyn.SolveDynamic`` calls (the settling before t = 0 and the run) and the first
  control period before the run's call, so that every part below nests in it;
* ``fluid``: the fluid-load update in the model's pre-step (:meth:`mbs_models.hydrodynamics.HydroLoads.update`);
* ``hook``: the runner's once-per-step function (everything below, plus its own bookkeeping);
* ``truth``: reading the true state (``World.read_truth``);
* ``agents``: the control step (sensors, the vehicles' software, network: ``World.control_step``);
* ``vehicles``: within it, the agents' own steps (:meth:`study.vehicle.agent.VehicleAgent.step`, timed by
  ``World.timer``);
* ``row``, ``store``: filling one time-series row in place, and taking the next row of the preallocated storage;
* ``thrusters``: the thruster lag (``World.advance_thrusters``).

The solver's own time is ``solve - fluid - hook``. Wall-clock accumulators (``time.perf_counter``, a
few per control period), not a profiler: the parts add up to the measured wall time.
"""
from __future__ import annotations

import contextlib
import time


class _Span:
    """Adds the wall time of its ``with`` block to one part (one per part, reused; not re-entrant)."""

    __slots__ = ("seconds", "part", "t0")

    def __init__(self, seconds: dict, part: str):
        self.seconds, self.part, self.t0 = seconds, part, 0.0

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds[self.part] += time.perf_counter() - self.t0
        return False


class PartTimer:
    """Wall-clock seconds by part: ``with timer("agents"): ...`` adds the block's wall time to
    ``timer.seconds["agents"]``."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._spans: dict[str, _Span] = {}

    def __call__(self, part: str) -> _Span:
        span = self._spans.get(part)
        if span is None:
            self.seconds.setdefault(part, 0.0)
            span = self._spans[part] = _Span(self.seconds, part)
        return span

    def get(self, part: str) -> float:
        """Seconds spent in ``part`` so far (0 if it never ran)."""
        return self.seconds.get(part, 0.0)

    def reset(self) -> None:
        for part in self.seconds:
            self.seconds[part] = 0.0


_NOTHING = contextlib.nullcontext()


def NO_TIMER(part: str):
    """The timer of an untimed run: every part's block runs as it is."""
    return _NOTHING
