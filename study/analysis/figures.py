"""Figures of Conti et al. (RAS 2015) drawn from a scenario run, and a top-view animation.

The module only draws. Its inputs are

* the time series of a run (``pandas.DataFrame`` written by :mod:`study.world.runner`, one row every
  0.1 s, world frame NED: x north, y east, z down);
* the :class:`study.world.scenario.Scenario` of that run (obstacles, desired path G_d(t));
* the :class:`study.parameters.Parameters` (Table 1 radius R, Table 3 influence distance d_O,
  hull and object boxes).

Nothing here simulates or evaluates the controller; the only computations are the geometry
needed to place a box or a circle on a plot, and picking a time stamp out of a column.

Every figure function returns a :class:`FigureResult`, so a caller (or a test) can look at the
drawn artists instead of pixels. Figures are built on :class:`matplotlib.figure.Figure` directly,
not through ``pyplot``: no backend is selected, no global figure registry is touched and the
figures are rendered by the Agg canvas when saved.

Conventions of the drawings
---------------------------
* Top views (Figs. 15, 16, 28 and the animation) put x (north) to the right and y (east)
  downwards, i.e. the reader looks down from above with z (down) into the page, so angles and
  left/right are not mirrored. The tick labels give the values.
* The 3-D view (Fig. 27) inverts the y and z axes for the same reason (a right-handed NED frame
  shown without mirror image); z is labelled "down".
* Angles are plotted in degrees, unwrapped in time so that a heading passing through +-180 deg
  draws a continuous curve.
* Figs. 5-7 use the signed convention of :mod:`study.vehicle.potentials`: f > 0 repulsive, f < 0
  attractive. Repulsive curves grow like 1/d^2 towards d = 0; their y axis is cut at the value
  reached at a quarter of the bound (the cut is written on the panel).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon
from matplotlib.ticker import MaxNLocator

from study.vehicle.potentials import FIGURE_CURVES, PotentialGains, characteristic_curves

__all__ = [
    "DPI",
    "FORCE_FIGURES",
    "FigureResult",
    "fig05_vehicle_vehicle",
    "fig06_vehicle_object",
    "fig07_vehicle_environment",
    "fig15_initial_conditions",
    "fig16_initial_zoom",
    "fig17_20_vehicle_motion",
    "fig21_total_force",
    "fig22_26_force",
    "fig27_trajectories_3d",
    "fig28_trajectories_xy",
    "draw_all",
    "animate_top_view",
]

#: Resolution of the PNG files written by :func:`draw_all`, dots per inch.
DPI = 130

#: Force contribution -> (paper figure number, what the caption names). Figs. 22-26.
FORCE_FIGURES: Mapping[str, tuple[int, str]] = {
    "swarm": (22, r"$V^{swarm}$"),
    "polygon": (23, r"$V^{polygon}$"),
    "collisions": (24, r"$V^{collisions}$"),
    "obstacle1": (25, r"the $V^{v-e}$ potential of the first obstacle"),
    "obstacle2": (26, r"the $V^{v-e}$ potential of the second obstacle"),
}

_AXES_XYZ = ("x", "y", "z")
_ANGLES = (("roll", r"roll $\alpha$"), ("pitch", r"pitch $\beta$"), ("yaw", r"yaw $\psi$"))
_COMPONENT_COLOURS = {"x": "tab:blue", "y": "tab:orange", "z": "tab:green"}
#: Vehicle colours; green and red are kept for the swarm sphere, the desired path and the obstacles.
_VEHICLE_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:cyan", "tab:olive", "tab:pink",
                    "darkgoldenrod")   # eight distinct colours: up to 8 vehicles
_OBJECT_COLOUR = "k"
_PATH_COLOUR = "red"
_SWARM_COLOUR = "green"
_INFLUENCE_COLOUR = "red"
_OBSTACLE_FACE = "0.55"
_OBSTACLE_MARK_STYLES = (":", "-.", "--")
_LEGEND_FONT = 7.5
#: Line style of each component (x, y, z): the figures read in greyscale.
_COMPONENT_STYLES = {"x": "-", "y": "--", "z": ":"}
_ANGLE_STYLES = {"roll": "-", "pitch": "--", "yaw": "-."}
#: Width of every figure drawn for print (the report's 174 mm text width), inches.
_W = 174.0 / 25.4
#: Smallest axis span of Fig. 27 as a fraction of the largest (the scales stay equal).
_MIN_SPAN_3D = 0.35
#: Fraction of a repulsive curve's bound at which the y axis of Figs. 5-7 is cut.
_CUT_FRACTION = 0.25


# ----------------------------------------------------------------------------
# result type
# ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FigureResult:
    """One drawn figure and the artists a reader of the code may want to inspect.

    Attributes
    ----------
    name : str
        File stem, ``figNN_<what>`` with NN the paper's figure number on two digits.
    number : int
        The paper's figure number.
    figure : matplotlib.figure.Figure
        The figure.
    axes : tuple of matplotlib.axes.Axes
        Its axes, top to bottom.
    lines : dict
        Label -> drawn artist (``Line2D``, ``Patch`` or collection), e.g. ``"x"`` for the x
        component of a force or ``"vehicle1"`` for a vehicle's trajectory.
    """

    name: str
    number: int
    figure: Figure
    axes: tuple
    lines: dict

    @property
    def title(self) -> str:
        """Text of the figure title (it starts with ``"Fig. NN:"``)."""
        return self.figure.get_suptitle()

    def save(self, out_dir, *, dpi: int = DPI, formats=("png", "pdf")) -> tuple[Path, ...]:
        """Write the figure as ``out_dir/<name>.<format>`` for every format.

        Parameters
        ----------
        out_dir : path-like
            Destination folder, created if missing.
        dpi : int, optional
            Resolution of raster formats, dots per inch.
        formats : sequence of str, optional
            File extensions understood by matplotlib.

        Returns
        -------
        tuple of pathlib.Path
            The files written, in the order of ``formats``.
        """
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = []
        for fmt in formats:
            path = out_dir / f"{self.name}.{fmt}"
            self.figure.savefig(path, dpi=dpi)
            paths.append(path)
        return tuple(paths)


# ----------------------------------------------------------------------------
# small helpers (data access and drawing geometry)
# ----------------------------------------------------------------------------
def _require(df, columns) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise KeyError(f"time series lacks column(s) {missing}")


def _vehicle_ids(df) -> list[int]:
    ids = []
    while f"v{len(ids) + 1}_x" in df.columns:
        ids.append(len(ids) + 1)
    if not ids:
        raise KeyError("time series has no vehicle columns (v1_x, ...)")
    return ids


def _obstacle_ids(df, vehicle: int = 1) -> list[int]:
    ids = []
    while f"v{vehicle}_f_obstacle{len(ids) + 1}_x" in df.columns:
        ids.append(len(ids) + 1)
    return ids


def vehicle_colour(i: int) -> str:
    """Colour of vehicle ``i`` (1-based) in every figure and in the 3-D replay (a matplotlib colour name)."""
    return _VEHICLE_COLOURS[(i - 1) % len(_VEHICLE_COLOURS)]


_vcolour = vehicle_colour


def _col(df, name) -> np.ndarray:
    return df[name].to_numpy(dtype=float)


def _position(df, prefix, row=None) -> np.ndarray:
    cols = [f"{prefix}_{c}" for c in _AXES_XYZ]
    _require(df, cols)
    if row is None:
        return df[cols].to_numpy(dtype=float)
    return df[cols].iloc[row].to_numpy(dtype=float)


def _pose(df, prefix, row) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and roll, pitch, yaw (3,) of ``prefix`` at row index ``row``."""
    cols = [f"{prefix}_{c}" for c in ("roll", "pitch", "yaw")]
    _require(df, cols)
    return _position(df, prefix, row), df[cols].iloc[row].to_numpy(dtype=float)


