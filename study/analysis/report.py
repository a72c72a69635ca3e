"""``make report`` / ``python -m study report``: the technical report, assembled from stored results.

The report is built only from what is stored:

* the paper run, ``reports/paper/`` (``metrics.json`` with its provenance, ``timeseries.csv``,
  ``network_log.csv``, ``summary.json``), written by ``make reproduce``;
* the studies, ``reports/studies/NAME/`` and their quick tiers ``NAME_quick/`` (``summary.json``,
  ``results.csv``, ``analysis/``), written by ``make sweep``, ``make analyze`` and ``make all``;
* the step-size evidence, ``reports/stepcheck/summary.json``, and benchmarks, ``reports/bench/*.json``;
* the parameter tables, ``params/*.csv``, and the scenario file named in the run's provenance.

It never simulates. The outline puts the answer first: page 1 is the summary (a three-sentence verdict
computed from the stored metrics, the claims scoreboard with value, threshold and unit, margin and the
tightest rows flagged, the key figure, the departures from the paper that matter, one line of
provenance); then the claims of sec. 4.1 with the metrics outside them, the departures with their
measured effects, the scenario and the model on one page, the reproduced Figs. 15-28 and the diagnostic
figures (formation, clearances, estimation errors, the acoustic schedule, still frames of the swarm at
each obstacle from :mod:`study.analysis.replay`), the studies (every shipped study in one table, a
section per stored study with an answer naming every factor), limitations and performance; appendices
hold Tables 1-8 with Figs. 5-7, the assumed values, the full provenance with every stored input dated
and checked (:mod:`study.analysis.inputs`: a result older than the tables or code it describes is
flagged STALE) and an index of the result files.

Figures are drawn at the page's text width (:data:`study.analysis.figures.PRINT_WIDTH_IN`) and embedded
at their natural size, so the font sizes drawn are the printed sizes (at least 7 pt).

Libraries: fpdf2 writes the document (pure Python, maintained, tables that break across pages with
repeated headings, outline bookmarks, a table-of-contents placeholder filled with page numbers, SVG
embedded as vector paths); matplotlib draws the figures. The text font is DejaVu Sans from
matplotlib's own data folder (full Unicode, so Greek letters and units print as written).

A missing input raises :class:`ReportInputError` naming each missing file and the command that makes
it; the CLI exits with status 2 and no PDF is written. The PDF is written to a temporary file beside
the target and renamed into place only when complete, with the mode of an ordinary file (0644 under
umask 022). Two builds from the same stored inputs give the same text: the dates printed are those
stored with the inputs (or their file times), never the clock.
"""
from __future__ import annotations

import csv
import datetime as _dt
import functools
import io
import json
import math
import os
import re
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from study.analysis import claims as claims_mod
from study import paths
from study.outputs import follow_umask, settle_running

__all__ = ["ReportInputError", "build", "gather", "PAPER_TABLES", "FIGURE_SENTENCES", "NOT_MODELLED",
           "model_counts", "SOLVER"]

#: The paper's parameter tables: number -> (file under params/, the paper's table title).
PAPER_TABLES = {
    1: ("table1_vehicle_vehicle.csv", "Vehicle-Vehicle potential"),
    2: ("table2_vehicle_object.csv", "Vehicle-Object potential"),
    3: ("table3_vehicle_environment.csv", "Vehicle-Environment potential"),
    4: ("table4_distance_vectors.csv", "Distance vectors"),
    5: ("table5_vehicle.csv", "I-AUV characteristics"),
    6: ("table6_dh.csv", "Denavit-Hartenberg parameters"),
    7: ("table7_arm.csv", "Robotic arm characteristics"),
    8: ("table8_object.csv", "Object characteristics"),
}

#: The solver as configured by ``mbs_models.system.Model.simulation_settings`` (a test checks that
#: these names match the settings it produces); the step and spectral radius come from simulation.csv.
SOLVER = {
    "integrator": "implicit generalized-alpha (Exudyn SolveDynamic), fixed step",
    "linear_solver": "EigenSparse",
    "newton": "modified Newton",
    "coordinates": "redundant coordinates: rigid bodies with Euler parameters (7 per body), algebraic joint "
                   "constraints",
}

#: One sentence per reproduced figure of the paper: what it shows. ``{...}`` fields are filled from
#: metrics.json (see :func:`_figure_sentence`).
FIGURE_SENTENCES = {
    5: "The characteristic functions of the vehicle-vehicle potentials (swarm, polygon, collision) against "
       "distance, with the bounds of Table 1.",
    6: "The characteristic functions of the workspace and arm-collision potentials against the vehicle to "
       "end-effector distance, with WS_min and WS_max of Table 2.",
    7: "The characteristic function of the obstacle potential against the distance to the obstacle, zero "
       "beyond d_O of Table 3.",
    15: "The swarm, the object, the desired path and the obstacles with their influence areas at the start of "
        "the run, seen from above.",
    16: "A close-up of the initial formation: the hulls, the object and the swarm sphere of radius R.",
    17: "Position and attitude of vehicle 1 over the run.",
    18: "Position and attitude of vehicle 2 over the run.",
    19: "Position and attitude of vehicle 3 over the run.",
    20: "Position and attitude of vehicle 4 over the run.",
    21: "The total potential force on vehicle 1, by component and magnitude.",
    22: "The swarm force on vehicle 1; its mean magnitude is {swarm_mean} N, the largest contribution.",
    23: "The polygon force on vehicle 1; its coefficient of variation over the run is {polygon_cv}.",
    24: "The collision force on vehicle 1; its largest magnitude on any vehicle is {collisions_max} N.",
    25: "The force of the first obstacle on vehicle 1 (mean magnitude {obstacle1_mean} N).",
    26: "The force of the second obstacle on vehicle 1 (mean magnitude {obstacle2_mean} N).",
    27: "The trajectories of the vehicles and the object in 3-D with the obstacles.",
    28: "The final conditions seen from above; the final distances of the vehicles to G_d are {final} m.",
}

#: What the model does not contain, with what stands in its place and where that is decided.
NOT_MODELLED = (
    ("Lift forces", "The paper lists drag and lift (sec. 3.1); the package applies added mass, linear and "
     "quadratic drag and buoyancy to every body, no lift.", "mbs_models/hydrodynamics.py"),
    ("Gripper", "Rigid weld between end-effector and object, as the paper assumes (sec. 3.1); no gripper "
     "dynamics or slip.", "mbs_models/system.py (ObjectJointGeneric, 6 locked axes)"),
    ("Contact", "No contact between bodies, obstacles or the object: avoidance comes only from the potentials; "
     "clearances are measured afterwards from the time series.", "study/analysis/metrics.py"),
    ("Object-environment potential", "The optional V_obj-e of sec. 2.1.4 is implemented but switched off, as "
     "in the paper's simulations.", "study/vehicle/potentials.py (object_environment=None)"),
    ("Sea state and currents", "No waves; the water current is zero in the scenarios (constant currents are "
     "supported).", "params/environment.csv"),
    ("Acoustic channel", "Delays from distance, sound speed, processing time and bit rate; no multipath; the "
     "paper scenario loses no packet (paper sec. 5 names losses as future work).", "params/network.csv"),
)

_MISSING_PAPER_CMD = "make reproduce"
_STUDY_CMD = "make sweep STUDY=smoke` then `make analyze STUDY=smoke"
_STATISTIC_PREFERENCE = ("ST", "mu_star", "effect", "S1")


class ReportInputError(RuntimeError):
    """A stored input the report needs is missing or unreadable; ``missing`` lists (what, command)."""

    def __init__(self, missing):
        self.missing = list(missing)
        lines = [f"  {what}: make it with `{cmd}`" for what, cmd in self.missing]
        super().__init__("the report needs stored results that are missing or unreadable:\n" + "\n".join(lines))


# ----------------------------------------------------------------------------------------------
# reading what is stored
# ----------------------------------------------------------------------------------------------
def _rel(path: Path) -> str:
    """A path as printed: relative to the checkout, or 'reports/...' for an output folder elsewhere; never the
    build machine's absolute path."""
    p = Path(path).resolve()
    for root, prefix in ((paths.PROJ_ROOT, ""), (paths.REPORTS_DIR.resolve(), "reports/"),
                         (paths.PARAMS_DIR, "params/")):
        try:
            return prefix + str(p.relative_to(root))
        except ValueError:
            continue
    return p.name


def _read_json(path: Path, missing: list, command: str):
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        missing.append((f"{_rel(path)} (not found)", command))
    except (OSError, ValueError) as exc:
        missing.append((f"{_rel(path)} (unreadable: {exc})", command))
    return None


def read_csv_table(path: Path) -> list[dict]:
    """Rows of a params CSV as dicts of the strings as written (values exactly as printed)."""
    with open(path, newline="", encoding="utf-8") as f:
        return [dict(r) for r in csv.DictReader(f)]


@dataclass
class StudyData:
    name: str
    folder: Path
    summary: dict
    indices: list[dict] = field(default_factory=list)
    figures: list[dict] = field(default_factory=list)
    analysed: bool = False
    results: object = None          #: results.csv as a DataFrame (None when not stored)

    @property
    def base(self) -> str:
        """The shipped study this folder holds (its quick tier is ``NAME_quick``)."""
        from study.sweeps.spec import QUICK_SUFFIX
        return self.name[:-len(QUICK_SUFFIX)] if self.name.endswith(QUICK_SUFFIX) else self.name

    @property
    def tier(self) -> str:
        return "quick" if self.base != self.name else "full"


@dataclass
class ReportData:
    metrics: dict
    provenance: dict
    summary: dict | None
    timeseries: object
    scenario: object
    parameters: object
    studies: list
    study_defs: list
    stepcheck: dict | None
    bench: dict
    inputs: list = field(default_factory=list)
    network_log: object = None
    dated: list = field(default_factory=list)     #: study.analysis.inputs.StoredInput per stored input


def _first(d: dict, *keys, default=None):
    for k in keys:
        if d is not None and k in d and d[k] is not None:
            return d[k]
    return default


def _run_date(prov: dict, source: Path) -> str:
    """The date stored with the run (provenance), else the stored file's modification time (UTC)."""
    stored = _first(prov, "date_utc", "date", "created", "timestamp", "finished")
    if stored:
        return str(stored)
    t = _dt.datetime.fromtimestamp(source.stat().st_mtime, tz=_dt.timezone.utc)
    return t.strftime("%Y-%m-%d %H:%M UTC") + " (time metrics.json was written)"


def _read_studies(missing) -> list[StudyData]:
    out = []
    root = paths.STUDIES_DIR
    if not root.is_dir():
        return out
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        # temporary siblings of a folder being written are not results
        if folder.name.startswith(".") or ".partial" in folder.name or ".tmp" in folder.name:
            continue
        s_path = folder / "summary.json"
        if not s_path.is_file():
            continue
        summary = _read_json(s_path, missing, f"make sweep STUDY={folder.name}")
        if summary is None:
            continue
        summary = settle_running(summary)            # a study killed while running says so
        sd = StudyData(name=str(summary.get("study", folder.name)), folder=folder, summary=summary)
        if (folder / "results.csv").is_file():
            import pandas as pd
            try:
                sd.results = pd.read_csv(folder / "results.csv")
            except (OSError, ValueError) as exc:
                missing.append((f"{_rel(folder / 'results.csv')} (unreadable: {exc})", f"make sweep STUDY={folder.name}"))
        an = folder / "analysis"
        ind = an / "indices.csv"
        if ind.is_file():
            try:
                sd.indices = read_csv_table(ind)
            except (OSError, csv.Error) as exc:
                missing.append((f"{_rel(ind)} (unreadable: {exc})", f"make analyze STUDY={folder.name}"))
            sd.analysed = True
        fj = an / "figures.json"
        if fj.is_file():
            figs = _read_json(fj, missing, f"make analyze STUDY={folder.name}") or []
            for f in figs:
                stem = str(f.get("stem", ""))
                svg, png = an / f"{stem}.svg", an / f"{stem}.png"
                f = dict(f, path=svg if svg.is_file() else (png if png.is_file() else None))
                sd.figures.append(f)
        out.append(sd)
    return out


