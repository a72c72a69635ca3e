"""Figures of the paper: the drawn artists, the files written, the animation.

Most tests draw a synthetic time series that has the runner's exact columns (so no simulation is
needed); one slow test draws a short real run of the paper scenario.
"""
from __future__ import annotations

import re
from dataclasses import FrozenInstanceError

import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from study.analysis import figures as F
from study.vehicle.potentials import PotentialGains, characteristic_curves
from study.world.runner import columns
from study.world.scenario import load_scenario

T_END = 60.0
T_OBSTACLE = (20.0, 40.0)  # peaks of the synthetic obstacle forces on every vehicle
OFFSETS = np.array([[1.05, 2.5], [-1.05, 2.5], [-1.05, -2.5], [1.05, -2.5]])


def synthetic_timeseries(n_obstacles: int = 2) -> pd.DataFrame:
    """A time series with the runner's columns: the swarm moving along x, forces with known peaks."""
    t = np.round(np.arange(0.0, T_END + 1e-9, 0.1), 10)
    df = pd.DataFrame(0.0, index=np.arange(len(t)), columns=columns(4, n_obstacles))
    df["t"] = t
    gd_x = 0.5 * t
    df["gd_x"], df["gd_y"], df["gd_z"] = gd_x, 0.0, 20.0
    df["obj_x"], df["obj_y"], df["obj_z"] = gd_x - 1.0, 0.3 * np.sin(0.1 * t), 20.0
    df["obj_yaw"] = 0.05 * np.sin(0.2 * t)
    for i, (dx, dy) in enumerate(OFFSETS, start=1):
        df[f"v{i}_x"] = df["obj_x"] + dx
        df[f"v{i}_y"] = df["obj_y"] + dy
        df[f"v{i}_z"] = 20.0 - 0.3 + 0.01 * t
        df[f"v{i}_roll"] = 0.01 * np.sin(t)
        df[f"v{i}_pitch"] = -0.01
        # heading towards the object and through +-pi for vehicle 3 (tests the unwrapping)
        base = -np.sign(dy) * np.radians(96.0)
        df[f"v{i}_yaw"] = np.angle(np.exp(1j * (base + (np.pi / 2 if i == 3 else 0.0) + 0.02 * t)))
        df[f"v{i}_f_swarm_x"] = 2.0 * np.maximum(np.sin(0.5 * t), 0.0)
        df[f"v{i}_f_polygon_y"] = 0.02 * np.sign(dy)
        for j in range(1, n_obstacles + 1):
            df[f"v{i}_f_obstacle{j}_y"] = -5.0 * np.exp(-((t - T_OBSTACLE[j - 1]) / 3.0) ** 2)
        for c in "xyz":
            parts = ["swarm", "polygon", "collisions", "ws", "racoll"] + [f"obstacle{j}" for j in
                                                                          range(1, n_obstacles + 1)]
            df[f"v{i}_f_total_{c}"] = sum(df[f"v{i}_f_{n}_{c}"] for n in parts)
    return df


@pytest.fixture(scope="module")
def df():
    return synthetic_timeseries()


@pytest.fixture(scope="module")
def sc():
    return load_scenario("paper")


def _all_results(df, sc, p):
    out = [F.fig05_vehicle_vehicle(p), F.fig06_vehicle_object(p), F.fig07_vehicle_environment(p),
           F.fig15_initial_conditions(df, sc, p), F.fig16_initial_zoom(df, sc, p)]
    out += [F.fig17_20_vehicle_motion(df, k) for k in (1, 2, 3, 4)]
    out.append(F.fig21_total_force(df))
    out += [F.fig22_26_force(df, name) for name in F.FORCE_FIGURES]
    out += [F.fig27_trajectories_3d(df, sc, p), F.fig28_trajectories_xy(df, sc, p)]
    return out


@pytest.fixture(scope="module")
def results(df, sc):
    import study

    return _all_results(df, sc, study.load_parameters())


def _has_legend(res) -> bool:
    return bool(res.figure.legends) or all(ax.get_legend() is not None for ax in res.axes)