def _rotation(roll, pitch, yaw) -> np.ndarray:
    """Body-to-world rotation, ZYX convention ``Rz(yaw) Ry(pitch) Rx(roll)`` (Fossen)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _rectangle_xy(centre, yaw, length, breadth) -> np.ndarray:
    """Corners (4, 2) of a ``length`` x ``breadth`` rectangle turned by ``yaw`` about z."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = 0.5 * np.array([[length, breadth], [-length, breadth], [-length, -breadth], [length, -breadth]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.asarray(centre, dtype=float)[:2]


def _box_edges(centre, rpy, sides) -> np.ndarray:
    """The 12 edges of a box as an array (12, 2, 3) of segment end points, world frame."""
    half = 0.5 * np.asarray(sides, dtype=float)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    world = corners @ _rotation(*rpy).T + np.asarray(centre, dtype=float)
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.count_nonzero(corners[a] != corners[b]) == 1]
    return np.array([[world[a], world[b]] for a, b in edges])


def _sizes(obj) -> tuple[float, float, float]:
    return float(obj.length), float(obj.breadth), float(obj.height)


def _new_figure(figsize, nrows=1, ncols=1, *, layout="constrained", **subplot_kw):
    fig = Figure(figsize=figsize, layout=layout)
    axes = fig.subplots(nrows, ncols, squeeze=False, **subplot_kw).ravel()
    return fig, tuple(axes)


def _finish_axes(ax, *, legend=True, loc="best", outside=False, ncol=3) -> None:
    """Grid and legend. ``outside``: below the axes, across the figure's width (never beside the axes,
    which would narrow the plot); otherwise inside the axes at ``loc``."""
    ax.grid(True, alpha=0.35)
    if legend:
        if outside:
            ax.figure.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=ncol,
                             fontsize=_LEGEND_FONT, frameon=False)
        else:
            ax.legend(loc=loc, fontsize=_LEGEND_FONT, framealpha=0.85)


def _result(name, number, fig, axes, lines) -> FigureResult:
    return FigureResult(name=name, number=number, figure=fig, axes=tuple(axes), lines=dict(lines))


def _unwrap_deg(a) -> np.ndarray:
    return np.degrees(np.unwrap(np.asarray(a, dtype=float)))


def _nearest_obstacle_times(df, vehicle: int) -> dict[int, float]:
    """Time of the largest obstacle force on ``vehicle``, per obstacle.

    The obstacle force of eq. 14-15 decreases monotonically with the distance to the obstacle
    surface, so its peak marks the vehicle's nearest approach (as long as the vehicle was inside
    the influence distance at all; obstacles that never pushed are left out).
    """
    t = _col(df, "t")
    out = {}
    for j in _obstacle_ids(df, vehicle):
        f = np.linalg.norm(df[[f"v{vehicle}_f_obstacle{j}_{c}" for c in _AXES_XYZ]].to_numpy(float), axis=1)
        if np.any(f > 0.0):
            out[j] = float(t[int(np.nanargmax(f))])
    return out


# ----------------------------------------------------------------------------
# Figs. 5-7: characteristic functions
# ----------------------------------------------------------------------------
_CURVE_TEXT = {
    "swarm": (r"$f^{swarm}$ (eq. 4): attraction to $G_d$", r"$d = \|\eta_i - G_d\|$"),
    "polygon": (r"$f^{polygon}$ (eq. 6): repulsion between vehicles", r"$d = \|\eta_i - \eta_j\|$"),
    "collisions": (r"$f^{collisions}$ (eq. 8): collision repulsion", r"$d = \|\eta_i - \eta_j\|$"),
    "ws": (r"$f^{WS}$ (eq. 11): workspace attraction", r"$d = \|\eta_v - \eta_{ee}\|$"),
    "racoll": (r"$f^{RAcoll}$ (eq. 13): arm-collision repulsion", r"$d = \|\eta_v - \eta_{ee}\|$"),
    "obstacle": (r"$f^{v-e}$ (eq. 15): obstacle repulsion", r"$d$ = distance to the obstacle surface"),
}
_CURVE_COLOURS = {"swarm": "tab:green", "polygon": "tab:blue", "collisions": "tab:purple",
                  "ws": "tab:blue", "racoll": "tab:purple", "obstacle": "tab:red"}
_BOUND_STYLES = ("--", "-.", ":")
#: The bound at which each characteristic function vanishes (names as in the bound lines).
_CURVE_BOUND = {"swarm": "R", "polygon": "2R", "collisions": "d_c", "ws": "WS_max", "racoll": "WS_min",
                "obstacle": "d_O"}


def _characteristic_figure(p, number, name, group, title, xlabel, bounds, bands=()):
    """Shared body of Figs. 5-7: one panel per curve, the bounds as dashed vertical lines."""
    curves = characteristic_curves(PotentialGains.from_parameters(p))
    names = FIGURE_CURVES[group]
    fig, axes = _new_figure((_W, 1.9 + 1.9 * len(names)), nrows=len(names), sharex=True)
    lines = {}
    for n, (ax, cname) in enumerate(zip(axes, names)):
        d, f = curves[cname]
        label, dlabel = _CURVE_TEXT[cname]
        for k, (lo, hi, text, colour) in enumerate(bands):
            span = ax.axvspan(lo, hi, color=colour, alpha=0.12, lw=0, label=text if n == 0 else None)
            lines.setdefault(f"band{k + 1}", span)
        (line,) = ax.plot(d, f, color=_CURVE_COLOURS[cname], lw=2, label=f"{label}, {dlabel}")
        lines[cname] = line
        for style, (bname, value, btext) in zip(_BOUND_STYLES, bounds):
            vl = ax.axvline(value, color="0.3", ls=style, lw=1.2, label=f"{btext} = {value:g} m")
            lines.setdefault(bname, vl)
        ax.axhline(0.0, color="0.5", lw=0.8)
        top, bottom = float(np.max(f)), float(np.min(f))
        if top > 0.0:  # repulsive: cut the 1/d^2 singularity
            bound = dict((b[0], b[1]) for b in bounds)[_CURVE_BOUND[cname]]
            cut = float(np.interp(_CUT_FRACTION * bound, d, f))
            ax.set_ylim(-0.08 * cut, 1.08 * cut)
            ax.text(0.99, 0.95, f"axis cut at {cut:.3g} N; the curve grows to +inf as d -> 0",
                    transform=ax.transAxes, ha="right", va="top", fontsize=7, color="0.3")
        else:
            ax.set_ylim(1.08 * bottom, -0.08 * bottom)
        ax.set_xlim(0.0, float(d[-1]))
        ax.set_ylabel("f [N], > 0 repulsive")
        _finish_axes(ax, loc="lower left" if top <= 0.0 else "center right")
    axes[-1].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=9.5)
    return _result(name, number, fig, axes, lines)