def gather() -> ReportData:
    """Read every stored input; raise :class:`ReportInputError` listing all that are missing."""
    import pandas as pd
    from study.parameters import ParameterError, load_parameters
    from study.world.scenario import ScenarioError, load_scenario

    missing: list[tuple[str, str]] = []
    paper = paths.PAPER_DIR
    metrics = _read_json(paper / "metrics.json", missing, _MISSING_PAPER_CMD)
    ts_path = paper / "timeseries.csv"
    timeseries = None
    if not ts_path.is_file():
        missing.append((f"{_rel(ts_path)} (not found)", _MISSING_PAPER_CMD))
    summary = None
    if (paper / "summary.json").is_file():
        summary = _read_json(paper / "summary.json", missing, _MISSING_PAPER_CMD)
    parameters = scenario = None
    try:
        parameters = load_parameters()
    except ParameterError as exc:
        missing.append((f"valid parameter tables in {_rel(paths.PARAMS_DIR)} ({exc})", "git checkout params/"))
    for number, (fname, _) in PAPER_TABLES.items():
        if not (paths.PARAMS_DIR / fname).is_file():
            missing.append((f"{_rel(paths.PARAMS_DIR / fname)} (Table {number}, not found)", "git checkout params/"))
    prov = {}
    if metrics is not None:
        prov = dict(metrics.get("provenance") or {})
        if summary and isinstance(summary.get("provenance"), dict):
            prov = {**summary["provenance"], **prov}
        if not prov:
            missing.append((f"{_rel(paper / 'metrics.json')} has no provenance", _MISSING_PAPER_CMD))
        else:
            name = prov.get("scenario", "paper")
            try:
                scenario = load_scenario(name)
            except ScenarioError as exc:
                missing.append((f"the scenario of the stored run ({exc})", "git checkout params/scenarios/"))
    if ts_path.is_file():
        try:
            timeseries = pd.read_csv(ts_path)
            if len(timeseries) < 2 or "t" not in timeseries.columns:
                raise ValueError("fewer than 2 rows or no column 't'")
        except (OSError, ValueError) as exc:
            missing.append((f"{_rel(ts_path)} (unreadable: {exc})", _MISSING_PAPER_CMD))
    studies = _read_studies(missing)
    stepcheck = None
    sc_path = paths.STEPCHECK_DIR / "summary.json"
    if sc_path.is_file():
        stepcheck = _read_json(sc_path, missing, "the step-size check")
    bench = {}
    if paths.BENCH_DIR.is_dir():
        for f in sorted(paths.BENCH_DIR.glob("*.json")):
            b = _read_json(f, missing, "make bench")
            if b is not None:
                bench[f.stem] = b
    network_log = None
    if (paper / "network_log.csv").is_file():
        try:
            network_log = pd.read_csv(paper / "network_log.csv")
        except (OSError, ValueError):
            network_log = None
    if missing:
        raise ReportInputError(missing)
    defs = sorted(p.stem for p in paths.STUDY_DEFS_DIR.glob("*.toml")) if paths.STUDY_DEFS_DIR.is_dir() else []
    inputs = [paper / "metrics.json", ts_path] + ([paper / "summary.json"] if summary else [])
    inputs += [s.folder / "summary.json" for s in studies] + ([sc_path] if stepcheck else [])
    inputs += [paths.BENCH_DIR / f"{k}.json" for k in bench]
    data = ReportData(metrics=metrics, provenance=prov, summary=summary, timeseries=timeseries, scenario=scenario,
                      parameters=parameters, studies=studies, study_defs=defs, stepcheck=stepcheck, bench=bench,
                      inputs=inputs, network_log=network_log)
    data.dated = date_inputs(data)
    return data


def date_inputs(data: ReportData) -> list:
    """Every stored input dated, with its command, and checked against today's tables and code."""
    from study.analysis import inputs as inp
    now = data.parameters.digest() if data.parameters is not None else None
    out = []
    paper = paths.PAPER_DIR
    cmd = (data.summary or {}).get("command")
    digest = data.provenance.get("parameters_sha256")
    out.append(inp.check("paper run", "paper run: metrics", paper / "metrics.json", cmd, digest, now))
    out.append(inp.check("paper run", "paper run: time series", paper / "timeseries.csv", cmd, digest, now))
    if data.stepcheck:
        st = data.stepcheck
        out.append(inp.check("step check", "step check", paths.STEPCHECK_DIR / "summary.json", st.get("command"),
                             (st.get("provenance") or {}).get("parameters_sha256"), now))
    for name, b in data.bench.items():
        out.append(inp.check("benchmark", f"benchmark {name}", paths.BENCH_DIR / f"{name}.json", b.get("command"),
                             b.get("parameters_sha256") or (b.get("provenance") or {}).get("parameters_sha256"), now))
    for s in data.studies:
        sm = s.summary
        pv = sm.get("provenance") or {}
        fn = bool(pv.get("function")) or not pv.get("parameters_sha256")
        out.append(inp.check("study results", f"study {s.name}: results", s.folder / "summary.json",
                             sm.get("command"), pv.get("parameters_sha256"), None if fn else now))
        ind = s.folder / "analysis" / "indices.csv"
        if ind.is_file():
            made = {}
            try:
                made = json.loads((s.folder / "analysis" / "analysis.json").read_text())
            except (OSError, ValueError):
                pass
            rec = inp.check("study analysis", f"study {s.name}: analysis", ind, made.get("command"), None, None)
            if ind.stat().st_mtime < (s.folder / "summary.json").stat().st_mtime:
                rec.stale.append("the study's results were written after its analysis")
            out.append(rec)
    return out


# ----------------------------------------------------------------------------------------------
# quantities derived from the tables
# ----------------------------------------------------------------------------------------------
def model_counts(parameters, n_vehicles: int) -> dict:
    """Bodies, joints, coordinates and degrees of freedom of the multibody, counted from the tables.

    Every vehicle (Table 5: ``dof`` = 6 for a free rigid body), its 7 arm links (Table 6) and the object
    are rigid bodies with 7 redundant coordinates (position and 4 Euler parameters, one normalisation
    constraint each); the arm joints are revolute (5 constraints each) and the grasps welds (6 each).
    ``tests/test_model.py`` checks the same count (34 for 4 vehicles) on the assembled Exudyn system.
    """
    from study.parameters import N_JOINTS
    n_links = n_vehicles * N_JOINTS
    n_bodies = n_vehicles + n_links + 1
    coords = 7 * n_bodies
    per_body = int(parameters.vehicle.dof)
    constraints = n_bodies + (per_body - 1) * n_links + per_body * n_vehicles
    return {"vehicles": n_vehicles, "links": n_links, "objects": 1, "bodies": n_bodies,
            "revolute_joints": n_links, "grasps": n_vehicles, "coordinates": coords, "constraints": constraints,
            "dof": coords - constraints,
            "dof_check": per_body * n_bodies - (per_body - 1) * n_links - per_body * n_vehicles}


def _fmt(x, digits: int = 3) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    if 1e3 <= abs(x) < 1e7:
        return f"{x:.0f}"
    if 1e-3 <= abs(x) < 1e3:
        return f"{x:.{digits}g}"
    return f"{x:.2e}"


def _pi_text(v: str) -> str:
    x = float(v)
    table = {0.0: "0", 0.5: "π/2", -0.5: "−π/2", 1.0: "π", -1.0: "−π", 0.25: "π/4", -0.25: "−π/4"}
    return table.get(x, f"{v} π")


def _rate_text(refs: str, parameters) -> str:
    """'control.csv:dt network.csv:exchange_period' -> the values with units, read from params/."""
    parts = []
    for ref in refs.split():
        fname, sym = ref.split(":")
        rows = {r["symbol"]: r for r in read_csv_table(paths.PARAMS_DIR / fname)}
        if sym not in rows:
            raise KeyError(f"{fname} has no symbol {sym!r} (Table 4 rates)")
        r = rows[sym]
        parts.append(f"{sym} = {r['value']} {r['unit']} ({fname})")
    return "; ".join(parts)


def _resolve_dotted(name: str):
    """Import ``study.vehicle.estimation.PositionPropagator`` and the like; raise if it does not exist."""
    import importlib
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(name)


def table4_rows(parameters) -> list[list[str]]:
    """Table 4 of the paper from ``params/table4_distance_vectors.csv``, rates resolved from the tables
    and every 'computed in' name checked to exist in the package."""
    rows = []
    for r in read_csv_table(paths.PARAMS_DIR / PAPER_TABLES[4][0]):
        for name in r["computed_in"].split():
            _resolve_dotted(name)
        rows.append([r["number"], r["vector"], r["potentials"], r["equation"], r["sensors"],
                     _rate_text(r["rates"], parameters),
                     "\n".join(re.sub(r"^study\.", "", n) for n in r["computed_in"].split())])
    return rows