def _has_grid(ax) -> bool:
    if ax.name == "3d":
        return bool(ax._draw_grid)
    return any(g.get_visible() for g in ax.get_xgridlines() + ax.get_ygridlines())


# ----------------------------------------------------------------------------
# every figure
# ----------------------------------------------------------------------------
def test_every_figure_has_number_title_legend_grid_and_labels(results):
    numbers = [r.number for r in results]
    assert numbers == [5, 6, 7, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28]
    for res in results:
        assert isinstance(res, F.FigureResult)
        assert re.fullmatch(rf"fig{res.number:02d}_[a-z0-9_]+", res.name)
        assert res.title.startswith(f"Fig. {res.number}:"), res.title
        assert _has_legend(res), res.name
        for ax in res.axes:
            assert _has_grid(ax), res.name
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), (res.name, ax.get_ylabel())
        assert "[" in res.axes[-1].get_xlabel(), (res.name, res.axes[-1].get_xlabel())
        assert res.lines and all(v is not None for v in res.lines.values())


def test_figure_result_is_frozen(params):
    res = F.fig07_vehicle_environment(params)
    with pytest.raises(FrozenInstanceError):
        res.number = 8


def test_text_is_inside_the_figure(results):
    """Nothing clipped: titles, axes with their labels and tick labels, legends lie inside the canvas."""
    for res in results:
        fig = res.figure
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        box = fig.bbox
        parts = [fig._suptitle, *fig.legends, *res.axes]
        assert len(parts) > 1
        for art in parts:
            ext = art.get_tightbbox(renderer) if hasattr(art, "get_tightbbox") else None
            ext = art.get_window_extent(renderer) if ext is None else ext
            tol = 2.0
            assert ext.x0 >= box.x0 - tol and ext.x1 <= box.x1 + tol, (res.name, art, ext, box)
            assert ext.y0 >= box.y0 - tol and ext.y1 <= box.y1 + tol, (res.name, art, ext, box)


# ----------------------------------------------------------------------------
# Figs. 5-7
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("func, curves, bounds", [
    (F.fig05_vehicle_vehicle, ("swarm", "polygon", "collisions"), ("R", "2R", "d_c")),
    (F.fig06_vehicle_object, ("ws", "racoll"), ("WS_min", "WS_max")),
    (F.fig07_vehicle_environment, ("obstacle",), ("d_O",)),
])
def test_characteristic_figures(func, curves, bounds, params):
    res = func(params)
    ref = characteristic_curves(PotentialGains.from_parameters(params))
    assert len(res.axes) == len(curves)
    for name in curves:
        line = res.lines[name]
        assert isinstance(line, Line2D)
        np.testing.assert_allclose(line.get_xdata(), ref[name][0])
        np.testing.assert_allclose(line.get_ydata(), ref[name][1])
    vv, vo, ve = params.vehicle_vehicle, params.vehicle_object, params.vehicle_environment
    expected = {"R": vv.R, "2R": 2 * vv.R, "d_c": vv.d_c, "WS_min": vo.WS_min, "WS_max": vo.WS_max,
                "d_O": ve.d_O}
    for name in bounds:
        line = res.lines[name]
        assert line.get_linestyle() != "-"
        assert np.allclose(line.get_xdata(), expected[name])
    for ax in res.axes:
        assert ax.get_ylabel() == "f [N], > 0 repulsive"
        assert "[m]" in res.axes[-1].get_xlabel()


def test_fig07_abscissa_is_the_surface_distance(params):
    res = F.fig07_vehicle_environment(params)
    assert "surface" in res.axes[0].get_xlabel()
    d, f = res.lines["obstacle"].get_data()
    assert np.all(f[d >= params.vehicle_environment.d_O] == 0.0)


