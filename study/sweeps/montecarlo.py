"""Analysis of a ``montecarlo`` study: how often each claim of sec. 4.1 holds, from the stored verdicts only.

Every case record carries its claims' verdicts (:func:`study.analysis.claims.verdicts`, columns
``pass_<claim>``, ``margin_<claim>`` and ``mission_passed`` of the results table), so nothing is recomputed.
Per design point (a fault and its onset, or the one point of a study without factors) and per group of
points (the fault kind over its onsets) it gives, for every claim and for the whole mission (every claim
passing), the pass rate with its 95 % Wilson interval (:func:`study.analysis.claims.wilson_interval`) and
the distribution of the claim's margin (its least row's distance to the limit, positive on the passing side,
in the claim's unit). Cases that failed to simulate (diverged) have no verdict: they are counted apart
(``failed`` in ``passrates.csv``) and left out of the rates.

Writes into the analysis folder ``passrates.csv`` (long form: point or kind, claim, n, passed, rate, low,
high, failed) and ``margins.csv`` (point, claim, n, min, p05, median, p95, max), and the figures: the
mission and per-claim pass rates per fault kind (bars with intervals), the margins against the nominal case
(boxes), and, when the study keeps time series, the worst case beside the nominal case of the same seed.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from matplotlib.ticker import MaxNLocator

from study.analysis.claims import CLAIMS, wilson_interval
from study.sweeps.common import save_figure

__all__ = ["analyze_montecarlo", "point_label", "kind_label"]

NOMINAL = "nominal"


def _faults_of(value):
    """The fault tables of a factor value (JSON text of an array of tables, or the array), else None."""
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except ValueError:
            return None
    if isinstance(value, list) and all(isinstance(x, dict) for x in value):
        return value
    return None


def _fault_text(f: dict) -> str:
    who = f" v{f['vehicle']}" if f.get("vehicle") is not None else ""
    if f.get("thruster") is not None:
        who += f" T{f['thruster']} {f.get('mode', 'zero')}"
    dur = f.get("duration", "permanent")
    dur = "permanent" if dur == "permanent" else f"{float(dur):g} s"
    return f"{f['kind']}{who} @{float(f['start']):g} s ({dur})"


def point_label(row, factors) -> str:
    """A design point in words: each factor's value (an array of faults as kind, target, onset)."""
    parts = []
    for f in factors:
        v = row[f["name"]]
        faults = _faults_of(v)
        if faults is not None:
            parts.append("; ".join(_fault_text(x) for x in faults) if faults else NOMINAL)
        elif v is None or (isinstance(v, float) and math.isnan(v)):
            parts.append(f"{f['name']} base")
        else:
            parts.append(f"{f['name']} = {v}")
    return ", ".join(parts) if parts else NOMINAL


def kind_label(row, factors) -> str:
    """The group of a point: its fault kinds (thruster losses with their mode), onsets merged."""
    parts = []
    for f in factors:
        faults = _faults_of(row[f["name"]])
        if faults is None:
            parts.append(point_label(row, [f]))
        elif not faults:
            parts.append(NOMINAL)
        else:
            parts.append("+".join(x["kind"] + (f" ({x.get('mode', 'zero')})" if x["kind"] == "thruster_loss" else "")
                                  for x in faults))
    return ", ".join(parts) if parts else NOMINAL


def _onset(row, factors) -> float:
    for f in factors:
        faults = _faults_of(row[f["name"]])
        if faults:
            return float(faults[0]["start"])
    return float("nan")


def _rates(sub: pd.DataFrame, col: str) -> dict:
    v = sub[col].to_numpy(float)
    ok = np.isfinite(v)
    n, k = int(ok.sum()), int((v[ok] > 0.5).sum())
    lo, hi = wilson_interval(k, n)
    return {"n": n, "passed": k, "rate": k / n if n else float("nan"), "low": lo, "high": hi}