# ----------------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------------
def schematic_figure(df, sc, p):
    """Top view of the swarm and the object at t = 0 from the stored first row and the tables."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon
    from mbs_models.rotations import rpy_to_rotation
    from study.analysis.metrics import n_vehicles

    from study.analysis.figures import PRINT_WIDTH_IN
    fig = Figure(figsize=(PRINT_WIDTH_IN, 4.9), layout="constrained")
    ax = fig.add_subplot()
    row = df.iloc[0]

    def pose(prefix):
        R = rpy_to_rotation([row[f"{prefix}_roll"], row[f"{prefix}_pitch"], row[f"{prefix}_yaw"]])
        return R, np.array([row[f"{prefix}_x"], row[f"{prefix}_y"], row[f"{prefix}_z"]])

    def box(R, c, L, B, colour, label, z=2):
        corners = np.array([[L, B], [L, -B], [-L, -B], [-L, B]]) * 0.5
        pts = [(c + R @ np.array([u, v, 0.0]))[:2] for u, v in corners]
        ax.add_patch(Polygon(pts, closed=True, fc=colour, ec="k", lw=1.0, alpha=0.85, label=label, zorder=z))

    Ro, co = pose("obj")
    box(Ro, co, p.object.length, p.object.breadth, "0.85", f"object {p.object.length:g} x {p.object.breadth:g} "
        f"x {p.object.height:g} m (Table 8)", z=1)
    n = n_vehicles(df)
    for i in range(1, n + 1):
        R, c = pose(f"v{i}")
        box(R, c, p.vehicle.length, p.vehicle.breadth, "tab:blue",
            f"I-AUV hull {p.vehicle.length:g} x {p.vehicle.breadth:g} m (Table 5)" if i == 1 else None)
        base = c + R @ np.asarray(p.arm_mounting.base_position)
        grasp = co + Ro @ np.asarray(p.grasps.position[i - 1])
        ax.plot([base[0], grasp[0]], [base[1], grasp[1]], color="tab:orange", lw=2.5,
                label="7-DOF arm, base to grasp" if i == 1 else None, zorder=3)
        ax.plot(*grasp[:2], marker="s", ms=6, color="k", zorder=4, label="rigid grasp (weld)" if i == 1 else None)
        ax.annotate(f"{i}", c[:2], ha="center", va="center", color="w", fontsize=10, fontweight="bold", zorder=5)
    gd = np.array([row["gd_x"], row["gd_y"]])
    R_s = p.vehicle_vehicle.R
    ax.add_patch(Circle(gd, R_s, fill=False, ls="--", color="green", lw=1.2, label=f"swarm sphere R = {R_s:g} m"))
    ax.plot(*gd, "+", color="green", ms=10)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(gd[0] - R_s - 0.5, gd[0] + R_s + 0.5)
    ax.set_ylim(gd[1] - R_s - 0.5, gd[1] + R_s + 0.5)
    ax.invert_yaxis()
    ax.set_xlabel("x (north) [m]")
    ax.set_ylabel("y (east) [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=7.5, frameon=False)
    ax.set_title("t = 0, seen from above (z down, into the page)", fontsize=9)
    return fig


def _plain(text: str) -> str:
    """A matplotlib title as plain text: the potentials named in words, mathtext markers removed, first
    letter capitalised."""
    text = text.replace("the $V^{v-e}$ potential", "the vehicle-environment potential")
    text = re.sub(r"\$V\^\{(\w+)\}\$", lambda m: f"the {m.group(1).rstrip('s')} potential", text)
    text = re.sub(r"\$([A-Za-z])_\{?(\w+)\}?\$", r"\1_\2", text)
    text = re.sub(r"[${}\\^]", "", text)
    return text[:1].upper() + text[1:]


def _figure_sentence(number: int, metrics: dict) -> str:
    def v(key):
        return metrics.get(key, {}).get("value")
    fields = {}
    means = v("vehicle1_mean_force") or {}
    fields["swarm_mean"] = _fmt(means.get("swarm"))
    fields["obstacle1_mean"] = _fmt(means.get("obstacle1"))
    fields["obstacle2_mean"] = _fmt(means.get("obstacle2"))
    fields["polygon_cv"] = _fmt(v("polygon_force_cv"))
    fields["collisions_max"] = _fmt(v("max_collisions_force"))
    final = v("final_distance_to_gd") or []
    fields["final"] = ", ".join(f"{x:.2f}" for x in final) if final else "-"
    return FIGURE_SENTENCES[number].format(**fields)


def draw_paper_figures(data: ReportData, folder: Path, numbers=None) -> list[dict]:
    """Re-draw the paper's figures (those numbered in ``numbers``, default all) from the stored time series
    into SVG files in ``folder``."""
    from study.analysis import figures as fig_mod
    df, sc, p = data.timeseries, data.scenario, data.parameters
    makers = [(5, lambda: fig_mod.fig05_vehicle_vehicle(p)), (6, lambda: fig_mod.fig06_vehicle_object(p)),
              (7, lambda: fig_mod.fig07_vehicle_environment(p)), (15, lambda: fig_mod.fig15_initial_conditions(df, sc, p)),
              (16, lambda: fig_mod.fig16_initial_zoom(df, sc, p))]
    makers += [(16 + k, lambda k=k: fig_mod.fig17_20_vehicle_motion(df, k)) for k in (1, 2, 3, 4)
               if f"v{k}_x" in df.columns]
    makers.append((21, lambda: fig_mod.fig21_total_force(df)))
    makers += [(fig_mod.FORCE_FIGURES[name][0], lambda name=name: fig_mod.fig22_26_force(df, name))
               for name in fig_mod.FORCE_FIGURES if f"v1_f_{name}_x" in df.columns]
    makers += [(27, lambda: fig_mod.fig27_trajectories_3d(df, sc, p)), (28, lambda: fig_mod.fig28_trajectories_xy(df, sc, p))]
    out = []
    for number, make in makers:
        if numbers is not None and number not in numbers:
            continue
        res = make()
        title = res.title
        title = _plain(re.sub(r"^Fig\.\s*\d+\s*:\s*", "", title).strip())
        st = res.figure._suptitle                       # the caption carries the title in the report
        if st is not None:
            st.set_visible(False)
            st.set_in_layout(False)
        path = folder / f"{res.name}.svg"
        res.figure.savefig(path, format="svg")
        inline_svg_uses(path)
        out.append({"number": res.number, "title": title, "path": path,
                    "sentence": _figure_sentence(res.number, data.metrics)})
    return out


_SVG_NS = "http://www.w3.org/2000/svg"
_XLINK_NS = "http://www.w3.org/1999/xlink"


def inline_svg_uses(path: Path) -> None:
    """Replace matplotlib's glyph ``<use>`` references by the glyph paths themselves, in place.

    matplotlib writes text as glyph outlines defined once and placed with ``<use>``; fpdf2 deep-copies
    the referenced element for every ``<use>``, which measured 1.6 times slower to embed (Fig. 17: 3.6 s
    against 2.2 s on this loaded machine) than parsing the same glyphs inlined. The drawing is unchanged
    (the ``use`` offset becomes a translate between the use's and the glyph's own transform).
    """
    import xml.etree.ElementTree as ET
    ET.register_namespace("", _SVG_NS)
    ET.register_namespace("xlink", _XLINK_NS)
    tree = ET.parse(path)
    root = tree.getroot()
    defs = {el.get("id"): el for el in root.iter(f"{{{_SVG_NS}}}path") if el.get("id")}
    parents = {c: p for p in root.iter() for c in p}
    for use in list(root.iter(f"{{{_SVG_NS}}}use")):
        ref = (use.get(f"{{{_XLINK_NS}}}href") or use.get("href") or "").lstrip("#")
        glyph = defs.get(ref)
        if glyph is None:
            continue
        parent = parents[use]
        if not glyph.get("d"):                      # a space: nothing to draw
            parent.remove(use)
            continue
        t = " ".join(x for x in (use.get("transform"), f"translate({use.get('x', '0')} {use.get('y', '0')})",
                                 glyph.get("transform")) if x)
        el = ET.Element(f"{{{_SVG_NS}}}path", {"d": glyph.get("d"), "transform": t})
        for k in ("style", "fill", "stroke"):
            if use.get(k):
                el.set(k, use.get(k))
        i = list(parent).index(use)
        parent.remove(use)
        parent.insert(i, el)
    tree.write(path)


def _svg_size(path: Path) -> tuple[float, float]:
    """Width and height of an SVG (pt) from its root attributes."""
    head = Path(path).read_text(errors="replace")[:4000]
    w = re.search(r'<svg[^>]*\swidth="([\d.]+)(pt|px)?"', head, re.S)
    h = re.search(r'<svg[^>]*\sheight="([\d.]+)(pt|px)?"', head, re.S)
    if not (w and h):
        return 4.0, 3.0
    return float(w.group(1)), float(h.group(1))


def _image_size(path: Path) -> tuple[float, float]:
    """Natural size of an image in mm: an SVG's size in pt, a PNG's pixels at its stored resolution."""
    if path.suffix == ".svg":
        w, h = _svg_size(path)
        return w * 25.4 / 72.0, h * 25.4 / 72.0
    from PIL import Image
    with Image.open(path) as im:
        dpi = float((im.info.get("dpi") or (100.0, 100.0))[0]) or 100.0
        return im.width / dpi * 25.4, im.height / dpi * 25.4


# ----------------------------------------------------------------------------------------------
# the document
# ----------------------------------------------------------------------------------------------
def _pdf_class():
    from fpdf import FPDF

    class ReportPDF(FPDF):
        short_title = ""

        def header(self):
            if self.page_no() > 1:
                self.set_font("dejavu", "", 7.5)
                self.set_text_color(110)
                self.cell(0, 5, self.short_title, align="R", new_x="LMARGIN", new_y="NEXT")
                self.set_text_color(0)
                self.ln(2)

        def footer(self):
            self.set_y(-12)
            self.set_font("dejavu", "", 8)
            self.set_text_color(110)
            self.cell(0, 6, f"{self.page_no()}", align="C")
            self.set_text_color(0)

    return ReportPDF


class _Doc:
    """Thin layer over fpdf2: headings with bookmarks, paragraphs, tables, figures."""

    def __init__(self, title: str, date: _dt.datetime | None):
        from matplotlib import get_data_path
        cls = _pdf_class()
        pdf = cls(orientation="P", unit="mm", format="A4")
        pdf.short_title = title
        fonts = Path(get_data_path()) / "fonts" / "ttf"
        pdf.add_font("dejavu", "", fonts / "DejaVuSans.ttf")
        pdf.add_font("dejavu", "B", fonts / "DejaVuSans-Bold.ttf")
        pdf.add_font("dejavu", "I", fonts / "DejaVuSans-Oblique.ttf")
        pdf.add_font("dejavu", "BI", fonts / "DejaVuSans-BoldOblique.ttf")
        pdf.add_font("dejavumono", "", fonts / "DejaVuSansMono.ttf")
        pdf.set_margins(18, 15, 18)
        pdf.set_auto_page_break(True, margin=16)
        pdf.set_title(title)
        pdf.set_author("iauv-coop")
        pdf.set_creator("iauv-coop study.analysis.report (fpdf2)")
        if date is not None:
            pdf.set_creation_date(date)
        pdf.set_font("dejavu", "", 9.5)
        self.pdf = pdf
        self.section_no = 0
        self.sub_no = 0
        #: the headings (not the figure and table bookmarks) listed in the contents
        self.toc_names: set[str] = set()

    # -- text ---------------------------------------------------------------------------
    def heading(self, text: str, level: int = 0, new_page: bool = False, numbered: bool = True):
        pdf = self.pdf
        if new_page:
            pdf.add_page()
        elif pdf.will_page_break(30):
            pdf.add_page()
        if level == 0:
            if numbered:
                self.section_no += 1
                self.sub_no = 0
                text = f"{self.section_no} {text}"
            pdf.start_section(text, level=0)
            self.toc_names.add(text)
            pdf.set_font("dejavu", "B", 15)
            pdf.multi_cell(0, 8, text, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(2)
        else:
            pdf.start_section(text, level=level)
            self.toc_names.add(text)
            pdf.set_font("dejavu", "B", 11.5 if level == 1 else 10)
            pdf.ln(2)
            pdf.multi_cell(0, 6, text, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1)
        pdf.set_font("dejavu", "", 9.5)

    def para(self, text: str, size: float = 9.5, style: str = "", markdown: bool = False):
        pdf = self.pdf
        pdf.set_font("dejavu", style, size)
        pdf.multi_cell(0, size * 0.5, text, new_x="LMARGIN", new_y="NEXT", markdown=markdown)
        pdf.ln(1.5)
        pdf.set_font("dejavu", "", 9.5)

    def caption(self, text: str):
        self.para(text, size=8.5, style="I")

    # -- tables -------------------------------------------------------------------------
    def table(self, caption: str | None, header: list[str], rows: list[list], widths: tuple, size: float = 8,
              bookmark: str | None = None, level: int = 1, align=None, keep: bool = True, compact: bool = False):
        from fpdf.fonts import FontFace
        pdf = self.pdf
        if keep and pdf.will_page_break(40):      # keep the caption with the heading row and a few rows
            pdf.add_page()
        if bookmark:
            pdf.start_section(bookmark, level=level)
        if caption:
            pdf.set_font("dejavu", "B", 9.5)
            pdf.multi_cell(0, 5, caption, new_x="LMARGIN", new_y="NEXT")
            pdf.ln(1)
        pdf.set_font("dejavu", "", size)
        heading = FontFace(emphasis="BOLD", fill_color=(225, 230, 238))
        with pdf.table(col_widths=widths, width=pdf.epw, headings_style=heading,
                       line_height=size * (0.42 if compact else 0.52), text_align=align or "LEFT", repeat_headings=1,
                       padding=(0.35, 1.0) if compact else (0.8, 1.2),
                       first_row_as_headings=True, borders_layout="SINGLE_TOP_LINE",
                       cell_fill_color=(246, 247, 250), cell_fill_mode="ROWS") as t:
            r = t.row()
            for h in header:
                r.cell(h)
            for row in rows:
                r = t.row()
                for c in row:
                    r.cell(breakable("" if c is None else str(c)))
        pdf.ln(3)
        pdf.set_font("dejavu", "", 9.5)

    # -- figures ------------------------------------------------------------------------
    def figure(self, path: Path, caption: str, bookmark: str | None = None, max_width: float | None = None,
               max_height: float = 200.0):
        pdf = self.pdf
        w_pt, h_pt = _image_size(path)
        # at its natural size (fonts print at the size they were drawn), shrunk only to fit the page
        w = min(pdf.epw, max_width or pdf.epw, w_pt)
        h = w * h_pt / w_pt
        if h > max_height:
            h = max_height
            w = h * w_pt / h_pt
        pdf.set_font("dejavu", "I", 8.5)
        cap_h = 5 * (1 + len(caption) // 105) + 4
        # never shrunk to fill the rest of a page: figures of one kind keep one width (and font size)
        if pdf.will_page_break(h + cap_h):
            pdf.add_page()
        if bookmark:
            pdf.start_section(bookmark, level=1)
        x = pdf.l_margin + (pdf.epw - w) / 2
        pdf.image(str(path), x=x, y=pdf.get_y(), w=w, h=h)
        pdf.set_y(pdf.get_y() + h + 1.5)
        self.caption(caption)
        pdf.ln(2)


_ZWSP = "\u200b"


def breakable(text: str) -> str:
    """Let a long identifier break only after '_', '.', '/' or ':' (a zero-width space there), never inside a
    word: fpdf2 otherwise cuts a token that is wider than its cell at any letter."""
    def fix(m):
        return re.sub(r"([_./:])(?=\w)", "\\1" + _ZWSP, m.group(0))
    return re.sub(r"\S{13,}", fix, text)


def _render_toc(pdf, outline, names=None):
    """The contents: the numbered sections and their sub-headings (``names``), with page numbers."""
    pdf.set_x(pdf.l_margin)
    pdf.set_font("dejavu", "B", 15)
    pdf.cell(0, 10, "Contents", new_x="LMARGIN", new_y="NEXT")
    pdf.ln(2)
    for s in outline:
        if s.level > 1 or (names is not None and s.level == 1 and s.name not in names):
            continue
        size = 10 if s.level == 0 else 9
        pdf.set_font("dejavu", "B" if s.level == 0 else "", size)
        indent = 6 * s.level
        link = pdf.add_link(page=s.page_number)
        pdf.set_x(pdf.l_margin + indent)
        w = pdf.epw - indent - 14
        name = s.name if pdf.get_string_width(s.name) < w - 4 else s.name[:90] + "…"
        pdf.cell(w, 5.2, name, link=link)
        pdf.cell(14, 5.2, str(s.page_number), align="R", link=link, new_x="LMARGIN", new_y="NEXT")
        if s.level == 0:
            pdf.ln(0.8)


def _parse_date(text: str) -> _dt.datetime | None:
    m = re.match(r"(\d{4})-(\d{2})-(\d{2})[ T]?(\d{2})?:?(\d{2})?", str(text))
    if not m:
        return None
    y, mo, d, h, mi = (int(x) if x else 0 for x in m.groups())
    return _dt.datetime(y, mo, d, h, mi, tzinfo=_dt.timezone.utc)



def _paper_tables(doc: _Doc, data: ReportData):
    doc.para("Tables 1-3 and 5-8 are typeset from params/ with the values as printed in the paper; Table 4 from "
             "params/table4_distance_vectors.csv, its rates read from the parameter tables and every function "
             "named in it checked to exist in the package.")
    for number, (fname, title) in PAPER_TABLES.items():
        caption = f"Table {number}: {title} (params/{fname})"
        if number == 4:
            rows = table4_rows(data.parameters)
            doc.table(caption, ["N", "distance vector", "potentials", "equation", "sensors", "rate",
                                "computed in (study.)"], rows, (7, 24, 16, 36, 26, 24, 37), size=6.5,
                      bookmark=f"Table {number}: {title}")
            continue
        rows = read_csv_table(paths.PARAMS_DIR / fname)
        if number == 6:
            _table6(doc, caption, rows, title)
            continue
        body = [[r["symbol"], r["value"], r["unit"], r["note"] + ("" if r["source"].startswith(f"paper Table {number}")
                                                                   else f" [source: {r['source']}]")] for r in rows]
        doc.table(caption, ["parameter", "value", "unit", "meaning and reading"], body, (27, 16, 18, 109), size=8,
                  bookmark=f"Table {number}: {title}")


def _table6(doc: _Doc, caption: str, rows: list[dict], title: str):
    v = {r["symbol"]: r["value"] for r in rows}
    t7 = {r["symbol"]: r["value"] for r in read_csv_table(paths.PARAMS_DIR / PAPER_TABLES[7][0])}
    body = []
    for i in range(1, 8):
        d = v.get(f"d_{i}")
        d_text = d if d is not None else f"d_{i} = {t7.get(f'd_{i}', '?')} (Table 7)"
        off = float(v[f"theta_offset_{i}"])
        theta = f"θ_{i}" + ("" if off == 0 else f" + {_pi_text(v[f'theta_offset_{i}'])}")
        body.append([str(i), v[f"a_{i}"], _pi_text(v[f"alpha_{i}"]), d_text, theta])
    doc.table(caption, ["link", "a_i [m]", "α_i", "d_i [m]", "θ_i"], body, (15, 25, 25, 60, 45), size=8.5,
              bookmark=f"Table 6: {title}")


def _status(source: str) -> str:
    s = source.strip().lower()
    if s.startswith("assumed"):
        return "assumed"
    if s.startswith("paper"):
        return "paper"
    return "datasheet / literature"


def claim_value_text(row) -> str:
    """The value cell of a claims-table row: number and unit (no unit for dimensionless ratios)."""
    unit = "" if row.unit == "1" else f" {row.unit.replace('^2', '²')}"
    return f"{_fmt(row.value, 4)}{unit}"


def _main_statistic(indices: list[dict]) -> str | None:
    stats = {r.get("statistic") for r in indices}
    for s in _STATISTIC_PREFERENCE:
        if s in stats:
            return s
    return sorted(s for s in stats if s)[0] if stats else None


def study_findings(indices: list[dict]) -> list[str]:
    """Per metric: a sentence naming the most and least influential factor, with the numbers."""
    stat = _main_statistic(indices)
    if stat is None:
        return []
    out = []
    metrics = sorted({r["metric"] for r in indices if r.get("statistic") == stat})
    for m in metrics:
        vals = []
        for r in indices:
            if r.get("statistic") == stat and r["metric"] == m:
                try:
                    x = float(r["value"])
                except (TypeError, ValueError):
                    continue
                if math.isfinite(x):
                    vals.append((abs(x), x, r["factor"]))
        if not vals:
            continue
        vals.sort(key=lambda t: (-t[0], t[2]))
        hi, lo = vals[0], vals[-1]
        if len(vals) == 1:
            out.append(f"For {m}, the only factor {hi[2]} has {stat} = {_fmt(hi[1])}.")
        else:
            out.append(f"For {m}, {hi[2]} is the most influential factor ({stat} = {_fmt(hi[1])}) and {lo[2]} the "
                       f"least ({stat} = {_fmt(lo[1])}).")
    return out


# ----------------------------------------------------------------------------------------------
# the claims: short names, thresholds with units, margins
# ----------------------------------------------------------------------------------------------
#: Short names of the claim groups for the scoreboard (the full statement is in the claims section).
CLAIM_SHORT = {
    "final_sphere": "every vehicle ends inside the sphere R",
    "formation": "formation kept (distance deviation)",
    "collision_force": "collision force nearly zero",
    "workspace_force": "workspace force zero",
    "arm_collision_force": "arm-collision force zero",
    "swarm_largest": "swarm force the largest share",
    "polygon_constant": "polygon force nearly constant (CV)",
    "obstacle_bend": "obstacle bends the path",
    "obstacle_vehicles": "hulls clear of the obstacle",
    "obstacle_object": "object clear of the obstacle",
    "smooth_acceleration": "smooth: acceleration (from t_start)",
    "smooth_attitude": "smooth: roll and pitch",
    "grasps_hold": "rigid grasps hold",
    "neighbour_estimation": "neighbour vectors estimated",
    "world_estimation": "world position estimated",
}

#: Which figure shows each claim (the paper's numbering; D-figures are the diagnostics of this report).
CLAIM_FIGURE = {
    "final_sphere": "Fig. 28", "formation": "Fig. D1", "collision_force": "Fig. 24", "workspace_force": "Fig. 21",
    "arm_collision_force": "Fig. 21", "swarm_largest": "Figs. 21-22", "polygon_constant": "Fig. 23",
    "obstacle_bend": "Figs. 27-28", "obstacle_vehicles": "Fig. D2", "obstacle_object": "Fig. D2",
    "smooth_acceleration": "Figs. 17-20", "smooth_attitude": "Figs. 17-20", "grasps_hold": "-",
    "neighbour_estimation": "Fig. D3", "world_estimation": "Fig. D3",
}


def unit_text(unit: str) -> str:
    """A unit as printed beside a number: '1' (dimensionless) becomes '(ratio)', 'm/s^2' 'm/s²'."""
    return "(ratio)" if unit in ("1", "") else _sup(unit)


def threshold_text(row) -> str:
    """The threshold cell: comparison, number and unit, e.g. '<= 5 m', '> 0 m', '< 0.1 (ratio)'."""
    if row.threshold is None:
        return "-"
    return f"{row.comparison} {_fmt(row.threshold, 4)} {unit_text(row.unit)}"


def _row_label(row) -> str:
    m = re.search(r"obstacle(\d+)", row.metric)
    short = CLAIM_SHORT.get(row.group, row.group)
    if row.group == "neighbour_estimation":
        short += " (rms)" if "rms" in row.metric else " (max)"
    return short + (f", obstacle {m.group(1)}" if m else "")


def margin(row) -> tuple[float | None, float | None]:
    """(margin in the claim's unit, margin relative to the threshold) of a claims row.

    Positive when the claim holds: threshold - value for < and <=, value - threshold for >; an exact
    equality claim has margin 0 when it holds. The relative margin is None for a threshold of 0.
    """
    if row.value is None or row.threshold is None or not math.isfinite(row.value):
        return None, None
    if row.comparison in ("<", "<="):
        m = row.threshold - row.value
    elif row.comparison in (">", ">="):
        m = row.value - row.threshold
    else:
        m = -abs(row.value - row.threshold)
    rel = m / abs(row.threshold) if row.threshold != 0 else None
    return m, rel


def tightest(rows, k: int = 3) -> list:
    """The ``k`` rows with the smallest relative margin (claims with a non-zero threshold)."""
    ranked = sorted((r for r in rows if margin(r)[1] is not None), key=lambda r: margin(r)[1])
    return ranked[:k]


def _margin_text(row) -> str:
    m, rel = margin(row)
    if m is None:
        return "-"
    if row.comparison == "==":
        return "exact" if m == 0 else f"off by {_fmt(-m)} {unit_text(row.unit)}"
    return f"{_fmt(m, 3)} {unit_text(row.unit)}" + (f" ({rel * 100:.0f} %)" if rel is not None else "")


def verdict(rows, data: ReportData) -> list[str]:
    """The three sentences of the summary, computed from the stored metrics and inputs."""
    pv = data.provenance
    n, n_pass = len(rows), sum(r.passed is True for r in rows)
    bad = [r for r in rows if r.passed is not True]
    sim = _first(pv, "simulated_time_s", "simulated_time")
    s1 = (f"On the stored paper run ({_fmt(sim)} s simulated, seed {pv.get('seed', '-')}, "
          f"{pv.get('estimation', '-')} estimation), {n_pass} of the {n} checked quantities of the sec. 4.1 claims hold"
          + ("." if not bad else "; " + ", ".join(f"'{_row_label(r)}' does not ({claim_value_text(r)} against "
                                                 f"{threshold_text(r)})" if r.value is not None else
                                                 f"'{_row_label(r)}' could not be evaluated" for r in bad) + "."))
    tight = tightest([r for r in rows if r.passed is True])
    s2 = ("The tightest margins are " + "; ".join(
        f"{_row_label(r)}: {claim_value_text(r)} against {threshold_text(r)} ({margin(r)[1] * 100:.0f} % margin)"
        for r in tight) + ".") if tight else "No claim with a non-zero threshold passed."
    stale = [d for d in data.dated if d.is_stale]
    shipped = len(data.study_defs)
    stored = sorted({s.base for s in data.studies if s.base in data.study_defs})
    s3 = (f"The paper states its results in words only, so every threshold here is this package's reading of a "
          f"sentence; {len(DEPARTURES)} departures from the paper's set-up bear on these results (below), "
          f"{len(stored)} of the {shipped} shipped studies are stored"
          + (f", and {len(stale)} stored input(s) are older than the tables or code they describe" if stale else
             ", and every stored input is newer than the tables and code it describes") + ".")
    return [s1, s2, s3]


# ----------------------------------------------------------------------------------------------
# departures from the paper
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Departure:
    """A choice of the package that departs from the paper's set-up and decides results."""
    key: str
    title: str
    paper: str          #: what the paper says (own words, section)
    refs: tuple         #: "file.csv:symbol" rows holding the package's choice (value and reason)
    package: str        #: what the package does, in words ({file.csv:symbol} fields filled from the tables)
    short: str = ""     #: one line for the summary page, paper -> package (fields as in ``package``)


DEPARTURES = (
    Departure("object", "Object construction", "a negatively buoyant object of non-hydrodynamic shape, mass and "
              "inertia not given (sec. 3.1, Table 8 gives only its size)", ("object_mass_properties.csv:construction",),
              "the open-frame reading (construction = {object_mass_properties.csv:construction}; 1 = closed box): "
              "the closed box broke the avoidance claim",
              "mass not given in the paper; an open frame here, since the closed box broke the avoidance claim"),
    Departure("sonar", "Obstacle sensor", "an echosounder (multibeam) gives the vector to the obstacle (sec. 2.2, "
              "3.3.4)", ("sensors.csv:echo_fov_half_angle", "sensors.csv:echo_scan_period"),
              "a mechanically scanning sonar head: half-angle {sensors.csv:echo_fov_half_angle} deg, one revolution "
              "every {sensors.csv:echo_scan_period} s",
              "the paper's echosounder becomes a scanning sonar, one sweep every {sensors.csv:echo_scan_period} s"),
    Departure("feedforward", "Weight feed-forward", "the control law has the potentials only (sec. 2.1)",
              ("control.csv:weight_compensation",),
              "the object's weight in water is compensated by feed-forward (factor "
              "{control.csv:weight_compensation}); the object is partly known a priori",
              "the object's weight in water is fed forward (the paper's law has the potentials only)"),
    Departure("obstacle_distance", "Obstacle distance", "Table 4 row IV: vehicle to the obstacle centre",
              ("table4_distance_vectors.csv:IV",), "vehicle to the nearest point of the obstacle's surface "
              "(what a sonar measures), so d_O counts from the surface",
              "measured to the obstacle's surface, where Table 4 uses its centre"),
    Departure("step", "Integration step", "ODE5 Dormand-Prince at a fixed step of 1e-4 s (sec. 4)",
              ("simulation.csv:step",), "implicit generalized-alpha at h = {simulation.csv:step} s",
              "h = {simulation.csv:step} s (implicit) against the paper's 1e-4 s (explicit ODE5)"),
    Departure("exchange", "Exchange period", "positions exchanged every second (sec. 2.2)",
              ("network.csv:bit_rate", "network.csv:exchange_period"), "one exchange frame every {frame} s at "
              "{network.csv:bit_rate} bit/s: the slots hold the modem's preamble and acquisition, the travel over the "
              "range and the clock guard, so the frame of all vehicles does not fit into 1 s (frames up to "
              "{network.csv:exchange_period} s are accepted)",
              "positions exchanged every {frame} s against the paper's 1 s"),
)


def _param_value(ref: str) -> str:
    fname, sym = ref.split(":")
    for r in read_csv_table(paths.PARAMS_DIR / fname):
        if r.get("symbol", r.get("number")) == sym:
            return r.get("value", "")
    raise KeyError(f"{fname} has no row {sym!r} (departures of the report)")


@functools.lru_cache(maxsize=1)
def _frame_length() -> str:
    """The exchange frame the schedule derives from the tables of params/ (s), as the report prints it."""
    from study.parameters import load_parameters
    from study.parameters.schedule import Schedule, n_vehicles_of
    p = load_parameters()
    return _fmt(Schedule(p.network, n_vehicles_of(p), p.control.dt).frame)


def departure_package_text(d: Departure, short: bool = False) -> str:
    """The package's choice in words, its numbers read from the tables (``short``: the summary's line)."""
    return re.sub(r"\{([^}]+)\}", lambda m: _frame_length() if m.group(1) == "frame" else _param_value(m.group(1)),
                  d.short if short and d.short else d.package)


def _study(data: ReportData, base: str):
    """The stored study ``base``: the full tier when stored, else its quick tier (None: neither)."""
    full = [s for s in data.studies if s.name == base]
    quick = [s for s in data.studies if s.base == base and s.tier == "quick"]
    return (full or quick or [None])[0]


def departure_effect(d: Departure, data: ReportData) -> str:
    """The measured effect of a departure from a stored study or check, or what would measure it."""
    if d.key == "object":
        s = _study(data, "presets")
        if s is not None and s.results is not None and "construction" in s.results.columns:
            df = s.results[s.results.status == "done"]
            parts = []
            for metric, label, unit in (("min_hull_obstacle_clearance", "hull clearance", "m"),
                                        ("min_object_obstacle_clearance", "object clearance", "m"),
                                        ("max_thruster_force", "largest thrust", "N")):
                if metric in df.columns:
                    vals = {int(r.construction): float(getattr(r, metric)) for r in df.itertuples()}
                    if 1 in vals and 2 in vals:
                        parts.append(f"{label} {_fmt(vals[2])} {unit} (open frame) against {_fmt(vals[1])} {unit} "
                                     f"(closed box)")
            if parts:
                return f"measured (study {s.name}): " + "; ".join(parts) + "."
        return "not measured by a stored study: `make sweep STUDY=presets` measures it."
    if d.key == "step":
        st = data.stepcheck
        if st:
            diffs = st.get("max_position_difference_m") or {}
            return ("measured (step check): largest position difference to the run at h "
                    + ", ".join(f"{k}: {_fmt(v * 1000)} mm" for k, v in diffs.items())
                    + f" (tolerance {_fmt((st.get('trajectory_tolerance_m') or 0) * 1000)} mm); metrics within "
                      f"tolerance: {_fmt(st.get('metrics_within_tolerance'))}. The paper's 1e-4 s is not run.")
        row = {r["symbol"]: r for r in read_csv_table(paths.PARAMS_DIR / "simulation.csv")}.get("step", {})
        note = _short_reason(row.get("source", ""), 260)
        return ("no step check is stored with these results (`make stepcheck` compares h, h/2 and h/4); the "
                f"table's step row records an earlier check: {note}" if note else
                "not measured: `make stepcheck` compares h, h/2 and h/4.")
    if d.key in _DEPARTURE_FACTORS:
        return _departures_study_effect(d.key, data)
    return "not measured by a stored study: no shipped study varies it."


#: Departure -> (factor of the ``departures`` study, its paper-side level in words, metrics worth naming).
_DEPARTURE_FACTORS = {
    "sonar": ("sonar_scan_period", "the idealised echosounder",
              (("min_hull_obstacle_clearance", "hull clearance", "m"),
               ("estimation_error.obstacle_vectors.rms", "obstacle-vector error rms", "m"))),
    "feedforward": ("weight_feedforward", "the potentials-only law",
                    (("min_hull_obstacle_clearance", "hull clearance", "m"),
                     ("max_thruster_force", "largest thrust", "N"), ("max_roll_pitch", "largest roll or pitch", "rad"))),
    "exchange": ("modem_bit_rate", "the datasheet's 13900 bit/s (the shortest frame)",
                 (("min_hull_obstacle_clearance", "hull clearance", "m"),
                  ("estimation_error.neighbour_vectors.rms", "neighbour-vector error rms", "m"))),
}


def _departures_study_effect(key: str, data: ReportData) -> str:
    """The package's default against the paper-side level of one factor of the stored ``departures`` study,
    seed by seed: claims passing (and which fail), and the metrics that factor moves."""
    from study.analysis.claims import CLAIMS
    factor, paper_side, metrics = _DEPARTURE_FACTORS[key]
    s = _study(data, "departures")
    if s is None or s.results is None or factor not in s.results.columns:
        return "not measured by a stored study: `make sweep STUDY=departures` measures it."
    df = s.results[s.results.status == "done"]
    base = {f["name"]: f.get("paper") for f in (s.summary.get("factors") or [])}
    if factor not in base or base[factor] is None:
        return f"not measured: the stored study {s.name} has no base level for {factor}."
    # one at a time: a factor left at its base level is stored empty
    df = df.fillna({name: b for name, b in base.items() if name in df.columns and b is not None})

    def at(level):            # rows with every other factor at its base and this one at ``level``
        m = df[factor] == level
        for name, b in base.items():
            if name != factor:
                m &= df[name] == b
        return df[m].set_index("seed")

    other = [v for v in df[factor].dropna().unique() if v != base[factor]]
    if not other:
        return "not measured: the stored departures study holds no case away from the package's default."
    pkg, alt = at(base[factor]), at(other[0])
    seeds = sorted(set(pkg.index) & set(alt.index))
    if not seeds:
        return "not measured: the stored departures study has no seed with both levels done."
    groups = [c.group for c in CLAIMS]

    def claims_text(r):
        if "mission_passed" not in r or not math.isfinite(r["mission_passed"]):
            return "claims not stored"
        failed = [CLAIM_SHORT.get(g, g) for g in groups if r.get(f"pass_{g}") == 0.0]
        evaluated = [g for g in groups if math.isfinite(r.get(f"pass_{g}", float("nan")))]
        n_ok = len(evaluated) - len(failed)
        return f"{n_ok} of {len(evaluated)} claims" + (f" (fails: {', '.join(failed)})" if failed else "")

    parts = []
    for seed in seeds:
        a, b = pkg.loc[seed], alt.loc[seed]
        vals = "; ".join(f"{label} {_fmt(a[m])} against {_fmt(b[m])} {unit}" for m, label, unit in metrics
                         if m in a and m in b)
        parts.append(f"seed {seed}: {claims_text(a)} against {claims_text(b)}; {vals}")
    return (f"measured (study {s.name}, the package's default against {paper_side}, every other choice at the "
            f"package's default, full mission): " + " | ".join(parts) + ".")


# ----------------------------------------------------------------------------------------------
# sections
# ----------------------------------------------------------------------------------------------
def _summary_page(doc: _Doc, data: ReportData, rows: list, figdir: Path):
    """Page 1: the verdict, the scoreboard, the key figure, the departures, one line of provenance."""
    from study.analysis import figures as fig_mod
    pdf = doc.pdf
    pdf.add_page()
    pdf.start_section("Verdict", level=0)
    pdf.set_font("dejavu", "B", 13)
    pdf.multi_cell(0, 6.5, "Cooperative transport by four I-AUVs, reproduced on Exudyn", new_x="LMARGIN",
                   new_y="NEXT")
    pdf.set_font("dejavu", "I", 7.5)
    pdf.multi_cell(0, 3.6, "Conti, Meli, Ridolfi, Allotta, An innovative decentralized strategy for I-AUVs cooperative "
                   "manipulation tasks, Robotics and Autonomous Systems (2015), doi:10.1016/j.robot.2015.06.006",
                   new_x="LMARGIN", new_y="NEXT")
    pdf.ln(1.5)
    pdf.set_font("dejavu", "B", 9.5)
    pdf.cell(0, 5, "Verdict", new_x="LMARGIN", new_y="NEXT")
    doc.para(" ".join(verdict(rows, data)), size=8.5)
    tight = {id(r) for r in tightest([r for r in rows if r.passed is True])}
    body = []
    for r in rows:
        flag = "FAIL" if r.passed is False else ("not evaluated" if r.passed is None else
                                                 ("pass, tightest" if id(r) in tight else "pass"))
        body.append([_row_label(r), claim_value_text(r) if r.value is not None else "not stored", threshold_text(r),
                     _margin_text(r), flag])
    doc.table("Scoreboard: the claims of sec. 4.1 on the paper run", ["claim", "value", "threshold", "margin",
                                                                       "result"], body, (60, 27, 30, 32, 21), size=7,
              bookmark=None, keep=False, compact=True)
    res = fig_mod.key_figure(data.timeseries, data.scenario, data.parameters)
    path = figdir / "key.svg"
    res.figure.savefig(path, format="svg")
    inline_svg_uses(path)
    doc.figure(path, "Key figure. The transport past the two obstacles seen from above: object centre and vehicle "
               "tracks, the swarm drawn at its closest approach to each obstacle.", max_height=50)
    pdf.set_font("dejavu", "B", 9.5)
    pdf.cell(0, 5, "Departures from the paper that matter", new_x="LMARGIN", new_y="NEXT")
    doc.para("\n".join(f"- {d.title}: {departure_package_text(d, short=True)}." for d in DEPARTURES), size=7.5)
    pv = data.provenance
    run = next((d for d in data.dated if d.label == "paper run: metrics"), None)
    doc.para(f"Provenance: package {pv.get('package_version', '-')}, commit {str(pv.get('git_commit', '-'))[:12]}, "
             f"Exudyn {pv.get('exudyn_version', '-')}, tables sha256 {str(pv.get('parameters_sha256', '-'))[:12]}; "
             f"paper run written {inp_when(run)} by `{run.command if run else '-'}`"
             + ("; STALE, see Appendix C" if run is not None and run.is_stale else "") + ".", size=7.5)


def inp_when(rec) -> str:
    from study.analysis.inputs import utc_text
    return utc_text(rec.written) if rec is not None else "-"


def _claims_section(doc: _Doc, data: ReportData, rows: list):
    doc.heading("The claims of sec. 4.1", new_page=True)
    n_pass = sum(r.passed is True for r in rows)
    doc.para("The paper reports its results as statements about its figures, without numbers to match. Each "
             "statement is therefore turned into a metric of the stored run and a threshold; the threshold is this "
             f"package's reading, given with its reason. {n_pass} of {len(rows)} rows pass. The same rows are "
             "asserted by the package's tests.")
    body = []
    seen = set()
    for r in rows:
        body.append([r.claim if r.group not in seen else "(same claim)", r.metric,
                     claim_value_text(r) if r.value is not None else "not stored", threshold_text(r), _margin_text(r),
                     CLAIM_FIGURE.get(r.group, "-"), r.status])
        seen.add(r.group)
    doc.table("The paper's statements and the reproduced values", ["statement (own words)", "metric", "value",
                                                                    "threshold", "margin", "figure", "result"], body,
              (44, 42, 20, 20, 20, 13, 11), size=7, bookmark="Claims table")
    lines = []
    seen = []
    for r in rows:
        if r.group in seen:
            continue
        seen.append(r.group)
        lines.append(f"- {CLAIM_SHORT.get(r.group, r.group)}: {_sup(r.basis)}.")
    doc.heading("Why these thresholds", level=1)
    doc.para("\n".join(lines), size=8)
    doc.heading("Metrics outside the claims", level=1)
    doc.para("The metrics below are stored with the run but no claim of the paper covers them; some look bad and "
             "are shown for that reason.", size=8.5)
    doc.table(None, ["metric", "value", "reading"], outside_rows(data.metrics, data.parameters), (62, 38, 70), size=7)


def outside_rows(m: dict, p) -> list[list[str]]:
    """Stored metrics that no claim covers, each with its unit and a reading."""
    def v(key):
        return (m.get(key) or {}).get("value")
    out = []
    e = v("estimation_error") or {}
    readings = {"obstacle_vectors": "no claim on this one", "world_position": "the claim checks the rms only",
                "vehicle_end_effector": "grasp geometry",
                "swarm_vector": "what the swarm potential used, against the true vehicle minus the planned G_d"}
    for key, label in (("obstacle_vectors", "obstacle vectors"), ("world_position", "world position"),
                       ("swarm_vector", "vehicle to G_d"), ("vehicle_end_effector", "vehicle to end-effector")):
        if key in e:
            out.append([f"estimation error, {label} (rms / max)", f"{_fmt(e[key]['rms'])} / {_fmt(e[key]['max'])} m",
                        readings[key]])
    acc = v("max_vehicle_acceleration_startup")
    if acc is not None:
        moving = v("max_vehicle_acceleration")
        more = ("larger: the start-up transient" if moving is not None and acc > 1.05 * moving else
                "the same: no start-up transient shows")
        out.append(["largest vehicle acceleration over the whole run", f"{_fmt(acc)} m/s²",
                    f"the smoothness claim is judged from the start of the desired motion (t_start) on, where it is "
                    f"{_fmt(moving)} m/s²; over the whole run it is {more}"])
    fd = v("final_distance_to_gd")
    if fd:
        R = float(p.vehicle_vehicle.R)
        out.append(["final distance to G_d, farthest vehicle", f"{_fmt(max(fd), 4)} m",
                    f"against R = {R:g} m (Table 1): margin {_fmt(R - max(fd))} m"])
    dmin = v("min_vehicle_vehicle_distance")
    if dmin is not None:
        dc = float(p.vehicle_vehicle.d_c)
        out.append(["closest vehicle pair", f"{_fmt(dmin, 4)} m", f"against d_c = {dc:g} m (Table 1), below which the "
                    f"collision potential acts: margin {_fmt(dmin - dc)} m"])
    at = v("arrival_time")
    if at is not None:
        out.append(["arrival time", f"{_fmt(at)} s", "from then on every vehicle stays within R of the final G_d"])
    ce = v("control_effort")
    if ce is not None:
        out.append(["control effort", f"{_fmt(ce)} N", "time mean of each vehicle's largest thruster command"])
    return out


def _departures_section(doc: _Doc, data: ReportData):
    doc.heading("Departures from the paper", new_page=True)
    doc.para("Where the package departs from the paper's set-up in a way that decides results, the departure is "
             "listed with the paper's statement, the package's choice (read from the tables, with its reason there) "
             "and its measured effect where a stored study or check measures it.")
    body = [[d.title, d.paper, departure_package_text(d), departure_effect(d, data)] for d in DEPARTURES]
    doc.table(None, ["item", "the paper", "this package", "measured effect"], body, (22, 42, 50, 56), size=7)
    doc.para("The reasons for each choice are in the 'source' column of the rows named: "
             + "; ".join(f"{d.title}: " + ", ".join(d.refs) for d in DEPARTURES) + ".", size=7.5)


def _scenario_model_page(doc: _Doc, data: ReportData, figdir: Path):
    """The scenario and the model on one page."""
    from study.analysis.metrics import n_vehicles
    sc = data.scenario
    p = data.parameters
    doc.heading("Scenario and model", new_page=True)
    tr = sc.trajectory
    n = n_vehicles(data.timeseries)
    c = model_counts(p, n)
    sim = p.simulation
    rows = [["scenario", f"{sc.name}: {sc.description}"], ["duration, seed", f"{sc.duration:g} s, seed {sc.seed}"],
            ["estimation, noise", f"{sc.estimation}, {'on' if sc.noise else 'off'}"],
            ["desired path G_d", f"{list(map(float, tr.start))} m to {list(map(float, tr.end))} m at {tr.speed:g} m/s "
                                 f"from t = {tr.t_start:g} s"]]
    for k, o in enumerate(sc.obstacles, start=1):
        rows.append([f"obstacle {k}", f"sphere, centre {list(map(float, o.centre))} m, radius {o.radius:g} m"])
    rows += [["multibody", f"{c['bodies']} rigid bodies ({c['vehicles']} vehicles, {c['links']} arm links, 1 object), "
                           f"{c['revolute_joints']} revolute joints, {c['grasps']} welded grasps: {c['dof']} degrees of "
                           f"freedom ({c['coordinates']} coordinates, {c['constraints']} constraints)"],
             ["vehicle", f"hull {p.vehicle.length:g} x {p.vehicle.breadth:g} x {p.vehicle.height:g} m (Table 5), "
                         f"{c['links'] // n}-link arm (Tables 6-7)"],
             ["object", f"{p.object.length:g} x {p.object.breadth:g} x {p.object.height:g} m (Table 8)"],
             ["solver", f"{SOLVER['integrator']}, h = {sim.step:g} s, spectral radius {sim.spectral_radius:g}; "
                        f"{SOLVER['linear_solver']}, {SOLVER['newton']}; control period {p.control.dt:g} s"]]
    doc.table(None, ["item", "value"], rows, (32, 138), size=7.5)
    fig = schematic_figure(data.timeseries, data.scenario, p)
    path = figdir / "schematic.svg"
    fig.savefig(path, format="svg")
    inline_svg_uses(path)
    doc.figure(path, "Fig. M1. The swarm and the object at t = 0 from above, drawn from the stored initial "
               "configuration and the tables; vehicle numbers at the hull centres.", max_height=100)
    doc.para("Not modelled (each with what stands in its place in Limitations): "
             + ", ".join(a.lower() for a, _, _ in NOT_MODELLED) + ".", size=7.5)


def _figures_section(doc: _Doc, data: ReportData, figdir: Path):
    doc.heading("Figures of the paper, reproduced", new_page=True)
    doc.para("Every figure is drawn from the stored time series of the paper run; the numbers are the paper's. "
             "Figs. 5-7 (the potentials' shapes) are in Appendix A.")
    for f in draw_paper_figures(data, figdir, numbers=range(15, 29)):
        n = f["number"]
        doc.figure(f["path"], f"Fig. {n}. {f['title']}. {f['sentence']}", bookmark=f"Fig. {n}", max_height=150)
    doc.heading("Diagnostic figures", new_page=True)
    doc.para("Quantities the paper does not plot, drawn from the same stored run: what the claims are judged on.")
    for res, label, caption in diagnostic_figures(data):
        path = figdir / f"diag_{label}.svg"
        res.figure.savefig(path, format="svg")
        inline_svg_uses(path)
        doc.figure(path, f"Fig. {label}. {caption}", bookmark=f"Fig. {label}", max_height=130)
    _stills(doc, data, figdir)


def diagnostic_figures(data: ReportData) -> list:
    """(FigureResult, label, caption) of the diagnostic figures, from the stored run (metrics' series)."""
    from study.analysis import figures as fig_mod
    from study.analysis import metrics as met
    from study.analysis import tolerances as tol
    df, sc, p = data.timeseries, data.scenario, data.parameters
    t = df.t.to_numpy(float)
    out = []
    pairs = met.pair_distances(df)
    dev = {f"pair {k}": 100.0 * (d - d[0]) for k, d in pairs.items()}
    limit = 100.0 * tol.FORMATION_DEVIATION_FRACTION * min(d[0] for d in pairs.values())
    out.append((fig_mod.series_figure(t, [{"series": dev, "ylabel": "d_ij(t) - d_ij(0) [cm]", "ncol": 3,
                                           "hline": (limit, f"claim threshold {limit:.1f} cm")}], height=3.0,
                                      name="formation"),
                "D1", "Deviation of every inter-vehicle distance from its initial value; the formation claim's "
                      "threshold (3 % of the shortest initial distance) as the dashed line, its negative not drawn."))
    r_hull = met.hull_bounding_radius(p)
    panels = []
    for k, ob in enumerate(sc.obstacles, start=1):
        c = met.obstacle_clearance_series(df, ob.centre, ob.radius) - r_hull
        oc = met.object_obstacle_clearance(df, p, ob.centre, ob.radius)
        series = {f"hull {i + 1}": c[:, i] for i in range(c.shape[1])}
        series["object box"] = oc
        panels.append({"series": series, "ylabel": f"clearance to obstacle {k} [m]", "hline": (0.0, "contact"),
                       "ylim": (-0.5, 8.0), "ncol": 3})
    if panels:
        out.append((fig_mod.series_figure(t, panels, name="clearance"), "D2",
                    "Clearance of each vehicle's hull (its bounding sphere) and of the object's box to each obstacle's "
                    "surface; the axis is cut at 8 m to show the passes."))
    n = met.n_vehicles(df)
    werr = met.world_position_error_series(df)
    nb = {f"vehicle {i}": df[f"v{i}_dnb_err"].to_numpy(float) for i in range(1, n + 1)}
    out.append((fig_mod.series_figure(t, [
        {"series": {f"vehicle {i + 1}": werr[:, i] for i in range(n)}, "ylabel": "world position error [m]",
         "ncol": 4},
        {"series": nb, "ylabel": "largest neighbour-vector error [m]", "ncol": 4}], name="estimation"),
        "D3", "Estimation errors against time: each vehicle's estimated world position against the truth (top) and "
              "the largest error of its neighbour distance vectors (bottom; eq. 16-18)."))
    if data.network_log is not None and len(data.network_log):
        out.append((fig_mod.acoustic_schedule(data.network_log), "D4",
                    "The acoustic schedule from the network log of the run: every frame sent by sender and kind over "
                    "the first minute (top) and the frames sent per minute over the run (bottom)."))
    return out


def _stills(doc: _Doc, data: ReportData, figdir: Path):
    """Still frames of the swarm with its arms at each obstacle (the replay's matplotlib renderer)."""
    from study.analysis import replay
    try:
        run = replay.load_run(paths.PAPER_DIR)
    except Exception as exc:                               # a stale or partial run: say why, draw no stills
        why = str(exc).replace(str(paths.REPORTS_DIR), "reports").replace(str(paths.PROJ_ROOT) + "/", "")
        doc.para(f"Still frames: not drawn ({why}).", size=8)
        return
    instants = [k for k in replay.key_instants(run) if k[0].startswith("obstacle")]
    scene = replay.build_scene(run, rows=[r for _, r, _ in instants])
    index = {int(r): f for f, r in enumerate(scene.rows)}
    for k, (name, row, caption) in enumerate(instants, start=1):
        res = replay.draw_still(scene, index[row], "above", caption=caption)
        from study.analysis.figures import PRINT_WIDTH_IN
        w, h = replay.STILL_SIZE_PX
        res.figure.set_size_inches(PRINT_WIDTH_IN, PRINT_WIDTH_IN * h / w)   # fonts print at their size
        path = figdir / f"still_{name}.png"
        res.figure.savefig(path, dpi=200)
        doc.figure(path, f"Fig. S{k}. The swarm with its arms at its {caption}; seen from above.",
                   bookmark=f"Fig. S{k}", max_height=110)


def _dt_text(seconds) -> str:
    if seconds is None:
        return "-"
    s = float(seconds)
    return f"{s / 60:.0f} min" if s >= 120 else f"{s:.0f} s"


def _studies_section(doc: _Doc, data: ReportData):
    from study.sweeps import size as size_mod
    from study.sweeps.spec import StudyError, load_study
    doc.heading("Robustness and studies", new_page=True)
    doc.para("Every shipped study (params/studies/), full and quick tier. `make all` runs each quick tier; "
             "`make sweep STUDY=NAME` runs the full one. Times are the study files' estimates for this 2-core "
             "machine with 2 workers, and the measured wall time of what is stored.")
    body = []
    for name in data.study_defs:
        try:
            full, quick = load_study(name), load_study(name, quick=True)
        except StudyError as exc:
            body.append([name, f"cannot be loaded: {exc}", "-", "-", "-", "-"])
            continue
        stored = [s for s in data.studies if s.base == name]
        st = "; ".join(f"{s.tier}: {s.summary.get('n_done', '-')}/{s.summary.get('n_cases', '-')} in "
                       f"{_dt_text(s.summary.get('wall_time_s'))}" for s in stored) or "none stored"
        body.append([name, full.question, full.design.kind,
                     f"{size_mod.n_cases(full)} / {size_mod.n_cases(quick)}",
                     f"{_dt_text(full.expected_wall_time_s)} / {_dt_text(quick.expected_wall_time_s)}", st])
    doc.table("Shipped studies", ["study", "question", "design", "cases full / quick", "expected full / quick",
                                  "stored (cases done, wall time)"], body, (18, 70, 14, 18, 20, 30), size=6.8)
    _seeds_section(doc, data)
    for s in sorted(data.studies, key=lambda s: (s.base not in data.study_defs, s.base, s.tier)):
        _one_study(doc, s)


def _seeds_section(doc: _Doc, data: ReportData):
    """The spread of the claims over seeds, when a Monte Carlo seeds study is stored.

    Reads the study's ``analysis/passrates.csv`` (claim, runs, passed, rate and its 95 % Wilson interval) and
    ``analysis/margins.csv`` (the least row's margin per run: min, median, max, in the claim's unit), as the
    ``montecarlo`` analysis writes them; without them, the spread of the stored metrics over the seeds."""
    import pandas as pd
    s = _study(data, "seeds")
    if s is None:
        doc.para("Spread over seeds: no seeds study is stored, so every claim above rests on one seed of one "
                 "scenario (`make sweep STUDY=seeds` runs it).", size=8.5)
        return
    doc.heading(f"The claims over seeds (study {s.name})", level=1)
    an = s.folder / "analysis"
    rates = margins = None
    try:
        rates = pd.read_csv(an / "passrates.csv")
        margins = pd.read_csv(an / "margins.csv")
    except (OSError, ValueError):
        pass
    if rates is not None and len(rates):
        pts = rates[rates.level == "point"] if "level" in rates.columns else rates
        mg = {} if margins is None else {r.claim: r for r in margins.itertuples()}
        body = []
        for r in pts.itertuples():
            m = mg.get(r.claim)
            spread = (f"{_fmt(m.min)} / {_fmt(m.median)} / {_fmt(m.max)} {unit_text(str(m.unit))}"
                      if m is not None else "-")
            body.append([CLAIM_SHORT.get(r.claim, "every claim (mission)" if r.claim == "mission" else r.claim),
                         f"{int(r.passed)} of {int(r.n)}", f"{100 * r.rate:.0f} % ({100 * r.low:.0f}-{100 * r.high:.0f} %)",
                         spread])
        doc.table(None, ["claim", "runs passed", "pass rate (95 % Wilson interval)", "margin min / median / max"],
                  body, (62, 24, 42, 42), size=7)
        return
    if s.results is None:
        doc.para("The seeds study is stored without results.", size=8.5)
        return
    df = s.results[s.results.status == "done"]
    rows = []
    for m in [m for m in s.summary.get("metrics", []) if m in df.columns]:
        x = df[m].astype(float)
        x = x[np.isfinite(x)]
        if len(x):
            rows.append([m, str(len(x)), _fmt(float(x.min())), _fmt(float(np.median(x))), _fmt(float(x.max())),
                         unit_text(_metric_unit(m))])
    doc.table(None, ["metric", "seeds", "min", "median", "max", "unit"], rows, (74, 14, 22, 22, 22, 16), size=7)


def factor_axis(f: dict) -> str:
    unit = f.get("unit") or ""
    return f"{f['name']} [{unit}]" if unit else f["name"]


def _unit_suffix(unit: str) -> str:
    """' m/s' after a level; nothing for a dimensionless factor ('1', or '1 (1 closed box, ...)')."""
    unit = (unit or "").strip()
    return "" if not unit or unit == "1" or unit.startswith("1 ") else f" {_sup(unit)}"


def _sup(unit: str) -> str:
    """Powers in a unit as superscripts: 'N m^2' -> 'N m²'."""
    return unit.replace("^2", "²").replace("^3", "³")


def study_answer(s: StudyData) -> list[str]:
    """Sentences answering a stored study's question with numbers, naming every factor.

    * a limit (``[limit]``): where the metric falls below its bound, for every level of the other factors,
      saying when the limit lies below or above the tested range;
    * a search (optuna): the best feasible gains against the paper's, and the metrics of both;
    * sensitivity indices (Morris mu*, Sobol ST): every factor with its index, largest first;
    * otherwise (grid, one at a time): the mean of the question's metric at each level of every factor,
      levels sorted by value, from the analysis' level rows (which hold the base case at the paper's level)
      or the results table.
    """
    sm = s.summary
    factors = sm.get("factors", [])
    names = [f["name"] for f in factors]
    metrics = sm.get("metrics", [])
    units = {f["name"]: _unit_suffix(f.get("unit", "")) for f in factors}
    out = []
    lim = [r for r in s.indices if r.get("statistic") == "first_below"]
    if lim and sm.get("limit"):
        spec = sm["limit"]
        along = spec["along"]
        fa = next((f for f in factors if f["name"] == along), {})
        levels = sorted(float(v) for v in (fa.get("values") or []))
        parts = []
        for r in lim:
            label = r["factor"].split("(", 1)[-1].rstrip(")")
            x = float(r["value"]) if r.get("value") not in (None, "") else float("nan")
            u = units.get(along, "")
            if not math.isfinite(x):
                parts.append(f"{label}: above the tested range (not below at any {along} up to "
                             f"{_fmt(levels[-1]) if levels else '-'}{u})")
            elif levels and x <= levels[0]:
                parts.append(f"{label}: at or below the tested range (below already at the lowest {along}, "
                             f"{_fmt(x)}{u})")
            else:
                parts.append(f"{label}: from {along} = {_fmt(x)}{u}")
        out.append(f"Limit: {spec['metric']} falls below {_fmt(spec['below'])} - " + "; ".join(parts) + ".")
    best = {r["factor"]: r for r in s.indices if r.get("metric") == "gain" and r.get("statistic") == "best"}
    if best:
        paper = {r["factor"]: r for r in s.indices if r.get("metric") == "gain" and r.get("statistic") == "paper"}
        out.append("Best feasible trial: " + ", ".join(
            f"{n} = {_fmt(float(best[n]['value']))}{units.get(n, '')} (paper {_fmt(float(paper[n]['value']))})"
            for n in names if n in best and n in paper) + ".")
        vals = {(r["factor"], r["metric"]): float(r["value"]) for r in s.indices if r.get("statistic") == "value"
                and r.get("factor") in ("(best trial)", "(paper gains)")}
        parts = [f"{m} {_fmt(vals[('(best trial)', m)])} against {_fmt(vals[('(paper gains)', m)])}"
                 for m in metrics if ("(best trial)", m) in vals and ("(paper gains)", m) in vals]
        if parts:
            out.append("Best trial against the paper's gains: " + "; ".join(parts) + ".")
        return out
    stat = _main_statistic([r for r in s.indices if r.get("factor") in names])
    if stat in ("ST", "mu_star", "S1"):
        for m in metrics[:3]:
            vals = []
            for r in s.indices:
                if r.get("statistic") == stat and r.get("metric") == m and r.get("factor") in names:
                    try:
                        vals.append((float(r["value"]), r["factor"]))
                    except (TypeError, ValueError):
                        pass
            if vals:
                vals.sort(key=lambda t: -abs(t[0]) if math.isfinite(t[0]) else 0)
                out.append(f"For {m}, the factors by {stat}: " + ", ".join(f"{n} {_fmt(v)}" for v, n in vals) + ".")
        return out
    m = sm["limit"]["metric"] if sm.get("limit") else (metrics[0] if metrics else None)
    if m is None:
        return out
    level_rows = {}
    for r in s.indices:
        if r.get("metric") == m and r.get("statistic") == "value" and "=" in r.get("factor", "") \
                and "," not in r["factor"]:
            name, lvl = r["factor"].split("=", 1)
            if name in names:
                level_rows.setdefault(name, []).append((lvl, float(r["value"])))
    parts = []
    df = s.results
    ok = None if df is None else (df[df.status == "done"] if "status" in df.columns else df)
    for f in factors:
        col = f["name"]
        if col in level_rows:
            pairs = level_rows[col]
        elif ok is not None and col in ok.columns and m in ok.columns:
            g = ok.groupby(col)[m].mean()
            pairs = [(_level(k), float(v)) for k, v in g.items()]
        else:
            continue
        pairs = sorted(pairs, key=lambda kv: _sort_key(kv[0]))
        parts.append(f"{col}: " + ", ".join(f"{_fmt(v)} at {k}{units.get(col, '')}" for k, v in pairs))
    if parts:
        out.append(f"Mean {m} [{unit_text(_metric_unit(m))}] at each level of every factor (the others at their "
                   f"base values or averaged over their levels): " + "; ".join(parts) + ".")
    return out


def _metric_unit(m: str) -> str:
    from study.analysis.metrics import metric_unit
    return metric_unit(m) or "1"


def _sort_key(v):
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


def _level(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, float, np.number)):
        return _fmt(float(v))
    return str(v)


