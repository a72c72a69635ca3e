"""The runner's public timing hook (:mod:`study.world.timing`), which the benchmark reads its split from."""
import contextlib

import numpy as np

from study.world import timing
from study.world.runner import run_scenario

#: Parts the runner and the model time (names the benchmark's split reads).
PARTS = ("solve", "fluid", "hook", "truth", "agents", "vehicles", "row", "store", "thrusters")


def test_part_timer_adds_the_wall_time_of_each_block(monkeypatch):
    ticks = iter([10.0, 10.5, 20.0, 20.25, 30.0, 31.0])
    monkeypatch.setattr(timing.time, "perf_counter", lambda: next(ticks))
    timer = timing.PartTimer()
    with timer("agents"):
        pass
    with timer("fluid"):
        pass
    with timer("agents"):
        pass
    assert timer.seconds == {"agents": 1.5, "fluid": 0.25}, f"accumulated seconds {timer.seconds}"
    assert timer.get("solve") == 0.0, "a part that never ran has spent nothing"
    timer.reset()
    assert timer.seconds == {"agents": 0.0, "fluid": 0.0}, "reset zeroes every part"


def test_no_timer_times_nothing_and_passes_exceptions():
    with timing.NO_TIMER("agents"):
        value = 1
    assert value == 1
    try:
        with timing.NO_TIMER("agents"):
            raise KeyError("x")
    except KeyError:
        pass
    else:
        raise AssertionError("NO_TIMER must not swallow an exception")


class _NestingTimer(timing.PartTimer):
    """A PartTimer that also notes, for each part, which parts were open each time it was entered."""

    def __init__(self):
        super().__init__()
        self.open: list[str] = []
        self.inside: dict[str, set] = {}

    def __call__(self, part):
        span, timer = super().__call__(part), self

        @contextlib.contextmanager
        def nested():
            timer.inside.setdefault(part, set()).add(tuple(timer.open))
            timer.open.append(part)
            try:
                with span:
                    yield
            finally:
                timer.open.pop()
        return nested()


def test_a_timed_run_measures_every_part_and_gives_the_same_results(params):
    timer = _NestingTimer()
    timed = run_scenario("hold", parameters=params, duration=0.5, timer=timer)
    plain = run_scenario("hold", parameters=params, duration=0.5)
    assert timed.failure is None and plain.failure is None, (timed.failure, plain.failure)
    missing = [part for part in PARTS if not timer.get(part) > 0.0]
    assert not missing, f"parts the hook never timed: {missing} (measured {timer.seconds})"
    # the bench's solver time is solve - fluid - hook: that needs fluid and hook always inside solve
    for part, outer in (("fluid", "solve"), ("hook", "solve"), ("thrusters", "hook")):
        outside = [ctx for ctx in timer.inside[part] if outer not in ctx]
        assert not outside, f"{part!r} was timed outside {outer!r} (open parts: {outside})"
    assert timed.timeseries.columns.equals(plain.timeseries.columns)
    assert np.array_equal(timed.timeseries.to_numpy(float), plain.timeseries.to_numpy(float), equal_nan=True), \
        "timing a run must not change its results"
