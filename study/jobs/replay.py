"""``python -m study replay [RUN_FOLDER]``: the 3-D replay of a stored run, its still frames and video.

Reads only what the run stored (:func:`study.analysis.replay.load_run`) and writes into the run folder:

* ``replay.html``: the animated scene, one self-contained file (plotly.js embedded);
* ``replay/``: still frames ``replay_<instant>_<view>.png`` and ``.svg`` at the start, the closest
  approach to each obstacle and the arrival, from the oblique view and from above;
* ``replay.mp4`` with ``--mp4``: the animation as a video.

Each output is written aside and renamed into place (:func:`study.outputs.file_written_atomically`,
:func:`study.outputs.folder_written_atomically`), so an interrupted job leaves the previous replay or
none, never a half-written one.
"""
from __future__ import annotations

import time
from pathlib import Path

from study.outputs import file_written_atomically, folder_written_atomically

HTML_NAME = "replay.html"
STILLS_DIR = "replay"
MP4_NAME = "replay.mp4"


def run(folder=None, stills: bool = True, mp4: bool = False) -> dict:
    """Write the replay of the run in ``folder`` (default ``reports/paper/``); returns what was written."""
    from study.analysis import replay as rp
    from study.paths import PAPER_DIR
    folder = Path(PAPER_DIR if folder is None else folder)
    t0 = time.perf_counter()
    run_ = rp.load_run(folder)
    scene = rp.build_scene(run_)
    n_rows = len(run_.timeseries)
    print(f"replay: {run_.label}, {n_rows} stored rows over {scene.t[-1]:g} s -> {len(scene.t)} frames "
          f"(one every {rp.FRAME_INTERVAL_S:g} s and the still instants) -> {folder}")
    out = {"frames": len(scene.t), "files": []}
    with file_written_atomically(folder / HTML_NAME) as tmp:
        rp.write_html(scene, tmp)
    size = (folder / HTML_NAME).stat().st_size
    out["html_bytes"] = size
    out["files"].append(folder / HTML_NAME)
    print(f"  {folder / HTML_NAME}: {size / 1e6:.1f} MB ({time.perf_counter() - t0:.1f} s)")
    if stills:
        with folder_written_atomically(folder / STILLS_DIR) as tmp_dir:
            files = rp.write_stills(scene, tmp_dir)
        out["files"] += [folder / STILLS_DIR / f.name for f in files]
        print(f"  {folder / STILLS_DIR}/: {len(files)} still frames ({time.perf_counter() - t0:.1f} s)")
    if mp4:
        with file_written_atomically(folder / MP4_NAME, suffix=".mp4") as tmp:
            rp.write_mp4(scene, tmp)
        out["files"].append(folder / MP4_NAME)
        print(f"  {folder / MP4_NAME}: {(folder / MP4_NAME).stat().st_size / 1e6:.1f} MB "
              f"({time.perf_counter() - t0:.1f} s)")
    return out
