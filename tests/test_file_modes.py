"""Outputs are ordinary files: their modes follow the umask (0644 files, 0755 folders under umask 022).

``tempfile.mkstemp``/``mkdtemp`` make private 0600/0700 entries; an output renamed into place from one
must not keep that mode. The report's PDF is checked in tests/test_report.py.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from study import outputs, paths
from study.sweeps.kinds import analyze, sweep
from study.sweeps.spec import load_study

LINEAR = '''name = "{name}"
question = "file modes"
function = "linear"
metrics = ["f"]
expected_wall_time_s = 30
[design]
kind = "grid"
[[factors]]
name = "x"
target = "arg:x"
values = [0.0, 1.0, 2.0]
'''


@pytest.fixture(params=[0o022, 0o027], ids=["umask022", "umask027"])
def umask(request):
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def _modes(root: Path) -> dict[str, int]:
    out = {".": stat.S_IMODE(root.stat().st_mode)}
    for p in sorted(root.rglob("*")):
        out[str(p.relative_to(root))] = stat.S_IMODE(p.stat().st_mode)
    return out


def _wrong(root: Path, mask: int) -> dict[str, str]:
    want_file, want_dir = 0o666 & ~mask, 0o777 & ~mask
    wrong = {}
    for name, mode in _modes(root).items():
        want = want_dir if (root / name).is_dir() else want_file
        if mode != want:
            wrong[name] = f"{mode:04o} (expected {want:04o})"
    return wrong


def test_current_umask_reads_the_process_mask(umask):
    assert outputs.current_umask() == umask


def test_a_study_its_cases_results_and_analysis_follow_the_umask(tmp_path, monkeypatch, umask):
    monkeypatch.setattr(paths, "STUDIES_DIR", tmp_path / "studies")
    path = tmp_path / "modes.toml"
    path.write_text(LINEAR.format(name="modes"))
    summary = sweep(load_study(path), workers=1, progress=False)
    assert summary["completed"] and summary["n_done"] == 3, summary
    analyze("modes")
    root = tmp_path / "studies" / "modes"
    names = set(_modes(root))
    assert {"summary.json", "analysis"} <= names and any(n.startswith("cases/") for n in names), sorted(names)
    assert any(n.startswith("results.") for n in names), sorted(names)
    assert not _wrong(root, umask), f"modes under umask {umask:04o}: {_wrong(root, umask)}"


def test_atomic_outputs_and_json_files_follow_the_umask(tmp_path, umask):
    with outputs.AtomicOutputs(tmp_path / "runs" / "x", command="test") as out:
        (out.path / "timeseries.csv").write_text("t\n0\n")
        out.commit({"provenance": {}})
    outputs.write_json_atomic(tmp_path / "bench" / "core.json", {"a": 1})
    for root in (tmp_path / "runs", tmp_path / "bench"):
        assert not _wrong(root, umask), f"{root.name} under umask {umask:04o}: {_wrong(root, umask)}"


def test_follow_umask_opens_a_private_temporary_file_and_folder(tmp_path, umask):
    import tempfile
    fd, name = tempfile.mkstemp(dir=tmp_path)
    os.close(fd)
    folder = tempfile.mkdtemp(dir=tmp_path)
    assert stat.S_IMODE(os.stat(name).st_mode) == 0o600 and stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    outputs.follow_umask(name)
    outputs.follow_umask(folder)
    assert stat.S_IMODE(os.stat(name).st_mode) == 0o666 & ~umask
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o777 & ~umask


def test_a_file_or_folder_written_atomically_replaces_whole_or_not_at_all(tmp_path, umask):
    root = tmp_path / "run"                     # pytest's own tmp_path is private (0700)
    root.mkdir()
    target, frames = root / "replay.html", root / "replay"
    target.write_text("old page")
    frames.mkdir()
    (frames / "old.png").write_text("old frame")
    with pytest.raises(RuntimeError):
        with outputs.file_written_atomically(target) as tmp:
            tmp.write_text("half a pa")
            raise RuntimeError("the writer failed")
    with pytest.raises(RuntimeError):
        with outputs.folder_written_atomically(frames) as tmp:
            (tmp / "new.png").write_text("new frame")
            raise RuntimeError("the writer failed")
    assert target.read_text() == "old page", "a failed write changed the file"
    assert sorted(p.name for p in frames.iterdir()) == ["old.png"], "a failed write changed the folder"
    with outputs.file_written_atomically(target, suffix=".html") as tmp:
        assert tmp.name.endswith(".html"), tmp.name
        tmp.write_text("new page")
    with outputs.folder_written_atomically(frames) as tmp:
        (tmp / "new.png").write_text("new frame")
    assert target.read_text() == "new page"
    assert sorted(p.name for p in frames.iterdir()) == ["new.png"], "the folder was not replaced whole"
    assert sorted(p.name for p in root.iterdir()) == ["replay", "replay.html"], "temporary entries left"
    assert not _wrong(root, umask), f"modes under umask {umask:04o}: {_wrong(root, umask)}"
