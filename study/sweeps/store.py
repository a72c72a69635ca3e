"""Persistence of a study: one JSON per case the moment it completes, the table and summary rebuilt from them.

Layout of ``reports/studies/NAME/``::

    cases/<case_id>.json   one record per finished case (done or failed), written atomically
    cases/<case_id>/timeseries.parquet   the case's time series, when the study keeps them
                           (``keep_timeseries = true``; written before the record)
    results.parquet        one row per planned case, rebuilt from cases/ (atomically replaced)
    results.csv            the same table
    summary.json           the study, its design and its progress: completed only when every case is done
    .lock                  held (flock) by the one driver running the study; names its process

Every file is written to a temporary name in the same folder and renamed into place
(``os.replace`` is atomic on POSIX), so an interrupted or killed study never leaves a truncated
file: at worst the last case's record is missing and the case runs again.
"""
from __future__ import annotations

import json
import math
import os
import socket
import time
from contextlib import contextmanager
from pathlib import Path

import pandas as pd

from study import paths
from study.outputs import settle_running, write_bytes_atomic, write_json_atomic


def study_dir(name: str) -> Path:
    return Path(paths.STUDIES_DIR) / name


def _clean(x):
    """JSON without NaN/inf (they become null)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _write_json(path: Path, obj, indent: int | None = 2) -> None:
    write_json_atomic(path, _clean(obj), indent=indent, durable=False)


def _text(v):
    """A factor value as text for a mixed column; a factor at its base value (None or NaN) stays None."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    return str(v)


