"""Running a study: every case through :func:`study.sweeps.cases.run_case`, locally or on Dask.

Modes (the same case function and the same results in each):

* local process pool (default): ``workers`` processes (default: every core), one thread each;
* ``dask=N``: a ``distributed.LocalCluster`` of N worker processes with one thread each;
* ``scheduler="tcp://HOST:8786"``: an existing Dask cluster (``dask scheduler`` on one machine,
  ``dask worker tcp://HOST:8786 --nthreads 1`` on the others, the same package version on all).

``distributed`` is the optional extra ``cluster`` and is imported only in the Dask modes.

Each finished case is stored at once by this (the only writing) process. A rerun skips the cases
already stored (failed ones too, unless ``retry_failed``: their failure is deterministic). Ctrl-C
or SIGTERM stops the study: running cases are abandoned (they run again next time), the table and
summary are rebuilt from what is stored and say ``completed: false``. A worker process that dies
(killed, out of memory, a crash in native code) costs only the cases it was running: the pool is
restarted, and a case that was running during two such deaths is recorded as failed with that cause.
"""
from __future__ import annotations

import sys
import time

from study.outputs import git_commit
from study.sweeps import cases as cases_mod
from study.sweeps.common import Interrupted, SigTerm, build_summary, plan_digest, progress_bar
from study.sweeps.definition import StudyError, StudySpec
from study.sweeps.design import describe, points
from study.sweeps.runners import RunnerError, make_runner, mode_text
from study.sweeps.store import Store

MAX_WORKER_DEATHS = 2

try:                                                    # Ctrl-C under the CLI's guard (study.exits)
    from study.exits import Interrupted as _GuardInterrupt
except ImportError:                                     # pragma: no cover
    _GuardInterrupt = KeyboardInterrupt


class _Single:
    """Picklable wrapper: a one-case task returns a one-record list."""

    def __init__(self, fn):
        self.fn = fn

    def __call__(self, group):
        return [self.fn(c) for c in group]


def execute(todo: list[dict], runner, store: Store, commit: str, fn=None, on_done=None, progress=True,
            desc="cases", max_cases=None, batch: int = 1) -> dict:
    """Run ``todo`` through ``runner``, storing each record as it completes.

    Returns counts {"ran", "done", "failed"}. Raises :class:`Interrupted` on Ctrl-C/SIGTERM after
    abandoning the running cases (nothing partial is stored). ``max_cases`` stops after that many
    completions (for tests of resuming), raising :class:`Interrupted` as an interrupt would.
    """
    if batch > 1 and fn is None:                         # cheap cases: several per task, recorded one by one
        queue = [todo[i:i + batch] for i in range(0, len(todo), batch)]
        fn = cases_mod.run_cases
    else:
        queue = [[c] for c in todo]
        fn = fn or cases_mod.run_case
        single = fn
        fn = _Single(single)
    deaths: dict[str, int] = {}
    suspects: set[str] = set()
    running: dict = {}

    def _suspect(group) -> bool:
        return any(c["case_id"] in suspects for c in group)
    counts = {"ran": 0, "done": 0, "failed": 0}
    bar = progress_bar(len(todo), progress, desc)
    depth = max(1, runner.workers) * 4

    checked = [False]
    warned: list = []

    def _finish(case, rec):
        if not checked[0] and rec.get("status") == "done":
            cases_mod.check_metrics(rec)               # a misspelt metric stops the study before it is stored
            checked[0] = True
        if rec.get("refused") and not warned:
            warned.append(case["case_id"])
            print(f"\n  case {case['case_id']} {rec['failure']}", file=sys.stderr)
        store.write_case(case, rec, commit)
        counts["ran"] += 1
        counts[rec["status"]] = counts.get(rec["status"], 0) + 1
        if on_done is not None:
            on_done(case, rec)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"done {counts['done']}, failed {counts['failed']}")
        if max_cases is not None and counts["ran"] >= max_cases:
            raise KeyboardInterrupt

    try:
        with SigTerm():
            while queue or running:
                while queue and len(running) < depth:
                    # a case present when a worker died runs alone: a second death is then its own
                    if running and (_suspect(queue[0]) or any(_suspect(g) for g in running.values())):
                        break
                    group = queue.pop(0)
                    running[runner.submit(fn, group)] = group
                broken = False
                for fut in runner.wait(running.keys()):
                    group = running.pop(fut)
                    try:
                        recs = fut.result()
                    except Exception as exc:              # noqa: BLE001
                        if runner.is_worker_death(exc):
                            broken = True
                            running[fut] = group          # handled with the other cases of the broken pool
                            continue
                        recs = [{"case_id": c["case_id"], "status": "failed",
                                 "failure": f"{type(exc).__name__}: {exc}", "metrics": {}} for c in group]
                    for case, rec in zip(group, recs):
                        _finish(case, rec)
                if broken:
                    # the pool broke (a worker died). With several cases in flight the culprit is unknown:
                    # each becomes a suspect and runs again alone, one per task. A case that was alone when
                    # a worker died killed it: it runs again up to MAX_WORKER_DEATHS deaths, then is recorded
                    # failed. (Counting every case present at a death let an innocent neighbour of a
                    # crashing case reach the limit too.)
                    alone = len(running) == 1 and len(next(iter(running.values()))) == 1
                    for fut in list(running):
                        group = running.pop(fut)
                        if not alone:
                            suspects.update(c["case_id"] for c in group)
                            queue[:0] = [[c] for c in group]
                            continue
                        case = group[0]
                        deaths[case["case_id"]] = deaths.get(case["case_id"], 0) + 1
                        if deaths[case["case_id"]] < MAX_WORKER_DEATHS:
                            queue.insert(0, group)
                        else:
                            _finish(case, {"case_id": case["case_id"], "status": "failed", "metrics": {},
                                           "failure": f"worker process died {MAX_WORKER_DEATHS} times while "
                                                      "running this case (killed, out of memory or crashed)"})
                    runner.restart()
    except (KeyboardInterrupt, _GuardInterrupt):
        for fut in running:
            fut.cancel()
        left = sum(len(g) for g in running.values()) + sum(len(g) for g in queue)
        raise Interrupted(f"interrupted with {left} case(s) not finished") from None
    finally:
        if bar is not None:
            bar.close()
    return counts


