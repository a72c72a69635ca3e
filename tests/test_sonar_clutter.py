"""The scanning head hears clutter (the carried frame, the neighbours' hulls, the seabed) with its beam and
occlusion; the agent drops what it can explain from its own knowledge; its tracker has a stated capacity."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from study.vehicle.estimation import ObstacleTracker, OwnGeometry, SonarPriors, reject_explained
from study.world.runner import track_obstacles
from study.world.scenario import load_scenario
from study.world.sensors import ScanningSonar, frame_echo_spheres, hull_echo_spheres
from study.world.world import World

DT = 0.1


def _sonar(params, seabed=math.inf):
    sp = dataclasses.replace(params.sensors.noiseless(), echo_beam_width=params.sensors.echo_beam_width)
    return ScanningSonar(sp, np.random.default_rng(0), seabed=seabed)


def _sweep(son, p, R, centres, radii):
    """One full turn of the head from t = 0: every sector pinged once."""
    out = None
    for k in range(int(round(son.params.echo_scan_period / DT)) + 1):
        out = son.measure(k * DT, p, R, centres, radii)
    return out


def _sector_of(son, direction):
    a = math.atan2(direction[1], direction[0]) % (2 * math.pi)
    return int(round(a / (2 * math.pi / son.n_sectors))) % son.n_sectors


def _frame(params, centre):
    l, b, h = params.object.dimensions
    c, r = frame_echo_spheres(l, b, h, params.object_mass.frame_member_diameter, 0.01)
    return c + centre, r


def _brute_first_echo(p, u, tubes, half, n=200_000, seed=3):
    """Independent oracle: the nearest of many random points on the tubes' surfaces that lie inside the cone."""
    rng = np.random.default_rng(seed)
    best = np.inf
    for a, b, r in tubes:
        s = rng.random(n)
        axis = (b - a) / np.linalg.norm(b - a)
        e1 = np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        phi = 2 * np.pi * rng.random(n)
        pts = a + s[:, None] * (b - a) + r * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        v = pts - p
        d = np.linalg.norm(v, axis=1)
        inside = v @ u >= d * math.cos(half)
        if inside.any():
            best = min(best, d[inside].min())
    return best


def test_each_clutter_source_echoes_in_its_beam_with_the_range_of_its_surface(params):
    """The frame 1.5 m ahead, a neighbour's hull 4 m to starboard and a seabed 3 m below all echo, each in
    its own sectors, each at the range of its nearest surface inside the beam."""
    son = _sonar(params, seabed=3.0)
    # the frame's near face 1.5 m ahead, its upper edge member on the head's level (the frame is open: a
    # beam through its middle passes between the members)
    z_c = 0.5 * (params.object.height - params.object_mass.frame_member_diameter)
    obj_c, obj_r = _frame(params, np.array([1.5 + 0.5 * params.object.length, 0.0, z_c]))
    hc, hr = hull_echo_spheres(*params.vehicle.dimensions)
    centres = np.vstack([obj_c, hc + [0.0, 4.0, 0.0]])
    radii = np.concatenate([obj_r, hr])
    ret, _ = _sweep(son, np.zeros(3), np.eye(3), centres, radii)
    src = son.sources
    k_obj, k_nb, k_back = _sector_of(son, [1, 0]), _sector_of(son, [0, 1]), _sector_of(son, [-1, 0])
    assert 0 <= src[k_obj] < len(obj_r), "the frame ahead echoes in the forward sector"
    assert src[k_nb] >= len(obj_r), "the neighbour's hull echoes in the starboard sector"
    assert src[k_back] == -2, "the seabed echoes where nothing nearer is in the beam"
    # the seabed: the steepest ray of a level 10 deg beam meets a plane 3 m below at 3 / sin(5 deg)
    half = 0.5 * son.params.echo_beam_width_rad
    assert np.linalg.norm(ret[k_back]) == pytest.approx(3.0 / math.sin(half), rel=1e-12)
    # the frame: the forward beam's nearest member surface, against random points on the tubes
    l, b, h = params.object.dimensions
    D = params.object_mass.frame_member_diameter
    x0 = 1.5 + 0.5 * D                                       # centre lines of the near face's members
    y, z = 0.5 * (b - D), 0.5 * (h - D)
    tubes = [(np.array([x0, -y, z_c + zz]), np.array([x0, y, z_c + zz]), 0.5 * D) for zz in (-z, z)]
    tubes += [(np.array([x0, yy, z_c - z]), np.array([x0, yy, z_c + z]), 0.5 * D) for yy in (-y, y)]
    oracle = _brute_first_echo(np.zeros(3), np.array([1.0, 0.0, 0.0]), tubes, half)
    assert np.linalg.norm(ret[k_obj]) == pytest.approx(oracle, abs=0.012), "the frame's range (stand-in finer than 1 cm)"
    # the hull: its near side is 4 - 0.3 m away (breadth 0.6 m), within the stand-in's rounding
    assert np.linalg.norm(ret[k_nb]) == pytest.approx(4.0 - 0.5 * params.vehicle.breadth, abs=0.02)
    # a level head with no seabed: the seabed sectors hold nothing
    son2 = _sonar(params)
    ret2, _ = _sweep(son2, np.zeros(3), np.eye(3), centres, radii)
    assert np.isnan(ret2[k_back]).all() and son2.sources[k_back] == -1


