"""The 3-D scene of a stored run: vehicles, arms, object, obstacles, G_d, surface vehicle, trails.

Only stored results are read (:func:`load_run`): the time series of the run (``timeseries.csv`` of a
run folder, or ``timeseries.parquet`` of a study case kept with ``keep_timeseries = true``), and what
identifies its inputs (the provenance in ``summary.json``, or the case record ``cases/KEY.json``):
the scenario file with its overrides and the parameter tables with theirs. The tables are checked
against the digest stored with the run, so the drawn geometry is the geometry that was simulated.

The scene is built once (:func:`build_scene`) and drawn by two renderers:

* :func:`plotly_figure` / :func:`write_html`: an animated plotly figure written as one HTML file that
  embeds plotly.js (no network when it is viewed);
* :func:`draw_still` and :func:`write_mp4`: matplotlib's 3-D axes for still frames (PNG, SVG) and a
  video (frames piped to the ffmpeg binary that the imageio-ffmpeg wheel ships).

Geometry. Each vehicle is its hull box (Table 5) at its stored pose; each arm is its 7 links, the
cylinders of the model (:func:`mbs_models.system.link_geometry`) placed by the forward kinematics of
:func:`mbs_models.arm.link_transforms` from the stored joint angles ``v<i>_q1..7`` and the mounting of
``arm_mounting.csv``; the gripper is drawn at the end-effector (DH frame 7). The object is its Table 8
envelope and, for the open-frame construction, its 12 edge members
(:func:`mbs_models.hydro_coefficients.frame_members`). The surface vehicle is drawn at
``G_d(t) + offset`` (eq. 20, as the world places it). The scenarios have no seabed, so none is drawn.

NED drawn the right way up: x north, y east, z down. Both renderers reverse the y and z axes, which
is a half turn about x (not a mirror image): depth grows downwards on the screen, and seen from above
north points right and east down the page, as in the top views of :mod:`study.analysis.figures`.

Subsampling. The page holds one animation frame every :data:`FRAME_INTERVAL_S` of simulated time
(the stored series has one row per control period), plus the instants of the still frames, so that
the 520 s paper run stays a few MB.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from mbs_models import arm as arm_kin
from mbs_models.hydro_coefficients import frame_members
from mbs_models.rotations import rpy_to_rotation
from mbs_models.system import grasp_frames, homogeneous, link_geometry
from study.exits import InputError

# ------------------------------------------------------------------------------------------ choices
#: Simulated time between two animation frames [s]. 2 s is 20 control periods: at the paper's
#: 0.1 m/s the swarm moves 0.2 m between frames (a quarter of a hull length), and the 520 s run
#: needs 261 frames, about 2 MB of scene data beside the 4.6 MB of plotly.js.
FRAME_INTERVAL_S = 2.0
#: Length of the trail drawn behind the object and each vehicle [s]: a growing trail would cost
#: the square of the number of frames; 60 s shows the last 6 m of path at the paper's speed.
TRAIL_S = 60.0
#: Decimal places of the coordinates of the bodies written into the page [m]: 1 mm, below any drawn
#: size (the links are 0.2 m thick) and below the few-mm check of the grippers on the grasp points.
DECIMALS = 3
#: Decimal places of the trails and of the swarm sphere's wire [m]: 1 cm, a tenth of a pixel at the
#: page's scale, and these lines are most of the numbers of a frame.
DECIMALS_LINES = 2
#: Playback speed of the page's play button and of the video: milliseconds per frame (10 frames
#: per second, 20 s of simulated time per second of playback at FRAME_INTERVAL_S).
FRAME_MS = 100
#: Still frames and video frames, pixels (width, height): 1280 x 800 reads on a slide and in the
#: report at full width; both even, as the H.264 encoder requires.
STILL_SIZE_PX = (1280, 800)
#: Resolution of the still frames, dots per inch (sets the text size relative to the pixels).
STILL_DPI = 100
#: Side of the cube a still frame shows, centred on the object [m]: holds the swarm (vehicles up to
#: 2.5 m from the object centre plus arm and hull) and an obstacle at its closest approach
#: (a few metres beyond the nearest vehicle); the whole scene is in the page.
STILL_WINDOW_M = 16.0
#: Camera of the oblique view: elevation and azimuth, degrees (matplotlib's convention, on the
#: drawn axes, whose up is the surface since z is reversed): 30 degrees above the horizon, from
#: behind the swarm (south) and from its east side.
OBLIQUE_VIEW_DEG = (30.0, -140.0)
#: Camera of the view from above (elevation, azimuth), degrees: straight down from the surface,
#: north to the right and east down the page (the top views of the figures).
ABOVE_VIEW_DEG = (90.0, -90.0)
#: Zoom of the view from above, so that its square fills the figure's height as the oblique cube does
ABOVE_ZOOM = 1.3
#: The page's camera: eye position in plotly's normalised scene coordinates (about the middle of
#: the scene; the y and z axes are reversed). Behind and above the start, looking along the path.
PAGE_CAMERA_EYE = {"x": -0.8, "y": -0.9, "z": 0.42}
#: Sphere drawing: points per circle of the swarm sphere wire and (longitude, latitude) divisions of
#: an obstacle mesh (smooth at the page's size, 200 vertices per obstacle).
CIRCLE_POINTS = 33
SPHERE_DIVISIONS = (20, 10)
#: Points of the desired path in a still frame: clipping to the window removes a segment with an end
#: outside, so the straight path is drawn as 0.2 m pieces (40 m path).
PATH_POINTS = 201
#: Drawn size of the surface vehicle (marker, pixels); the model has no hull for it.
SURFACE_MARKER_PX = 9
#: A scene element drawn nowhere in the 2-D figures gets a colour here (named matplotlib colours).
OBSTACLE_COLOUR = "0.55"         # as the obstacles of the figures (_OBSTACLE_FACE there)
SURFACE_COLOUR = "tab:red"

#: Kinds of traces of the page, stored in each trace's ``meta`` (the test reads them back).
TRACE_KINDS = ("vehicle", "link", "gripper", "object", "obstacle", "path", "gd", "swarm_sphere",
               "surface_vehicle", "trail")

TIMESERIES_CSV = "timeseries.csv"
TIMESERIES_PARQUET = "timeseries.parquet"


class ReplayInputError(InputError):
    """A run folder does not hold what a replay needs (names the file and what is missing): exit 2."""


# ------------------------------------------------------------------------------------- stored run
@dataclass
class StoredRun:
    """One stored run: its time series and the inputs it was run with."""
    folder: Path
    timeseries: pd.DataFrame
    scenario: object
    parameters: object
    label: str                    #: what the page's title names (scenario, case)
    metrics: dict = field(default_factory=dict)


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ReplayInputError(f"{path}: unreadable ({exc})") from None


def _timeseries(folder: Path) -> pd.DataFrame:
    csv, parquet = folder / TIMESERIES_CSV, folder / TIMESERIES_PARQUET
    try:
        if parquet.is_file():
            df = pd.read_parquet(parquet)
        elif csv.is_file():
            df = pd.read_csv(csv)
        else:
            raise ReplayInputError(f"{folder}: no {TIMESERIES_CSV} or {TIMESERIES_PARQUET}; expected a run "
                                   "folder (reports/paper/, reports/runs/NAME/) or a study case kept with "
                                   "keep_timeseries = true")
    except (OSError, ValueError) as exc:
        raise ReplayInputError(f"{folder}: time series unreadable ({exc})") from None
    if len(df) < 1 or "t" not in df.columns:
        raise ReplayInputError(f"{folder}: the time series has no rows or no column 't'")
    if "v1_q1" not in df.columns:
        raise ReplayInputError(f"{folder}: the time series has no joint angles (v1_q1 ...): it was written "
                               "before they were stored; run it again")
    return df


def load_run(folder) -> StoredRun:
    """Read a run folder (``summary.json`` with provenance) or a study case folder ``cases/KEY``.

    Raises :class:`ReplayInputError` naming the file when something is missing or the parameter
    tables changed since the run (their digest differs from the stored one).
    """
    from study.parameters import ParameterError, load_parameters
    from study.world.runner import scenario_parameters
    from study.world.scenario import ScenarioError, load_scenario
    folder = Path(folder)
    if not folder.is_dir():
        raise ReplayInputError(f"{folder}: no such folder; expected a run folder such as reports/paper/")
    df = _timeseries(folder)
    record = folder.parent / f"{folder.name}.json"
    try:
        if (folder / "summary.json").is_file():
            summary = _read_json(folder / "summary.json")
            if summary.get("completed") is False:
                raise ReplayInputError(f"{folder / 'summary.json'}: the run did not complete "
                                       f"({summary.get('failure')}); nothing to replay")
            pv = summary.get("provenance") or {}
            if "scenario" not in pv:
                raise ReplayInputError(f"{folder / 'summary.json'}: no provenance naming the scenario")
            pfolder = pv.get("parameters_folder")
            povr = {tuple(k.split(":", 1)): v for k, v in (pv.get("parameter_overrides") or {}).items()}
            name = pv.get("scenario_file") or pv["scenario"]
            from study.paths import PROJ_ROOT
            path = Path(name) if Path(name).is_absolute() else PROJ_ROOT / name
            sc = load_scenario(path if path.is_file() else pv["scenario"], pv.get("scenario_overrides") or None)
            p = scenario_parameters(sc, load_parameters(*([pfolder] if pfolder else []), overrides=povr or None))
            digest, where = pv.get("parameters_sha256"), folder / "summary.json"
            label = f"scenario '{sc.name}'"
        elif record.is_file():
            rec = _read_json(record)
            inp = rec.get("inputs") or {}
            if not inp.get("scenario"):
                raise ReplayInputError(f"{record}: not a scenario case (a function study stores no scene)")
            sc = load_scenario(inp["scenario"], dict((k, v) for k, v in inp.get("scenario_overrides", [])) or None)
            p = scenario_parameters(sc, load_parameters(overrides={(f, s): v for f, s, v in
                                                                   inp.get("parameter_overrides", [])} or None))
            digest, where = rec.get("parameters_sha256"), record
            label = f"study '{rec.get('study', folder.parent.parent.name)}', case {folder.name}"
        else:
            raise ReplayInputError(f"{folder}: neither summary.json nor a case record {record.name} beside it")
    except (ParameterError, ScenarioError) as exc:
        raise ReplayInputError(f"{folder}: the run's inputs cannot be loaded now: {exc}") from None
    if digest and p.digest() != digest:
        raise ReplayInputError(f"{where}: the run used parameter tables with digest {digest[:12]}, the tables "
                               f"now give {p.digest()[:12]}: the drawn geometry would not be the simulated one; "
                               "run it again")
    metrics = {}
    if (folder / "metrics.json").is_file():
        metrics = _read_json(folder / "metrics.json")
    if "arrival_time" not in metrics:
        from study.analysis import metrics as metrics_mod
        metrics = metrics_mod.compute(df, sc, p)
    return StoredRun(folder=folder, timeseries=df, scenario=sc, parameters=p, label=label, metrics=metrics)


# ------------------------------------------------------------------------------------ key instants
def closest_approach(df: pd.DataFrame, centre, radius) -> tuple[int, int, float]:
    """(row, vehicle 1..n, clearance [m]) of the smallest vehicle-centre distance to a sphere's surface."""
    n = _n_vehicles(df)
    d = np.stack([np.linalg.norm(df[[f"v{i}_{c}" for c in "xyz"]].to_numpy(float) - centre, axis=1) - radius
                  for i in range(1, n + 1)], axis=1)
    row, veh = np.unravel_index(int(np.nanargmin(d)), d.shape)
    return int(row), int(veh) + 1, float(d[row, veh])


