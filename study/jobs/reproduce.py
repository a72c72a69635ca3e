"""``make reproduce``: run a named scenario end to end and write its results, metrics and figures.

Outputs for scenario NAME (``paper`` by default), see :func:`study.paths.reproduce_dirs`:

* the full paper scenario: ``reports/paper/`` (``timeseries.csv``, ``network_log.csv``,
  ``metrics.json``, ``summary.json``) and its figures in ``reports/figures/``;
* any other scenario, or any run whose ``--duration`` differs from its scenario's:
  ``reports/reproduce/NAME/`` or ``reports/reproduce/NAME-<d>s/`` with the figures in ``figures/``
  inside it. A short check can therefore never replace or pass for the paper's results.

``metrics.json`` holds every metric of :mod:`study.analysis.metrics` with its unit, plus provenance (package
version, git commit, Exudyn version, parameter hash, seed, simulated and wall time); ``summary.json``
says whether the job completed, its failure, the exact command and the provenance.
Everything, figures included, is written into temporary folders and renamed into place only when
complete (:class:`study.outputs.AtomicOutputs`); a diverged or interrupted job leaves the previous
outputs untouched and its own partial results in ``<folder>.partial-<time>/``.
"""
from __future__ import annotations

import json
import sys
import time

from study import exits
from study.analysis import metrics as metrics_mod
from study.outputs import AtomicOutputs, provenance as _provenance
from study.parameters import load_parameters
from study.paths import reproduce_dirs
from study.world.runner import run_scenario
from study.world.scenario import load_scenario


def provenance(parameters, scenario, result) -> dict:
    """Provenance of one reproduce run (see :func:`study.outputs.provenance`)."""
    return _provenance(parameters, scenario, result)


def output_dirs(name: str, duration: float | None = None):
    """(data folder, figures folder) of scenario ``name`` (``duration`` None: the scenario's own)."""
    return reproduce_dirs(name, duration)


def reproduce(name="paper", figures: bool = True, animation: bool = True, duration: float | None = None,
              parameters=None) -> dict:
    """Run scenario ``name`` (name, path or Scenario) and write every output; returns the metrics (with provenance).

    Raises :class:`study.exits.RunFailed` if the run diverged (its time series and network log are
    kept in the partial folder) and :class:`study.exits.Interrupted` on Ctrl-C.
    """
    from study.world.scenario import Scenario
    sc = name if isinstance(name, Scenario) else load_scenario(name)
    p = load_parameters() if parameters is None else parameters
    if duration is not None and abs(float(duration) - sc.duration) < 1e-9:
        duration = None
    out_dir, fig_dir = output_dirs(sc.name, duration)
    T = sc.duration if duration is None else float(duration)
    targets = {"data": out_dir}
    if figures and fig_dir.parent != out_dir:
        targets["figures"] = fig_dir
    print(f"reproduce: scenario '{sc.name}' ({sc.description}), {T:g} s simulated -> {out_dir}")
    t_job = time.perf_counter()
    with AtomicOutputs(targets) as out:
        tmp_fig = out.dir("figures") if "figures" in targets else out.path / "figures"
        try:
            result = run_scenario(sc, parameters=p, duration=duration, progress=True)
        except exits.Interrupted as exc:
            if exc.result is not None:
                _write_data(out.path, exc.result)
                exc.folder = out.abandon(exc.message, {"provenance": provenance(p, sc, exc.result)})
            raise
        _write_data(out.path, result)
        if result.failure is not None:
            folder = out.abandon(result.failure, {"provenance": provenance(p, sc, result)})
            raise exits.RunFailed(result.failure, folder)
        out.info["provenance"] = provenance(p, sc, result)
        out.stage = "computing the metrics"
        m = metrics_mod.compute(result.timeseries, sc, result.parameters, result.network_log)
        m["claims"] = claims_entry(m, result.parameters)
        m["provenance"] = provenance(p, sc, result)
        (out.path / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
        files = ["timeseries.csv", "network_log.csv", "metrics.json", "summary.json"]
        n_fig = 0
        if figures:
            from study.analysis import figures as fig_mod
            out.stage = "drawing the figures"
            t0 = time.perf_counter()
            tmp_fig.mkdir(parents=True, exist_ok=True)
            drawn = fig_mod.draw_all(result.timeseries, sc, result.parameters, tmp_fig)
            n_fig = len(drawn)
            if animation:
                fig_mod.animate_top_view(result.timeseries, sc, p, tmp_fig / "animation_top_view.gif")
            print(f"  {n_fig} figures drawn ({time.perf_counter() - t0:.0f} s)")
        out.stage = "putting the folders in place"
        replaced = out.commit({"provenance": m["provenance"], "scenario": sc.name,
                               "duration_s": T, "full_scenario": duration is None,
                               "files": files, "n_figures": n_fig, "health": result.health,
                               # the whole job (run, metrics, figures, animation), against the run's own
                               # wall time in the provenance (the simulation only)
                               "job_wall_time_s": time.perf_counter() - t_job,
                               "figures_folder": str(fig_dir) if figures else None})
    summary(m, [out_dir / f for f in files] + ([fig_dir] if figures else []), result.health)
    if duration is not None:
        print(f"  NOTE: shortened run ({T:g} s of the scenario's {sc.duration:g} s): not the full scenario's "
              f"results; written to {out_dir} only")
    for path in replaced:
        print(f"  replaced the previous results in {path}")
    return m


def claims_entry(m: dict, parameters) -> dict:
    """The ``claims`` entry of a ``metrics.json``: the verdicts of sec. 4.1 (:func:`study.analysis.claims.verdicts`)."""
    from study.analysis.claims import verdicts
    return {"value": verdicts(m, parameters), "unit": "verdict",
            "note": "each claim of sec. 4.1 (study/analysis/claims.py): passed, least margin to its limit "
                    "(positive: on the passing side, in the claim's unit) and its rows"}


def _write_data(folder, result) -> None:
    result.timeseries.to_csv(folder / "timeseries.csv", index=False)
    result.network_log.to_csv(folder / "network_log.csv", index=False)


def summary(m: dict, files, health: dict | None = None) -> None:
    """One screen: the main metrics, the mission health and where the files are."""
    pv = m["provenance"]
    status = "completed" if pv.get("failure") is None else f"STOPPED: {pv['failure']}"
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
    if health is not None:
        from study.world.health import health_line
        print(health_line(health))
    print("  files: " + ", ".join(str(f) for f in files))
    sys.stdout.flush()
