"""Gain tuning with optuna: a search whose trials are cases of the study engine.

Why optuna: its TPE sampler handles constraints (trials that break the hull clearance or formation
bound are kept as infeasible rather than discarded), it works ask-and-tell, so every trial is an
ordinary case run by the same case function on the local pool or on Dask (``workers`` trials in
flight), and its SQLite storage (``reports/studies/NAME/optuna.db``) keeps every trial: an
interrupted search resumes where it stopped. (scipy's differential evolution would need its
population evaluated in lock-step and keeps no state between runs.)

The cost is the weighted sum of the metrics of ``design.objective`` (minimised); each
``design.constraints`` entry is a bound on a metric. A trial whose cost or constraint metric is NaN
(a diverged run, or the swarm not inside the final sphere, so no arrival time) is infeasible.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from study.outputs import git_commit
from study.sweeps import cases as cases_mod
from study.sweeps.common import Interrupted, SigTerm, build_summary, save_figure
from study.sweeps.definition import StudyError
from study.sweeps.design import Point
from study.sweeps.runners import make_runner, mode_text
from study.sweeps.store import Store


def cost_and_violations(spec_design_objective, spec_design_constraints, metrics: dict):
    """(cost, [violation >= 0 ... ]) of one record; NaN metrics make the cost inf and violations 1e9."""
    cost = 0.0
    for m, w in spec_design_objective:
        v = metrics.get(m)
        v = float("nan") if v is None else float(v)
        cost += w * v
    viol = []
    for m, bound, b in spec_design_constraints:
        v = metrics.get(m)
        v = float("nan") if v is None else float(v)
        if not math.isfinite(v):
            viol.append(1e9)
        else:
            viol.append(max(0.0, b - v) if bound == "min" else max(0.0, v - b))
    if not math.isfinite(cost):
        cost = float("inf")
        viol = [max(x, 1e9) for x in viol] or [1e9]
    return cost, viol


def score(objective, constraints, metrics: dict) -> tuple[float, bool]:
    """(cost, feasible) of one record: feasible when its cost is finite and no constraint is violated
    (:func:`cost_and_violations`); the one rule by which the analysis and the rerun pick the best trial."""
    cost, viol = cost_and_violations(objective, constraints, metrics)
    return cost, math.isfinite(cost) and all(v == 0 for v in viol)


def paper_point(spec) -> dict:
    """The factors' paper values (``paper = ...`` of each factor), or {} when a factor has none.

    The search runs this point as trial 0, so the best gains are compared with Tables 1-3 under the same
    scenario, seed and code."""
    if any(f.paper is None for f in spec.factors):
        return {}
    return {f.name: f.paper for f in spec.factors}


def _distributions(spec):
    import optuna
    out = {}
    for f in spec.factors:
        if f.is_range:
            out[f.name] = optuna.distributions.FloatDistribution(f.low, f.high, log=f.log)
        else:
            out[f.name] = optuna.distributions.CategoricalDistribution(list(f.values))
    return out


def tune(spec, workers=None, dask=None, scheduler=None, progress=True, command=None, max_cases=None, folder=None,
         rerun=True):
    """Run (or resume) the optuna search of ``spec``; when it completes, rerun the scenario with the best
    gains and with the paper's (:func:`rerun_best_and_paper`, skipped with ``rerun=False``)."""
    import optuna
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    command = command or f"python -m study sweep {spec.name}"
    store = Store(spec.name, folder)
    store.dir.mkdir(parents=True, exist_ok=True)
    digests = cases_mod.base_digests(spec)
    seed = (spec.seeds or [None])[0]
    d = spec.design
    storage = f"sqlite:///{store.dir / 'optuna.db'}"
    sampler = optuna.samplers.TPESampler(seed=d.seed, n_startup_trials=min(10, max(2, d.n // 4)))
    study = optuna.create_study(storage=storage, study_name=spec.name, direction="minimize", sampler=sampler,
                                load_if_exists=True)
    dists = _distributions(spec)
    paper = paper_point(spec)
    if paper and not study.get_trials(deepcopy=False):
        study.enqueue_trial(paper)        # trial 0: the paper's gains, same scenario, seed and code as the search
    commit = git_commit()
    recs = store.records()

    def case_of(trial_number, params):
        return cases_mod.make_case(spec, Point(trial_number, dict(params), None), seed, digests)

    def tell(trial, rec):
        cost, viol = cost_and_violations(d.objective, d.constraints, rec.get("metrics") or {})
        for (m, bound, _b), v in zip(d.constraints, viol):
            trial.set_constraint(f"{m}_{bound}", v)      # feasible when every value is <= 0
        if rec.get("status") == "done" and math.isfinite(cost):
            study.tell(trial, cost)
        else:
            study.tell(trial, state=optuna.trial.TrialState.FAIL)

    # trials left RUNNING by an interrupted search: use a stored result, or run the same point again
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        c = case_of(t.number, t.params)
        if c["case_id"] in recs:
            tell(optuna.trial.Trial(study, t._trial_id), recs[c["case_id"]])
        else:
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            study.enqueue_trial(t.params, skip_if_exists=False)

    def n_finished():
        return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)))

    def planned():
        trials = study.get_trials(deepcopy=False)
        return [case_of(t.number, t.params) for t in trials if t.params]

    t0 = time.perf_counter()
    failure = None
    runner = None
    ran = 0
    checked = False
    start = n_finished()
    print(f"study '{spec.name}': optuna TPE, {d.n} trials, {start} already finished; storage {storage}", file=sys.stderr)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=d.n, initial=min(start, d.n), desc=spec.name, unit="trial", file=sys.stderr)
    try:
        with SigTerm():
            running = {}
            while n_finished() < d.n or running:
                while len(running) < (runner.workers if runner else 1) and n_finished() + len(running) < d.n:
                    trial = study.ask(dists)
                    c = case_of(trial.number, trial.params)
                    if c["case_id"] in recs and recs[c["case_id"]].get("status") == "done":
                        tell(trial, recs[c["case_id"]])
                        continue
                    if runner is None:
                        runner = make_runner(workers, dask, scheduler)
                        print(f"  on {mode_text(runner)}", file=sys.stderr)
                    running[runner.submit(cases_mod.run_case, c)] = (trial, c)
                if not running:
                    continue
                for fut in runner.wait(running.keys()):
                    trial, c = running.pop(fut)
                    try:
                        rec = fut.result()
                    except Exception as exc:            # noqa: BLE001
                        rec = {"case_id": c["case_id"], "status": "failed", "metrics": {},
                               "failure": f"{type(exc).__name__}: {exc}"}
                    if not checked:
                        try:
                            cases_mod.check_metrics(rec)
                        except StudyError as exc:
                            failure = f"stopped: {exc}"
                            raise StudyError(f"{spec.path}: {exc}") from None
                        checked = rec.get("status") == "done"
                    store.write_case(c, rec, commit)
                    tell(trial, rec)
                    ran += 1
                    if bar is not None:
                        best = study.best_value if any(t.state == optuna.trial.TrialState.COMPLETE for t in study.get_trials(deepcopy=False)) else float("nan")
                        bar.update(1)
                        bar.set_postfix_str(f"best cost {best:.4g}")
                    if max_cases is not None and ran >= max_cases:
                        raise KeyboardInterrupt
    except KeyboardInterrupt:
        failure = f"interrupted after {ran} trial(s) this run"
        raise Interrupted(failure) from None
    finally:
        if bar is not None:
            bar.close()
        if runner is not None:
            runner.close(abandon=failure is not None)
        p = planned()
        store.write_table(store.table(spec, p))
        n_target = d.n
        summary = build_summary(spec, p, store, time.perf_counter() - t0, command, digests, failure=failure,
                                extra={"ran_this_time": ran, "optuna_storage": "optuna.db", "n_trials": n_target},
                                n_points=n_target)
        summary["completed"] = failure is None and n_finished() >= n_target
        store.write_summary(summary)
    if summary["completed"] and spec.scenario and rerun:
        rerun_best_and_paper(spec, store, command)
    return summary