def _number_or_none(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _invalid(rec, stem: str) -> str | None:
    """Why ``rec`` (read from ``cases/<stem>.json``) is not a case record, or None."""
    if not isinstance(rec, dict):
        return f"a JSON {type(rec).__name__}, not a record"
    if rec.get("case_id") != stem:
        return f"case_id {rec.get('case_id')!r} does not match the file name"
    if rec.get("status") not in ("done", "failed"):
        return f"status {rec.get('status')!r}, expected 'done' or 'failed'"
    metrics = rec.get("metrics")
    if rec["status"] == "done":
        if not isinstance(metrics, dict):
            return f"a done case with metrics {metrics!r}, expected a table of numbers"
        bad = {k: v for k, v in metrics.items() if not _number_or_none(v)}
        if bad:
            return f"metric value(s) {bad!r} are not numbers"
    return None


def claim_columns(claims: dict | None) -> dict:
    """The claims' verdicts of one record (:func:`study.analysis.claims.verdicts`) as table columns:
    ``mission_passed`` and, per claim group, ``pass_<group>`` (1, 0 or NaN: not evaluated or not run) and
    ``margin_<group>`` (the least row margin, in the claim's unit)."""
    from study.analysis.claims import CLAIMS
    nan = float("nan")
    got = (claims or {}).get("claims") or {}
    out = {"mission_passed": nan if not claims else float(bool(claims.get("passed")))}
    for c in CLAIMS:
        v = got.get(c.group) or {}
        p = v.get("passed")
        out[f"pass_{c.group}"] = nan if p is None else float(bool(p))
        m = v.get("margin")
        out[f"margin_{c.group}"] = nan if m is None else float(m)
    return out


class StudyLocked(RuntimeError):
    """Another driver holds the study folder (exit status 2: nothing was run)."""


class Store:
    """The results folder of one study."""

    def __init__(self, name: str, folder: Path | None = None):
        self.dir = Path(folder) if folder else study_dir(name)
        self.cases_dir = self.dir / "cases"
        self._records = None

    @contextmanager
    def lock(self):
        """Hold the study folder for this driver: a second driver on the same study raises
        :class:`StudyLocked` naming the process that holds it. The lock is an ``flock`` on ``.lock``: the
        system releases it when the holder ends, however it ends (``kill -9`` included)."""
        import fcntl
        self.dir.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.dir / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                holder = os.pread(fd, 4096, 0).decode(errors="replace").strip() or "another process"
            finally:
                os.close(fd)
            raise StudyLocked(f"{self.dir}: the study is being run by {holder}; wait for it to end or stop it "
                              "(one driver per study folder)") from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"process {os.getpid()} on {socket.gethostname()} since "
                          f"{time.strftime('%Y-%m-%d %H:%M:%S')}\n".encode(), 0)
            yield
        finally:
            try:
                os.ftruncate(fd, 0)
            finally:
                os.close(fd)                              # closing releases the flock

    def record_path(self, case_id: str) -> Path:
        return self.cases_dir / f"{case_id}.json"

    def write_case(self, case: dict, rec: dict, commit: str) -> None:
        """Store one finished case (inputs, seed, metrics, status, failure, mission health, wall time, commit).

        A kept time series (``rec["timeseries"]``) is written first, so a record on disk always has
        its series complete beside it."""
        ts = rec.get("timeseries")
        if ts is not None:
            import io
            buf = io.BytesIO()
            ts.to_parquet(buf, index=False)
            write_bytes_atomic(self.cases_dir / case["case_id"] / "timeseries.parquet", buf.getvalue(), durable=False)
        body = {**{k: case[k] for k in ("case_id", "study", "index", "seed", "factors", "unit", "inputs")},
                "requires": case.get("requires"),
                **{k: rec.get(k) for k in ("status", "failure", "metrics", "wall_time", "simulated_time",
                                           "worker_pid", "parameters_sha256", "code_sha256", "health",
                                           "claims")},
                **({"refused": True} if rec.get("refused") else {}),
                "commit": commit}
        _write_json(self.record_path(case["case_id"]), body, indent=None)
        if self._records is not None:
            self._records[case["case_id"]] = body

    def records(self, reload: bool = False) -> dict[str, dict]:
        """Every stored record by case_id.

        A file that is not a valid record (not JSON, not an object, a key that does not match its name, a
        status other than done/failed, a done case whose metrics are not numbers) is set aside into
        ``cases/corrupt/`` with a message on stderr, and its case runs again. Atomic writes never leave
        such a file; a disk fault or a hand edit can. Read from disk once, then kept up to date by
        :meth:`write_case`."""
        if self._records is not None and not reload:
            return self._records
        out = {}
        if not self.cases_dir.is_dir():
            return out
        for p in sorted(self.cases_dir.glob("*.json")):
            try:
                rec = json.loads(p.read_text())
                why = _invalid(rec, p.stem)
            except (OSError, ValueError) as exc:
                why = f"not readable JSON ({exc})"
            if why:
                self._set_aside(p, why)
                continue
            out[rec["case_id"]] = rec
        self._records = out
        return out

    def _set_aside(self, path: Path, why: str) -> None:
        import sys
        dest_dir = self.cases_dir / "corrupt"
        dest_dir.mkdir(exist_ok=True)
        dest = dest_dir / f"{path.name}.{time.strftime('%Y%m%dT%H%M%S')}"
        try:
            os.replace(path, dest)
        except OSError as exc:
            print(f"warning: case file {path} is corrupted ({why}) and cannot be moved ({exc}); its case runs "
                  "again", file=sys.stderr)
            return
        print(f"warning: case file {path} is corrupted ({why}): set aside as {dest}; its case runs again",
              file=sys.stderr)

    def newest_case_mtime(self) -> int:
        """Modification time [ns] of the newest case file (0 without any)."""
        if not self.cases_dir.is_dir():
            return 0
        return max((p.stat().st_mtime_ns for p in self.cases_dir.glob("*.json")), default=0)

    def table(self, spec, planned: list[dict]) -> pd.DataFrame:
        """One row per planned case (missing ones with status 'pending'), in design order."""
        recs = self.records()
        rows = []
        range_names = [f.name for f in spec.factors if f.is_range]
        for c in planned:
            r = recs.get(c["case_id"], {})
            row = {"case_id": c["case_id"], "index": c["index"], "seed": c["seed"]}
            for f in spec.factors:
                row[f.name] = c["factors"].get(f.name)
            if c.get("unit"):
                row.update({f"u_{n}": u for n, u in zip(range_names, c["unit"])})
            metrics = r.get("metrics") or {}
            for m in spec.metrics:
                v = metrics.get(m)
                row[m] = float("nan") if v is None else float(v)
            row.update({"status": r.get("status", "pending"), "failure": r.get("failure"),
                        "wall_time": r.get("wall_time"), "commit": r.get("commit")})
            if spec.scenario is not None:            # a simulated case: its claims' verdicts beside its metrics
                row.update(claim_columns(r.get("claims")))
            rows.append(row)
        df = pd.DataFrame(rows)
        for f in spec.factors:
            col = df[f.name]
            given = [v for v in col if not (v is None or (isinstance(v, float) and math.isnan(v)))]
            if any(isinstance(v, (list, dict)) for v in given):     # arrays of tables (scenario:faults): as JSON
                df[f.name] = col.map(lambda v: None if v is None else json.dumps(v, sort_keys=True))
            elif given and all(isinstance(v, bool) for v in given):
                # a switch: booleans in both files (nullable: a case at its base value is missing)
                df[f.name] = pd.array([None if v is None or (isinstance(v, float) and math.isnan(v)) else bool(v)
                                       for v in col], dtype="boolean")
            elif any(isinstance(v, (str, bool)) for v in given):   # text levels, or mixed: readable text
                df[f.name] = col.map(_text)
        return df

    def write_table(self, df: pd.DataFrame) -> None:
        import io
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        write_bytes_atomic(self.dir / "results.parquet", buf.getvalue())
        write_bytes_atomic(self.dir / "results.csv", df.to_csv(index=False).encode())

    def write_summary(self, summary: dict) -> None:
        if summary.get("failure") == "running":     # who is running it, so a reader can tell a dead run
            summary = {**summary, "running_pid": os.getpid(), "running_host": socket.gethostname()}
        _write_json(self.dir / "summary.json", summary)

    def read_summary(self) -> dict:
        """The study's summary (one whose process died while running says so: :func:`settle_running`)."""
        return settle_running(json.loads((self.dir / "summary.json").read_text()))

    def read_table(self) -> pd.DataFrame:
        return pd.read_parquet(self.dir / "results.parquet")