def analyze_montecarlo(df, summary, rows, figs, out, notes, store=None):
    """The ``montecarlo`` kind's analysis (see the module docstring)."""
    factors = summary["factors"]
    df = df.copy()
    df["point"] = [point_label(r, factors) for _, r in df.iterrows()]
    df["kind"] = [kind_label(r, factors) for _, r in df.iterrows()]
    df["onset"] = [_onset(r, factors) for _, r in df.iterrows()]
    done = df[df.status == "done"]
    failed = df[df.status == "failed"]
    points = list(dict.fromkeys(df.sort_values("index")["point"]))
    kinds = list(dict.fromkeys(df.sort_values("index")["kind"]))
    claims = [("mission", "mission_passed", "every claim passes")] + [
        (c.group, f"pass_{c.group}", c.text) for c in CLAIMS]
    long = []
    for level, labels in (("point", points), ("kind", kinds)):
        for lab in labels:
            sub = done[done[level] == lab]
            n_failed = int((failed[level] == lab).sum())
            for group, col, _ in claims:
                if col not in sub:
                    continue
                r = _rates(sub, col)
                long.append({"level": level, "label": lab, "claim": group, **r, "failed": n_failed})
                if level == "point":
                    rows += [(group, lab, "pass_rate", r["rate"]), (group, lab, "wilson_low", r["low"]),
                             (group, lab, "wilson_high", r["high"]), (group, lab, "n", float(r["n"]))]
    rates = pd.DataFrame(long)
    rates.to_csv(out / "passrates.csv", index=False)
    marg = []
    for lab in points:
        sub = done[done.point == lab]
        for c in CLAIMS:
            v = sub.get(f"margin_{c.group}")
            v = np.array([] if v is None else v.to_numpy(float))
            v = v[np.isfinite(v)]
            if v.size:
                marg.append({"point": lab, "claim": c.group, "unit": c.unit, "n": int(v.size), "min": float(v.min()),
                             "p05": float(np.percentile(v, 5)), "median": float(np.median(v)),
                             "p95": float(np.percentile(v, 95)), "max": float(v.max())})
    pd.DataFrame(marg).to_csv(out / "margins.csv", index=False)

    mission = rates[(rates.claim == "mission")]
    for _, r in mission[mission.level == "point"].iterrows():
        notes.append(f"{r.label}: mission (every claim) passed in {r.passed} of {r.n} seeds, "
                     f"{100 * r.rate:.0f} % (95 % Wilson interval {100 * r.low:.0f}-{100 * r.high:.0f} %)"
                     + (f"; {r.failed} case(s) did not complete" if r.failed else "") + ".")
    breaking = rates[(rates.level == "kind") & (rates.claim != "mission") & (rates.rate < 1.0)]
    for _, r in breaking.iterrows():
        notes.append(f"{r.label} breaks '{r.claim}': passed in {r.passed} of {r.n} "
                     f"({100 * r.rate:.0f} %, {100 * r.low:.0f}-{100 * r.high:.0f} %).")

    _bars(rates, kinds, done, figs, out)
    _margin_boxes(done, kinds, figs, out)
    if store is not None:
        _worst_case(df, done, store, figs, out, notes)


def _bar_panel(ax, sub: pd.DataFrame, labels, title, colour="C0"):
    sub = sub.set_index("label").reindex(labels)
    x = np.arange(len(labels))
    rate = sub["rate"].to_numpy(float)
    lo, hi = sub["low"].to_numpy(float), sub["high"].to_numpy(float)
    ax.bar(x, rate, color=colour, alpha=0.8)
    ax.errorbar(x, rate, yerr=[rate - lo, hi - rate], fmt="none", ecolor="k", capsize=3, lw=1)
    for k, (r, n) in enumerate(zip(rate, sub["n"].to_numpy(float))):
        if np.isfinite(r):
            ax.text(k, 1.02, f"{int(round(r * n))}/{int(n)}", ha="center", va="bottom", fontsize=6)
    ax.set_ylim(0, 1.12)
    ax.set_title(title, fontsize=8)
    ax.set_xticks(x, labels, rotation=40, ha="right", fontsize=6)
    ax.tick_params(axis="y", labelsize=7)


