"""Results folders that cannot lie: written aside, renamed into place only when complete.

Every command that writes results writes one (or a few, e.g. ``reports/paper/`` and
``reports/figures/``) folder(s) through :class:`AtomicOutputs`:

1. each target ``T`` gets a fresh temporary sibling ``.T.tmp-<time>-<pid>/`` and the command writes
   every file there (time series, metrics, figures, ...);
2. :meth:`AtomicOutputs.commit` writes ``summary.json`` (``completed: true``) last, then swaps each
   temporary folder with its target (``renameat2(RENAME_EXCHANGE)`` on Linux: one atomic step; else
   two renames) and removes the previous contents. Ctrl-C is deferred while the folders are swapped;
3. if anything fails or is interrupted before that, the targets are never touched: the temporary
   folders are moved to ``<primary>.partial-<time>/`` (the other targets as its sub-folders) with a
   ``summary.json`` that says ``completed: false`` and gives the failure.

So a folder under ``reports/`` named as a target is always a complete set from one job, and a
folder named ``*.partial-*`` is always marked incomplete.

``summary.json``: ``{"completed", "failure", "command", "provenance": {...}, ...}``.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import json
import os
import shutil
import socket
import sys
import time
from pathlib import Path

from study import exits

SUMMARY_FILE = "summary.json"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def command_line(argv=None) -> str:
    """The exact command as typed, e.g. ``python -m study run --scenario hold`` (or ``iauv-coop run ...``)."""
    args = sys.argv[1:] if argv is None else list(argv)
    import shlex
    prog = "iauv-coop" if Path(sys.argv[0]).name == "iauv-coop" else "python -m study"
    return prog + " " + " ".join(shlex.quote(a) for a in args)


def timestamp() -> str:
    """UTC time stamp for folder names: 20261215T061502Z."""
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two existing paths (Linux renameat2); False if unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):          # EINVAL, ENOSYS, EOPNOTSUPP: file system cannot exchange
        return False
    raise OSError(err, os.strerror(err), str(a))


def json_text(data, indent: int | None = 2) -> str:
    """The package's JSON: numpy scalars and arrays as numbers and lists, paths as strings."""
    return json.dumps(data, indent=indent, default=_json_default) + "\n"


def write_json(path: Path, data) -> None:
    """Write JSON and flush it to disk."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(json_text(data))
        fh.flush()
        os.fsync(fh.fileno())


def current_umask() -> int:
    """The process's file-mode creation mask (read from /proc on Linux, else set and restored)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def follow_umask(path) -> Path:
    """Give ``path`` the mode an ordinary ``open``/``mkdir`` would: 0666 (files) or 0777 (folders) less
    the umask, i.e. 0644 / 0755 under umask 022. ``tempfile.mkstemp``/``mkdtemp`` make private 0600 /
    0700 entries, which outputs renamed into place must not keep."""
    path = Path(path)
    os.chmod(path, (0o777 if path.is_dir() else 0o666) & ~current_umask())
    return path