def fig05_vehicle_vehicle(p) -> FigureResult:
    """Fig. 5: the Vehicle-Vehicle characteristic functions against distance.

    Parameters
    ----------
    p : study.parameters.Parameters
        Gains and bounds (Table 1).

    Returns
    -------
    FigureResult
        Three panels (swarm, polygon, collisions); ``lines`` holds the curves under their names
        and the bound lines under ``"R"``, ``"2R"`` and ``"d_c"``.
    """
    vv = p.vehicle_vehicle
    bounds = (("R", vv.R, "R"), ("2R", 2.0 * vv.R, "2R"), ("d_c", vv.d_c, "$d_c$"))
    return _characteristic_figure(p, 5, "fig05_vehicle_vehicle", "figure5",
                                  "Fig. 5: Vehicle-Vehicle characteristic functions",
                                  "distance d [m]", bounds)


def fig06_vehicle_object(p) -> FigureResult:
    """Fig. 6: the Vehicle-Object characteristic functions against the end-effector distance.

    The three intervals of sec. 2.1.2 are shaded: repulsion below ``WS_min``, no potential action
    (kinematic control of the arm) between ``WS_min`` and ``WS_max``, attraction beyond.

    Parameters
    ----------
    p : study.parameters.Parameters
        Gains and bounds (Table 2).

    Returns
    -------
    FigureResult
        Two panels (workspace, arm collision); ``lines`` holds ``"ws"``, ``"racoll"``, the
        bounds ``"WS_min"``, ``"WS_max"`` and the shaded intervals ``"band1"`` .. ``"band3"``.
    """
    vo = p.vehicle_object
    curves_end = 1.5 * vo.WS_max  # default grid end of characteristic_curves for Figure 6
    bounds = (("WS_min", vo.WS_min, "$WS_{min}$"), ("WS_max", vo.WS_max, "$WS_{max}$"))
    bands = ((0.0, vo.WS_min, "repulsive interval", "tab:purple"),
             (vo.WS_min, vo.WS_max, "no potential action (arm kinematic control)", "tab:gray"),
             (vo.WS_max, curves_end, "attractive interval", "tab:blue"))
    return _characteristic_figure(p, 6, "fig06_vehicle_object", "figure6",
                                  "Fig. 6: Vehicle-Object characteristic functions",
                                  r"distance end-effector to vehicle $d_{ee,v}$ [m]", bounds, bands)


def fig07_vehicle_environment(p) -> FigureResult:
    """Fig. 7: the Vehicle-Environment characteristic function against the surface distance.

    Parameters
    ----------
    p : study.parameters.Parameters
        Gain and influence distance (Table 3).

    Returns
    -------
    FigureResult
        One panel; ``lines`` holds ``"obstacle"`` and the bound ``"d_O"``.
    """
    ve = p.vehicle_environment
    return _characteristic_figure(p, 7, "fig07_vehicle_environment", "figure7",
                                  "Fig. 7: Vehicle-Environment characteristic function",
                                  "distance from the vehicle to the obstacle surface [m]",
                                  (("d_O", ve.d_O, "$d_O$"),))


# ----------------------------------------------------------------------------
# Figs. 15-16: initial conditions (top view)
# ----------------------------------------------------------------------------
def _top_view_axes(ax) -> None:
    ax.set_aspect("equal", adjustable="box")
    if not ax.yaxis_inverted():
        ax.invert_yaxis()
    ax.set_xlabel("x (north) [m]")
    ax.set_ylabel("y (east) [m]")


def _fit_height(fig, ax, axes_width: float, extra: float = 1.5) -> None:
    """Resize ``fig`` so that an equal-aspect top view ``axes_width`` inches wide fits its data."""
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    ratio = abs(y1 - y0) / max(abs(x1 - x0), 1e-9)
    fig.set_size_inches(fig.get_figwidth(), float(np.clip(axes_width * ratio + extra, 3.5, 9.0)))


def _draw_environment_xy(ax, sc, p, *, influence=True) -> dict:
    """Obstacles, their influence areas and the desired path on a top view."""
    lines = {}
    tr = sc.trajectory
    (lines["desired_path"],) = ax.plot([tr.start[0], tr.end[0]], [tr.start[1], tr.end[1]],
                                       color=_PATH_COLOUR, lw=1.6, label="desired trajectory of the swarm $G_d(t)$")
    d_o = p.vehicle_environment.d_O
    for j, ob in enumerate(sc.obstacles, start=1):
        body = Circle(ob.centre[:2], ob.radius, facecolor=_OBSTACLE_FACE, edgecolor="k", lw=1.0,
                      label=f"obstacle (sphere, r = {ob.radius:g} m)" if j == 1 else None)
        lines[f"obstacle{j}"] = ax.add_patch(body)
        ax.annotate(str(j), ob.centre[:2], ha="center", va="center", color="w", fontsize=9, weight="bold")
        if influence:
            ring = Circle(ob.centre[:2], ob.radius + d_o, fill=False, edgecolor=_INFLUENCE_COLOUR, lw=1.2,
                          ls="--", label=(f"vehicle-obstacle influence (r + $d_O$ = {ob.radius + d_o:g} m)"
                                          if j == 1 else None))
            lines[f"obstacle{j}_influence"] = ax.add_patch(ring)
    return lines