def _bars(rates, kinds, done, figs, out):
    by_kind = rates[rates.level == "kind"]
    # the mission: one bar per fault kind, and beside it one per onset
    fig = Figure(figsize=(max(6.4, 0.7 * len(kinds) + 2.5), 4.2))
    ax = fig.add_subplot()
    _bar_panel(ax, by_kind[by_kind.claim == "mission"], kinds,
               "mission success (every claim of sec. 4.1 passes): pass rate per fault kind, 95 % Wilson interval")
    ax.set_ylabel("pass rate over seeds (and onsets)")
    fig.tight_layout()
    save_figure(fig, out, "passrate_mission", figs,
                "Share of the runs in which every claim of sec. 4.1 holds, per fault kind (onsets together); "
                "bars: 95 % Wilson intervals; numbers: passed/runs.")
    failing = [c for c in CLAIMS if (by_kind[by_kind.claim == c.group]["rate"] < 1.0).any()]
    holding = [c.group for c in CLAIMS if c not in failing]
    if failing:
        ncol = min(3, len(failing))
        nrow = math.ceil(len(failing) / ncol)
        fig = Figure(figsize=(max(4.2, 0.45 * len(kinds) + 1.5) * ncol, 3.2 * nrow))
        for k, c in enumerate(failing):
            ax = fig.add_subplot(nrow, ncol, k + 1)
            _bar_panel(ax, by_kind[by_kind.claim == c.group], kinds, c.group, colour=f"C{1 + k % 8}")
            if k % ncol == 0:                      # one label a row: the panels share the 0-1 scale
                ax.set_ylabel("pass rate over seeds (and onsets)", fontsize=7)
        fig.suptitle("pass rate per fault kind of each claim that fails somewhere (95 % Wilson intervals)", fontsize=9)
        fig.tight_layout()
        save_figure(fig, out, "passrate_claims", figs,
                    "Pass rate of each claim that fails in at least one fault kind, per fault kind (onsets "
                    "together), with 95 % Wilson intervals. Claims passing in every run: "
                    + (", ".join(holding) if holding else "none") + ".")
    # per claim and point: a table of rates as a heat map
    by_point = rates[(rates.level == "point")]
    pts = list(dict.fromkeys(by_point.label))
    mat = by_point.pivot_table(index="claim", columns="label", values="rate", aggfunc="first")
    mat = mat.reindex(index=["mission"] + [c.group for c in CLAIMS], columns=pts)
    fig = Figure(figsize=(max(6.4, 0.42 * len(pts) + 3.5), 6.0))
    ax = fig.add_subplot()
    im = ax.imshow(mat.to_numpy(float), vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    for i in range(mat.shape[0]):
        for j in range(mat.shape[1]):
            v = mat.iat[i, j]
            if np.isfinite(v):
                ax.text(j, i, f"{100 * v:.0f}", ha="center", va="center", fontsize=6)
    ax.set_yticks(range(mat.shape[0]), mat.index, fontsize=7)
    ax.set_xticks(range(mat.shape[1]), mat.columns, rotation=60, ha="right", fontsize=6)
    fig.colorbar(im, ax=ax, label="pass rate", shrink=0.8)
    ax.set_title("pass rate (%) of each claim at each design point", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out, "passrate_table", figs,
                "Pass rate in per cent of every claim (rows) at every design point (columns: fault, target "
                "and onset), over the seeds.")


def _margin_boxes(done, kinds, figs, out):
    cols = [c for c in CLAIMS if f"margin_{c.group}" in done and np.isfinite(done[f"margin_{c.group}"]).any()]
    if not cols:
        return
    ncol = 3
    nrow = math.ceil(len(cols) / ncol)
    fig = Figure(figsize=(max(4.0, 0.42 * len(kinds) + 1.6) * ncol, 2.9 * nrow))
    for k, c in enumerate(cols):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        data = []
        for lab in kinds:
            v = done.loc[done.kind == lab, f"margin_{c.group}"].to_numpy(float)
            data.append(v[np.isfinite(v)])
        pos = [i for i, d in enumerate(data) if d.size]
        bp = ax.boxplot([data[i] for i in pos], positions=pos, widths=0.6, patch_artist=True,
                        medianprops={"color": "k"}, flierprops={"markersize": 2})
        for i, patch in zip(pos, bp["boxes"]):
            patch.set_facecolor("0.8" if kinds[i] == NOMINAL else "C0")
            patch.set_alpha(0.7)
        ax.axhline(0.0, color="r", lw=0.8, ls="--")
        ax.set_xticks(range(len(kinds)), kinds, rotation=40, ha="right", fontsize=6)
        ax.set_title(f"{c.group} [{c.unit}]", fontsize=8)
        ax.tick_params(axis="y", labelsize=6)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4))
    fig.suptitle("margin of each claim to its limit (positive: passes; red dashed: the limit; grey: nominal)",
                 fontsize=9)
    fig.tight_layout()
    save_figure(fig, out, "margins", figs,
                "Distribution over seeds and onsets of each claim's margin (its least row's distance to the "
                "limit, in the claim's unit, positive on the passing side), per fault kind, the nominal case "
                "in grey; red dashed: the limit.")