def analyze_tuning(df, summary, rows, figs, out, notes, store):
    """Best feasible trial against the paper's values; the history of the cost."""
    d = summary["design_spec"]
    spec_obj = [(m, w) for m, w in d.get("objective", [])]
    spec_con = [tuple(c) for c in d.get("constraints", [])]
    ok = df[df.status == "done"].copy()
    if ok.empty:
        notes.append("No trial finished.")
        return
    res = [score(spec_obj, spec_con, r.to_dict()) for _, r in ok.iterrows()]
    ok["cost"] = [c for c, _ in res]
    ok["feasible"] = [f for _, f in res]
    feas = ok[ok.feasible]
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    ax.plot(ok["index"], ok.cost.replace(np.inf, np.nan), "o", mfc="none", color="0.5", label="infeasible or any")
    ax.plot(feas["index"], feas.cost, "o", color="C0", label="feasible")
    if not feas.empty:
        ax.plot(feas.sort_values("index")["index"], feas.sort_values("index").cost.cummin(), "-", color="C3", label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel("cost [dimensionless]")
    ax.set_title("Gain search (optuna TPE): cost per trial")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out, "tuning_history", figs, "Cost of every trial of the gain search; filled: trials meeting the "
                                            "constraints; red: the best feasible cost so far.")
    if feas.empty:
        notes.append(f"No feasible trial among {len(ok)} finished ones.")
        return
    best = feas.sort_values("cost").iloc[0]
    rows.append(("cost", "(all)", "best", float(best.cost)))
    at_paper = ok[np.logical_and.reduce([np.isclose(ok[f["name"]].astype(float), float(f["paper"]))
                                         for f in summary["factors"] if f.get("paper") is not None])] \
        if all(f.get("paper") is not None for f in summary["factors"]) else ok.iloc[0:0]
    if not at_paper.empty:
        ref = at_paper.iloc[0]
        rows.append(("cost", "(all)", "paper", float(ref.cost)))
        for m in summary["metrics"]:
            rows.append((m, "(paper gains)", "value", float(ref[m])))
        notes.append(f"The paper's gains (trial {int(ref['index'])}) cost {ref.cost:.4g}"
                     + (" and meet the constraints" if ref.feasible else " and break a constraint")
                     + f"; the best feasible trial costs {best.cost:.4g} ("
                     + ", ".join(f"{m} {ref[m]:.3g} -> {best[m]:.3g}" for m in summary["metrics"]) + ").")
    _best_vs_paper_figure(store, figs, out, notes)
    for f in summary["factors"]:
        rows.append(("gain", f["name"], "best", float(best[f["name"]])))
        if f.get("paper") is not None:
            rows.append(("gain", f["name"], "paper", float(f["paper"])))
    for m in summary["metrics"]:
        rows.append((m, "(best trial)", "value", float(best[m])))
    notes.append(f"Best feasible trial {int(best['index'])} of {len(ok)} (cost {best.cost:.4g}): "
                 + ", ".join(f"{f['name']} = {best[f['name']]:.3g} (paper {f.get('paper')})" for f in summary["factors"]) + ".")