def _draw_swarm_xy(ax, df, p, row, *, numbers=False, start_label=True) -> dict:
    """Object box and vehicle hulls at row ``row`` on a top view (numbered outside the object)."""
    lines = {}
    pos, rpy = _pose(df, "obj", row)
    L, B, _ = _sizes(p.object)
    lines["object"] = ax.add_patch(Polygon(_rectangle_xy(pos, rpy[2], L, B), closed=True, facecolor="0.85",
                                           edgecolor=_OBJECT_COLOUR, lw=1.5,
                                           label=f"object ({L:g} m x {B:g} m)" if start_label else None))
    Lv, Bv, _ = _sizes(p.vehicle)
    for i in _vehicle_ids(df):
        vpos, vrpy = _pose(df, f"v{i}", row)
        colour = _vcolour(i)
        hull = Polygon(_rectangle_xy(vpos, vrpy[2], Lv, Bv), closed=True, facecolor=colour, alpha=0.8,
                       edgecolor="k", lw=0.8, label=f"vehicle {i}" if start_label else None)
        lines[f"vehicle{i}"] = ax.add_patch(hull)
        bow = vpos[:2] + 0.5 * Lv * np.array([np.cos(vrpy[2]), np.sin(vrpy[2])])
        ax.plot([vpos[0], bow[0]], [vpos[1], bow[1]], color="k", lw=1.0)
        if numbers:
            away = vpos[:2] - pos[:2]
            away = away / max(float(np.linalg.norm(away)), 1e-9)
            ax.annotate(f"{i}", vpos[:2] + 0.75 * Lv * away, ha="center", va="center", fontsize=10,
                        color=colour, weight="bold")
    return lines


def _initial_scene(df, sc, p, number, name, title, zoom):
    fig, (ax,) = _new_figure((_W, 4.2) if not zoom else (_W, 5.6), layout="constrained")
    lines = _draw_environment_xy(ax, sc, p)
    R = p.vehicle_vehicle.R
    gd0 = _position(df, "gd", 0)
    lines["swarm_sphere"] = ax.add_patch(Circle(gd0[:2], R, fill=False, edgecolor=_SWARM_COLOUR, lw=1.6,
                                                label=f"vehicle-vehicle influence (R = {R:g} m around $G_d(0)$)"))
    (lines["gd"],) = ax.plot(gd0[0], gd0[1], "+", color=_SWARM_COLOUR, ms=10, mew=2, label="$G_d(0)$")
    lines.update(_draw_swarm_xy(ax, df, p, 0, numbers=zoom))
    _top_view_axes(ax)
    if zoom:
        half = R + 1.5
        obj = _position(df, "obj", 0)
        ax.set_xlim(obj[0] - half, obj[0] + half)
        ax.set_ylim(obj[1] + half, obj[1] - half)
        ax.set_aspect("equal", adjustable="box")
    else:
        ax.margins(0.03)
        ax.autoscale_view()
        _fit_height(fig, ax, _W - 0.6, extra=1.9)
    ax.set_title(f"t = {_col(df, 't')[0]:g} s, view from above (z down, into the page)", fontsize=8)
    _finish_axes(ax, outside=True, ncol=2)
    fig.suptitle(title, fontsize=9.5)
    return _result(name, number, fig, (ax,), lines)


def fig15_initial_conditions(df, sc, p) -> FigureResult:
    """Fig. 15: initial conditions of the swarm with the object, obstacles and influence areas.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series of the run; the first row gives the initial poses.
    sc : study.world.scenario.Scenario
        Obstacles and desired trajectory.
    p : study.parameters.Parameters
        R (green circle), d_O (red circles), vehicle and object sizes.

    Returns
    -------
    FigureResult
        ``lines`` holds ``"object"``, ``"vehicle1"`` .. ``"vehicleN"`` (hull rectangles),
        ``"obstacleJ"`` and ``"obstacleJ_influence"`` (circles), ``"swarm_sphere"``, ``"gd"`` and
        ``"desired_path"``.
    """
    return _initial_scene(df, sc, p, 15, "fig15_initial_conditions",
                          "Fig. 15: initial conditions of the I-AUV swarm, object, obstacles and influence areas",
                          zoom=False)


def fig16_initial_zoom(df, sc, p) -> FigureResult:
    """Fig. 16: Fig. 15 zoomed on the swarm (the object and R + 1.5 m around it).

    Parameters
    ----------
    df, sc, p
        As for :func:`fig15_initial_conditions`.

    Returns
    -------
    FigureResult
        Same artists as :func:`fig15_initial_conditions`; the vehicles are numbered.
    """
    return _initial_scene(df, sc, p, 16, "fig16_initial_zoom",
                          "Fig. 16: zoom on the initial conditions of the swarm with the influence areas",
                          zoom=True)


# ----------------------------------------------------------------------------
# Figs. 17-20: motion of each vehicle
# ----------------------------------------------------------------------------
def fig17_20_vehicle_motion(df, k: int) -> FigureResult:
    """Figs. 17-20: position and orientation of vehicle ``k`` against time.

    The times at which the vehicle is nearest to each obstacle (peak of its obstacle force) are
    marked by vertical lines on both panels.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series of the run.
    k : int
        Vehicle number, 1 to 4; the figure is the paper's Fig. ``16 + k``.

    Returns
    -------
    FigureResult
        Two panels; ``lines`` holds ``"x"``, ``"y"``, ``"z"`` (m), ``"roll"``, ``"pitch"``,
        ``"yaw"`` (deg) and ``"nearest_obstacleJ"`` for the marks.
    """
    if k not in (1, 2, 3, 4):
        raise ValueError(f"k must be 1, 2, 3 or 4 (Figs. 17-20), got {k!r}")
    prefix = f"v{k}"
    _require(df, ["t"] + [f"{prefix}_{c}" for c in _AXES_XYZ + ("roll", "pitch", "yaw")])
    t = _col(df, "t")
    # five panels: x (tens of metres), y and z (decimetres of change) each on its own axis, and yaw (degrees)
    # apart from the roll and pitch (tenths of a degree) the smoothness claim is about
    fig, (ax_x, ax_y, ax_z, ax_rp, ax_yaw) = _new_figure((_W, 8.0), nrows=5, sharex=True)
    panels = (ax_x, ax_y, ax_z, ax_rp, ax_yaw)
    lines = {}
    for c, text, ax in (("x", "x (north)", ax_x), ("y", "y (east)", ax_y), ("z", "z (down)", ax_z)):
        (lines[c],) = ax.plot(t, _col(df, f"{prefix}_{c}"), color=_COMPONENT_COLOURS[c], ls=_COMPONENT_STYLES[c],
                              label=text)
    for (c, text), colour in zip(_ANGLES, _COMPONENT_COLOURS.values()):
        ax = ax_yaw if c == "yaw" else ax_rp
        (lines[c],) = ax.plot(t, _unwrap_deg(df[f"{prefix}_{c}"]), color=colour, ls=_ANGLE_STYLES[c], label=text)
    for (j, tj), style in zip(_nearest_obstacle_times(df, k).items(), _OBSTACLE_MARK_STYLES):
        for n, ax in enumerate(panels):
            vl = ax.axvline(tj, color="0.35", ls=style, lw=1.0,
                            label=f"nearest to obstacle {j} (t = {tj:.0f} s)" if n == 0 else None)
            lines.setdefault(f"nearest_obstacle{j}", vl)
    ax_x.set_ylabel("x [m]")
    ax_y.set_ylabel("y [m]")
    ax_z.set_ylabel("z [m]")
    ax_rp.set_ylabel("roll, pitch [deg]")
    ax_yaw.set_ylabel("yaw [deg]")
    ax_yaw.set_xlabel("t [s]")
    ax_x.set_title("position (world NED) and orientation (ZYX Euler angles, unwrapped)", fontsize=8)
    for ax in panels:
        _finish_axes(ax, loc="best")
        ax.ticklabel_format(axis="y", useOffset=False)
    ax_x.set_xlim(t[0], t[-1])
    fig.suptitle(f"Fig. {16 + k}: vehicle {k} position and orientation", fontsize=9.5)
    return _result(f"fig{16 + k:02d}_vehicle{k}_motion", 16 + k, fig, panels, lines)