def run_design(spec: StudySpec, workers=None, dask=None, scheduler=None, retry_failed=False, progress=True,
               command=None, max_cases=None, folder=None, batch=None) -> dict:
    """Run (or resume) a study whose design lists its points in advance (every kind but ``optuna``);
    returns its summary (raises :class:`~study.sweeps.common.Interrupted`)."""
    command = command or f"python -m study sweep {spec.name}"
    store = Store(spec.name, folder)
    digests = cases_mod.base_digests(spec)
    pts = points(spec)
    planned = [cases_mod.make_case(spec, p, s, digests) for p in pts for s in (spec.seeds or [None])]
    recs = store.records()
    skip = {"done", "failed"} if not retry_failed else {"done"}
    # a case a worker refused (its tables, scenario or code differed) is not a result: it runs again
    todo = [c for c in planned if recs.get(c["case_id"], {}).get("status") not in skip
            or recs[c["case_id"]].get("refused")]
    if spec.design.kind == "montecarlo" and spec.seeds:
        # seed by seed: a study stopped early holds every point at its first seeds, not some points at all
        rank = {s: k for k, s in enumerate(spec.seeds)}
        todo.sort(key=lambda c: (rank.get(c["seed"], 0), c["index"]))
    commit = git_commit()
    t0 = time.perf_counter()
    prior_wall = 0.0
    try:
        prior = store.read_summary()
        # the wall time of earlier runs counts only if they ran this same plan (same case keys: same design,
        # tables, scenario and code inputs); a plan whose inputs changed starts its clock again
        same = (prior.get("plan_sha256") == plan_digest(planned) if "plan_sha256" in prior
                else prior.get("n_cases") == len(planned))
        if same:
            prior_wall = float(prior.get("wall_time_s") or 0.0)
    except (OSError, ValueError):
        pass
    store.write_summary(build_summary(spec, planned, store, prior_wall, command, digests,
                                      failure="running" if todo else None, n_points=len(pts)))
    print(f"study '{spec.name}': {describe(spec, len(pts))}; {len(planned)} case(s), {len(planned) - len(todo)} already stored, "
          f"{len(todo)} to run (expected about {spec.expected_wall_time_s:.0f} s for the whole study)", file=sys.stderr)
    failure = None
    counts = {"ran": 0, "done": 0, "failed": 0}
    runner = None
    try:
        if todo:
            runner = make_runner(workers, dask, scheduler)
            print(f"  on {mode_text(runner)}", file=sys.stderr)
            counts = execute(todo, runner, store, commit, progress=progress, desc=spec.name, max_cases=max_cases,
                             batch=batch or (64 if spec.function else 1))
    except Interrupted as exc:
        failure = str(exc)
        raise
    except RunnerError as exc:                          # the cluster cannot be reached: nothing ran
        failure = str(exc)
        raise
    except StudyError as exc:                           # the first case shows the study file is wrong
        failure = f"stopped: {exc}"
        raise StudyError(f"{spec.path}: {exc}") from None
    finally:
        if runner is not None:
            runner.close(abandon=failure is not None)
        wall = prior_wall + time.perf_counter() - t0
        store.write_table(store.table(spec, planned))
        summary = build_summary(spec, planned, store, wall, command, digests, failure=failure,
                                extra={"ran_this_time": counts["ran"]}, n_points=len(pts))
        store.write_summary(summary)
    return summary