def _one_study(doc: _Doc, s: StudyData):
    sm = s.summary
    title = f"Study {s.base}" + (" (quick tier)" if s.tier == "quick" else "")
    doc.heading(title, level=1)
    doc.para(f"Question: {sm.get('question', '-')}", size=8.5)
    doc.para(f"Design: {sm.get('design', '-')}; scenario {sm.get('scenario', '-')}"
             + (f", {_fmt(sm.get('duration'))} s per case" if sm.get("duration") else "")
             + f"; {sm.get('n_done', '-')} of {sm.get('n_cases', '-')} cases done, {sm.get('n_failed', 0)} failed; "
               f"seeds {', '.join(str(x) for x in sm.get('seeds') or []) or 'the scenario seed'}; wall time "
               f"{_dt_text(sm.get('wall_time_s'))} (expected {_dt_text(sm.get('expected_wall_time_s'))})."
             + ("" if sm.get("completed") else " The study is not complete."), size=8.5)
    facs = [[f.get("name", "-"), _fmt(f.get("low")) + " .. " + _fmt(f.get("high")) if f.get("values") is None else
             ", ".join(_level(v) for v in _sorted_levels(f["values"])), _sup(f.get("unit", "") or "-"),
             _level(f.get("paper")) if f.get("paper") is not None else "-"] for f in sm.get("factors", [])]
    doc.table(None, ["factor", "range or levels", "unit", "paper"], facs, (30, 80, 35, 25), size=7)
    answer = study_answer(s) if s.analysed or s.results is not None else []
    if not s.analysed:
        doc.para(f"Not analysed yet: run `make analyze STUDY={s.base}`" + (" with --quick" if s.tier == "quick" else "")
                 + ", then rebuild the report.", size=8.5)
    if answer:
        doc.para("Answer: " + " ".join(answer), size=8.5)
    elif s.analysed:
        doc.para("Answer: no finite result is stored for its metrics.", size=8.5)
    for k, f in enumerate(s.figures, start=1):
        if f.get("path") is None:
            continue
        doc.figure(f["path"], f"Fig. {s.base}-{k}. {f.get('caption', '')}", max_height=120)