# ----------------------------------------------------------------------------
# Figs. 21-26: forces on vehicle 1
# ----------------------------------------------------------------------------
def _force_figure(df, contribution, vehicle, number, name, title, magnitude):
    cols = [f"v{vehicle}_f_{contribution}_{c}" for c in _AXES_XYZ]
    _require(df, ["t"] + cols)
    t = _col(df, "t")
    F = df[cols].to_numpy(dtype=float)
    fig, (ax,) = _new_figure((_W, 3.6))
    lines = {}
    for c, column in zip(_AXES_XYZ, F.T):
        (lines[c],) = ax.plot(t, column, color=_COMPONENT_COLOURS[c], ls=_COMPONENT_STYLES[c], lw=1.2,
                              label=f"$F_{c}$")
    if magnitude:
        (lines["magnitude"],) = ax.plot(t, np.linalg.norm(F, axis=1), color="k", lw=1.6, alpha=0.6,
                                        label=r"$\|F\|$")
    ax.axhline(0.0, color="0.5", lw=0.8)
    for (j, tj), style in zip(_nearest_obstacle_times(df, vehicle).items(), _OBSTACLE_MARK_STYLES):
        lines[f"nearest_obstacle{j}"] = ax.axvline(tj, color="0.35", ls=style, lw=1.0,
                                                   label=f"nearest to obstacle {j} (t = {tj:.0f} s)")
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("force [N] (world frame NED)")
    _finish_axes(ax, outside=True, ncol=3)
    fig.suptitle(title, fontsize=9.5)
    return _result(name, number, fig, (ax,), lines)


def fig21_total_force(df, *, vehicle: int = 1) -> FigureResult:
    """Fig. 21: total potential force on a vehicle (components and magnitude) against time.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series with the columns ``v{vehicle}_f_total_{x,y,z}``.
    vehicle : int, optional
        Vehicle number; the paper shows vehicle 1.

    Returns
    -------
    FigureResult
        ``lines`` holds ``"x"``, ``"y"``, ``"z"``, ``"magnitude"`` and the nearest-obstacle marks.
    """
    return _force_figure(df, "total", vehicle, 21, "fig21_total_force",
                         f"Fig. 21: vehicle {vehicle} total force due to the potential interactions",
                         magnitude=True)


def fig22_26_force(df, name: str, *, vehicle: int = 1) -> FigureResult:
    """Figs. 22-26: one potential contribution to the force on a vehicle against time.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series with the columns ``v{vehicle}_f_{name}_{x,y,z}``.
    name : str
        ``"swarm"`` (Fig. 22), ``"polygon"`` (23), ``"collisions"`` (24), ``"obstacle1"`` (25)
        or ``"obstacle2"`` (26); see :data:`FORCE_FIGURES`.
    vehicle : int, optional
        Vehicle number; the paper shows vehicle 1.

    Returns
    -------
    FigureResult
        ``lines`` holds the world-frame components ``"x"``, ``"y"``, ``"z"`` and the
        nearest-obstacle marks.
    """
    if name not in FORCE_FIGURES:
        raise ValueError(f"name must be one of {sorted(FORCE_FIGURES)}, got {name!r}")
    number, what = FORCE_FIGURES[name]
    return _force_figure(df, name, vehicle, number, f"fig{number}_force_{name}",
                         f"Fig. {number}: vehicle {vehicle} force due to {what}", magnitude=False)