@contextlib.contextmanager
def file_written_atomically(path, durable: bool = True, suffix: str = ""):
    """Yield a temporary sibling path for a writer that needs a file name (a plotting library, a
    video encoder); when the block ends normally the file is flushed to disk (unless ``durable`` is
    false), given the ordinary file mode (:func:`follow_umask`) and renamed over ``path`` in one step
    with Ctrl-C deferred. On any failure the temporary file is removed and ``path`` keeps its previous
    contents. ``suffix`` keeps an extension a writer needs to pick its format (``.mp4``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.tmp-{os.getpid()}{suffix}"
    try:
        yield tmp
        if durable:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        follow_umask(tmp)
        with exits.critical():
            os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


@contextlib.contextmanager
def folder_written_atomically(path):
    """Yield an empty temporary sibling folder; when the block ends normally its files are flushed and
    it takes the place of ``path`` in one step (an exchange where the file system allows it, else two
    renames), the previous contents being removed afterwards. On any failure the temporary folder is
    removed and ``path`` is untouched. For a folder of derived files (a replay's still frames) that
    needs no ``summary.json`` of its own; a job's results folders use :class:`AtomicOutputs`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    previous = None
    try:
        yield tmp
        _fsync_tree(tmp)
        follow_umask(tmp)
        with exits.critical():
            if path.exists():
                if _exchange(tmp, path):
                    previous = tmp
                else:
                    previous = path.parent / f".{path.name}.old-{os.getpid()}"
                    os.rename(path, previous)
                    os.rename(tmp, path)
            else:
                os.rename(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if previous is not None:
        shutil.rmtree(previous, ignore_errors=True)


def write_bytes_atomic(path: Path, data: bytes, durable: bool = True) -> Path:
    """Write one file that is never seen half-written (:func:`file_written_atomically`); a study's many
    case records pass ``durable=False`` and skip the flush, which a crash of the machine, not of the
    job, would need."""
    with file_written_atomically(path, durable) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return Path(path)


def write_json_atomic(path: Path, data, indent: int | None = 2, durable: bool = True) -> Path:
    """Write one JSON file that is never seen half-written (e.g. ``reports/bench/core.json``, a study's
    case records); see :func:`write_bytes_atomic`. The package's only atomic JSON writer."""
    return write_bytes_atomic(path, json_text(data, indent).encode("utf-8"), durable)


def _json_default(obj):
    import numpy as np
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def _fsync_tree(root: Path) -> None:
    for dirpath, _dirs, files in os.walk(root):
        for name in files:
            try:
                fd = os.open(os.path.join(dirpath, name), os.O_RDONLY)
            except OSError:
                continue
            try:
                os.fsync(fd)
            finally:
                os.close(fd)


def pid_alive(pid: int) -> bool:
    """True if a process ``pid`` exists on this host (signal 0 probes without sending anything)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def settle_running(summary: dict) -> dict:
    """A study summary left 'running' by a process of this host that no longer exists (killed with
    SIGKILL, out of memory, the machine restarted) says so in its ``failure``; others are returned
    as they are. Every reader of a study's ``summary.json`` goes through this."""
    pid = summary.get("running_pid")
    if (summary.get("failure") == "running" and isinstance(pid, int)
            and summary.get("running_host") == socket.gethostname() and not pid_alive(pid)):
        summary = {**summary, "failure": f"process {pid} ended before the study completed (killed or "
                                         "crashed); running the study again finishes it"}
    return summary


def _mark_stale(target: Path) -> None:
    """Temporary folders of ``target`` left by a process that no longer runs (killed with SIGKILL,
    power loss) become ``<target>.partial-<time>/`` with a summary saying so."""
    for tmp in target.parent.glob(f".{target.name}.tmp-*-*"):
        try:
            pid = int(tmp.name.rsplit("-", 1)[1])
        except ValueError:
            continue
        if pid == os.getpid() or pid_alive(pid) or not tmp.is_dir():
            continue
        stamp = tmp.name[len(f".{target.name}.tmp-"):].rsplit("-", 1)[0]
        partial = target.parent / f"{target.name}.partial-{stamp}"
        try:
            if not (tmp / SUMMARY_FILE).exists():
                write_json(tmp / SUMMARY_FILE, {"completed": False, "command": None, "provenance": {},
                                                "failure": f"process {pid} ended before the job completed"})
            if not partial.exists():
                os.rename(tmp, partial)
        except OSError:
            pass


class AtomicOutputs:
    """Write one job's folders aside and put them in place only when every file is written.

    Parameters
    ----------
    targets : Path or mapping name -> Path
        Final folder(s). The first is the primary one: it receives ``summary.json`` and names the
        partial folder. Others (e.g. ``{"data": reports/paper, "figures": reports/figures}``) are
        committed together with it.
    command : str, optional
        The command line recorded in ``summary.json`` (default: this process's).

    Use as a context manager::

        with AtomicOutputs(REPORTS_DIR / "runs" / "hold") as out:
            frame.to_csv(out.path / "timeseries.csv")
            out.commit({"provenance": {...}})

    Leaving the block without :meth:`commit` (an exception, Ctrl-C, or an explicit
    :meth:`abandon`) keeps the targets untouched and moves what was written to
    ``<primary>.partial-<time>/`` with ``completed: false``.
    """

    def __init__(self, targets, command: str | None = None):
        if isinstance(targets, (str, os.PathLike)):
            targets = {"data": Path(targets)}
        self.targets = {k: Path(v) for k, v in targets.items()}
        self.primary = next(iter(self.targets))
        self.command = command_line() if command is None else command
        self.stamp = timestamp()
        self.temp: dict[str, Path] = {}
        self.done = False
        self.partial: Path | None = None
        self.replaced: list[Path] = []
        self.discarded = False
        self._unregister = lambda: None
        #: what the job is doing (named in the failure of a partial folder), e.g. "drawing the figures"
        self.stage: str | None = None
        #: summary fields known so far (e.g. provenance), written into a partial folder's summary.json
        self.info: dict = {}

    # ------------------------------------------------------------------ life cycle
    def __enter__(self) -> "AtomicOutputs":
        try:
            for key, target in self.targets.items():
                target.parent.mkdir(parents=True, exist_ok=True)
                _mark_stale(target)
                tmp = target.parent / f".{target.name}.tmp-{self.stamp}-{os.getpid()}"
                tmp.mkdir()
                self.temp[key] = tmp
        except BaseException:
            self.discard()
            raise
        self._unregister = exits.on_hard_stop(self._hard_stop)
        return self

    def _hard_stop(self) -> None:
        """Called from the SIGINT watchdog just before the process ends: keep the part as partial."""
        if not (self.done or self.partial is not None or self.discarded):
            self.abandon(f"{exits.interrupt_reason()} (stopped inside a solver call)")

    def __exit__(self, exc_type, exc, tb):
        self._unregister()
        if self.done or self.partial is not None or self.discarded:
            return False
        if exc is None:
            failure = "the job ended without committing its outputs"
        elif isinstance(exc, KeyboardInterrupt):
            failure = getattr(exc, "message", None) or exits.interrupt_reason()
        else:
            failure = f"{type(exc).__name__}: {exc}"
        if self.stage:
            failure += f" while {self.stage}"
        try:
            with exits.critical():
                self.abandon(failure)
        except exits.Interrupted:
            pass
        except OSError as err:        # cannot even keep the partial results: remove the temporary folders
            print(f"warning: could not keep partial results ({err})", file=sys.stderr)
            self.discard()
        if isinstance(exc, (exits.Interrupted, exits.RunFailed)) and getattr(exc, "folder", None) is None:
            exc.folder = self.partial
        if isinstance(exc, exits.Interrupted) and self.stage and self.stage not in exc.message:
            exc.message += f" while {self.stage}"
        return False

    @property
    def path(self) -> Path:
        """Temporary folder of the primary target: write the job's files here."""
        return self.temp[self.primary]

    def dir(self, key: str) -> Path:
        """Temporary folder of target ``key``."""
        return self.temp[key]

    def final(self, key: str | None = None) -> Path:
        """Final location of target ``key`` (primary by default)."""
        return self.targets[self.primary if key is None else key]

    # ------------------------------------------------------------------ outcomes
    def _summary(self, extra: dict, completed: bool, failure: str | None) -> dict:
        summary = {"completed": completed, "failure": failure, "command": self.command}
        summary.update({k: v for k, v in extra.items() if k not in ("completed", "failure", "command")})
        summary.setdefault("provenance", {})
        if len(self.targets) > 1:
            summary.setdefault("folders", {k: str(v) for k, v in self.targets.items()})
        return summary

    def commit(self, summary: dict | None = None) -> list[Path]:
        """Write ``summary.json`` (completed) and put every folder in place; returns the replaced targets."""
        if self.done:
            raise RuntimeError("AtomicOutputs.commit called twice")
        write_json(self.path / SUMMARY_FILE, self._summary(summary or {}, True, None))
        for tmp in self.temp.values():
            _fsync_tree(tmp)
        with exits.critical():
            done = []                                    # (key, how, previous contents or None)
            try:
                for key, target in self.targets.items():
                    tmp = self.temp[key]
                    if target.exists() or target.is_symlink():
                        if _exchange(tmp, target):
                            done.append((key, "exchange", tmp))   # tmp now holds the previous contents
                        else:
                            aside = target.parent / f".{target.name}.old-{self.stamp}-{os.getpid()}"
                            os.rename(target, aside)
                            try:
                                os.rename(tmp, target)
                            except OSError:
                                os.rename(aside, target)
                                raise
                            done.append((key, "aside", aside))
                    else:
                        os.rename(tmp, target)
                        done.append((key, "new", None))
            except BaseException:
                self._roll_back(done)                    # all or nothing: put the earlier folders back
                raise
            self.done = True
        for key, how, previous in done:
            if previous is not None:
                self.replaced.append(self.targets[key])
                shutil.rmtree(previous, ignore_errors=True)
        return self.replaced

    def _roll_back(self, done) -> None:
        for key, how, previous in reversed(done):
            target, tmp = self.targets[key], self.temp[key]
            if how == "exchange":
                _exchange(tmp, target)
            elif how == "aside":
                os.rename(target, tmp)
                os.rename(previous, target)
            else:
                os.rename(target, tmp)

    def abandon(self, failure: str, summary: dict | None = None) -> Path:
        """Keep what was written as ``<primary>.partial-<time>/`` marked incomplete; targets untouched."""
        if self.done:
            raise RuntimeError("AtomicOutputs.abandon after commit")
        if self.partial is not None:
            return self.partial
        write_json(self.path / SUMMARY_FILE, self._summary({**self.info, **(summary or {})}, False, failure))
        target = self.final()
        partial = target.parent / f"{target.name}.partial-{self.stamp}"
        n = 1
        while partial.exists():
            n += 1
            partial = target.parent / f"{target.name}.partial-{self.stamp}-{n}"
        os.rename(self.path, partial)
        for key, tmp in self.temp.items():
            if key != self.primary and tmp.exists():
                os.rename(tmp, partial / key)
        self.partial = partial
        return partial

    def discard(self) -> None:
        """Remove the temporary folders (nothing kept)."""
        for tmp in self.temp.values():
            shutil.rmtree(tmp, ignore_errors=True)
        self.discarded = True


# --------------------------------------------------------------------------- provenance
def git_commit() -> str:
    """HEAD commit of the project's repository, with '+dirty' if the tree has changes ('unknown' outside git)."""
    import subprocess
    from study.paths import PROJ_ROOT
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PROJ_ROOT, capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJ_ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_version() -> str:
    from importlib import metadata
    try:
        return metadata.version("iauv-coop")
    except metadata.PackageNotFoundError:
        return "unknown"


def _canonical(name: str) -> str:
    import re
    return re.sub(r"[-_.]+", "-", name).lower()


def read_lock(path=None) -> dict[str, str]:
    """``{canonical name: version}`` of the ``name==version`` lines of the lock file (constraints.txt)."""
    from study.paths import LOCK_FILE
    pins = {}
    for line in Path(LOCK_FILE if path is None else path).read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" in line:
            name, version = line.split("==", 1)
            pins[_canonical(name)] = version.strip()
    return pins


@functools.lru_cache(maxsize=1)
def runtime_distributions() -> dict[str, str]:
    """``{name: installed version}`` of every distribution the package needs at run time: its
    requirements without extras, and theirs, transitively (what the numbers can depend on)."""
    from importlib import metadata
    from packaging.requirements import Requirement
    try:
        todo = list(metadata.requires("iauv-coop") or [])
    except metadata.PackageNotFoundError:                 # sources on sys.path, not installed
        return {}
    found: dict[str, str] = {}
    while todo:
        req = Requirement(todo.pop())
        if req.marker is not None and not req.marker.evaluate({"extra": ""}):
            continue
        key = _canonical(req.name)
        if key in found:
            continue
        try:
            dist = metadata.distribution(req.name)
        except metadata.PackageNotFoundError:
            found[key] = "not installed"
            continue
        found[key] = dist.version
        todo.extend(dist.requires or [])
    return dict(sorted(found.items()))


def dependency_provenance() -> dict:
    """The Python version, the installed version of every run-time dependency, the lock file's digest
    and every dependency whose installed version is not the pinned one (empty when all match)."""
    import hashlib
    import platform
    from study.paths import LOCK_FILE
    installed = runtime_distributions()
    out = {"python_version": platform.python_version(), "dependencies": installed}
    try:
        out["constraints_sha256"] = hashlib.sha256(Path(LOCK_FILE).read_bytes()).hexdigest()
        pins = read_lock()
    except OSError:
        out["constraints_sha256"] = None
        out["dependencies_not_pinned"] = "no constraints.txt beside the package"
        return out
    out["dependencies_not_pinned"] = {k: f"installed {v}, constraints.txt {pins.get(k, 'absent')}"
                                      for k, v in installed.items() if pins.get(k) != v}
    return out


def provenance(parameters=None, scenario=None, result=None, **extra) -> dict:
    """What identifies a job's outputs: versions (the package's, Python's and every run-time
    dependency's, against the pinned ones), commit, parameter hash, scenario, seed, times."""
    import exudyn as exu
    from study.paths import PROJ_ROOT
    pv = {"package_version": package_version(), "git_commit": git_commit(), "exudyn_version": exu.__version__}
    pv.update(dependency_provenance())
    if result is not None and getattr(result, "world", None) is not None:
        parameters = result.parameters       # what the run used: with the scenario's own rows
    if parameters is not None:
        pv["parameters_sha256"] = parameters.digest()
        pv["parameters_folder"] = str(parameters.folder)
        overrides = getattr(parameters, "overrides", None)
        if overrides:
            pv["parameter_overrides"] = {f"{f}:{s}": v for (f, s), v in overrides.items()}
    if scenario is not None:
        path = Path(scenario.path)
        pv.update({"scenario": scenario.name,
                   "scenario_file": str(path.relative_to(PROJ_ROOT)) if path.is_relative_to(PROJ_ROOT) else str(path),
                   "seed": scenario.seed, "estimation": scenario.estimation, "noise": scenario.noise,
                   "vehicles": getattr(scenario, "vehicles", 4), "scenario_duration_s": scenario.duration})
        overrides = getattr(scenario, "overrides", None)
        if overrides:
            pv["scenario_overrides"] = dict(overrides)
        rows = getattr(scenario, "parameters", None)
        if rows:
            pv["scenario_parameter_rows"] = {f"{f}:{s}": v for (f, s), v in rows.items()}
    if result is not None:
        # both spellings: simulated_time/wall_time, and the _s ones metrics.json has used
        pv.update({"simulated_time": result.simulated_time, "wall_time": result.wall_time,
                   "simulated_time_s": result.simulated_time, "wall_time_s": result.wall_time,
                   "failure": result.failure})
    pv.update(extra)
    return pv