# ----------------------------------------------------------------------------
# Figs. 15-16
# ----------------------------------------------------------------------------
def test_fig15_initial_conditions(df, sc, params):
    res = F.fig15_initial_conditions(df, sc, params)
    (ax,) = res.axes
    assert ax.get_aspect() == 1.0
    assert ax.yaxis_inverted()
    assert ax.get_xlabel() == "x (north) [m]" and ax.get_ylabel() == "y (east) [m]"
    # object box: centre and sizes from the first row and Table 8
    obj = res.lines["object"]
    assert isinstance(obj, Polygon)
    xy = obj.get_xy()[:4]
    np.testing.assert_allclose(xy.mean(axis=0), df.loc[0, ["obj_x", "obj_y"]].to_numpy(float), atol=1e-12)
    sides = sorted({round(float(np.linalg.norm(xy[k] - xy[k - 1])), 9) for k in range(4)})
    assert sides == sorted([params.object.length, params.object.breadth])
    for i in range(1, 5):
        hull = res.lines[f"vehicle{i}"].get_xy()[:4]
        np.testing.assert_allclose(hull.mean(axis=0), df.loc[0, [f"v{i}_x", f"v{i}_y"]].to_numpy(float))
        edge = hull[0] - hull[1]  # along the hull length
        assert np.isclose(np.linalg.norm(edge), params.vehicle.length)
        assert np.isclose(np.arctan2(edge[1], edge[0]), df.loc[0, f"v{i}_yaw"])
    swarm = res.lines["swarm_sphere"]
    assert isinstance(swarm, Circle) and swarm.get_radius() == params.vehicle_vehicle.R
    np.testing.assert_allclose(swarm.center, df.loc[0, ["gd_x", "gd_y"]].to_numpy(float))
    assert swarm.get_edgecolor()[:3] == pytest.approx((0.0, 0.5019607843137255, 0.0))
    for j, ob in enumerate(sc.obstacles, start=1):
        body, ring = res.lines[f"obstacle{j}"], res.lines[f"obstacle{j}_influence"]
        assert body.get_fill() and body.get_radius() == ob.radius
        assert not ring.get_fill()
        assert ring.get_radius() == pytest.approx(ob.radius + params.vehicle_environment.d_O)
        assert ring.get_edgecolor()[:3] == pytest.approx((1.0, 0.0, 0.0))
    path = res.lines["desired_path"]
    np.testing.assert_allclose(path.get_xdata(), [sc.trajectory.start[0], sc.trajectory.end[0]])
    np.testing.assert_allclose(path.get_ydata(), [sc.trajectory.start[1], sc.trajectory.end[1]])
    # the whole scene is in view
    x0, x1 = sorted(ax.get_xlim())
    assert x0 < sc.trajectory.start[0] and x1 > sc.trajectory.end[0]


def test_fig16_is_zoomed_on_the_swarm(df, sc, params):
    full = F.fig15_initial_conditions(df, sc, params).axes[0]
    zoom = F.fig16_initial_zoom(df, sc, params).axes[0]
    width = abs(np.diff(zoom.get_xlim())[0])
    assert width < 0.5 * abs(np.diff(full.get_xlim())[0])
    assert 2 * params.vehicle_vehicle.R <= width <= 2 * params.vehicle_vehicle.R + 6.0
    assert zoom.yaxis_inverted()


# ----------------------------------------------------------------------------
# Figs. 17-20
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("k", [1, 2, 3, 4])
def test_vehicle_motion(df, k):
    res = F.fig17_20_vehicle_motion(df, k)
    assert res.number == 16 + k and res.name == f"fig{16 + k}_vehicle{k}_motion"
    assert res.title == f"Fig. {16 + k}: vehicle {k} position and orientation"
    # quantities of different scale on separate axes: x apart from y and z, yaw apart from roll and pitch
    ax_x, ax_y, ax_z, ax_rp, ax_yaw = res.axes
    assert all("[m]" in a.get_ylabel() for a in (ax_x, ax_y, ax_z)) and all("[deg]" in a.get_ylabel() for a in (ax_rp, ax_yaw))
    assert ax_yaw.get_xlabel() == "t [s]"
    for c, ax in (("x", ax_x), ("y", ax_y), ("z", ax_z)):
        np.testing.assert_allclose(res.lines[c].get_ydata(), df[f"v{k}_{c}"])
        assert res.lines[c].axes is ax, f"{c} on the wrong panel"
    for c, ax in (("roll", ax_rp), ("pitch", ax_rp), ("yaw", ax_yaw)):
        assert res.lines[c].axes is ax, f"{c} on the wrong panel"
        np.testing.assert_allclose(res.lines[c].get_ydata(), np.degrees(np.unwrap(df[f"v{k}_{c}"])))
    # greyscale: the lines sharing a panel differ in line style, not only in colour
    for ax in res.axes:
        styles = [ln.get_linestyle() for ln in ax.get_lines() if not ln.get_label().startswith("nearest")
                  and ln.get_label()[:1] != "_"]
        assert len(set(styles)) == len(styles), f"{ax.get_ylabel()}: lines differ only by colour ({styles})"
    assert np.all(np.abs(np.diff(res.lines["yaw"].get_ydata())) < 5.0)  # no +-180 deg jump
    for j, tj in enumerate(T_OBSTACLE, start=1):
        assert res.lines[f"nearest_obstacle{j}"].get_xdata()[0] == pytest.approx(tj)