def _worst_case(df, done, store, figs, out, notes):
    """The worst case (fewest claims passing, then the least final-sphere margin) beside the nominal case of
    its seed, from the time series the study keeps."""
    faulty = done[done.kind != NOMINAL]
    if faulty.empty:
        return
    score = faulty[[f"pass_{c.group}" for c in CLAIMS]].sum(axis=1)
    worst = faulty.assign(score=score).sort_values(["score", "margin_final_sphere"]).iloc[0]
    nominal = done[(done.kind == NOMINAL) & (done.seed == worst.seed)]
    path_w = store.cases_dir / worst.case_id / "timeseries.parquet"
    if not path_w.is_file():
        notes.append(f"worst case {worst.point} (seed {worst.seed}): no time series stored "
                     "(keep_timeseries = false); no time-series figure.")
        return
    series = [(f"worst: {worst.point}, seed {worst.seed}", pd.read_parquet(path_w), "C3")]
    if len(nominal):
        p = store.cases_dir / nominal.iloc[0].case_id / "timeseries.parquet"
        if p.is_file():
            series.insert(0, (f"nominal, seed {worst.seed}", pd.read_parquet(p), "k"))
    rec = store.records().get(worst.case_id, {})
    faults = dict((k, v) for k, v in (rec.get("inputs") or {}).get("scenario_overrides", [])).get("faults") or []
    fig = Figure(figsize=(17.0, 3.9))
    ax1, ax2, ax3, ax4 = (fig.add_subplot(1, 4, k) for k in (1, 2, 3, 4))
    summary = store.read_summary()
    obstacles = _obstacles(summary)
    for lab, ts, colour in series:
        n = sum(1 for c in ts.columns if c.endswith("_x") and c[1:-2].isdigit() and c.startswith("v"))
        t = ts["t"].to_numpy(float)
        P = np.array([ts[[f"v{i}_{c}" for c in "xyz"]].to_numpy(float) for i in range(1, n + 1)])
        centre = P.mean(axis=0)
        gd = ts[["gd_x", "gd_y", "gd_z"]].to_numpy(float)
        ax1.plot(ts["obj_x"], ts["obj_y"], color=colour, lw=1, label=lab)
        ax2.plot(t, np.linalg.norm(centre - gd, axis=1), color=colour, lw=1, label=lab)
        if obstacles:
            clear = np.min([np.linalg.norm(P[i] - c, axis=1) - r for i in range(n) for c, r in obstacles], axis=0)
            ax3.plot(t, clear, color=colour, lw=1, label=lab)
        used = [f"v{i}_gd_used" for i in range(1, n + 1)]
        if all(c in ts for c in used):               # what the vehicles' degradation left acting
            ax4.plot(t, ts[used].sum(axis=1), color=colour, lw=1, label=lab)
    for c, r in obstacles:
        ax1.add_patch(Circle((c[0], c[1]), r, color="0.6", alpha=0.5))
    for f in faults:
        dur = f.get("duration", "permanent")
        end = series[-1][1]["t"].iloc[-1] if dur == "permanent" else f["start"] + float(dur)
        for ax in (ax2, ax3, ax4):
            ax.axvspan(f["start"], end, color="C3", alpha=0.08)
    ax1.set_aspect("equal")
    ax1.set_xlabel("x [m] (north)")
    ax1.set_ylabel("y [m]")
    ax1.set_title("object path (grey: obstacles)", fontsize=9)
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("|swarm centre - G_d| [m]")
    ax2.set_title("distance of the swarm centre to G_d (shaded: fault)", fontsize=9)
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("least vehicle-obstacle distance [m]")
    ax3.set_title("vehicle origin to the nearest sphere surface", fontsize=9)
    ax4.set_xlabel("t [s]")
    ax4.set_ylabel("vehicles")
    ax4.yaxis.set_major_locator(MaxNLocator(integer=True))     # a count of vehicles: whole numbers only
    ax4.set_title("vehicles whose swarm potential acts", fontsize=9)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out, "worst_case", figs,
                f"The worst case of the study ({worst.point}, seed {worst.seed}: {int(worst.score)} of {len(CLAIMS)} "
                "claims pass) beside the nominal case of the same seed: the object's path, the swarm centre's "
                "distance to G_d, the least vehicle-obstacle distance and the number of vehicles whose swarm "
                "potential acts (fresh G_d and a trusted own position); shaded: the fault's window.")
    notes.append(f"worst case: {worst.point}, seed {worst.seed}, {int(worst.score)} of {len(CLAIMS)} claims pass.")


def _obstacles(summary) -> list:
    """The scenario's obstacles (centre, radius), read from the shipped scenario file of the study."""
    try:
        from study.world.scenario import load_scenario
        sc = load_scenario(summary["scenario"])
    except Exception:                                  # noqa: BLE001 - a figure without the obstacles
        return []
    return [(np.asarray(o.centre, float), float(o.radius)) for o in sc.obstacles]
