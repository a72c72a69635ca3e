"""How runs end, end to end: divergence, Ctrl-C and a shortened reproduce (slow: they simulate).

Each simulates a few seconds of the ``hold`` or ``paper`` scenario and writes only into a temporary
reports folder; earlier results are planted there first and must come out byte-identical.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from study import cli, exits
from study.world import runner
from study.paths import PROJ_ROOT

pytestmark = pytest.mark.slow


def snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def plant(folder: Path) -> dict:
    """Earlier results that must survive: returns their snapshot."""
    folder.mkdir(parents=True)
    (folder / "timeseries.csv").write_text("t,x\n0,1\n")
    (folder / "summary.json").write_text('{"completed": true}\n')
    return snapshot(folder)


def test_diverged_run_exits_1_with_time_and_cause_and_keeps_previous_results(reports_dir, capsys, monkeypatch):
    before = plant(reports_dir / "runs" / "hold-2s")
    monkeypatch.setattr(runner, "MAX_SPEED", 1e-9)          # any motion now counts as divergence
    code = cli.main(["run", "--scenario", "hold", "--duration", "2"])
    _out, err = capsys.readouterr()
    assert code == exits.EXIT_FAILED, f"a diverged run exited {code}"
    first = err.strip().splitlines()[0]
    assert first.startswith("error: diverged at t = ") and "vehicle speed" in first, err
    assert snapshot(reports_dir / "runs" / "hold-2s") == before, "the diverged run changed the earlier results"
    partial = [p for p in (reports_dir / "runs").iterdir() if p.name.startswith("hold-2s.partial-")]
    assert len(partial) == 1
    summary = json.loads((partial[0] / "summary.json").read_text())
    assert summary["completed"] is False and summary["failure"].startswith("diverged at t = ")
    assert (partial[0] / "timeseries.csv").stat().st_size > 0


@pytest.mark.parametrize("signum, says", [(signal.SIGINT, "interrupted by Ctrl-C"),
                                           (signal.SIGTERM, "terminated by SIGTERM")])
def test_a_stop_signal_ends_the_run_exits_130_and_keeps_previous_results(tmp_path, signum, says):
    """Ctrl-C and SIGTERM (kill, a batch scheduler's time limit) end a run the same way."""
    reports = tmp_path / "reports"
    # 600 s simulated: long enough to be interrupted at the compiled code's speed (the first progress
    # line comes after 2 s of wall time, the signal 1 s later)
    before = plant(reports / "runs" / "hold-600s")
    env = dict(os.environ, IAUV_REPORTS_DIR=str(reports), PYTHONPATH=str(PROJ_ROOT), MPLBACKEND="Agg")
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err_file:
        proc = subprocess.Popen([sys.executable, "-m", "study", "run", "--scenario", "hold", "--duration", "600"],
                                cwd=PROJ_ROOT, env=env, stdout=subprocess.PIPE, stderr=err_file, text=True)
        deadline = time.monotonic() + 240
        while "simulated" not in err_path.read_text() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
        assert proc.poll() is None, f"the run ended before it could be interrupted: {err_path.read_text()}"
        time.sleep(1.0)                                     # well inside the solver
        t0 = time.monotonic()
        proc.send_signal(signum)
        try:
            proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        stopped = time.monotonic() - t0
    err = err_path.read_text()
    assert proc.returncode == exits.EXIT_INTERRUPTED, f"exit {proc.returncode}: {err}"
    assert "Traceback" not in err and "SOLVER FAILED" not in err, err
    assert f"{says} at t = " in err and "marked incomplete" in err, err
    # no wall-clock bound here (the machine is shared): a run that ignored the signal is killed after
    # 30 s and fails the exit-status check above; the latency is printed for a reader of `pytest -s`
    print(f"{signum.name} stopped the run after {stopped:.2f} s")
    assert snapshot(reports / "runs" / "hold-600s") == before, f"{signum.name} changed the earlier results"
    partial = [p for p in (reports / "runs").iterdir() if p.name.startswith("hold-600s.partial-")]
    assert len(partial) == 1, list((reports / "runs").iterdir())
    summary = json.loads((partial[0] / "summary.json").read_text())
    assert summary["completed"] is False and summary["failure"].startswith(says), summary["failure"]
    assert summary["simulated_time"] < 600
    assert not [p for p in (reports / "runs").iterdir() if p.name.startswith(".")], "temporary folders left"


def test_reproduce_with_duration_does_not_touch_the_paper_folders(reports_dir, capsys):
    paper = plant(reports_dir / "paper")
    figures = plant(reports_dir / "figures")
    code = cli.main(["reproduce", "--duration", "1", "--no-figures"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert snapshot(reports_dir / "paper") == paper and snapshot(reports_dir / "figures") == figures
    short = reports_dir / "reproduce" / "paper-1s"
    summary = json.loads((short / "summary.json").read_text())
    assert summary["completed"] is True and summary["full_scenario"] is False and summary["duration_s"] == 1.0
    assert (short / "metrics.json").is_file() and "shortened run" in out