# ------------------------------------------------------------------ the paper scenario, best gains beside the paper's
RERUN_DIR = "best_vs_paper"


def _best_and_paper_cases(spec, store):
    """(best feasible case, paper-gains case) of a finished search, from the stored records (None if absent)."""
    recs = [r for r in store.records(reload=True).values() if r.get("status") == "done"]
    d = spec.design
    scored = []
    for r in recs:
        scored.append((*score(d.objective, d.constraints, r.get("metrics") or {}), r))
    feas = sorted((x for x in scored if x[1]), key=lambda x: x[0])
    paper = paper_point(spec)
    ref = [r for _c, _f, r in scored if paper and all(
        math.isclose(float(r["factors"][k]), float(v)) for k, v in paper.items())]
    return (feas[0][2] if feas else None), (ref[0] if ref else None)


def rerun_best_and_paper(spec, store, command=None) -> dict | None:
    """Rerun the study's scenario with the best feasible gains and with the paper's, keeping their time series.

    The search stores only metrics per trial; this reruns the two cases (their stored inputs: same
    scenario, seed, overrides) and writes ``best_vs_paper/{best,paper}_timeseries.csv`` and
    ``best_vs_paper/summary.json`` (gains, metrics, which trials) in one atomic folder, for the
    analysis to draw side by side. Returns that summary, or None when there is no feasible trial or no
    paper-gains trial.
    """
    from study.analysis import metrics as metrics_mod
    from study.outputs import AtomicOutputs
    from study.sweeps.cases import scalar
    from study.parameters import load_parameters
    from study.world.scenario import load_scenario
    from study.world.runner import run_scenario
    best, ref = _best_and_paper_cases(spec, store)
    if best is None or ref is None:
        return None
    out_summary = {"study": spec.name, "command": command, "runs": {}}
    with AtomicOutputs(store.dir / RERUN_DIR) as out:
        for label, rec in (("paper", ref), ("best", best)):
            inp = rec["inputs"]
            p = load_parameters("params", {(f, s): v for f, s, v in inp["parameter_overrides"]})
            sc = load_scenario(inp["scenario"], dict((k, v) for k, v in inp["scenario_overrides"]))
            print(f"  rerun of the {label} gains (trial {rec['index']}): scenario '{sc.name}'", file=sys.stderr)
            res = run_scenario(sc, parameters=p, duration=inp["duration"], progress=True)
            if res.failure:
                raise RuntimeError(f"rerun of the {label} gains failed: {res.failure}")
            res.timeseries.to_csv(out.path / f"{label}_timeseries.csv", index=False)
            m = metrics_mod.compute(res.timeseries, sc, res.parameters, res.network_log)
            out_summary["runs"][label] = {"trial": rec["index"], "case_id": rec["case_id"], "gains": rec["factors"],
                                          "metrics": {k: scalar(m, k) for k in spec.metrics},
                                          "scenario": sc.name, "obstacles": [[*o.centre, o.radius] for o in sc.obstacles]}
        out.commit(out_summary)
    return out_summary