def key_instants(run: StoredRun) -> list[tuple[str, int, str]]:
    """Still-frame instants ``(name, row, caption)``: start, closest approach to each obstacle, arrival."""
    df = run.timeseries
    t = df.t.to_numpy(float)
    out = [("start", 0, "start: the initial grasp configuration")]
    for k, ob in enumerate(run.scenario.obstacles, start=1):
        row, veh, clear = closest_approach(df, ob.centre, ob.radius)
        out.append((f"obstacle{k}", row, f"closest approach to obstacle {k}: vehicle {veh}, "
                                         f"{clear:.2f} m from its surface"))
    arrival = (run.metrics.get("arrival_time") or {}).get("value")
    if arrival is not None and math.isfinite(arrival):
        row = int(np.searchsorted(t, arrival - 1e-9))
        out.append(("arrival", row, f"arrival: every vehicle within R of G_d(t_end) from t = {arrival:.1f} s on"))
    else:
        out.append(("arrival", len(t) - 1, "end of the run: the swarm did not arrive inside R"))
    return out


def frame_rows(t: np.ndarray, extra=()) -> np.ndarray:
    """Rows of the animation: one every :data:`FRAME_INTERVAL_S`, the last row and the ``extra`` rows."""
    t = np.asarray(t, float)
    marks = np.arange(t[0], t[-1] + 1e-9, FRAME_INTERVAL_S)
    rows = set(np.searchsorted(t, marks - 1e-6).tolist()) | {len(t) - 1} | {int(r) for r in extra}
    return np.array(sorted(r for r in rows if 0 <= r < len(t)), dtype=int)


