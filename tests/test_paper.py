"""The paper's claims of sec. 4.1 on the reproduced run of ``params/scenarios/paper.toml``.

One session-scoped run of the whole scenario (about 80 s of wall time); every test reads its
stored time series or its metrics (pure functions of the time series).
"""
from __future__ import annotations

import numpy as np
import pytest

from study.analysis import claims
from study.analysis import metrics as metrics_mod
from study.world.runner import run_scenario
from study.world.scenario import load_scenario

pytestmark = pytest.mark.slow


@pytest.fixture(scope="session")
def paper_run(params):
    r = run_scenario("paper", parameters=params)
    assert r.failure is None, r.failure
    return r


@pytest.fixture(scope="session")
def paper_metrics(paper_run, params):
    return metrics_mod.compute(paper_run.timeseries, paper_run.scenario, params, paper_run.network_log)


def value(m, key):
    return m[key]["value"]


def assert_claims(metrics, params, *groups):
    """Assert the rows of the named claims of :data:`study.analysis.claims.CLAIMS` (the report typesets the same rows)."""
    rows = [r for r in claims.evaluate(metrics, params) if r.group in groups]
    assert {r.group for r in rows} == set(groups), f"claims {groups} not all evaluated"
    for r in rows:
        assert r.passed is True, (f"{r.claim} {r.metric} = {r.value!r} {r.unit}, required {r.comparison} "
                                  f"{r.threshold!r} ({r.basis})")


def test_vehicles_reach_the_final_desired_sphere(paper_metrics, params):
    # the claim is "within the sphere": no tolerance beyond R itself
    assert_claims(paper_metrics, params, "final_sphere")
    assert value(paper_metrics, "all_within_final_sphere") is True


def test_formation_is_kept_and_collision_force_is_nearly_zero(paper_metrics, paper_run, params):
    # "nearly constant": the arms and grasps are rigid up to servo compliance; 3 % of the shortest
    # initial distance (2.1 m -> 6 cm) separates compliance from a formation that opens or closes.
    # The initial distances stored in the metrics are those of the time series' first row:
    df = paper_run.timeseries
    for pair, d in value(paper_metrics, "initial_inter_vehicle_distance").items():
        i, j = (int(x) for x in pair.split("-"))
        d0 = np.linalg.norm(metrics_mod.positions(df, i)[0] - metrics_mod.positions(df, j)[0])
        assert d == pytest.approx(d0, abs=1e-12), f"initial distance {pair}"
    # collision potential (eq. 8) active only below d_c: nearly zero means below 1 % of the mean
    # swarm force on vehicle 1 at any time
    assert_claims(paper_metrics, params, "formation", "collision_force")


def test_workspace_and_arm_collision_forces_are_zero_throughout(paper_metrics, params):
    # eq. 11 and 13 vanish inside [WS_min, WS_max]: the arm controller keeps the end-effector there,
    # so the forces must be exactly zero, not merely small
    assert_claims(paper_metrics, params, "workspace_force", "arm_collision_force")


def test_swarm_potential_is_the_largest_contribution_and_polygon_force_nearly_constant(paper_metrics, params):
    # "quite constant": the polygon force depends only on the nearly constant inter-vehicle distances;
    # a coefficient of variation of 10 % allows for their centimetre-level changes
    assert_claims(paper_metrics, params, "swarm_largest", "polygon_constant")


def test_obstacles_bend_the_path_and_are_avoided_by_vehicles_and_object(paper_metrics, paper_run, params):
    # measurable: well above the position noise of the object on a straight run (centimetres);
    # avoided: the hull's bounding sphere never touches the sphere, nor does the object's box
    n_obstacles = len(paper_run.scenario.obstacles)
    assert len(value(paper_metrics, "max_lateral_deviation_near_obstacle")) == n_obstacles, "one row per obstacle"
    assert_claims(paper_metrics, params, "obstacle_bend", "obstacle_vehicles", "obstacle_object")


def test_avoidance_is_smooth(paper_metrics, params):
    # bounded acceleration during the transport: the potential forces (tens of N) on the assembly
    # (about 2000 kg rigid plus 15000 kg added mass) give centimetres per second squared; 0.1 m/s^2
    # is an order of magnitude above that and far below a jerky manoeuvre; roll/pitch below 0.1 rad
    assert_claims(paper_metrics, params, "smooth_acceleration", "smooth_attitude")


def test_grasps_hold_and_estimation_errors_are_bounded(paper_metrics, params):
    # neighbour vectors from the object frame (eq. 16-18): heading error x distance; [channel] with the
    # magnetometer calibration residual the heading error is of the datasheet's 1 deg RMS (3 deg at most):
    # about 0.09 m typical and 0.26 m at most over 5 m (thresholds in study.analysis.claims);
    # world position from relayed USBL fixes (eq. 19): GPS 5 cm + USBL + propagation, decimetres
    assert_claims(paper_metrics, params, "grasps_hold", "neighbour_estimation", "world_estimation")


def test_same_seed_gives_identical_results(paper_run, params):
    """A second run of the first 60 s with the same seed reproduces the stored series bit for bit."""
    again = run_scenario("paper", parameters=params, duration=60.0)
    a = paper_run.timeseries.iloc[: len(again.timeseries) - 1]
    b = again.timeseries.iloc[: len(again.timeseries) - 1]
    assert a.shape == b.shape
    assert np.array_equal(a.to_numpy(), b.to_numpy(), equal_nan=True), "same seed, different time series"
    sc = load_scenario("paper")
    ma = metrics_mod.compute(a, sc, params)
    mb = metrics_mod.compute(b, sc, params)
    import json
    assert json.dumps(ma, sort_keys=True) == json.dumps(mb, sort_keys=True), "same seed, different metrics"