def _best_vs_paper_figure(store, figs, out, notes) -> None:
    """Top view of the vehicles' and the object's paths with the paper's gains and with the best ones."""
    import json
    folder = store.dir / RERUN_DIR
    if not (folder / "summary.json").is_file():
        notes.append(f"No rerun of the best and the paper's gains stored ({RERUN_DIR}/): it is made when the "
                     "search completes (python -m study sweep tuning).")
        return
    info = json.loads((folder / "summary.json").read_text())
    runs = info.get("runs") or info.get("info", {}).get("runs") or {}
    fig = Figure(figsize=(7.0, 3.6))
    ax = fig.add_subplot()
    styles = {"paper": ("0.45", "--"), "best": ("C3", "-")}
    for label in ("paper", "best"):
        path = folder / f"{label}_timeseries.csv"
        if label not in runs or not path.is_file():
            continue
        df = pd.read_csv(path)
        colour, ls = styles[label]
        n = sum(1 for c in df.columns if c.endswith("_x") and c[1:-2].isdigit() and c.startswith("v"))
        for i in range(1, n + 1):
            ax.plot(df[f"v{i}_x"], df[f"v{i}_y"], ls, color=colour, lw=0.8,
                    label=f"{label} gains (trial {runs[label]['trial']}): vehicles" if i == 1 else None)
        ax.plot(df["obj_x"], df["obj_y"], ls, color=colour, lw=2.0, label=f"{label} gains: object")
    obstacles = next(iter(runs.values())).get("obstacles", [])
    import matplotlib.patches as mpatches
    for x, y, _z, r in obstacles:
        ax.add_patch(mpatches.Circle((x, y), r, color="0.8", zorder=0))
    ax.set_aspect("equal")
    ax.set_xlabel("x (north) [m]")
    ax.set_ylabel("y (east) [m]")
    ax.set_title("Paper scenario: best gains found beside Tables 1-3")
    # below the axes: inside them the legend covers an obstacle or the paths (a 520 s path fills the box)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=2, frameon=False)
    fig.tight_layout(rect=(0.0, 0.12, 1.0, 1.0))
    save_figure(fig, out, "tuning_best_vs_paper", figs,
          "Top view of the paper scenario run with the paper's gains (grey, dashed) and with the best feasible "
          "gains of the search (red); thin lines: the vehicles, thick: the object; grey discs: the obstacles.")