def mission_phase(run: StoredRun, t: float) -> str:
    """What the swarm is doing at ``t``, from the scenario's G_d(t) and the stored arrival time.

    Phases: at rest (G_d held at its start), transport (G_d moving), passing obstacle k (while G_d is
    within R plus the sphere's radius of the obstacle centre, along the path), settling (G_d at its
    end, not every vehicle inside R yet) and arrived (from the arrival time of the metrics on).
    """
    tr = run.scenario.trajectory
    arrival = (run.metrics.get("arrival_time") or {}).get("value")
    if arrival is not None and math.isfinite(arrival) and t >= arrival - 1e-9 and t >= tr.arrival_time:
        return "arrived: every vehicle within R of G_d"
    if t < tr.t_start:
        return "at rest: G_d held at its start"
    if t >= tr.arrival_time:
        return "settling: G_d at its end"
    gd = tr(t)
    R = run.parameters.vehicle_vehicle.R
    for k, ob in enumerate(run.scenario.obstacles, start=1):
        if np.linalg.norm((gd - ob.centre)[:2]) <= R + ob.radius:
            return f"transport, passing obstacle {k}"
    return "transport: G_d moving"


# ---------------------------------------------------------------------------------------- scene
@dataclass
class Scene:
    """Everything drawn, at the selected rows (F frames, n vehicles)."""
    run: StoredRun
    rows: np.ndarray             #: rows of the time series (F,)
    t: np.ndarray                #: times (F,)
    phase: list                  #: mission phase per frame
    hull: np.ndarray             #: (F, n, 8, 3) hull box corners
    links: np.ndarray            #: (F, n, 7, 2, 3) end points of each link's axis
    ee: np.ndarray               #: (F, n, 3) end-effector positions (DH frame 7)
    grasp: np.ndarray            #: (F, n, 3) grasp points on the object
    object_box: np.ndarray       #: (F, 8, 3) envelope corners
    members: np.ndarray | None   #: (F, 12, 2, 3) frame member centre lines (open frame), else None
    gd: np.ndarray               #: (F, 3)
    surface: np.ndarray          #: (F, 3) surface vehicle
    trails: np.ndarray           #: (n + 1, T, 3) every stored position (vehicles, then the object)
    trail_t: np.ndarray          #: (T,) times of the trail samples
    link_diameter: float
    R: float
    colours: list                #: hex colour per vehicle (those of the 2-D figures)

    @property
    def n(self) -> int:
        return self.hull.shape[1]