def test_the_nearest_body_in_a_beam_hides_the_farther_ones(params):
    """Occlusion: an obstacle behind the frame, or beyond the seabed ring, gives no echo of its own."""
    son = _sonar(params, seabed=3.0)
    z_c = 0.5 * (params.object.height - params.object_mass.frame_member_diameter)
    obj_c, obj_r = _frame(params, np.array([1.5 + 0.5 * params.object.length, 0.0, z_c]))
    centres = np.vstack([[[12.0, 0.0, 0.0], [-45.0, 0.0, 0.0]], obj_c])      # obstacle behind the frame; one behind the seabed ring
    radii = np.concatenate([[2.0, 2.0], obj_r])
    ret, _ = _sweep(son, np.zeros(3), np.eye(3), centres, radii)
    assert son.sources[_sector_of(son, [1, 0])] >= 2, "the frame hides the obstacle behind it"
    assert son.sources[_sector_of(son, [-1, 0])] == -2, "the seabed (34 m) hides the obstacle at 43 m"
    assert not np.any(son.sources == 1)
    # without the frame and the seabed, the same obstacles are heard
    son2 = _sonar(params)
    _sweep(son2, np.zeros(3), np.eye(3), centres[:2], radii[:2])
    assert son2.sources[_sector_of(son2, [1, 0])] == 0 and son2.sources[_sector_of(son2, [-1, 0])] == 1


def test_the_beam_width_decides_what_echoes(params):
    """A body above the scanning plane is heard only within the half beam; a head pitched down meets the
    seabed nearer."""
    son = _sonar(params)
    half = 0.5 * son.params.echo_beam_width_rad
    r_small = 0.05
    for elev_deg, heard in ((3.0, True), (8.0, False)):
        e = math.radians(elev_deg)
        c = 6.0 * np.array([[math.cos(e), 0.0, -math.sin(e)]])           # NED: up is -z
        edge = e - math.asin(r_small / 6.0)
        assert (edge <= half) == heard
        s = _sonar(params)
        ret, _ = _sweep(s, np.zeros(3), np.eye(3), c, np.array([r_small]))
        assert bool(np.isfinite(ret[:, 0]).any()) == heard, f"a sphere {elev_deg} deg above the plane"
    # pitched down by 5 deg (nose down: R = Ry(-5 deg) in NED turns body x below the horizontal)
    th = math.radians(-5.0)
    R = np.array([[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0, math.cos(th)]])
    son3 = _sonar(params, seabed=3.0)
    ret3, _ = _sweep(son3, np.zeros(3), R, np.zeros((0, 3)), np.zeros(0))
    fwd = np.linalg.norm(ret3[_sector_of(son3, [1, 0])])
    assert fwd == pytest.approx(3.0 / math.sin(half + math.radians(5.0)), rel=1e-9)
    aft = ret3[_sector_of(son3, [-1, 0])]
    assert np.isnan(aft).all(), "aft the beam points up by 5 deg: its steepest ray is level, no echo"


def _priors(params, seabed=math.inf):
    sp = params.sensors
    return SonarPriors(0.5 * np.asarray(params.object.dimensions), float(params.vehicle.bounding_radius), seabed,
                       float(sp.echo_reject_margin), 0.5 * float(sp.echo_beam_width_rad))


def test_returns_of_the_known_bodies_are_dropped_and_obstacles_kept(params):
    """Object box from the own grasp (eq. 16), neighbours at the own estimated vectors, the charted seabed."""
    priors = _priors(params, seabed=23.0)
    # own vehicle 2.5 m to the -y side of the object centre, frames aligned
    eta_obj, R_ov = np.array([0.0, -2.5, 0.0]), np.eye(3)
    neighbour = np.array([0.0, 0.0, 0.0]) + np.array([1.2, 0.0, 0.0])     # a neighbour 1.2 m ahead (relative)
    own = OwnGeometry(eta_obj, R_ov, neighbour[None, :], 20.0)
    body = np.array([[0.0, 0.6, 0.0],          # 0.6 m to starboard: the object's face is 0.5 m away -> object
                     [1.0, 0.0, 0.0],          # the neighbour's hull (its centre 1.2 m ahead) -> neighbour
                     [0.0, -12.0, 0.0],        # 12 m to port, away from the object: an obstacle -> kept
                     [-40.0, 0.0, 0.0],        # 40 m aft: the steepest ray reaches 20 + 40 sin 5 deg = 23.5 m -> seabed
                     [-30.0, 0.0, 0.0]])       # 30 m aft: it reaches 22.6 m, 0.4 m short of the seabed -> kept
    out, n = reject_explained(body, body.copy(), np.eye(3), own, priors)
    assert n == 3
    assert np.isnan(out[[0, 1, 3]]).all(), "object, neighbour and seabed returns dropped"
    np.testing.assert_array_equal(out[[2, 4]], body[[2, 4]])
    # the neighbour is only explained by the agent's estimate: without it, its return stays
    out, n = reject_explained(body, body.copy(), np.eye(3), OwnGeometry(eta_obj, R_ov, np.zeros((0, 3)), 20.0), priors)
    assert np.all(np.isfinite(out[1])) and n == 2
    # the object's box rotates with the own estimate: turned 90 deg about down, starboard is the box's -x
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    out, _ = reject_explained(body[:1], body[:1].copy(), np.eye(3), OwnGeometry(np.array([2.5, 0.0, 0.0]), Rz,
                                                                                  np.zeros((0, 3)), 20.0), priors)
    assert np.isfinite(out).all(), "turned away, the box is 2.5 - 0.875 m off that return: kept"