def test_paper_network_log_has_zero_collisions_on_the_half_duplex_channel(paper_run, params):
    """[channel] The default schedule keeps every transmission apart at every node."""
    assert params.network.half_duplex == 1, "the paper run must use the half-duplex channel"
    log = paper_run.network_log
    collisions = log[log.event == "collision"]
    assert len(collisions) == 0, f"{len(collisions)} collisions, first: {collisions.head(3).to_dict('records')}"
    sends = log[log.event == "send"]
    for kind in ("position", "usbl_ping", "usbl_reply", "usbl_fix", "gd"):
        assert (sends.kind == kind).any(), f"no {kind!r} message in the paper run"
    # every relayed fix rides in the USBL vehicle's position message (header + position + fix bytes)
    k = params.network.usbl_index
    rides = sends[(sends.kind == "position") & (sends.src == k) & (sends.size_bytes == params.network.position_fix_bytes)]
    assert len(rides) >= (sends.kind == "usbl_fix").sum() - 1


def test_scan_period_echosounder_avoids_both_obstacles(paper_run, paper_metrics, params):
    """[channel] A mechanically scanned head (unlabelled returns, held per sector) still avoids both spheres."""
    assert params.sensors.echo_scan_period > 0 and paper_run.world.scanning
    hull = value(paper_metrics, "min_hull_obstacle_clearance")
    obj = value(paper_metrics, "min_object_obstacle_clearance")
    assert len(hull) == 2
    for k in hull:
        assert min(hull[k]) > 0.0, f"{k}: hull clearances {np.round(hull[k], 3)} m"
        assert obj[k] > 0.0, f"{k}: object clearance {obj[k]:.3f} m"
    # the head hears the carried frame and the neighbours all along; the agents drop those echoes once
    # they know their neighbours' positions: from the start of the transport no track is clutter
    df = paper_run.timeseries
    moving = df.t.to_numpy() >= paper_run.scenario.trajectory.t_start
    for i in range(1, 5):
        for kind in ("object", "neighbour"):
            assert (df[f"v{i}_echo_{kind}"] > 0).mean() > 0.5, f"vehicle {i} seldom hears the {kind}"
        labels = df[[f"v{i}_track{k}_obstacle" for k in range(1, paper_run.world.n_tracks + 1)]].to_numpy()
        late = np.flatnonzero(moving & np.any(labels == 0, axis=1))
        assert late.size == 0, f"vehicle {i}: a clutter track at t = {df.t.iloc[late[0]]:.1f} s"


def test_obstacle_forces_are_labelled_by_the_true_obstacle_they_belong_to(paper_run, params):
    """The force near obstacle 1 is labelled obstacle 1: at the peak of each vehicle's ``f_obstacle{o}`` the
    vehicle is nearer to obstacle o's surface than to any other; every labelled track lies on its obstacle."""
    df = paper_run.timeseries
    obstacles = paper_run.scenario.obstacles
    centres = np.array([o.centre for o in obstacles])
    radii = np.array([o.radius for o in obstacles])
    peaks = 0
    for i in range(1, 5):
        p = metrics_mod.positions(df, i)
        gaps = np.linalg.norm(p[:, None, :] - centres[None], axis=2) - radii[None]
        for o in range(1, len(obstacles) + 1):
            f = np.linalg.norm(metrics_mod.force(df, i, f"obstacle{o}"), axis=1)
            if f.max() < 0.5:                      # N: this vehicle never came near obstacle o
                continue
            k = int(np.argmax(f))
            peaks += 1
            assert np.argmin(gaps[k]) == o - 1, (f"vehicle {i}: f_obstacle{o} peaks at {f[k]:.2f} N at t = "
                                                  f"{df.t.iloc[k]:.1f} s, {gaps[k, o - 1]:.2f} m from obstacle {o}, "
                                                  f"{gaps[k].min():.2f} m from obstacle {np.argmin(gaps[k]) + 1}")
        # the per-obstacle and clutter forces are the track forces regrouped: their sums agree at every row
        n_tracks = paper_run.world.n_tracks
        tracks = sum(df[[f"v{i}_f_track{k}_{c}" for c in "xyz"]].to_numpy() for k in range(1, n_tracks + 1))
        by_obstacle = sum(metrics_mod.force(df, i, f"obstacle{o}") for o in range(1, len(obstacles) + 1))
        np.testing.assert_allclose(by_obstacle + metrics_mod.force(df, i, "clutter"), tracks, atol=1e-9,
                                   err_msg=f"vehicle {i}")
    assert peaks >= 4, "each obstacle pushes at least the two vehicles on its side"
    # an obstacle without a track gives NaN, never the other obstacle's error (which reached 20 m when the
    # rows were paired by error): the error stays at the metre level of the tracker
    n_obs = len(obstacles)
    for i in range(1, 5):
        labels = df[[f"v{i}_track{k}_obstacle" for k in range(1, paper_run.world.n_tracks + 1)]].to_numpy()
        for o in range(1, n_obs + 1):
            untracked = ~np.any(labels == o, axis=1)
            assert untracked.any() and np.all(np.isnan(df[f"v{i}_dobs{o}_err"].to_numpy()[untracked])), \
                f"vehicle {i}: obstacle {o} without a track must have no error value"
    errs = df[[f"v{i}_dobs{o}_err" for i in range(1, 5) for o in range(1, n_obs + 1)]].to_numpy()
    assert np.nanmax(errs) < 5.0, f"largest obstacle-vector error {np.nanmax(errs):.2f} m"


def test_paper_run_reports_a_healthy_mission(paper_run):
    h = paper_run.health
    assert h["ok"] is True and h["reasons"] == [], h["reasons"]
    assert max(v["age"] for v in h["max_fix_age_s"].values()) <= h["limits"]["max_fix_age_s"]