#: Corners of the unit box in the order of :data:`_BOX_TRIANGLES` (signs of half-sides).
_BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
_BOX_TRIANGLES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                           [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
_BOX_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8)
              if np.count_nonzero(_BOX_CORNERS[a] != _BOX_CORNERS[b]) == 1]


def _n_vehicles(df) -> int:
    n = 0
    while f"v{n + 1}_x" in df.columns:
        n += 1
    return n


def _poses(df, prefix, rows) -> np.ndarray:
    xyz = df[[f"{prefix}_{c}" for c in "xyz"]].to_numpy(float)[rows]
    rpy = df[[f"{prefix}_{c}" for c in ("roll", "pitch", "yaw")]].to_numpy(float)[rows]
    return np.array([homogeneous(rpy_to_rotation(a), p) for p, a in zip(xyz, rpy)])


def _box(T, sides) -> np.ndarray:
    return (0.5 * _BOX_CORNERS * np.asarray(sides, float)) @ T[:3, :3].T + T[:3, 3]


def vehicle_colours(n: int) -> list[str]:
    """Hex colours of vehicles 1..n, those of the 2-D figures."""
    from matplotlib.colors import to_hex
    from study.analysis.figures import vehicle_colour
    return [to_hex(vehicle_colour(i)) for i in range(1, n + 1)]


def build_scene(run: StoredRun, rows=None) -> Scene:
    """The scene at ``rows`` (default :func:`frame_rows` with the still instants)."""
    df, p, sc = run.timeseries, run.parameters, run.scenario
    n = _n_vehicles(df)
    instants = key_instants(run)
    if rows is None:
        rows = frame_rows(df.t.to_numpy(float), [r for _, r, _ in instants])
    rows = np.asarray(rows, dtype=int)
    dh = arm_kin.DHTable.from_parameters(p)
    base = homogeneous(rpy_to_rotation(p.arm_mounting.base_rpy), p.arm_mounting.base_position)
    lengths, centres = link_geometry(p, dh)
    frames = grasp_frames(p, n)
    hull_sides = (p.vehicle.length, p.vehicle.breadth, p.vehicle.height)
    obj_sides = np.asarray(p.object.dimensions, float)
    T_obj = _poses(df, "obj", rows)
    F = len(rows)
    hull = np.empty((F, n, 8, 3))
    links = np.empty((F, n, 7, 2, 3))
    ee = np.empty((F, n, 3))
    grasp = np.empty((F, n, 3))
    for i in range(n):
        T_v = _poses(df, f"v{i + 1}", rows)
        q = df[[f"v{i + 1}_q{k}" for k in range(1, 8)]].to_numpy(float)[rows]
        for f in range(F):
            hull[f, i] = _box(T_v[f], hull_sides)
            Ts = T_v[f] @ base @ arm_kin.link_transforms(q[f], dh)        # (8,4,4): frames 0..7 in the world
            o, z = Ts[:7, :3, 3], Ts[:7, :3, 2]                          # link k+1 lies along z_k
            links[f, i, :, 0] = o + z * (centres - 0.5 * lengths)[:, None]
            links[f, i, :, 1] = o + z * (centres + 0.5 * lengths)[:, None]
            ee[f, i] = Ts[7, :3, 3]
            grasp[f, i] = (T_obj[f] @ frames[i])[:3, 3]
    object_box = np.array([_box(T, obj_sides) for T in T_obj])
    members = None
    if int(p.object_mass.construction) == 2:
        c, a, L = frame_members(*obj_sides, p.object_mass.frame_member_diameter)
        ends = np.stack([c - 0.5 * L[:, None] * a, c + 0.5 * L[:, None] * a], axis=1)      # (12,2,3) body frame
        members = np.einsum("fij,mkj->fmki", T_obj[:, :3, :3], ends) + T_obj[:, None, None, :3, 3]
    gd = df[["gd_x", "gd_y", "gd_z"]].to_numpy(float)[rows]
    trails = np.stack([df[[f"v{i}_{c}" for c in "xyz"]].to_numpy(float) for i in range(1, n + 1)]
                      + [df[[f"obj_{c}" for c in "xyz"]].to_numpy(float)])
    t = df.t.to_numpy(float)
    return Scene(run=run, rows=rows, t=t[rows], phase=[mission_phase(run, float(x)) for x in t[rows]],
                 hull=hull, links=links, ee=ee, grasp=grasp, object_box=object_box, members=members, gd=gd,
                 surface=gd + np.asarray(sc.surface_offset, float), trails=trails, trail_t=t,
                 link_diameter=float(p.arm.d_l), R=float(p.vehicle_vehicle.R), colours=vehicle_colours(n))