def _sorted_levels(values):
    try:
        return sorted(values, key=float)
    except (TypeError, ValueError):
        return list(values)


#: Benchmark quantities printed in the performance section: key -> (label, unit or format).
BENCH_QUANTITIES = {
    "rtf_full": ("full paper scenario, simulated per wall second", "x real time"),
    "rtf_bare": ("bare multibody (no fluid, no agents), simulated per wall second", "x real time"),
    "cost_ratio": ("cost of the full scenario over the bare multibody", "(ratio)"),
    "simulated_time": ("simulated time of the benchmark run", "s"),
    "wall_full": ("wall time of the full run", "s"),
    "n_scaling_ratio_8_4": ("cost with 8 vehicles over 4", "(ratio)"),
}
_SPLIT_LABELS = {"solver": "solver (Exudyn)", "fluid": "fluid loads", "agents": "vehicles' software and world",
                 "recording": "recording", "other": "other"}


def _performance_section(doc: _Doc, data: ReportData, figdir: Path):
    doc.heading("Performance", new_page=True)
    pv = data.provenance
    sim, wall = _first(pv, "simulated_time_s", "simulated_time"), _first(pv, "wall_time_s", "wall_time")
    job = (data.summary or {}).get("job_wall_time_s")
    rate = f"{sim / wall:.1f}" if sim and wall else "-"
    b = data.bench.get("scenario")
    text = (f"The paper run: {_fmt(sim)} s simulated in {_fmt(wall)} s of wall time for the simulation alone, "
            f"{rate} x real time" + (f"; the whole `reproduce` command (run, metrics, 17 figures and the animation) "
                                     f"took {_fmt(job)} s, {sim / job:.1f} x real time" if job and sim else "") + ".")
    if b:
        text += (f" The benchmark of the same scenario ran {_fmt(b.get('simulated_time'))} s at "
                 f"{_fmt(b.get('rtf_full'))} x real time. The two differ because they measure different spans "
                 "(the run's rate counts the whole mission from the settled start, the benchmark a stretch after a "
                 "warm-up of the same length) and were measured at different times on a shared 2-core machine; "
                 "only ratios measured within one benchmark run compare.")
    if not b:
        text += (" No benchmark is stored, so where the time goes is not shown: `make bench` (about 5 min) times the "
                 "solver, fluid loads, the vehicles' software and recording apart, and the cost with 4, 6 and 8 "
                 "vehicles.")
    doc.para(text, size=8.5)
    if b:
        rows = [[label, f"{_fmt(b[k])} {unit}"] for k, (label, unit) in BENCH_QUANTITIES.items() if k in b]
        for n, v in sorted((b.get("n_scaling") or {}).items(), key=lambda kv: int(kv[0])):
            rows.append([f"wall time per simulated second, {n} vehicles", f"{_fmt(v)} s/s"])
        doc.table("Benchmark of the paper scenario", ["quantity", "value"], rows, (110, 60), size=7.5)
        split = b.get("split_seconds") or {}
        if split:
            from study.analysis import figures as fig_mod
            res = fig_mod.time_split_chart(split, {k: _SPLIT_LABELS.get(k, k) for k in split},
                                           b.get("split_detail_seconds") or {})
            path = figdir / "time_split.svg"
            res.figure.savefig(path, format="svg")
            inline_svg_uses(path)
            doc.figure(path, f"Fig. P1. Where the wall time of the benchmark's {_fmt(b.get('simulated_time'))} s of "
                       "the paper scenario goes, by part of the run (seconds).", max_height=70)
    for name, bb in data.bench.items():
        if name == "scenario":
            continue
        rows = [[k.replace("_", " "), _fmt(v)] for k, v in bb.items()
                if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if rows:
            doc.table(f"Benchmark '{name}' (as stored; the names are the file's keys)", ["quantity", "value"], rows,
                      (110, 60), size=7)


def _limitations(doc: _Doc, data: ReportData, assumed: list, claim_rows: list):
    doc.heading("Limitations", new_page=True)
    total = sum(n for _, n, _, _ in assumed)
    n_ass = sum(a for _, _, a, _ in assumed)
    doc.para(f"What the paper leaves out was assumed in its place: {n_ass} of the {total} rows of the package's own "
             f"parameter tables are marked 'assumed', each with its reason (Appendix B).", size=8.5)
    doc.table("Not modelled", ["item", "what the package does"], [[a, b] for a, b, _ in NOT_MODELLED], (30, 140),
              size=7.5)
    bad = [r for r in claim_rows if r.passed is not True]
    one_seed = not any(s.base == "seeds" for s in data.studies)
    lines = []
    if bad:
        lines.append("Claims the stored run does not meet or could not evaluate: "
                     + "; ".join(f"{_row_label(r)} ({r.status})" for r in bad) + ".")
    lines.append("The claims are checked on one run" + (" of one seed" if one_seed else "") + " of one scenario; "
                 "the studies above say how far they carry to other gains, speeds, sensors and networks.")
    lines.append("The thresholds are this package's readings of the paper's words (their reasons are given with the "
                 "claims); a different reading moves the verdict, not the stored numbers.")
    quick = [s.base for s in data.studies if s.tier == "quick"]
    if quick:
        lines.append("Quick tiers (" + ", ".join(sorted(quick)) + ") use fewer or shorter cases than the full "
                     "studies: their answers are rough, and the full tier (`make sweep STUDY=NAME`) is the one to "
                     "quote.")
    doc.para("\n".join(f"- {x}" for x in lines), size=8.5)
    readings = []
    for number, (fname, _) in PAPER_TABLES.items():
        if number == 4:
            continue
        for r in read_csv_table(paths.PARAMS_DIR / fname):
            note = r["note"].lower()
            if "assumed" in note or "approximate" in note or ("printed" in note and '"' in note):
                readings.append([f"Table {number}", r["symbol"], r["value"] + " " + r["unit"], r["note"]])
    if readings:
        doc.table("Values of the paper's own tables that had to be read (approximate, printed differently, or "
                  "with a unit assumed)", ["table", "symbol", "value", "reading"], readings, (18, 22, 22, 108), size=7)


def _appendix_tables(doc: _Doc, data: ReportData, figdir: Path):
    doc.heading("Appendix A. Tables 1-8 and Figs. 5-7 of the paper", new_page=True, numbered=False)
    _paper_tables(doc, data)
    for f in draw_paper_figures(data, figdir, numbers=(5, 6, 7)):
        n = f["number"]
        doc.figure(f["path"], f"Fig. {n}. {f['title']}. {f['sentence']}", bookmark=f"Fig. {n}", max_height=120)


#: Assumed rows whose reason is printed in full (they bear on the departures or the claims).
MATTERING = {ref for d in DEPARTURES for ref in d.refs}


def _short_reason(text: str, limit: int = 150) -> str:
    text = text.strip()
    if len(text) <= limit:
        return text
    cut = text[:limit]
    k = max(cut.rfind("; "), cut.rfind(". "), cut.rfind(", "))
    return (cut[:k] if k > 60 else cut.rstrip()) + " …"


def _assumed_appendix(doc: _Doc, n_vehicles: int = 4) -> list[tuple[str, int, int, list[str]]]:
    """Every value not printed in the paper, with its source; reasons in full for the rows that matter."""
    doc.heading("Appendix B. Assumed and sourced values", new_page=True, numbered=False)
    doc.para("Every number the paper does not give lives in the package's tables with its source. Rows marked "
             "'assumed' carry the reason for the value; it is printed in full for the rows the departures name, "
             "shortened (…) elsewhere, and always complete in the table file named.", size=8.5)
    paper_files = {f for f, _ in PAPER_TABLES.values()}
    summary = []
    for path in sorted(paths.PARAMS_DIR.glob("*.csv")):
        if path.name in paper_files:
            continue
        rows = read_csv_table(path)
        if not rows:
            continue
        if "symbol" not in rows[0]:
            keys = list(rows[0])
            doc.table(path.name, keys, [[r[k] for k in keys] for r in rows], tuple([170 / len(keys)] * len(keys)),
                      size=7, bookmark=path.name)
            continue
        body, assumed = [], []
        for r in rows:
            st = _status(r["source"])
            if st == "assumed":
                assumed.append(r["symbol"])
            src = re.sub(r"^assumed:\s*", "", r["source"].strip()) if st == "assumed" else r["source"]
            if f"{path.name}:{r['symbol']}" not in MATTERING:
                src = _short_reason(src)
            body.append([r["symbol"], r["value"], r["unit"], st, src])
        if path.name == "grasps.csv":
            body = _grasps_in_use(body, n_vehicles)
        doc.table(f"{path.name}: {len(assumed)} of {len(rows)} rows assumed",
                  ["symbol", "value", "unit", "status", "source or reason"], body, (31, 15, 16, 17, 91), size=7,
                  bookmark=path.name)
        summary.append((path.name, len(rows), len(assumed), assumed))
    return summary


def _grasps_in_use(body, n_vehicles: int):
    """The grasp rows of the vehicles the run has (gK_* for K <= n), plus one line counting the others."""
    def used(sym):
        m = re.match(r"g(\d+)_", sym) or re.match(r"n(\d+)_v", sym)     # a vehicle's grasp, or a larger layout
        return m is None or int(m.group(1)) <= n_vehicles
    keep = [b for b in body if used(b[0])]
    if len(keep) < len(body):
        keep.append(["(others)", "-", "-", "-", f"{len(body) - len(keep)} rows for vehicles {n_vehicles + 1} and up "
                                               f"(layouts of larger swarms), not used by the paper run"])
    return keep


def _provenance_appendix(doc: _Doc, data: ReportData):
    from study.analysis.inputs import utc_text
    doc.heading("Appendix C. Provenance and the stored inputs", new_page=True, numbered=False)
    pv = data.provenance
    rows = [["package version", pv.get("package_version", "-")], ["git commit", pv.get("git_commit", "-")],
            ["Exudyn version", pv.get("exudyn_version", "-")],
            ["parameter digest (sha256)", pv.get("parameters_sha256", "-")],
            ["scenario", f"{pv.get('scenario', '-')} ({pv.get('scenario_file', '-')})"], ["seed", pv.get("seed", "-")],
            ["estimation, noise", f"{pv.get('estimation', '-')}, {pv.get('noise', '-')}"],
            ["date of the run", _run_date(pv, paths.PAPER_DIR / "metrics.json")]]
    doc.table("The paper run", ["item", "value"], rows, (45, 125), size=7.5)
    now = data.parameters.digest()
    if now != pv.get("parameters_sha256"):
        doc.para(f"Warning: today's parameter tables have digest {now[:12]}, not the {str(pv.get('parameters_sha256'))[:12]} "
                 "stored with the run. The tables printed are today's; the results are those of the stored run.",
                 style="B", size=8.5)
    stale = [d for d in data.dated if d.is_stale]
    doc.para(f"Every stored input the report read, when it was written (UTC) and by which command; "
             f"{len(stale)} of {len(data.dated)} are older than the tables or the code they describe (STALE: rerun "
             "the command).", size=8.5)
    body = [[d.label, _rel(d.path), utc_text(d.written), d.command,
             ("STALE: " + "; ".join(d.stale)) if d.stale else "current"] for d in data.dated]
    doc.table("Stored inputs", ["input", "file", "written", "command", "check"], body, (30, 36, 22, 34, 48), size=6.8,
              bookmark="Stored inputs")


def _files_appendix(doc: _Doc, data: ReportData):
    doc.heading("Appendix D. Index of the result files", new_page=True, numbered=False)
    rows = []
    root = paths.REPORTS_DIR

    def add(p: Path, what: str):
        if p.exists():
            size = sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) if p.is_dir() else p.stat().st_size
            rows.append([str(p.relative_to(root)) + ("/" if p.is_dir() else ""), what, f"{size / 1e6:.2f} MB"])
    add(paths.PAPER_DIR / "metrics.json", "metrics of the paper run, with its provenance")
    add(paths.PAPER_DIR / "timeseries.csv", "time series of the paper run, one row per control period")
    add(paths.PAPER_DIR / "network_log.csv", "every acoustic frame of the paper run")
    add(paths.PAPER_DIR / "summary.json", "how the paper run was made")
    add(paths.FIGURES_DIR, "the paper's figures as PNG and PDF, and the top-view animation")
    add(paths.STEPCHECK_DIR / "summary.json", "the step-size check")
    for name in data.bench:
        add(paths.BENCH_DIR / f"{name}.json", f"benchmark '{name}'")
    for s in data.studies:
        add(s.folder / "results.csv", f"study {s.name}: one row per case")
        add(s.folder / "analysis", f"study {s.name}: indices, figures, findings")
    doc.table(None, ["file or folder (under reports/)", "what", "size"], rows, (70, 80, 20), size=7)


