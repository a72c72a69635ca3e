"""Analysis of a study from its stored results only (``summary.json`` and ``results.parquet``).

Nothing here simulates or reads a study file: the design, factors and metrics are those recorded in
``summary.json``, the values those of the table. Writes ``reports/studies/NAME/analysis/``:

* ``indices.csv`` (long form: metric, factor, statistic, value): Morris ``mu_star``, ``sigma``,
  ``mu_star_conf``, ``mu`` (SALib, on the unit-cube coordinates, so an elementary effect is the change
  of the metric over the factor's whole range); Sobol ``S1``, ``S1_conf``, ``ST``, ``ST_conf``
  (SALib); one-at-a-time ``effect`` (metric at the highest level minus at the lowest), ``low``,
  ``high`` and ``range``; for sampled designs the Spearman rank correlation ``spearman``; over seeds
  ``mean``, ``std``, ``p05``, ``p95`` and ``n`` per design point (factor = the point's label);
* figures (PNG and PDF, listed with captions in ``figures.json``): tornado charts (one-at-a-time),
  mu*-sigma plots (Morris), index bars with confidence intervals (Sobol), heat maps (grids), violin
  plots (seeds), scatter plots (sampled designs);
* ``findings.md``: the numbers as Markdown tables and generated sentences.

The folder is built in a temporary sibling and renamed into place when complete.

Cases that failed are left out (and counted in ``findings.md``); for Morris and Sobol a trajectory or
Saltelli block holding a failed case is dropped as a whole, since the estimators need complete blocks.
"""
from __future__ import annotations

import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from study.outputs import follow_umask, write_json_atomic
from study.sweeps.common import save_figure, stem
from study.sweeps.store import Store


class AnalysisError(ValueError):
    """The stored results cannot be analysed (missing files, nothing done)."""


def _mean_by_index(df: pd.DataFrame, metric: str) -> pd.Series:
    ok = df[df.status == "done"]
    return ok.groupby("index")[metric].mean()