def scene_bounds(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corner of everything the scene ever draws (with the spheres), m."""
    pts = [scene.hull.reshape(-1, 3), scene.object_box.reshape(-1, 3), scene.surface, scene.trails.reshape(-1, 3),
           scene.gd - scene.R, scene.gd + scene.R]
    for ob in scene.run.scenario.obstacles:
        pts += [ob.centre[None] - ob.radius, ob.centre[None] + ob.radius]
    tr = scene.run.scenario.trajectory
    pts.append(np.array([tr.start, tr.end], float))
    allp = np.vstack(pts)
    return np.nanmin(allp, axis=0), np.nanmax(allp, axis=0)


def trail_points(scene: Scene, f: int) -> np.ndarray:
    """(n + 1, k, 3) stored positions over the :data:`TRAIL_S` before frame ``f`` (at the frame sampling)."""
    t_now = scene.t[f]
    keep = [r for r in scene.rows[: f + 1] if scene.trail_t[r] >= t_now - TRAIL_S - 1e-9]
    return scene.trails[:, keep]


def sphere_wire(centre, radius, n=CIRCLE_POINTS) -> np.ndarray:
    """(3 * n + 2, 3) three great circles (horizontal, north-down, east-down), NaN between them."""
    a = np.linspace(0.0, 2.0 * np.pi, n)
    c, s, z = np.cos(a), np.sin(a), np.zeros_like(a)
    gap = np.full((1, 3), np.nan)
    rings = [np.column_stack(v) for v in ((c, s, z), (c, z, s), (z, c, s))]
    return np.vstack([rings[0], gap, rings[1], gap, rings[2]]) * radius + np.asarray(centre, float)


def sphere_mesh(centre, radius, divisions=SPHERE_DIVISIONS):
    """Vertices (V, 3) and triangles (K, 3) of a latitude-longitude sphere."""
    n_lon, n_lat = divisions
    lon = np.linspace(0.0, 2.0 * np.pi, n_lon, endpoint=False)
    lat = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    ring = np.array([[np.cos(o) * np.sin(a), np.sin(o) * np.sin(a), np.cos(a)] for a in lat for o in lon])
    verts = np.vstack([[0, 0, 1], ring, [0, 0, -1]]) * radius + np.asarray(centre, float)
    tri = []
    top, bottom = 0, len(verts) - 1
    idx = lambda r, k: 1 + r * n_lon + (k % n_lon)                            # noqa: E731
    for k in range(n_lon):
        tri.append([top, idx(0, k), idx(0, k + 1)])
        tri.append([bottom, idx(n_lat - 2, k + 1), idx(n_lat - 2, k)])
        for r in range(n_lat - 2):
            tri += [[idx(r, k), idx(r + 1, k), idx(r + 1, k + 1)], [idx(r, k), idx(r + 1, k + 1), idx(r, k + 1)]]
    return verts, np.array(tri)


# ---------------------------------------------------------------------------------------- plotly
def _r(a, decimals=DECIMALS) -> list:
    """Coordinates rounded to ``decimals`` as JSON-ready lists (NaN -> None: a gap in a line)."""
    a = np.round(np.asarray(a, float), decimals)
    return [None if not math.isfinite(x) else x for x in a.tolist()]


def _xyz(points, decimals=DECIMALS) -> dict:
    pts = np.asarray(points, float).reshape(-1, 3)
    return {"x": _r(pts[:, 0], decimals), "y": _r(pts[:, 1], decimals), "z": _r(pts[:, 2], decimals)}


def _segments(segs) -> np.ndarray:
    """(m, 2, 3) segments -> one polyline with a NaN gap after each segment."""
    segs = np.asarray(segs, float)
    gaps = np.full((segs.shape[0], 1, 3), np.nan)
    return np.concatenate([segs, gaps], axis=1).reshape(-1, 3)


def _title(scene: Scene, f: int) -> str:
    return (f"{scene.run.label}: t = {scene.t[f]:.1f} s, {scene.phase[f]}")


def _dynamic(scene: Scene, f: int) -> list[dict]:
    """Data of the moving traces at frame ``f``, in the order :func:`plotly_figure` adds them."""
    mesh = line = _xyz
    out = [mesh(scene.hull[f, i]) for i in range(scene.n)]
    out += [line(scene.links[f, i, k]) for i in range(scene.n) for k in range(7)]
    out += [line(scene.ee[f, i]) for i in range(scene.n)]
    out.append(mesh(scene.object_box[f]))
    if scene.members is not None:
        out.append(line(_segments(scene.members[f])))
    out.append(line(scene.gd[f]))
    out.append(_xyz(sphere_wire(scene.gd[f], scene.R), DECIMALS_LINES))
    out.append(line(scene.surface[f]))
    trail = trail_points(scene, f)
    out += [_xyz(trail[i], DECIMALS_LINES) for i in range(trail.shape[0])]
    return out


def plotly_figure(scene: Scene):
    """The animated plotly figure of ``scene`` (static traces first, then the moving ones)."""
    import plotly.graph_objects as go
    from matplotlib.colors import to_hex
    sc = scene.run.scenario
    fig = go.Figure()
    obstacle = to_hex(OBSTACLE_COLOUR)
    for k, ob in enumerate(sc.obstacles, start=1):
        v, tri = sphere_mesh(ob.centre, ob.radius)
        fig.add_trace(go.Mesh3d(**_xyz(v), i=tri[:, 0], j=tri[:, 1], k=tri[:, 2], color=obstacle, opacity=0.9,
                                flatshading=False, name=f"obstacle {k} (r = {ob.radius:g} m)", showlegend=True,
                                meta="obstacle", hoverinfo="name"))
    tr = sc.trajectory
    fig.add_trace(go.Scatter3d(**_xyz([tr.start, tr.end]), mode="lines", line=dict(color="red", width=3, dash="dash"),
                               name="desired path of G_d", meta="path", hoverinfo="name"))
    it = iter(_dynamic(scene, 0))
    for i in range(scene.n):
        fig.add_trace(go.Mesh3d(**next(it), i=_BOX_TRIANGLES[:, 0], j=_BOX_TRIANGLES[:, 1], k=_BOX_TRIANGLES[:, 2],
                                color=scene.colours[i], opacity=1.0, flatshading=True, name=f"vehicle {i + 1}",
                                legendgroup=f"v{i + 1}", showlegend=True, meta="vehicle", hoverinfo="name"))
    width = max(2.0, 40.0 * scene.link_diameter)          # line width in px: a 0.2 m link at 8 px
    for i in range(scene.n):
        for k in range(7):
            fig.add_trace(go.Scatter3d(**next(it), mode="lines", line=dict(color=scene.colours[i], width=width),
                                       name=f"arm {i + 1}" if k == 0 else f"arm {i + 1} link {k + 1}",
                                       legendgroup=f"v{i + 1}", showlegend=False, meta="link", hoverinfo="name"))
    for i in range(scene.n):
        fig.add_trace(go.Scatter3d(**next(it), mode="markers", marker=dict(size=5, color="black", symbol="diamond"),
                                   name=f"gripper {i + 1}", legendgroup=f"v{i + 1}", showlegend=False,
                                   meta="gripper", hoverinfo="name"))
    fig.add_trace(go.Mesh3d(**next(it), i=_BOX_TRIANGLES[:, 0], j=_BOX_TRIANGLES[:, 1], k=_BOX_TRIANGLES[:, 2],
                            color="#bbbbbb", opacity=0.25 if scene.members is not None else 0.8, flatshading=True,
                            name="object" + (" envelope" if scene.members is not None else ""), legendgroup="obj",
                            showlegend=True, meta="object", hoverinfo="name"))
    if scene.members is not None:
        fig.add_trace(go.Scatter3d(**next(it), mode="lines", line=dict(color="black", width=6),
                                   name="object frame members", legendgroup="obj", showlegend=True, meta="object",
                                   hoverinfo="name"))
    fig.add_trace(go.Scatter3d(**next(it), mode="markers", marker=dict(size=5, color="green", symbol="cross"),
                               name="G_d", meta="gd", hoverinfo="name"))
    fig.add_trace(go.Scatter3d(**next(it), mode="lines", line=dict(color="green", width=2),
                               name=f"swarm sphere (R = {scene.R:g} m)", meta="swarm_sphere", hoverinfo="name"))
    fig.add_trace(go.Scatter3d(**next(it), mode="markers",
                               marker=dict(size=SURFACE_MARKER_PX, color=to_hex(SURFACE_COLOUR), symbol="square"),
                               name="surface vehicle", meta="surface_vehicle", hoverinfo="name"))
    for i in range(scene.n + 1):
        colour = scene.colours[i] if i < scene.n else "black"
        fig.add_trace(go.Scatter3d(**next(it), mode="lines", line=dict(color=colour, width=2),
                                   name=f"trail (last {TRAIL_S:g} s)" if i == scene.n else f"trail {i + 1}",
                                   legendgroup=f"v{i + 1}" if i < scene.n else "obj",
                                   showlegend=i == scene.n, meta="trail", hoverinfo="name"))
    names = [f"{t:.1f}" for t in scene.t]
    lo, hi = scene_bounds(scene)
    span = np.maximum(hi - lo, 1.0) * 1.06
    centre = 0.5 * (lo + hi)
    lo, hi = centre - 0.5 * span, centre + 0.5 * span
    ratio = span / span.max()
    play = dict(frame=dict(duration=FRAME_MS, redraw=True), transition=dict(duration=0), fromcurrent=True,
                mode="immediate")
    fig.update_layout(
        title=dict(text=_title(scene, 0), x=0.01, font=dict(size=15)),
        scene=dict(xaxis=dict(title="x north [m]", range=[lo[0], hi[0]]),
                   yaxis=dict(title="y east [m]", range=[hi[1], lo[1]]),
                   zaxis=dict(title="z down (depth) [m]", range=[hi[2], lo[2]]),
                   aspectmode="manual", aspectratio=dict(x=ratio[0], y=ratio[1], z=ratio[2]),
                   camera=dict(eye=PAGE_CAMERA_EYE, up=dict(x=0, y=0, z=1))),
        legend=dict(x=0.0, y=0.92, font=dict(size=11), bgcolor="rgba(255,255,255,0.7)"),
        margin=dict(l=0, r=0, t=40, b=90), uirevision="scene",
        updatemenus=[dict(type="buttons", direction="left", x=0.0, y=-0.02, xanchor="left", yanchor="top",
                          pad=dict(t=10, r=10), showactive=False,
                          buttons=[dict(label="play", method="animate", args=[None, play]),
                                   dict(label="pause", method="animate",
                                        args=[[None], dict(frame=dict(duration=0, redraw=False), mode="immediate",
                                                           transition=dict(duration=0))])])],
        # one step per frame: their labels would overlap, so only the current value is written
        sliders=[dict(active=0, x=0.12, y=-0.02, len=0.86, xanchor="left", yanchor="top", pad=dict(t=10),
                      font=dict(color="rgba(0,0,0,0)"), ticklen=3, minorticklen=0,
                      currentvalue=dict(prefix="t = ", suffix=" s", font=dict(size=13, color="black")),
                      steps=[dict(label=names[f], method="animate",
                                  args=[[names[f]], dict(frame=dict(duration=0, redraw=True), mode="immediate",
                                                         transition=dict(duration=0))])
                             for f in range(len(scene.t))])])
    return fig


def page_dict(scene: Scene) -> dict:
    """The figure as a plain dict with its animation frames.

    The frames are written as plain data (the coordinates of the moving traces and the title), not
    through plotly's validators: they hold only keys of traces the figure has validated already, and
    validating some 13 000 frame traces of the 520 s run cost most of the writing time.
    """
    fig = plotly_figure(scene)
    moving = [k for k, tr in enumerate(fig.data) if tr.meta not in ("obstacle", "path")]
    out = fig.to_dict()
    out["frames"] = [{"name": f"{scene.t[f]:.1f}", "data": _dynamic(scene, f), "traces": moving,
                      "layout": {"title": {"text": _title(scene, f)}}} for f in range(len(scene.t))]
    return out


#: Script run by the page once plotly has drawn it: writes the page's own trace counts by kind into
#: a hidden element (``#replay-check``) that a test reads back from the browser's DOM.
_CHECK_SCRIPT = """
var gd = document.getElementById('{plot_id}');
var counts = {};
gd.data.forEach(function (tr) { var k = tr.meta || 'other'; counts[k] = (counts[k] || 0) + 1; });
var el = document.createElement('pre');
el.id = 'replay-check';
el.style.display = 'none';
var canvas = gd.querySelector('.gl-container canvas');
var webgl = !!(canvas && canvas.getContext('webgl'));
el.textContent = JSON.stringify({counts: counts, webgl: webgl, no_webgl_message: !!gd.querySelector('.no-webgl'),
                                 frames: (gd._transitionData || {})._frames ?
                                 gd._transitionData._frames.length : null, ready_ms: performance.now()});
document.body.appendChild(el);
"""


def write_html(scene: Scene, path) -> Path:
    """Write the page: one self-contained HTML file (plotly.js embedded)."""
    import plotly.io as pio
    path = Path(path)
    pio.write_html(page_dict(scene), path, include_plotlyjs=True, full_html=True, auto_play=False,
                   post_script=_CHECK_SCRIPT, validate=False, config={"displaylogo": False, "responsive": True})
    return path


# ------------------------------------------------------------------------------------ matplotlib
@dataclass
class StillResult:
    """One drawn still frame: the figure and the artists by name (``link1_7`` is vehicle 1's link 7)."""
    figure: object
    axes: object
    artists: dict


def _plot(ax, *args, **kw):
    """A line on the 3-D axes, clipped to the axes' limits (the still frames show a window)."""
    return ax.plot(*args, axlim_clip=True, **kw)


def _add(ax, collection):
    return ax.add_collection3d(collection, axlim_clip=True)


def draw_still(scene: Scene, f: int, view: str = "oblique", window: float | None = STILL_WINDOW_M,
               caption: str | None = None) -> StillResult:
    """The scene at frame ``f`` on matplotlib's 3-D axes, ``view`` "oblique" or "above".

    The cube shown has side ``window`` centred on the object (None: the whole scene); ``caption``
    is a second title line (the instant of a still frame).
    """
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
    w, h = STILL_SIZE_PX
    fig = Figure(figsize=(w / STILL_DPI, h / STILL_DPI), dpi=STILL_DPI)
    # fixed drawing order (obstacles, object, hulls, arms, grippers): the small arms stay visible
    ax = fig.add_axes((0.0, 0.05, 0.8, 0.86), projection="3d", computed_zorder=False)
    arts = {}
    sc = scene.run.scenario
    if window is None:
        lo, hi = scene_bounds(scene)
        centre, side = 0.5 * (lo + hi), np.maximum(hi - lo, 1.0) * 1.04
    else:
        centre, side = scene.object_box[f].mean(axis=0), np.full(3, float(window))
    lo, hi = centre - 0.5 * side, centre + 0.5 * side
    first = True
    for k, ob in enumerate(sc.obstacles, start=1):
        v, tri = sphere_mesh(ob.centre, ob.radius)
        inside = np.all((v[tri] >= lo - 1e-9) & (v[tri] <= hi + 1e-9), axis=(1, 2))     # whole triangles only
        if inside.any():
            arts[f"obstacle{k}"] = _add(ax, Poly3DCollection(v[tri[inside]], facecolor=OBSTACLE_COLOUR,
                                                             edgecolor="0.45", lw=0.2, alpha=0.55, zorder=1,
                                                             label="obstacles" if first else None))
            first = False
    tr = sc.trajectory
    path = np.linspace(tr.start, tr.end, PATH_POINTS)              # dense: clipping drops whole segments
    (arts["path"],) = _plot(ax, *path.T, color="red", ls="--", lw=1.2, label="desired path of G_d")
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    box = scene.object_box[f]
    arts["object"] = _add(ax, Poly3DCollection([box[q] for q in faces], facecolor="0.75",
                                                          alpha=0.18 if scene.members is not None else 0.6,
                                                          edgecolor="0.4", lw=0.5, label="object", zorder=2))
    if scene.members is not None:
        arts["object_members"] = _add(ax, Line3DCollection(scene.members[f], colors="k", linewidths=3.0,
                                                                               zorder=2))
    trail = trail_points(scene, f)
    for i in range(scene.n):
        c = scene.colours[i]
        arts[f"vehicle{i + 1}"] = _add(ax, Poly3DCollection([scene.hull[f, i][q] for q in faces],
                                                                       facecolor=c, edgecolor="k", lw=0.4, zorder=3,
                                                                       alpha=0.95, label=f"vehicle {i + 1}"))
        for k in range(7):
            (arts[f"link{i + 1}_{k + 1}"],) = _plot(ax, *scene.links[f, i, k].T, color=c, lw=3.0, zorder=4,
                                                      solid_capstyle="round")
        (arts[f"gripper{i + 1}"],) = _plot(ax, *scene.ee[f, i][:, None], "D", color="k", ms=3.5, zorder=5)
        (arts[f"trail{i + 1}"],) = _plot(ax, *trail[i].T, color=c, lw=1.0, alpha=0.8)
    (arts["trail_object"],) = _plot(ax, *trail[-1].T, color="k", lw=1.0, alpha=0.8, label=f"trails (last {TRAIL_S:g} s)")
    (arts["gd"],) = _plot(ax, *scene.gd[f][:, None], "+", color="green", ms=10, mew=2, label="G_d")
    (arts["swarm_sphere"],) = _plot(ax, *sphere_wire(scene.gd[f], scene.R).T, color="green", lw=0.9,
                                      label=f"swarm sphere (R = {scene.R:g} m)")
    s = scene.surface[f]
    if np.all(np.abs(s - centre) <= 0.5 * side):
        (arts["surface_vehicle"],) = _plot(ax, *s[:, None], "s", color=SURFACE_COLOUR, ms=7, label="surface vehicle")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])                # y (east) and z (down) reversed: a half turn about x, no mirror
    ax.set_zlim(hi[2], lo[2])
    # from above the 3-D box projects to a square that fills a third of the figure: enlarge it
    ax.set_box_aspect(tuple(side), zoom=ABOVE_ZOOM if view == "above" else 1.0)
    ax.set_xlabel("x north [m]")
    ax.set_ylabel("y east [m]")
    ax.set_zlabel("z down [m]")
    elev, azim = OBLIQUE_VIEW_DEG if view == "oblique" else ABOVE_VIEW_DEG
    ax.view_init(elev=elev, azim=azim)
    if view == "above":
        ax.set_proj_type("ortho")            # a map: no perspective shift of what lies off the centre
        ax.set_zticks([])
        ax.set_zlabel("")
    fig.legend(*ax.get_legend_handles_labels(), loc="center right", fontsize=9, frameon=True)
    text = _title(scene, f) + (f"\n{caption}" if caption else "")
    note = "" if "surface_vehicle" in arts else f"; surface vehicle at z = {s[2]:g} m, outside the window"
    fig.suptitle(text, fontsize=11, x=0.02, ha="left")
    fig.text(0.02, 0.015, f"view {view}, {side[0]:g} m cube centred on the object{note}; NED, z down",
             fontsize=8, color="0.3")
    return StillResult(figure=fig, axes=ax, artists=arts)