def test_vehicle_motion_rejects_other_numbers(df):
    with pytest.raises(ValueError):
        F.fig17_20_vehicle_motion(df, 5)


# ----------------------------------------------------------------------------
# Figs. 21-26
# ----------------------------------------------------------------------------
def test_fig21_total_force(df):
    res = F.fig21_total_force(df)
    cols = [f"v1_f_total_{c}" for c in "xyz"]
    for c in "xyz":
        np.testing.assert_allclose(res.lines[c].get_ydata(), df[f"v1_f_total_{c}"])
    np.testing.assert_allclose(res.lines["magnitude"].get_ydata(), np.linalg.norm(df[cols].to_numpy(), axis=1))
    assert "[N]" in res.axes[0].get_ylabel() and res.axes[0].get_xlabel() == "t [s]"
    assert "Fig. 21: vehicle 1 total force" in res.title


@pytest.mark.parametrize("name, number", [("swarm", 22), ("polygon", 23), ("collisions", 24),
                                          ("obstacle1", 25), ("obstacle2", 26)])
def test_force_contributions(df, name, number):
    res = F.fig22_26_force(df, name)
    assert res.number == number and res.name == f"fig{number}_force_{name}"
    assert res.title.startswith(f"Fig. {number}: vehicle 1 force due to")
    for c in "xyz":
        np.testing.assert_allclose(res.lines[c].get_ydata(), df[f"v1_f_{name}_{c}"])
        np.testing.assert_allclose(res.lines[c].get_xdata(), df["t"])
    assert "[N]" in res.axes[0].get_ylabel() and "world" in res.axes[0].get_ylabel()


def test_force_figure_errors(df):
    with pytest.raises(ValueError):
        F.fig22_26_force(df, "total")
    with pytest.raises(KeyError):
        F.fig22_26_force(synthetic_timeseries(n_obstacles=0), "obstacle1")


# ----------------------------------------------------------------------------
# Figs. 27-28
# ----------------------------------------------------------------------------
def test_fig27_trajectories_3d(df, sc, params):
    res = F.fig27_trajectories_3d(df, sc, params)
    (ax,) = res.axes
    assert ax.name == "3d"
    assert ax.zaxis_inverted()
    assert "down" in ax.get_zlabel() and "[m]" in ax.get_zlabel()
    for i in range(1, 5):
        x, y, z = res.lines[f"vehicle{i}"].get_data_3d()
        np.testing.assert_allclose(z, df[f"v{i}_z"])
        segments = res.lines[f"vehicle{i}_final"]
        assert len(segments._segments3d) == 12
    obj = np.asarray(res.lines["object_final"]._segments3d)
    assert obj.shape == (12, 2, 3)
    np.testing.assert_allclose(obj.reshape(-1, 3).mean(axis=0),
                               df[["obj_x", "obj_y", "obj_z"]].iloc[-1].to_numpy(float), atol=1e-9)
    for j in range(1, len(sc.obstacles) + 1):
        assert isinstance(res.lines[f"obstacle{j}"], LineCollection)  # wireframe