# ----------------------------------------------------------------------------
# Figs. 27-28: trajectories and final conditions
# ----------------------------------------------------------------------------
def _sphere_wire(centre, radius, n=16):
    u, v = np.meshgrid(np.linspace(0.0, 2.0 * np.pi, n + 1), np.linspace(0.0, np.pi, n // 2 + 1))
    return (centre[0] + radius * np.cos(u) * np.sin(v), centre[1] + radius * np.sin(u) * np.sin(v),
            centre[2] + radius * np.cos(v))


def fig27_trajectories_3d(df, sc, p) -> FigureResult:
    """Fig. 27: final conditions of the swarm with the 3-D trajectories.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series of the run.
    sc : study.world.scenario.Scenario
        Obstacles (wireframe spheres) and desired path.
    p : study.parameters.Parameters
        Box sizes of the vehicles and the object, R.

    Returns
    -------
    FigureResult
        One 3-D axes. ``lines`` holds the trajectories ``"vehicle1"`` .. and ``"object"``, the
        boxes at the last sample ``"vehicle1_final"`` .. and ``"object_final"`` (line
        collections), ``"obstacleJ"`` (wireframes), ``"desired_path"`` and
        ``"swarm_sphere_final"`` (the horizontal great circle of the swarm sphere at the end).
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    fig = Figure(figsize=(_W, 5.6), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    lines = {}
    pts = []
    last = len(df) - 1
    for i in _vehicle_ids(df):
        xyz = _position(df, f"v{i}")
        (lines[f"vehicle{i}"],) = ax.plot(*xyz.T, color=_vcolour(i), lw=1.2, ls=LINE_STYLES[(i - 1) % 4],
                                          label=f"vehicle {i}")
        pos, rpy = _pose(df, f"v{i}", last)
        lines[f"vehicle{i}_final"] = ax.add_collection3d(
            Line3DCollection(_box_edges(pos, rpy, _sizes(p.vehicle)), colors=_vcolour(i), linewidths=1.5))
        pts.append(xyz)
    xyz = _position(df, "obj")
    (lines["object"],) = ax.plot(*xyz.T, color=_OBJECT_COLOUR, lw=1.6, label="object centre")
    pos, rpy = _pose(df, "obj", last)
    lines["object_final"] = ax.add_collection3d(
        Line3DCollection(_box_edges(pos, rpy, _sizes(p.object)), colors=_OBJECT_COLOUR, linewidths=1.5,
                         label="final configuration (boxes)"))
    pts.append(xyz)
    tr = sc.trajectory
    (lines["desired_path"],) = ax.plot(*np.array([tr.start, tr.end]).T, color=_PATH_COLOUR, lw=1.2, ls="--",
                                       label="desired trajectory $G_d(t)$")
    for j, ob in enumerate(sc.obstacles, start=1):
        lines[f"obstacle{j}"] = ax.plot_wireframe(*_sphere_wire(ob.centre, ob.radius), color="0.45", lw=0.5,
                                                  label="obstacles" if j == 1 else None)
        pts.append(ob.centre + ob.radius * np.vstack([np.eye(3), -np.eye(3)]))
    R = p.vehicle_vehicle.R
    gd = _position(df, "gd", last)
    a = np.linspace(0.0, 2.0 * np.pi, 121)
    ring = np.column_stack([gd[0] + R * np.cos(a), gd[1] + R * np.sin(a), np.full_like(a, gd[2])])
    (lines["swarm_sphere_final"],) = ax.plot(*ring.T, color=_SWARM_COLOUR, lw=1.2,
                                             label=f"swarm sphere at the end (R = {R:g} m)")
    pts.append(ring)
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 1.0) * 1.04
    span = np.maximum(span, _MIN_SPAN_3D * span.max())  # equal scales; room in the thin directions
    centre = 0.5 * (lo + hi)
    for setter, c, s in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, span):
        setter(c - 0.5 * s, c + 0.5 * s)
    ax.set_box_aspect(tuple(span), zoom=1.05)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.invert_yaxis()
    ax.invert_zaxis()
    ax.set_xlabel("x (north) [m]")
    ax.set_ylabel("y (east) [m]")
    ax.set_zlabel("z (down) [m]")
    ax.view_init(elev=24.0, azim=-58.0)
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=_LEGEND_FONT,
               frameon=False)
    ax.set_title(f"trajectories over 0-{_col(df, 't')[-1]:g} s, boxes at the last sample; "
                 "equal scales, z axis points down", fontsize=8)
    fig.suptitle("Fig. 27: final conditions of the I-AUV swarm (3-D trajectories)", fontsize=9.5)
    return _result("fig27_trajectories_3d", 27, fig, (ax,), lines)


def fig28_trajectories_xy(df, sc, p) -> FigureResult:
    """Fig. 28: final conditions of the swarm with the trajectories in the x-y plane.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series of the run.
    sc : study.world.scenario.Scenario
        Obstacles and desired path.
    p : study.parameters.Parameters
        R (final desired sphere), vehicle and object sizes.

    Returns
    -------
    FigureResult
        ``lines`` holds the trajectories ``"vehicle1_path"`` .., ``"object_path"``,
        ``"desired_path"``, ``"obstacleJ"``, ``"swarm_sphere_final"`` (circle of radius R around
        G_d at the last sample) and the final hulls ``"vehicle1"`` .. and ``"object"``.
    """
    fig, (ax,) = _new_figure((_W, 4.0), layout="constrained")
    lines = _draw_environment_xy(ax, sc, p, influence=False)
    for i in _vehicle_ids(df):
        xy = _position(df, f"v{i}")
        (lines[f"vehicle{i}_path"],) = ax.plot(xy[:, 0], xy[:, 1], color=_vcolour(i), lw=1.1,
                                               ls=LINE_STYLES[(i - 1) % 4], label=f"vehicle {i} trajectory")
        ax.plot(xy[0, 0], xy[0, 1], "o", color=_vcolour(i), ms=4)
    xy = _position(df, "obj")
    (lines["object_path"],) = ax.plot(xy[:, 0], xy[:, 1], color=_OBJECT_COLOUR, lw=1.4, label="object centre")
    last = len(df) - 1
    R = p.vehicle_vehicle.R
    gd = _position(df, "gd", last)
    lines["swarm_sphere_final"] = ax.add_patch(
        Circle(gd[:2], R, fill=False, edgecolor=_SWARM_COLOUR, lw=1.6,
               label=f"desired swarm sphere at the end (R = {R:g} m)"))
    (lines["gd_final"],) = ax.plot(gd[0], gd[1], "+", color=_SWARM_COLOUR, ms=10, mew=2,
                                   label=f"$G_d$ at t = {_col(df, 't')[last]:g} s")
    final = _draw_swarm_xy(ax, df, p, last, start_label=False)
    lines.update(final)
    _top_view_axes(ax)
    ax.margins(0.04)
    ax.autoscale_view()
    _fit_height(fig, ax, _W - 0.6, extra=1.9)
    ax.set_title("view from above (z down, into the page); dots: start, boxes: last sample", fontsize=8)
    _finish_axes(ax, outside=True, ncol=3)
    fig.suptitle("Fig. 28: final conditions of the I-AUV swarm (2-D trajectories, x-y plane)", fontsize=9.5)
    return _result("fig28_trajectories_xy", 28, fig, (ax,), lines)


# ----------------------------------------------------------------------------
# everything, and the animation
# ----------------------------------------------------------------------------
def draw_all(df, sc, p, out_dir, *, dpi: int = DPI, formats=("png", "pdf")) -> dict[str, FigureResult]:
    """Draw every figure of the paper that the run supports and write it to ``out_dir``.

    Figs. 5-7 and 15-24, 27 and 28 are always drawn; Figs. 25 and 26 only when the time series
    holds the force of the first, respectively second, obstacle.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series of the run.
    sc : study.world.scenario.Scenario
        The scenario of the run.
    p : study.parameters.Parameters
        The parameters of the run.
    out_dir : path-like
        Destination folder (created if missing); files are ``figNN_<what>.<format>``.
    dpi : int, optional
        Resolution of the PNG files.
    formats : sequence of str, optional
        File formats written for each figure.

    Returns
    -------
    dict
        File stem -> :class:`FigureResult`, in the order of the paper's numbers.
    """
    results = [fig05_vehicle_vehicle(p), fig06_vehicle_object(p), fig07_vehicle_environment(p),
               fig15_initial_conditions(df, sc, p), fig16_initial_zoom(df, sc, p)]
    results += [fig17_20_vehicle_motion(df, k) for k in (1, 2, 3, 4) if f"v{k}_x" in df.columns]
    results.append(fig21_total_force(df))
    for name in FORCE_FIGURES:
        if f"v1_f_{name}_x" in df.columns:
            results.append(fig22_26_force(df, name))
    results += [fig27_trajectories_3d(df, sc, p), fig28_trajectories_xy(df, sc, p)]
    out = {}
    for res in results:
        res.save(out_dir, dpi=dpi, formats=formats)
        out[res.name] = res
    return out


def animate_top_view(df, sc, p, path, *, fps: int = 12, max_frames: int = 150, dpi: int = 90,
                     trail_seconds: float | None = None) -> Path:
    """Write a GIF of the transport seen from above.

    Each frame shows the object box and the vehicle hulls at one sample, the obstacles with their
    influence areas, the desired path, G_d with its swarm circle of radius R, and the trails of
    the vehicles and the object. Samples are taken evenly over the run so that at most
    ``max_frames`` frames are written.

    Parameters
    ----------
    df : pandas.DataFrame
        Time series of the run.
    sc : study.world.scenario.Scenario
        Obstacles and desired path.
    p : study.parameters.Parameters
        R, d_O and the box sizes.
    path : path-like
        Output file (``.gif``); its folder is created if missing.
    fps : int, optional
        Frames per second of the GIF.
    max_frames : int, optional
        Upper bound on the number of frames.
    dpi : int, optional
        Resolution of the frames (the figure is 10 in wide, its height fits the scene).
    trail_seconds : float or None, optional
        Length of the trails in seconds; ``None`` draws the whole past.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from matplotlib.animation import PillowWriter

    if max_frames < 1 or fps < 1:
        raise ValueError("fps and max_frames must be positive")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    t = _col(df, "t")
    rows = np.unique(np.linspace(0, len(df) - 1, min(int(max_frames), len(df))).round().astype(int))
    vehicles = _vehicle_ids(df)
    L, B, _ = _sizes(p.object)
    Lv, Bv, _ = _sizes(p.vehicle)
    R = p.vehicle_vehicle.R

    fig = Figure(figsize=(10.0, 4.5))
    ax = fig.add_subplot()
    _draw_environment_xy(ax, sc, p)
    obj_xy = _position(df, "obj")[:, :2]
    veh_xy = {i: _position(df, f"v{i}")[:, :2] for i in vehicles}
    gd_xy = _position(df, "gd")[:, :2]
    obj_yaw = _col(df, "obj_yaw")
    veh_yaw = {i: _col(df, f"v{i}_yaw") for i in vehicles}
    obj_patch = ax.add_patch(Polygon(_rectangle_xy(obj_xy[0], obj_yaw[0], L, B), closed=True, facecolor="0.8",
                                     edgecolor="k", lw=1.2, label="object"))
    (obj_trail,) = ax.plot([], [], color="k", lw=0.9)
    hulls, trails = {}, {}
    for i in vehicles:
        hulls[i] = ax.add_patch(Polygon(_rectangle_xy(veh_xy[i][0], veh_yaw[i][0], Lv, Bv), closed=True,
                                        facecolor=_vcolour(i), edgecolor="k", lw=0.6, label=f"vehicle {i}"))
        (trails[i],) = ax.plot([], [], color=_vcolour(i), lw=0.8)
    swarm = ax.add_patch(Circle(gd_xy[0], R, fill=False, edgecolor=_SWARM_COLOUR, lw=1.2,
                                label=f"swarm sphere R = {R:g} m"))
    (gd_mark,) = ax.plot(*gd_xy[0], "+", color=_SWARM_COLOUR, ms=8, mew=2, label="$G_d(t)$")
    clock = ax.text(0.01, 0.02, "", transform=ax.transAxes, fontsize=9,
                    bbox=dict(facecolor="w", edgecolor="0.7", alpha=0.85))
    # the view holds the motion, G_d's circle and the obstacles; the influence rings are cut by it
    every = [obj_xy, gd_xy - R, gd_xy + R] + list(veh_xy.values())
    every += [np.array([ob.centre[:2] - ob.radius, ob.centre[:2] + ob.radius]) for ob in sc.obstacles]
    every = np.vstack(every)
    lo, hi = every.min(axis=0) - 1.5, every.max(axis=0) + 1.5
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(hi[1], lo[1])
    _top_view_axes(ax)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=5, fontsize=7)
    ax.set_title(f"{sc.name} scenario: transport seen from above (z down, into the page)", fontsize=10)
    _fit_height(fig, ax, 9.0, extra=1.7)
    fig.tight_layout()
    step = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    span = None if trail_seconds is None else max(1, int(round(trail_seconds / step)))

    writer = PillowWriter(fps=int(fps))
    with writer.saving(fig, str(path), dpi):
        for r in rows:
            first = 0 if span is None else max(0, r - span)
            obj_patch.set_xy(_rectangle_xy(obj_xy[r], obj_yaw[r], L, B))
            obj_trail.set_data(obj_xy[first:r + 1, 0], obj_xy[first:r + 1, 1])
            for i in vehicles:
                hulls[i].set_xy(_rectangle_xy(veh_xy[i][r], veh_yaw[i][r], Lv, Bv))
                trails[i].set_data(veh_xy[i][first:r + 1, 0], veh_xy[i][first:r + 1, 1])
            swarm.set_center(gd_xy[r])
            gd_mark.set_data([gd_xy[r, 0]], [gd_xy[r, 1]])
            clock.set_text(f"t = {t[r]:6.1f} s")
            writer.grab_frame()
    return path


# ----------------------------------------------------------------------------
# the report's own figures: drawn at print size (one width), greyscale-safe
# ----------------------------------------------------------------------------
#: Width of a full-width figure on the report's A4 page (174 mm text width), inches: figures drawn at
#: this width are embedded unscaled, so a font of N pt prints at N pt.
PRINT_WIDTH_IN = 174.0 / 25.4
#: Smallest font of any text at print size, pt.
MIN_PRINT_FONT = 7.0
#: Line styles and markers that tell series apart without colour (vehicles, pairs, components).
LINE_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)))
MARKERS = ("o", "s", "^", "D", "v", "x", "P", "*")