def _blocks(df, metric, size, n_points):
    """Y over complete blocks of ``size`` consecutive design indices, and the kept index list."""
    y = _mean_by_index(df, metric).reindex(range(n_points))
    keep = []
    for b in range(n_points // size):
        idx = list(range(b * size, (b + 1) * size))
        if np.all(np.isfinite(y.loc[idx].to_numpy())):
            keep += idx
    return y.loc[keep].to_numpy(dtype=float), keep


def _problem(factors):
    fs = [f for f in factors if f["values"] is None]
    return {"num_vars": len(fs), "names": [f["name"] for f in fs], "bounds": [[0.0, 1.0]] * len(fs)}


def _unit_matrix(df, problem, keep):
    cols = [f"u_{n}" for n in problem["names"]]
    first = df.sort_values(["index", "seed"]).groupby("index")[cols].first()
    return first.loc[keep].to_numpy(dtype=float)


# ----------------------------------------------------------------------------------- analyses
def morris(df, summary, rows, figs, out, notes, store=None):
    from SALib.analyze import morris as sa_morris
    factors = summary["factors"]
    problem = _problem(factors)
    D = problem["num_vars"]
    n_points = int(df["index"].max()) + 1
    levels = summary["design_spec"]["levels"]
    for metric in summary["metrics"]:
        y, keep = _blocks(df, metric, D + 1, n_points)
        r = len(keep) // (D + 1)
        if r < 2:
            notes.append(f"Morris for {metric}: fewer than 2 complete trajectories; not computed.")
            continue
        X = _unit_matrix(df, problem, keep)
        res = sa_morris.analyze(problem, X, y, num_levels=levels, seed=1)
        for k, name in enumerate(problem["names"]):
            for stat in ("mu_star", "sigma", "mu_star_conf", "mu"):
                rows.append((metric, name, stat, float(res[stat][k])))
        rows.append((metric, "(all)", "trajectories", float(r)))
        fig = Figure(figsize=(6.4, 4.8))
        ax = fig.add_subplot()
        ms, sg, cf = np.asarray(res["mu_star"]), np.asarray(res["sigma"]), np.asarray(res["mu_star_conf"])
        ax.errorbar(ms, sg, xerr=cf, fmt="o", color="C0", ecolor="0.6", capsize=2)
        lim = max(float(np.nanmax(ms + cf)) if ms.size else 1.0, float(np.nanmax(sg)) if sg.size else 1.0) * 1.1 or 1.0
        # name the points away from the origin; the ones crowded there (within 3 % of the axes) are listed
        # in one line instead of overprinting each other
        near = [k for k in range(len(ms)) if max(ms[k], sg[k]) < 0.03 * lim]
        for k, name in enumerate(problem["names"]):
            if k not in near:
                ax.annotate(name, (ms[k], sg[k]), textcoords="offset points", xytext=(4, 3), fontsize=8)
        if near:
            ax.text(0.98, 0.02, "near 0: " + ", ".join(problem["names"][k] for k in near), transform=ax.transAxes,
                    ha="right", va="bottom", fontsize=7, color="0.3")
        ax.plot([0, lim], [0, lim], ":", color="0.5", lw=0.8, label="sigma = mu*")
        ax.set_xlim(0, lim)
        ax.set_ylim(0, lim)
        ax.set_xlabel(f"mu* of {metric} [{_munit(metric)}] (change over the full factor range)")
        ax.set_ylabel(f"sigma [{_munit(metric)}] (interaction or non-linearity)")
        ax.set_title(f"Morris screening: {metric} ({r} trajectories)")
        ax.legend(loc="upper left", fontsize=8)
        save_figure(fig, out, f"morris_{stem(metric)}", figs,
              f"Morris mu* against sigma of {metric} over {r} trajectories; bars: 95 % bootstrap interval of mu*.")
    # ranking over every metric: mu* normalised by its largest value per metric, then averaged
    tab = pd.DataFrame([r for r in rows if r[2] == "mu_star"], columns=["metric", "factor", "statistic", "value"])
    if not tab.empty:
        tab["norm"] = tab.groupby("metric").value.transform(lambda v: v / v.max() if v.max() > 0 else 0.0)
        rank = tab.groupby("factor").norm.mean().sort_values(ascending=False)
        for name, v in rank.items():
            rows.append(("all", name, "mean_normalised_mu_star", float(v)))
        notes.append("Ranking by mu* normalised per metric and averaged over the metrics: "
                     + ", ".join(f"{n} ({v:.2f})" for n, v in rank.items()) + ".")


def sobol(df, summary, rows, figs, out, notes, store=None):
    from SALib.analyze import sobol as sa_sobol
    problem = _problem(summary["factors"])
    D = problem["num_vars"]
    n_points = int(df["index"].max()) + 1
    for metric in summary["metrics"]:
        y, keep = _blocks(df, metric, D + 2, n_points)
        N = len(keep) // (D + 2)
        if N < 2:
            notes.append(f"Sobol for {metric}: fewer than 2 complete Saltelli blocks; not computed.")
            continue
        if float(np.var(y)) == 0.0:
            notes.append(f"Sobol for {metric}: the metric does not vary over the design; indices undefined.")
            continue
        res = sa_sobol.analyze(problem, y, calc_second_order=False, seed=1)
        for k, name in enumerate(problem["names"]):
            for stat in ("S1", "S1_conf", "ST", "ST_conf"):
                rows.append((metric, name, stat, float(res[stat][k])))
        rows.append((metric, "(all)", "N", float(N)))
        fig = Figure(figsize=(6.4, 4.0))
        ax = fig.add_subplot()
        x = np.arange(D)
        ax.bar(x - 0.18, res["S1"], 0.36, yerr=res["S1_conf"], capsize=3, label="S1 (first order)")
        ax.bar(x + 0.18, res["ST"], 0.36, yerr=res["ST_conf"], capsize=3, label="ST (total)", hatch="//",
               edgecolor="k", lw=0.5)                   # hatched: the pair reads in greyscale
        ax.set_xticks(x, problem["names"], rotation=30, ha="right")
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_ylabel("Sobol index [dimensionless]")
        ax.set_title(f"Sobol indices of {metric} (N = {N}, Saltelli)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        save_figure(fig, out, f"sobol_{stem(metric)}", figs,
              f"First-order and total Sobol indices of {metric} with 95 % confidence intervals (N = {N}).")


def _label(row, factors, varying):
    parts = []
    for f in factors:
        if f["name"] in varying:
            v = row[f["name"]]
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue                                  # at its base value
            parts.append(f"{f['name']}={_fmt(v)}")
    return ", ".join(parts) if parts else "base"


def _axis(f) -> str:
    return f"{f['name']} [{f['unit']}]" if f.get("unit") else f["name"]


def _munit(metric: str) -> str:
    """A metric's unit as printed on an axis or a colour bar: 'dimensionless' for ratios and test functions."""
    from study.analysis.metrics import metric_unit
    u = metric_unit(metric)
    return "dimensionless" if u in ("", "1") else u.replace("^2", "²")


def _maxis(metric: str) -> str:
    """Axis label of a metric with its unit."""
    return f"{metric} [{_munit(metric)}]"


def _is_number_col(col) -> bool:
    """A numeric factor column (booleans are levels, not numbers)."""
    return pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)


