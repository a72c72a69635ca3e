"""When, by which command and from which inputs each stored result the report reads was made.

The report (:mod:`study.analysis.report`) reads only stored results. Each of them describes parameter
tables and code as they were when it was written; if either has changed since, the stored numbers may
no longer be what today's package computes. :func:`check` dates every stored input and says so:

* **when**: the time the file was written (its modification time, UTC): the moment the job renamed it
  into place (every job writes atomically, so this is when the job completed);
* **by which command**: the ``command`` the job recorded (``summary.json`` of a run, a study, the step
  check; the benchmark's own file), else "not recorded";
* **stale against the parameters**: the parameter digest stored with the result differs from the digest
  of today's tables (content, not file times), or, for a result that stores none, a table file is newer;
* **stale against the code**: a source file of the code that produced the result (the simulation
  packages and the job's own module, see :data:`CODE_OF`) was modified after the result was written.
  File times are what a checkout, a ``git pull`` or an edit changes, so a result made before either is
  flagged; a fresh clone (every file dated at the clone) flags nothing made after it.
"""
from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path

from study import paths

__all__ = ["StoredInput", "CODE_OF", "check", "newest_source", "utc_text"]

#: The simulation code every stored run depends on (relative to the folder above the package).
_SIMULATION = ("mbs_models", "study/world", "study/vehicle", "study/parameters", "study/analysis/metrics.py")

#: Kind of stored input -> the source files and folders whose change makes it stale.
CODE_OF = {
    "paper run": _SIMULATION + ("study/jobs/reproduce.py",),
    "step check": _SIMULATION + ("study/jobs/stepcheck.py",),
    "benchmark": _SIMULATION + ("study/jobs/bench.py", "study/jobs/bench_sweeps.py", "study/world/timing.py"),
    "study results": _SIMULATION + ("study/sweeps/cases.py", "study/sweeps/design.py", "study/sweeps/execute.py",
                                    "study/sweeps/store.py", "study/sweeps/tuning.py"),
    "study analysis": ("study/sweeps/analyze.py", "study/sweeps/tuning.py"),
}


@dataclass
class StoredInput:
    """One stored file the report reads, dated and checked."""
    kind: str                      #: a key of :data:`CODE_OF`
    label: str                     #: what it is, e.g. "paper run", "study avoidance_quick"
    path: Path
    written: _dt.datetime          #: modification time, UTC
    command: str                   #: the command recorded with it, or "not recorded"
    stale: list = field(default_factory=list)   #: reasons it is older than what it describes (empty: current)

    @property
    def is_stale(self) -> bool:
        return bool(self.stale)


def utc_text(t: _dt.datetime) -> str:
    return t.strftime("%Y-%m-%d %H:%M UTC")


def _mtime(path: Path) -> _dt.datetime:
    return _dt.datetime.fromtimestamp(Path(path).stat().st_mtime, tz=_dt.timezone.utc)


def newest_source(kind: str) -> tuple[Path | None, float]:
    """The newest ``.py`` file of the code a stored input of ``kind`` depends on, and its mtime (epoch s)."""
    newest, when = None, 0.0
    for rel in CODE_OF[kind]:
        p = paths.PROJ_ROOT / rel
        files = [p] if p.is_file() else (sorted(p.rglob("*.py")) if p.is_dir() else [])
        for f in files:
            if "__pycache__" in f.parts:
                continue
            m = f.stat().st_mtime
            if m > when:
                newest, when = f, m
    return newest, when


def _newest_table() -> tuple[Path | None, float]:
    newest, when = None, 0.0
    for f in list(paths.PARAMS_DIR.glob("*.csv")) + list(paths.SCENARIOS_DIR.glob("*.toml")):
        m = f.stat().st_mtime
        if m > when:
            newest, when = f, m
    return newest, when


def _rel(p: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(paths.PROJ_ROOT))
    except ValueError:
        try:
            return str(Path(p).resolve().relative_to(paths.PARAMS_DIR.parent))
        except ValueError:
            return Path(p).name


def check(kind: str, label: str, path: Path, command: str | None, stored_digest: str | None,
          current_digest: str | None) -> StoredInput:
    """Date the stored file ``path`` and list why it is stale (see the module docstring).

    ``stored_digest`` is the parameter digest recorded with it (None: not recorded), ``current_digest``
    that of today's tables (None: not applicable, e.g. a study of a test function).
    """
    path = Path(path)
    written = _mtime(path)
    rec = StoredInput(kind, label, path, written, command or "not recorded")
    if current_digest is not None:
        if stored_digest is not None and stored_digest != current_digest:
            rec.stale.append(f"the parameter tables changed since (digest {stored_digest[:12]} stored, "
                             f"{current_digest[:12]} now)")
        elif stored_digest is None:
            table, t_table = _newest_table()
            if table is not None and t_table > path.stat().st_mtime:
                rec.stale.append(f"{_rel(table)} was modified after it ({utc_text(_mtime(table))})")
    src, t_src = newest_source(kind)
    if src is not None and t_src > path.stat().st_mtime:
        rec.stale.append(f"the code that made it changed after it: {_rel(src)} modified "
                         f"{utc_text(_mtime(src))}")
    return rec