# ----------------------------------------------------------------------------------------------
# entry point
# ----------------------------------------------------------------------------------------------
def build(out: Path | None = None, verbose: bool = True) -> Path:
    """Build the report from the stored results; write it atomically to ``out`` (default REPORT_PDF).

    Raises :class:`ReportInputError` (nothing written) when a stored input is missing.
    """
    import logging
    import matplotlib
    matplotlib.use("Agg")
    t0 = time.perf_counter()
    data = gather()
    out = Path(out) if out is not None else paths.REPORT_PDF
    date = _run_date(data.provenance, paths.PAPER_DIR / "metrics.json")
    logging.getLogger("fpdf.svg").setLevel(logging.ERROR)
    doc = _Doc("iauv-coop report: cooperative transport by four I-AUVs", _parse_date(date))
    rows = claims_mod.evaluate(data.metrics, data.parameters)
    with tempfile.TemporaryDirectory(prefix="iauv-report-") as tmp:
        figdir = Path(tmp)
        _summary_page(doc, data, rows, figdir)
        doc.pdf.add_page()                        # the placeholder breaks to a new page after the contents
        doc.pdf.insert_toc_placeholder(lambda pdf, outline: _render_toc(pdf, outline, doc.toc_names), pages=1,
                                       allow_extra_pages=True)
        _claims_section(doc, data, rows)
        _departures_section(doc, data)
        _scenario_model_page(doc, data, figdir)
        _figures_section(doc, data, figdir)
        _studies_section(doc, data)
        assumed = _assumed_counts()
        _limitations(doc, data, assumed, rows)
        _performance_section(doc, data, figdir)
        _appendix_tables(doc, data, figdir)
        from study.analysis.metrics import n_vehicles
        _assumed_appendix(doc, n_vehicles(data.timeseries))
        _provenance_appendix(doc, data)
        _files_appendix(doc, data)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_pdf = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
        os.close(fd)
        try:
            follow_umask(tmp_pdf)                 # mkstemp makes it 0600; the report is an ordinary file
            doc.pdf.output(tmp_pdf)
            os.replace(tmp_pdf, out)
        except BaseException:
            Path(tmp_pdf).unlink(missing_ok=True)
            raise
    if verbose:
        stale = [d for d in data.dated if d.is_stale]
        print(f"report: {out} ({len(doc.pdf.pages)} pages, {time.perf_counter() - t0:.0f} s) from "
              + ", ".join(_rel(p) for p in data.inputs))
        for d in stale:
            print(f"  STALE input {_rel(d.path)}: " + "; ".join(d.stale))
    return out


def _assumed_counts() -> list[tuple[str, int, int, list[str]]]:
    """(file, rows, assumed rows, assumed symbols) of every table of the package's own."""
    paper_files = {f for f, _ in PAPER_TABLES.values()}
    out = []
    for path in sorted(paths.PARAMS_DIR.glob("*.csv")):
        if path.name in paper_files:
            continue
        rows = read_csv_table(path)
        if rows and "symbol" in rows[0]:
            a = [r["symbol"] for r in rows if _status(r["source"]) == "assumed"]
            out.append((path.name, len(rows), len(a), a))
    return out