def _style(k: int, n_points: int) -> dict:
    """Colour, line style and sparse markers of series ``k`` (0-based) of ``n_points`` samples."""
    return {"color": _VEHICLE_COLOURS[k % len(_VEHICLE_COLOURS)], "ls": LINE_STYLES[k % len(LINE_STYLES)],
            "marker": MARKERS[k % len(MARKERS)], "markevery": max(1, n_points // 8) + 3 * k, "ms": 3.5, "lw": 1.1}


def _legend_below(ax, ncol: int = 4, fontsize: float = 7.5) -> None:
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=ncol, fontsize=fontsize,
                  frameon=False)


def key_figure(df, sc, p) -> FigureResult:
    """The report's key figure: the transport seen from above, hulls drawn at the closest approach to
    each obstacle (the row where a vehicle's frame origin is nearest the obstacle's surface)."""
    fig, (ax,) = _new_figure((PRINT_WIDTH_IN, 2.6))
    lines = _draw_environment_xy(ax, sc, p, influence=False)
    P = {i: _position(df, f"v{i}") for i in _vehicle_ids(df)}
    n = len(df)
    for k, (i, xy) in enumerate(P.items()):
        st = _style(k, n)
        (lines[f"vehicle{i}_path"],) = ax.plot(xy[:, 0], xy[:, 1], label=f"vehicle {i}", **dict(st, lw=0.9))
    obj = _position(df, "obj")
    (lines["object_path"],) = ax.plot(obj[:, 0], obj[:, 1], color="k", lw=1.6, label="object centre")
    for j, ob in enumerate(sc.obstacles, start=1):
        d = np.stack([np.linalg.norm(xy - ob.centre, axis=1) for xy in P.values()], axis=1)
        row = int(np.unravel_index(int(np.argmin(d)), d.shape)[0])
        _draw_swarm_xy(ax, df, p, row, numbers=False, start_label=False)
    allxy = np.vstack(list(P.values()) + [obj])
    pad = 1.5
    ax.set_xlim(min(allxy[:, 0].min(), min(o.centre[0] - o.radius for o in sc.obstacles)) - pad,
                max(allxy[:, 0].max(), max(o.centre[0] + o.radius for o in sc.obstacles)) + pad)
    ax.set_ylim(min(allxy[:, 1].min(), min(o.centre[1] - o.radius for o in sc.obstacles)) - pad,
                max(allxy[:, 1].max(), max(o.centre[1] + o.radius for o in sc.obstacles)) + pad)
    _top_view_axes(ax)
    ax.tick_params(labelsize=7.5)
    ax.xaxis.label.set_size(8)
    ax.yaxis.label.set_size(8)
    ax.grid(True, alpha=0.3)
    _legend_below(ax, ncol=4, fontsize=7)
    return _result("key_figure", 0, fig, (ax,), lines)


def series_figure(t, panels, *, title=None, xlabel="t [s]", height=None, name="series") -> FigureResult:
    """Time series on stacked panels with a shared time axis.

    ``panels`` is a list of dicts: ``{"series": {label: y}, "ylabel": str, "hline": (value, label) | None,
    "ylim": (lo, hi) | None}``; each series gets its own colour, line style and markers.
    """
    n = len(panels)
    fig, axes = _new_figure((PRINT_WIDTH_IN, height or (1.2 + 1.9 * n)), nrows=n, sharex=True)
    lines = {}
    t = np.asarray(t, float)
    for ax, panel in zip(axes, panels):
        for k, (label, y) in enumerate(panel["series"].items()):
            y = np.asarray(y, float)
            if panel.get("ylim"):                   # outside the shown range: not drawn (no stray markers)
                y = np.where((y < panel["ylim"][0]) | (y > panel["ylim"][1]), np.nan, y)
            (lines[label],) = ax.plot(t, y, label=label, **_style(k, len(t)))
        if panel.get("hline"):
            value, hl = panel["hline"]
            ax.axhline(value, color="0.2", ls=(0, (6, 3)), lw=1.0, label=hl)
        if panel.get("ylim"):
            ax.set_ylim(*panel["ylim"])
        ax.set_ylabel(panel["ylabel"], fontsize=8)
        ax.tick_params(labelsize=7.5)
        ax.grid(True, alpha=0.3)
        ax.legend(loc=panel.get("loc", "upper right"), fontsize=7, ncol=panel.get("ncol", 3), framealpha=0.85)
    axes[-1].set_xlabel(xlabel, fontsize=8)
    axes[0].set_xlim(t[0], t[-1])
    if title:
        fig.suptitle(title, fontsize=9)
    return _result(name, 0, fig, axes, lines)


def acoustic_schedule(log, first_s: float = 60.0) -> FigureResult:
    """The acoustic schedule from a run's network log: each frame sent, by sender (rows) and kind
    (marker), over the first ``first_s`` seconds (top) and the whole run as frames per minute (bottom)."""
    sends = log[log.event == "send"]
    kinds = sorted(sends.kind.unique())
    srcs = sorted(sends.src.unique())
    name = {s: ("surface vehicle" if s < 0 else f"vehicle {int(s) + 1}") for s in srcs}
    fig, (ax1, ax2) = _new_figure((PRINT_WIDTH_IN, 4.6), nrows=2)
    lines = {}
    early = sends[sends.time <= first_s]
    for k, kind in enumerate(kinds):
        sub = early[early.kind == kind]
        y = [srcs.index(s) for s in sub.src]
        lines[kind] = ax1.scatter(sub.time, y, marker=MARKERS[k % len(MARKERS)], s=16,
                                  color=_VEHICLE_COLOURS[k % len(_VEHICLE_COLOURS)], label=kind.replace("_", " "),
                                  edgecolors="k", linewidths=0.3)
    ax1.set_yticks(range(len(srcs)), [name[s] for s in srcs], fontsize=7.5)
    ax1.set_xlabel("t [s]", fontsize=8)
    ax1.set_xlim(0, first_s)
    ax1.set_title(f"frames sent in the first {first_s:g} s", fontsize=8)
    ax1.tick_params(labelsize=7.5)
    ax1.grid(True, axis="x", alpha=0.3)
    ax1.legend(loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=len(kinds), fontsize=7, frameon=False)
    t_end = float(log.time.max())
    edges = np.arange(0.0, t_end + 60.0, 60.0)
    for k, kind in enumerate(kinds):
        sub = sends[sends.kind == kind]
        h, _ = np.histogram(sub.time, edges)
        ax2.plot(edges[:-1] / 60.0, h, drawstyle="steps-post", label=kind.replace("_", " "),
                 **{kk: v for kk, v in _style(k, len(h)).items() if kk != "markevery"}, markevery=2)
    lost = log[(log.event == "deliver") & (log.lost.astype(str).str.lower() == "true")] if "lost" in log else []
    ax2.set_xlabel("t [min]", fontsize=8)
    ax2.set_ylabel("frames sent per minute", fontsize=8)
    ax2.set_title(f"frames per minute over the run ({len(sends)} sent, {len(lost)} lost)", fontsize=8)
    ax2.tick_params(labelsize=7.5)
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc="center right", fontsize=7, ncol=1, framealpha=0.85)
    return _result("acoustic_schedule", 0, fig, (ax1, ax2), lines)