def test_agent_tracks_an_obstacle_among_clutter_and_drops_the_clutter(params):
    """Through the tracker: object and neighbour returns never open a track; the obstacle's does."""
    tr = ObstacleTracker(params.sensors.echo_max_tracks, params.sensors.echo_gate, _priors(params))
    body = np.array([[0.0, 0.6, 0.0], [0.0, 0.7, 0.1], [1.0, 0.0, 0.0], [0.0, -12.0, 0.0], [np.nan] * 3])
    own = OwnGeometry(np.array([0.0, -2.5, 0.0]), np.eye(3), np.array([[1.2, 0.0, 0.0]]), 20.0)
    tracks = tr.update_from_echoes(body, np.zeros(5), np.eye(3), np.zeros(3), own)
    live = tracks[np.isfinite(tracks[:, 0])]
    np.testing.assert_array_equal(live, [[0.0, -12.0, 0.0]])
    assert tr.rejected == 3
    # without its knowledge the same returns open clutter tracks
    tr2 = ObstacleTracker(params.sensors.echo_max_tracks, params.sensors.echo_gate)
    tracks = tr2.update_from_echoes(body, np.zeros(5), np.eye(3), np.zeros(3))
    assert np.isfinite(tracks[:, 0]).sum() == 2, "one group near the vehicle (object + neighbour), one obstacle"


def test_held_echoes_of_bodies_that_move_along_are_still_explained(params):
    """A 5 s old return of the neighbour, while the swarm moves at 0.1 m/s: the own-motion compensation is
    for fixed obstacles; the neighbour (and the object) moved along and are looked for where they were heard."""
    tr = ObstacleTracker(params.sensors.echo_max_tracks, params.sensors.echo_gate, _priors(params))
    body = np.array([[1.0, 0.0, 0.0], [0.0, 0.6, 0.0]])         # the neighbour ahead, the object to starboard
    own = OwnGeometry(np.array([0.0, -2.5, 0.0]), np.eye(3), np.array([[1.2, 0.0, 0.0]]), 20.0)
    tracks = tr.update_from_echoes(body, np.array([5.0, 5.0]), np.eye(3), np.array([0.0, -0.1, 0.0]), own)
    assert np.isnan(tracks).all() and tr.rejected == 2


def test_a_full_tracker_gives_its_free_rows_to_the_nearest_groups():
    tr = ObstacleTracker(2, gate=1.0)
    tracks = tr.update(np.array([[30.0, 0.0, 0.0], [0.0, 20.0, 0.0], [5.0, 0.0, 0.0], [0.0, -40.0, 0.0]]))
    np.testing.assert_array_equal(tracks, [[0.0, 20.0, 0.0], [5.0, 0.0, 0.0]])


def test_tracker_capacity_is_a_parameter_not_the_obstacle_count(params):
    """The agents' tracker rows come from ``echo_max_tracks``, whatever the scenario's obstacles; the agent
    also knows its object box, hull size and the chart's seabed for the rejection."""
    sc = load_scenario("paper")
    assert params.sensors.echo_max_tracks != len(sc.obstacles)
    for obstacles in (sc.obstacles, sc.obstacles[:1]):
        w = World(params, dataclasses.replace(sc, obstacles=obstacles))
        for a in w.agents:
            assert a.k.n_obstacles == params.sensors.echo_max_tracks
            assert a._tracker.tracks.shape == (params.sensors.echo_max_tracks, 3)
            assert a.k.sonar_priors.seabed == sc.seabed_depth
        assert w.n_tracks == params.sensors.echo_max_tracks


def test_world_labels_tracks_of_clutter_zero_and_obstacles_by_identity():
    centres = np.array([[10.0, 0.0, 0.0], [0.0, 2.0, 0.0]])      # obstacle 1, then one clutter sphere
    radii = np.array([2.0, 0.1])
    rows = -np.array([[8.1, 0.0, 0.0], [0.0, 1.9, 0.0], [0.0, 0.0, 5.0], [np.nan] * 3])   # vehicle at the origin
    lab = track_obstacles(np.zeros(3), rows, centres, radii, n_obstacles=1, seabed=5.0)
    np.testing.assert_array_equal(lab[:3], [1.0, 0.0, 0.0])
    assert np.isnan(lab[3])