def _sort_levels(values) -> list:
    """Factor levels in the order of their values (numbers by value, False before True, text as text)."""
    vals = list(values)
    try:
        return sorted(vals, key=float)
    except (TypeError, ValueError):
        return sorted(vals, key=str)


def _fmt(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "base"
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _at_paper(df, f):
    """The rows of ``df`` with factor ``f`` at its numeric paper value, or None when ``f`` has no numeric
    paper value among its tested levels (a switch, or a range that missed it)."""
    pv = f.get("paper")
    col = df[f["name"]]
    if not isinstance(pv, (int, float)) or isinstance(pv, bool) or not _is_number_col(col):
        return None
    hit = np.isclose(col.astype(float), float(pv))
    return df[hit] if hit.any() else None


def limit(df, summary, rows, figs, out, notes):
    """Where ``limit.metric`` falls below ``limit.below`` along factor ``limit.along``.

    The answer is given for every combination of levels of the other factors that vary (one line of the
    figure and one sentence each): the lowest tested level of ``along`` whose mean over seeds is below the
    bound. When the metric is below the bound already at the lowest tested level, the limit lies at or
    below the tested range; when it is below at no tested level, the limit lies above it; both are said.
    """
    spec = summary["limit"]
    metric, bound, along = spec["metric"], float(spec["below"]), spec["along"]
    ok = df[df.status == "done"].copy()
    groups = [f["name"] for f in summary["factors"] if f["name"] != along and ok[f["name"]].nunique() > 1]
    unit = next((f.get("unit") for f in summary["factors"] if f["name"] == along), "") or ""
    u = f" {unit}" if unit else ""
    keys = [()] if not groups else sorted({tuple(r) for r in ok[groups].itertuples(index=False)},
                                          key=lambda k: tuple(_sort_key(x) for x in k))
    fig = Figure(figsize=(6.4, 4.2 + 0.18 * len(keys)))
    ax = fig.add_subplot()
    parts = []
    for n, key in enumerate(keys):
        sub = ok
        for g, v in zip(groups, key):
            sub = sub[sub[g] == v]
        label = ", ".join(f"{g} = {_fmt(v)}" for g, v in zip(groups, key)) or "all cases"
        g = sub.groupby(along)[metric].mean().sort_index()
        if g.empty:
            continue
        below = [lvl for lvl, v in g.items() if v < bound]
        first = float(below[0]) if below else float("nan")
        rows.append((metric, f"{along} limit ({label})", "first_below", first))
        lo, hi = float(g.index.min()), float(g.index.max())
        if not below:
            parts.append(f"{label}: above the tested range (not below {bound:g} at any {along} up to {_fmt(hi)}{u})")
        elif first == lo:
            parts.append(f"{label}: at or below the tested range (already below at the lowest {along}, {_fmt(lo)}{u})")
        else:
            parts.append(f"{label}: from {along} = {_fmt(first)}{u}")
        st = {"ls": ("-", "--", "-.", ":")[n % 4], "marker": "osD^vx"[n % 6]}
        ax.plot(g.index.astype(float), g.to_numpy(), label=label, ms=4, lw=1.2, **st)
    ax.axhline(bound, color="k", ls=(0, (6, 3)), lw=1, label=f"bound {bound:g} {_munit(metric)}")
    ax.set_xlabel(f"{along} [{unit}]" if unit else along)
    ax.set_ylabel(_maxis(metric))
    ax.set_title(f"{metric} along {along}, every level of {', '.join(groups) or 'the design'}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.tight_layout()
    save_figure(fig, out, f"limit_{stem(metric)}", figs,
          f"{metric} (mean over seeds) against {along}, one line per combination of the other factors' levels; "
          f"dashed: the bound {bound:g}.")
    notes.append(f"{metric} falls below {bound:g} {_munit(metric)} along {along}: " + "; ".join(parts) + ".")


def _sort_key(v):
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


def oat(df, summary, rows, figs, out, notes, store=None):
    factors = summary["factors"]
    names = [f["name"] for f in factors]
    ok = df[df.status == "done"]
    base = ok[ok[names].isna().all(axis=1)]
    for metric in summary["metrics"]:
        base_v = float(base[metric].mean()) if len(base) else float("nan")
        rows.append((metric, "base", "value", base_v))
        bars = []
        for f in factors:
            sub = ok[ok[f["name"]].notna()]
            if sub.empty:
                continue
            g = sub.groupby(f["name"], sort=False)[metric].mean()
            if f.get("paper") is not None and math.isfinite(base_v) and f["paper"] not in list(g.index):
                g = pd.concat([g, pd.Series({f["paper"]: base_v})])   # the base case is the paper's level
            try:
                order = sorted(g.index, key=float)
            except (TypeError, ValueError):
                order = list(g.index)
            g = g.loc[order]
            lo, hi = float(g.iloc[0]), float(g.iloc[-1])
            rows += [(metric, f["name"], "low", lo), (metric, f["name"], "high", hi),
                     (metric, f["name"], "effect", hi - lo), (metric, f["name"], "range", float(g.max() - g.min()))]
            for lvl, v in g.items():
                rows.append((metric, f"{f['name']}={_fmt(lvl)}", "value", float(v)))
            lo_b, hi_b = float(g.min()), float(g.max())
            if math.isfinite(base_v):                     # the bar spans the base case too
                lo_b, hi_b = min(lo_b, base_v), max(hi_b, base_v)
            levels = f"{_fmt(order[0])} .. {_fmt(order[-1])}" if len(order) > 1 else f"base .. {_fmt(order[0])}"
            unit = f.get("unit", "") or ""
            bars.append((f["name"], lo_b, hi_b, levels, "" if unit == "1" else unit))   # "1": dimensionless
        if not bars:
            continue
        bars.sort(key=lambda b: b[2] - b[1])
        fig = Figure(figsize=(6.4, 0.6 * len(bars) + 1.6))
        ax = fig.add_subplot()
        for k, (name, lo, hi, levels, unit) in enumerate(bars):
            ax.barh(k, hi - lo, left=lo, color="C0", alpha=0.8)
            ax.text(hi, k, f"  {levels} {unit}".rstrip(), va="center", fontsize=7)
        xmin, xmax = min(b[1] for b in bars), max(b[2] for b in bars)
        pad = 0.35 * (xmax - xmin) if xmax > xmin else max(abs(xmax), 1e-12) * 0.1
        ax.set_xlim(xmin - 0.05 * pad, xmax + pad)
        ax.set_yticks(range(len(bars)), [b[0] for b in bars])
        if math.isfinite(base_v):
            ax.axvline(base_v, color="C3", lw=1, label=f"base case ({base_v:.3g})")
            ax.legend(fontsize=8, loc="lower right")
        ax.set_xlabel(_maxis(metric))
        ax.set_title(f"One at a time: range of {metric}")
        fig.tight_layout()
        save_figure(fig, out, f"tornado_{stem(metric)}", figs,
              f"Range of {metric} when each factor alone moves over its levels (others at their base values); "
              "red: the base case.")


def grid(df, summary, rows, figs, out, notes, store=None):
    """A full grid: heat maps of the first two numeric factors, one panel per combination of the levels of
    every remaining factor (so that every tested level appears), a table row per cell; with one varying
    factor, every metric against it."""
    import itertools
    factors = summary["factors"]
    ok = df[df.status == "done"]
    multi = [f for f in factors if ok[f["name"]].nunique() > 1]
    numeric = [f for f in multi if _is_number_col(ok[f["name"]])]
    other = [f for f in multi if f not in numeric]
    for metric in summary["metrics"]:
        if len(numeric) >= 2:
            fx, fy = numeric[0], numeric[1]
            rest = numeric[2:] + other
            levels = [_sort_levels(ok[f["name"]].dropna().unique()) for f in rest]
            panels = list(itertools.product(*levels)) if rest else [()]
            ncol = min(len(panels), 2 if len(panels) == 4 else 3)
            nrow = math.ceil(len(panels) / ncol)
            fig = Figure(figsize=(6.4, 2.5 * nrow + 0.9), layout="constrained")
            vmin, vmax = float(ok[metric].min()), float(ok[metric].max())
            im = None
            for k, key in enumerate(panels):
                sub = ok
                for f, v in zip(rest, key):
                    sub = sub[sub[f["name"]] == v]
                ax = fig.add_subplot(nrow, ncol, k + 1)
                piv = sub.groupby([fy["name"], fx["name"]])[metric].mean().unstack()
                piv = piv.reindex(index=_sort_levels(ok[fy["name"]].unique()),
                                  columns=_sort_levels(ok[fx["name"]].unique()))
                im = ax.imshow(piv.to_numpy(), origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
                ax.set_xticks(range(piv.shape[1]), [_fmt(v) for v in piv.columns], fontsize=7)
                ax.set_yticks(range(piv.shape[0]), [_fmt(v) for v in piv.index], fontsize=7)
                for i in range(piv.shape[0]):
                    for j in range(piv.shape[1]):
                        v = piv.iat[i, j]
                        if np.isfinite(v):
                            bright = vmax > vmin and (v - vmin) / (vmax - vmin) > 0.6   # viridis is light there
                            ax.text(j, i, f"{v:.2g}", ha="center", va="center", fontsize=7,
                                    color="k" if bright else "w", zorder=3)
                ax.set_xlabel(_axis(fx), fontsize=7.5)
                ax.set_ylabel(_axis(fy), fontsize=7.5)
                label = ", ".join(f"{f['name']} = {_fmt(v)}" for f, v in zip(rest, key))
                ax.set_title(label or metric, fontsize=7.5)
                for (a_, b_), v in sub.groupby([fy["name"], fx["name"]])[metric].mean().sort_index().items():
                    rows.append((metric, f"{fy['name']}={_fmt(a_)}, {fx['name']}={_fmt(b_)}"
                                 + (f", {label.replace(' = ', '=')}" if label else ""), "mean", float(v)))
            if im is not None:
                fig.colorbar(im, ax=fig.axes, label=_maxis(metric), shrink=0.9)
            fig.suptitle(f"{metric} over {fx['name']} and {fy['name']}"
                         + (f", one panel per {' x '.join(f['name'] for f in rest)}" if rest else ""), fontsize=9)
            save_figure(fig, out, f"heatmap_{stem(metric)}", figs,
                  f"{metric} (mean over seeds) over the grid of {fx['name']} and {fy['name']}"
                  + (f", one panel per level of {' and '.join(f['name'] for f in rest)}" if rest else "")
                  + "; every tested level appears.")
        elif multi:
            f = multi[0]
            g = ok.groupby(f["name"])[metric].mean()
            for lvl, v in g.items():
                rows.append((metric, f"{f['name']}={_fmt(lvl)}", "mean", float(v)))
            lo, hi = float(g.iloc[0]), float(g.iloc[-1])
            rows.append((metric, f["name"], "effect", hi - lo))
    if len(multi) == 1 or (len(numeric) < 2 and multi):
        f = multi[0]
        ms = summary["metrics"]
        ncol = min(3, len(ms))
        nrow = math.ceil(len(ms) / ncol)
        fig = Figure(figsize=(6.4, 2.1 * nrow + 0.3))          # the report's width: printed unscaled
        for k, metric in enumerate(ms):
            ax = fig.add_subplot(nrow, ncol, k + 1)
            g = ok.groupby(f["name"])[metric]
            x = list(g.mean().index)
            xs = range(len(x)) if not _is_number_col(ok[f["name"]]) else x
            ax.plot(xs, g.mean().to_numpy(), "o-")
            ax.set_ylabel(f"[{_munit(metric)}]", fontsize=7)
            if len(summary.get("seeds") or []) > 1:
                ax.fill_between(xs, g.min().to_numpy(), g.max().to_numpy(), alpha=0.2, label="seed range")
            if not _is_number_col(ok[f["name"]]):
                ax.set_xticks(list(xs), [_fmt(v) for v in x])
            pv = f.get("paper")
            if isinstance(pv, (int, float)) and not isinstance(pv, bool):
                ax.axvline(pv, color="r", ls="--", lw=1, label="paper")
            ax.set_xlabel(_axis(f), fontsize=7)
            ax.set_title(metric.replace("estimation_error.", "est. error ").replace("_", " "), fontsize=7)
            ax.tick_params(labelsize=7)
            ax.ticklabel_format(axis="y", useOffset=False, style="sci", scilimits=(-3, 4))
        fig.tight_layout()
        save_figure(fig, out, f"lines_{f['name']}", figs,
              f"Every metric against {f['name']} (mean over seeds); dashed red: the paper's value.")


def sampled(df, summary, rows, figs, out, notes, store=None):
    from scipy.stats import spearmanr
    factors = [f for f in summary["factors"] if f["values"] is None]
    ok = df[df.status == "done"]
    for metric in summary["metrics"]:
        fig = Figure(figsize=(3.0 * len(factors), 3.0))
        for k, f in enumerate(factors):
            ax = fig.add_subplot(1, len(factors), k + 1)
            x, y = ok[f["name"]].astype(float), ok[metric].astype(float)
            ax.plot(x, y, ".", ms=4)
            rho = float(spearmanr(x, y).statistic) if len(ok) > 2 and y.nunique() > 1 else float("nan")
            rows.append((metric, f["name"], "spearman", rho))
            ax.set_xlabel(_axis(f), fontsize=8)
            ax.set_title(f"rho = {rho:.2f}", fontsize=8)
            if k == 0:
                ax.set_ylabel(_maxis(metric), fontsize=8)
        fig.tight_layout()
        save_figure(fig, out, f"scatter_{stem(metric)}", figs,
              f"{metric} against each factor over the sampled design, with Spearman's rank correlation.")


def seeds(df, summary, rows, figs, out, notes):
    factors = summary["factors"]
    ok = df[df.status == "done"].copy()
    varying = [f["name"] for f in factors if ok[f["name"]].nunique(dropna=False) > 1]
    ok["label"] = [_label(r, factors, varying) for _, r in ok.iterrows()]
    order = list(dict.fromkeys(ok.sort_values("index")["label"]))
    for metric in summary["metrics"]:
        data = []
        for lab in order:
            v = ok.loc[ok.label == lab, metric].astype(float)
            v = v[np.isfinite(v)]
            data.append(v.to_numpy())
            if len(v):
                rows += [(metric, lab, "mean", float(v.mean())), (metric, lab, "std", float(v.std(ddof=1)) if len(v) > 1 else float("nan")),
                         (metric, lab, "p05", float(np.percentile(v, 5))), (metric, lab, "p95", float(np.percentile(v, 95))),
                         (metric, lab, "n", float(len(v)))]
        if not any(len(d) > 1 for d in data):
            continue
        fig = Figure(figsize=(max(6.4, 0.55 * len(order) + 2), 4.4))
        ax = fig.add_subplot()
        pos = [k for k, d in enumerate(data) if len(d) > 1]
        ax.violinplot([data[k] for k in pos], positions=pos, showmedians=True, widths=0.8)
        for k, d in enumerate(data):
            ax.plot(np.full(len(d), k), d, ".", color="k", ms=3)
        ax.set_xticks(range(len(order)), order, rotation=45, ha="right", fontsize=7)
        ax.set_ylabel(_maxis(metric))
        ax.set_title(f"{metric} over seeds ({len(summary['seeds'])} per point)")
        fig.tight_layout()
        save_figure(fig, out, f"violin_{stem(metric)}", figs,
              f"Distribution of {metric} over the seeds at each design point (violins with medians; dots: the cases).")


def _natural(text: str):
    """Sort key of a row label: its numbers by value ('k_O=5' before 'k_O=10'), the rest as text."""
    import re
    return [(0, float(t), "") if re.fullmatch(r"[-+]?\d+(\.\d+)?([eE][-+]?\d+)?", t) else (1, 0.0, t)
            for t in re.split(r"([-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)", str(text)) if t]


def failure_kinds(failures) -> list[tuple[str, int, str]]:
    """(kind, count, one example) of the failure messages of a study's cases, most frequent first.

    The kind is the message with its numbers, quoted values and the source line removed: failures that
    differ only in a time, a value or a case (e.g. one divergence at 97 different instants) are one kind.
    """
    import re
    groups: dict[str, list[str]] = {}
    for msg in failures.fillna("no message recorded"):
        kind = re.sub(r"\s*\([\w.]+\.py:\d+\)\s*$", "", str(msg))            # the source line
        kind = re.sub(r"(?<![\w/])(/[\w.+-]+)+/?", "<path>", kind)               # absolute paths
        kind = re.sub(r"\b[0-9a-f]{8,64}\b", "<digest>", kind)                    # digests
        kind = re.sub(r"(?<!\w)'[^']*'(?!\w)|\"[^\"]*\"", "'...'", kind)           # quoted values
        kind = re.sub(r"(?<![\w.])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.])", "#", kind)   # numbers
        kind = re.sub(r"\s+", " ", kind).strip()[:140]
        groups.setdefault(kind, []).append(str(msg))
    return sorted(((k, len(v), v[0]) for k, v in groups.items()), key=lambda t: (-t[1], t[0]))


# -------------------------------------------------------------------------------------- output
def _md_table(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in r) + " |")
    return "\n".join(lines)


def _sentences(summary, ind: pd.DataFrame) -> list[str]:
    out = []
    kind = summary["design_spec"]["kind"]
    for metric in summary["metrics"]:
        m = ind[ind.metric == metric]
        if kind == "morris" and not m[m.statistic == "mu_star"].empty:
            ms = m[m.statistic == "mu_star"].sort_values("value", ascending=False)
            sg = m[m.statistic == "sigma"].set_index("factor").value
            top = ms.iloc[0]
            out.append(f"- {metric}: the most influential factor is {top.factor} (mu* = {top.value:.3g}, sigma = "
                       f"{sg.get(top.factor, float('nan')):.3g}); then " + ", ".join(ms.factor.iloc[1:4]) + ".")
        if kind == "saltelli" and not m[m.statistic == "ST"].empty:
            st = m[m.statistic == "ST"].sort_values("value", ascending=False)
            s1 = m[m.statistic == "S1"].set_index("factor").value
            top = st.iloc[0]
            conf = m[m.statistic == "ST_conf"].set_index("factor").value
            total = s1.sum()
            # S1 sums to at most 1 for the true indices; above that (or S1 above ST) is the estimator's
            # sampling error, which the confidence interval states
            if float(conf.max()) > 0.2:
                reading = (f"intervals up to +- {float(conf.max()):.2f} at N = {int(summary['design_spec']['n'])}: "
                           "too wide to tell interaction from sampling error; a larger N narrows them")
            elif total > 1.05:
                reading = "above 1, which only the estimator's sampling error can give"
            else:
                reading = "little interaction" if total > 0.9 else "noticeable interaction"
            out.append(f"- {metric}: {top.factor} has the largest total index (ST = {top.value:.3f} +- "
                       f"{conf.get(top.factor, float('nan')):.3f}, S1 = {s1.get(top.factor, float('nan')):.3f}); "
                       f"the first-order indices sum to {total:.2f} ({reading}).")
        if kind == "oat" and not m[m.statistic == "range"].empty:
            rg = m[m.statistic == "range"].sort_values("value", ascending=False)
            top = rg.iloc[0]
            eff = m[(m.statistic == "effect") & (m.factor == top.factor)].value
            out.append(f"- {metric}: one at a time, {top.factor} moves it most (range {top.value:.3g}, "
                       f"highest minus lowest level {float(eff.iloc[0]) if len(eff) else float('nan'):.3g}).")
        if kind == "grid" and not m[m.statistic == "effect"].empty:
            e = m[m.statistic == "effect"].iloc[0]
            out.append(f"- {metric}: from the lowest to the highest {e.factor} it changes by {e.value:.3g}.")
        means = m[m.statistic == "mean"]
        if len(summary.get("seeds") or []) > 1 and not means.empty:
            lo, hi = means.sort_values("value").iloc[0], means.sort_values("value").iloc[-1]
            out.append(f"- {metric}: mean over seeds from {lo.value:.3g} ({lo.factor}) to {hi.value:.3g} ({hi.factor}).")
    return out


def analyze(name: str, analyzers, folder: Path | None = None) -> dict:
    """Analyse study ``name`` from ``reports/studies/NAME/`` with the analysis its design kind registers in
    ``analyzers`` (``{kind: fn(df, summary, rows, figs, out, notes, store)}``, see
    :data:`study.sweeps.kinds.STUDY_KINDS`); returns {"indices": DataFrame, "figures": [...], "folder"}."""
    store = Store(name, folder)
    try:
        summary = store.read_summary()
        df = store.read_table()
    except FileNotFoundError as exc:
        raise AnalysisError(f"{store.dir}: no stored results ({exc.filename}); run 'python -m study sweep {name}' first") from None
    table_mtime = (store.dir / "results.parquet").stat().st_mtime_ns
    if store.newest_case_mtime() > table_mtime:
        newer = sum(1 for p in store.cases_dir.glob("*.json") if p.stat().st_mtime_ns > table_mtime)
        raise AnalysisError(f"{store.dir / 'results.parquet'} is older than {newer} case file(s) in {store.cases_dir} "
                            f"(a sweep stopped before rebuilding it); rerun 'python -m study sweep {name}' to "
                            "rebuild the table (stored cases are not run again)")
    if "design_spec" not in summary:
        raise AnalysisError(f"{store.dir / 'summary.json'}: no 'design_spec'; rerun the sweep with this version")
    if not (df.status == "done").any():
        raise AnalysisError(f"{store.dir}: no case is done yet ({len(df)} planned)")
    kind = summary["design_spec"]["kind"]
    final = store.dir / "analysis"
    tmp = follow_umask(tempfile.mkdtemp(prefix=".analysis.", dir=store.dir))   # mkdtemp makes it 0700
    try:
        rows, figs, notes = [], [], []
        if kind not in analyzers:
            raise AnalysisError(f"{store.dir / 'summary.json'}: design kind {kind!r} has no analysis; "
                                f"expected one of {sorted(analyzers)}")
        analyzers[kind](df, summary, rows, figs, tmp, notes, store)
        if summary.get("limit"):
            limit(df, summary, rows, figs, tmp, notes)
        if len(summary.get("seeds") or []) > 1:
            seeds(df, summary, rows, figs, tmp, notes)
        if (df.status == "failed").any():
            for kind, n, _ in failure_kinds(df[df.status == "failed"].failure):
                rows.append(("failures", kind, "count", float(n)))
        ind = pd.DataFrame(rows, columns=["metric", "factor", "statistic", "value"])
        ind.to_csv(tmp / "indices.csv", index=False)
        write_json_atomic(tmp / "figures.json", figs)
        from study.outputs import command_line
        write_json_atomic(tmp / "analysis.json", {"command": command_line(), "study": name})
        n_failed = int((df.status == "failed").sum())
        lines = [f"# Study `{name}`", "", f"Question: {summary['question']}", "",
                 f"Design: {summary['design']}. Scenario: {summary['scenario']}"
                 + (f", shortened to {summary['duration']:g} s" if summary.get("duration") else "") + ".",
                 f"Cases: {summary['n_cases']} planned, {summary['n_done']} done, {summary['n_failed']} failed"
                 + ("" if summary.get("completed") else " (the study is NOT complete)") + ".", ""]
        if n_failed:
            kinds = failure_kinds(df[df.status == "failed"].failure)
            lines += [f"Failed cases by kind of cause ({n_failed} in all):", ""]
            lines += [f"- {n} x {kind} (e.g. {example[:160]})" for kind, n, example in kinds] + [""]
        lines += ["## Findings", ""] + _sentences(summary, ind) + [f"- {n}" for n in notes] + [""]
        for metric in ind.metric.unique():
            sub = ind[ind.metric == metric]
            wide = sub.pivot_table(index="factor", columns="statistic", values="value", aggfunc="first")
            wide = wide.loc[sorted(wide.index, key=_natural)].reset_index()      # levels by value, not as text
            lines += [f"## {metric}", "", _md_table(wide), ""]
        lines += ["## Figures", ""] + [f"- `{f['stem']}.png`: {f['caption']}" for f in figs] + [""]
        (tmp / "findings.md").write_text("\n".join(lines))
        old = None
        if final.exists():
            old = store.dir / f".analysis.old.{os.getpid()}"
            os.replace(final, old)
        os.replace(tmp, final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {"indices": ind, "figures": figs, "folder": final}