def test_fig28_trajectories_xy(df, sc, params):
    res = F.fig28_trajectories_xy(df, sc, params)
    (ax,) = res.axes
    for i in range(1, 5):
        np.testing.assert_allclose(res.lines[f"vehicle{i}_path"].get_xdata(), df[f"v{i}_x"])
    np.testing.assert_allclose(res.lines["object_path"].get_ydata(), df["obj_y"])
    ring = res.lines["swarm_sphere_final"]
    assert ring.get_radius() == params.vehicle_vehicle.R
    np.testing.assert_allclose(ring.center, df[["gd_x", "gd_y"]].iloc[-1].to_numpy(float))
    assert all(isinstance(res.lines[f"obstacle{j}"], Circle) for j in (1, 2))
    assert ax.get_aspect() == 1.0


# ----------------------------------------------------------------------------
# files
# ----------------------------------------------------------------------------
EXPECTED = ["fig05_vehicle_vehicle", "fig06_vehicle_object", "fig07_vehicle_environment",
            "fig15_initial_conditions", "fig16_initial_zoom", "fig17_vehicle1_motion",
            "fig18_vehicle2_motion", "fig19_vehicle3_motion", "fig20_vehicle4_motion", "fig21_total_force",
            "fig22_force_swarm", "fig23_force_polygon", "fig24_force_collisions", "fig25_force_obstacle1",
            "fig26_force_obstacle2", "fig27_trajectories_3d", "fig28_trajectories_xy"]


def test_draw_all_writes_png_and_pdf(df, sc, params, tmp_path):
    results = F.draw_all(df, sc, params, tmp_path)
    assert list(results) == EXPECTED
    for name in EXPECTED:
        png, pdf = tmp_path / f"{name}.png", tmp_path / f"{name}.pdf"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert pdf.read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{n}.{ext}" for n in EXPECTED for ext in ("png", "pdf"))


def test_draw_all_without_obstacles(sc, params, tmp_path):
    results = F.draw_all(synthetic_timeseries(n_obstacles=0), sc, params, tmp_path, formats=("png",))
    assert "fig25_force_obstacle1" not in results and "fig26_force_obstacle2" not in results
    assert len(list(tmp_path.glob("*.png"))) == len(EXPECTED) - 2


def test_animation_gif(df, sc, params, tmp_path):
    from PIL import Image

    path = F.animate_top_view(df, sc, params, tmp_path / "sub" / "top.gif", fps=10, max_frames=12, dpi=50)
    assert path.is_file() and path.stat().st_size > 0
    assert path.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    with Image.open(path) as im:
        assert 2 <= im.n_frames <= 12


@pytest.mark.slow
def test_figures_of_a_short_paper_run(params, tmp_path):
    from study.world.runner import run_scenario

    run = run_scenario("paper", duration=20.0)
    assert run.failure is None
    results = F.draw_all(run.timeseries, run.scenario, params, tmp_path, formats=("png",))
    assert list(results) == EXPECTED
    F.animate_top_view(run.timeseries, run.scenario, params, tmp_path / "top.gif", max_frames=5, dpi=40)
    assert (tmp_path / "top.gif").stat().st_size > 0


def test_every_text_prints_at_7_pt_or_more_at_one_width(results):
    """Drawn at the report's text width (174 mm) and embedded unscaled: every text's size is its print size."""
    for res in results:
        fig = res.figure
        assert fig.get_figwidth() == pytest.approx(F.PRINT_WIDTH_IN, abs=0.01), \
            f"{res.name}: {fig.get_figwidth():.2f} in wide, not the print width {F.PRINT_WIDTH_IN:.2f} in"
        small = [(t.get_text()[:30], t.get_fontsize()) for t in fig.findobj(lambda a: hasattr(a, "get_fontsize"))
                 if hasattr(t, "get_text") and t.get_text().strip() and t.get_visible() and t.get_fontsize() < F.MIN_PRINT_FONT]
        assert not small, f"{res.name}: text below {F.MIN_PRINT_FONT} pt at print size: {small[:5]}"