def write_stills(scene: Scene, folder, formats=("png", "svg")) -> list[Path]:
    """Still frames at the key instants, from the oblique view and from above: ``replay_<instant>_<view>.<fmt>``."""
    folder = Path(folder)
    out = []
    index = {int(r): f for f, r in enumerate(scene.rows)}
    for name, row, caption in key_instants(scene.run):
        for view in ("oblique", "above"):
            res = draw_still(scene, index[row], view, caption=caption)
            for fmt in formats:
                path = folder / f"replay_{name}_{view}.{fmt}"
                res.figure.savefig(path, dpi=STILL_DPI)
                out.append(path)
    return out


def write_mp4(scene: Scene, path, view: str = "oblique") -> Path:
    """The animation as an H.264 MP4 (imageio-ffmpeg's ffmpeg), one video frame per scene frame."""
    import imageio_ffmpeg
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    path = Path(path)
    w, h = STILL_SIZE_PX
    writer = imageio_ffmpeg.write_frames(str(path), (w, h), fps=1000.0 / FRAME_MS, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=1, quality=7)
    writer.send(None)
    try:
        for f in range(len(scene.t)):
            res = draw_still(scene, f, view)
            canvas = FigureCanvasAgg(res.figure)
            canvas.draw()
            writer.send(np.asarray(canvas.buffer_rgba())[:, :, :3].tobytes())
    finally:
        writer.close()
    return path
