"""``make reproduce``: run a named scenario end to end and write its results, metrics and figures.

Outputs for scenario NAME (``paper`` by default):

* ``reports/NAME/timeseries.csv`` (control rate), ``reports/NAME/network_log.csv``;
* ``reports/NAME/metrics.json``: every metric of :mod:`study.metrics` with its unit, plus provenance
  (package version, git commit, Exudyn version, parameter hash, seed, simulated and wall time);
* figures as PNG and PDF (``reports/figures/`` for the paper scenario, ``reports/NAME/figures/``
  otherwise) and a GIF of the transport seen from above.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from importlib import metadata

import exudyn as exu

from study import metrics as metrics_mod
from study.parameters import load_parameters
from study.paths import FIGURES_DIR, PROJ_ROOT, REPORTS_DIR
from study.runner import run_scenario
from study.scenario import load_scenario


def git_commit() -> str:
    """HEAD commit of the project's repository, with '+dirty' if the tree has changes ('unknown' outside git)."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PROJ_ROOT, capture_output=True, text=True,
                              check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=PROJ_ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def provenance(parameters, scenario, result) -> dict:
    try:
        version = metadata.version("iauv-coop")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return {"package_version": version, "git_commit": git_commit(), "exudyn_version": exu.__version__,
            "parameters_sha256": parameters.digest(), "scenario": scenario.name,
            "scenario_file": str(scenario.path.relative_to(PROJ_ROOT)) if scenario.path.is_relative_to(PROJ_ROOT) else str(scenario.path),
            "seed": scenario.seed, "estimation": scenario.estimation, "noise": scenario.noise,
            "simulated_time_s": result.simulated_time, "wall_time_s": result.wall_time,
            "failure": result.failure}


def output_dirs(name: str):
    out = REPORTS_DIR / name
    fig = FIGURES_DIR if name == "paper" else out / "figures"
    return out, fig


def reproduce(name: str = "paper", figures: bool = True, animation: bool = True, duration: float | None = None) -> dict:
    """Run scenario ``name`` and write every output; returns the metrics dict (with provenance)."""
    sc = load_scenario(name)
    p = load_parameters()
    out, fig_dir = output_dirs(sc.name)
    out.mkdir(parents=True, exist_ok=True)
    print(f"reproduce: scenario '{sc.name}' ({sc.description}), {sc.duration if duration is None else duration:.0f} s simulated")
    result = run_scenario(sc, parameters=p, duration=duration, progress=True)
    result.timeseries.to_csv(out / "timeseries.csv", index=False)
    result.network_log.to_csv(out / "network_log.csv", index=False)
    m = metrics_mod.compute(result.timeseries, sc, p, result.network_log)
    m["provenance"] = provenance(p, sc, result)
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    written = [out / "timeseries.csv", out / "network_log.csv", out / "metrics.json"]
    if figures:
        from study import figures as fig_mod
        t0 = time.perf_counter()
        fig_dir.mkdir(parents=True, exist_ok=True)
        drawn = fig_mod.draw_all(result.timeseries, sc, p, fig_dir)
        if animation:
            gif = fig_dir / "animation_top_view.gif"
            fig_mod.animate_top_view(result.timeseries, sc, p, gif)
            written.append(gif)
        print(f"  {len(drawn)} figures in {fig_dir} ({time.perf_counter() - t0:.0f} s)")
    summary(m, written)
    return m


def summary(m: dict, files) -> None:
    """One screen: the main metrics and where the files are."""
    pv = m["provenance"]
    status = "completed" if pv["failure"] is None else f"STOPPED: {pv['failure']}"
    print(f"\n{status}: {pv['simulated_time_s']:.0f} s simulated in {pv['wall_time_s']:.0f} s wall "
          f"(seed {pv['seed']}, {pv['estimation']} estimation)")
    fd = m["final_distance_to_gd"]["value"]
    print(f"  final distance to G_d      {', '.join(f'{x:.2f}' for x in fd)} m; all within R: {m['all_within_final_sphere']['value']}")
    print(f"  min vehicle distance       {m['min_vehicle_vehicle_distance']['value']:.2f} m")
    for k, v in m["min_vehicle_obstacle_clearance"]["value"].items():
        print(f"  {k}: vehicle clearance {min(v):.2f} m (hull {min(m['min_hull_obstacle_clearance']['value'][k]):.2f} m), "
              f"object {m['min_object_obstacle_clearance']['value'][k]:.2f} m, "
              f"lateral deviation {m['max_lateral_deviation_near_obstacle']['value'][k]:.2f} m")
    share = m["vehicle1_force_share"]["value"]
    print("  vehicle 1 force shares     " + ", ".join(f"{k} {v:.2f}" for k, v in share.items()))
    print(f"  max roll/pitch {m['max_roll_pitch']['value']:.3f} rad, max acceleration "
          f"{m['max_vehicle_acceleration']['value']:.3f} m/s^2, grasp violation {m['max_grasp_violation']['value']:.1e}")
    e = m["estimation_error"]["value"]
    print(f"  estimation error (rms/max) neighbours {e['neighbour_vectors']['rms']:.3f}/{e['neighbour_vectors']['max']:.3f} m, "
          f"world position {e['world_position']['rms']:.3f}/{e['world_position']['max']:.3f} m")
    if "acoustic_load" in m:
        load = m["acoustic_load"]["value"]
        print("  acoustic load (sent+recv)  " + ", ".join(f"{k} {v['sent'] + v['received']:.0f}" for k, v in load.items()) + " byte/s")
    print("  files: " + ", ".join(str(f) for f in files))
    sys.stdout.flush()