def time_split_chart(seconds: Mapping[str, float], labels: Mapping[str, str], detail=None) -> FigureResult:
    """Horizontal bars of the wall seconds of each part of a run (a benchmark's split), with percentages."""
    items = sorted(seconds.items(), key=lambda kv: kv[1])
    total = sum(v for _, v in items) or 1.0
    fig, (ax,) = _new_figure((PRINT_WIDTH_IN, 0.45 * len(items) + 1.0))
    hatches = ("", "//", "..", "xx", "\\\\", "++")
    bars = ax.barh(range(len(items)), [v for _, v in items], color="0.7", edgecolor="k", lw=0.6)
    for k, (b, (key, v)) in enumerate(zip(bars, items)):
        b.set_hatch(hatches[k % len(hatches)])
        ax.text(v, k, f"  {v:.2f} s ({100 * v / total:.0f} %)", va="center", fontsize=7.5)
    ax.set_yticks(range(len(items)), [labels.get(k, k) for k, _ in items], fontsize=7.5)
    ax.set_xlabel("wall time [s]", fontsize=8)
    ax.set_xlim(0, max(v for _, v in items) * 1.35)
    ax.tick_params(labelsize=7.5)
    ax.grid(True, axis="x", alpha=0.3)
    return _result("time_split", 0, fig, (ax,), {k: b for (k, _), b in zip(items, bars)})
