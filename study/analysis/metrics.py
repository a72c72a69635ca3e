"""Metrics of a scenario run: pure functions of the stored time series, the scenario and the tables.

Every metric is returned as ``{"value": ..., "unit": "..."}`` (values are floats, lists or dicts of
floats) so that ``metrics.json`` is self-describing. Nothing here reads a multibody model.
"""
from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from mbs_models.system import rpy_to_rotation

#: Names of the force contributions in the time series (Figures 21-26).
CONTRIBUTIONS_FIXED = ("swarm", "polygon", "collisions", "ws", "racoll")


def _m(value, unit: str, note: str | None = None) -> dict:
    out = {"value": value, "unit": unit}
    if note:
        out["note"] = note
    return out


#: The unit of every top-level metric of :func:`compute` (a study's dotted metric name takes the unit of its
#: first part); ``tests/test_report.py`` checks it against the units ``compute`` writes.
METRIC_UNITS = {
    "final_distance_to_gd": "m", "all_within_final_sphere": "bool", "max_inter_vehicle_distance_deviation": "m",
    "initial_inter_vehicle_distance": "m", "min_vehicle_vehicle_distance": "m", "min_vehicle_obstacle_clearance": "m",
    "min_hull_obstacle_clearance": "m", "min_object_obstacle_clearance": "m",
    "max_lateral_deviation_near_obstacle": "m", "max_grasp_violation": "m or rad", "max_ws_force": "N",
    "max_racoll_force": "N", "max_collisions_force": "N", "vehicle1_force_share": "1", "vehicle1_mean_force": "N",
    "force_share_by_vehicle": "1", "polygon_force_cv": "1", "max_roll_pitch": "rad",
    "max_vehicle_acceleration": "m/s^2", "max_vehicle_acceleration_startup": "m/s^2", "estimation_error": "m",
    "arrival_time": "s", "control_effort": "N", "grasp_force": "N", "grasp_torque": "N m",
    "max_thruster_force": "N", "acoustic_load": "byte/s", "sonar_clutter": "1, s, N",
    "tilt_acceleration_slope": "1, rad",
}


def metric_unit(name: str) -> str:
    """Unit of a (dotted) metric name, '' when unknown (a study of a test function)."""
    return METRIC_UNITS.get(name.split(".")[0], "")


def n_vehicles(df: pd.DataFrame) -> int:
    n = 0
    while f"v{n + 1}_x" in df.columns:
        n += 1
    return n


def positions(df: pd.DataFrame, i: int) -> np.ndarray:
    """(T,3) true world positions of vehicle i (1-based)."""
    return df[[f"v{i}_x", f"v{i}_y", f"v{i}_z"]].to_numpy()


def force(df: pd.DataFrame, i: int, name: str) -> np.ndarray:
    """(T,3) world-frame force of contribution ``name`` on vehicle i."""
    return df[[f"v{i}_f_{name}_{c}" for c in "xyz"]].to_numpy()


def contributions(df: pd.DataFrame) -> list[str]:
    """The force contributions stored (obstacle ones included), without 'total'."""
    names = list(CONTRIBUTIONS_FIXED)
    k = 1
    while f"v1_f_obstacle{k}_x" in df.columns:
        names.append(f"obstacle{k}")
        k += 1
    if "v1_f_clutter_x" in df.columns:          # the obstacle force of tracks of clutter (scanning head)
        names.append("clutter")
    return names


def pair_distances(df: pd.DataFrame) -> dict[str, np.ndarray]:
    """(T,) distance between every pair of vehicles, keyed 'i-j' (1-based, i < j) [m]."""
    n = n_vehicles(df)
    P = [positions(df, i) for i in range(1, n + 1)]
    return {f"{i + 1}-{j + 1}": np.linalg.norm(P[i] - P[j], axis=1) for i, j in itertools.combinations(range(n), 2)}


def obstacle_clearance_series(df: pd.DataFrame, centre, radius) -> np.ndarray:
    """(T, n) distance of each vehicle's frame origin to a sphere's surface over time [m]."""
    n = n_vehicles(df)
    return np.stack([np.linalg.norm(positions(df, i) - np.asarray(centre, float), axis=1) - radius
                     for i in range(1, n + 1)], axis=1)


def world_position_error_series(df: pd.DataFrame) -> np.ndarray:
    """(T, n) distance between each vehicle's estimated and true world position [m] (NaN before a fix)."""
    n = n_vehicles(df)
    return np.stack([np.linalg.norm(df[[f"v{i}_est_{c}" for c in "xyz"]].to_numpy() - positions(df, i), axis=1)
                     for i in range(1, n + 1)], axis=1)


def hull_bounding_radius(parameters) -> float:
    """Radius of the sphere around the vehicle frame origin that contains the hull box [m]."""
    return float(parameters.vehicle.bounding_radius)


def object_obstacle_clearance(df: pd.DataFrame, parameters, centre, radius) -> np.ndarray:
    """(T,) clearance between the object's box (Table 8) and a sphere's surface over time [m]."""
    half = 0.5 * np.array([parameters.object.length, parameters.object.breadth, parameters.object.height])
    p = df[["obj_x", "obj_y", "obj_z"]].to_numpy()
    rpy = df[["obj_roll", "obj_pitch", "obj_yaw"]].to_numpy()
    out = np.empty(len(df))
    for k in range(len(df)):
        R = rpy_to_rotation(rpy[k])
        local = R.T @ (np.asarray(centre, float) - p[k])
        closest = np.clip(local, -half, half)
        d = np.linalg.norm(local - closest)
        if d == 0.0:                            # centre inside the box: minus the depth to the nearest face
            d = -float(np.min(half - np.abs(local)))
        out[k] = d - radius
    return out


def lateral_deviation(df: pd.DataFrame, trajectory, centre, window: float) -> float:
    """Largest distance of the object centre from the straight desired path, within ``window``
    metres (along the path) of an obstacle's centre [m]."""
    a, b = trajectory.start, trajectory.end
    u = (b - a) / np.linalg.norm(b - a)
    p = df[["obj_x", "obj_y", "obj_z"]].to_numpy() - a
    along = p @ u
    lateral = np.linalg.norm(p - np.outer(along, u), axis=1)
    s_obs = float((np.asarray(centre) - a) @ u)
    near = np.abs(along - s_obs) <= window
    return float(lateral[near].max()) if np.any(near) else float("nan")


def tilt_acceleration_slope(df: pd.DataFrame, g: float, t_from: float = 0.0) -> dict:
    """How much of the horizontal acceleration the attitude filters take for tilt (from stored columns).

    A filter that levels on the accelerometer sees the apparent vertical ``g_E - a`` and tilts its estimate
    of down by ``-a_h / g`` (small angles). Per vehicle and period (from ``t_from`` on), ``x = -a_h / g``
    (``a`` from second differences of the true positions, world horizontal components) and ``y`` the
    horizontal components of the estimated down direction seen in the true world frame,
    ``R_true R_est^T e_z``; the slope is the least-squares ``y = s x`` through the origin over every
    vehicle and both axes (1: the estimate follows the apparent vertical fully; 0: not at all), with the
    correlation of x and y and the rms of each.
    """
    t = df["t"].to_numpy(float)
    n = n_vehicles(df)
    xs, ys = [], []
    keep = np.flatnonzero(t >= t_from)
    keep = keep[(keep > 0) & (keep < len(t) - 1)]
    for i in range(1, n + 1):
        P = positions(df, i)
        a = np.zeros_like(P)
        dt = np.diff(t)
        v = np.diff(P, axis=0) / dt[:, None]
        a[1:-1] = np.diff(v, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None]
        true = df[[f"v{i}_roll", f"v{i}_pitch", f"v{i}_yaw"]].to_numpy(float)
        est = df[[f"v{i}_est_roll", f"v{i}_est_pitch", f"v{i}_est_yaw"]].to_numpy(float)
        for k in keep:
            if not np.all(np.isfinite(est[k])):
                continue
            d = rpy_to_rotation(true[k]) @ rpy_to_rotation(est[k])[2]
            xs.append(-a[k, :2] / g)
            ys.append(d[:2])
    if not xs:
        return {"slope": float("nan"), "correlation": float("nan"), "rms_tilt_error": float("nan"),
                "rms_acceleration_over_g": float("nan")}
    x, y = np.concatenate(xs), np.concatenate(ys)
    return {"slope": float(x @ y / (x @ x)), "correlation": float(np.corrcoef(x, y)[0, 1]),
            "rms_tilt_error": float(np.sqrt(np.mean(y ** 2))), "rms_acceleration_over_g": float(np.sqrt(np.mean(x ** 2)))}


def acoustic_load(network_log: pd.DataFrame, t_end: float, n: int) -> dict:
    """Bytes per second sent and received by each vehicle (from the network log)."""
    out = {}
    if t_end <= 0:
        return out
    for i in range(n):
        sent = network_log[(network_log.event == "send") & (network_log.src == i)].size_bytes.sum()
        recv = network_log[(network_log.event == "deliver") & (network_log.receiver == i)
                           & (network_log.time <= t_end)].size_bytes.sum()
        out[f"vehicle{i + 1}"] = {"sent": float(sent) / t_end, "received": float(recv) / t_end}
    return out


def load_metrics(df: pd.DataFrame) -> dict:
    """Loads of the run: the grasp welds' reaction force and torque and the largest thruster force.

    Sampled at the control instants (the rows of the time series): ``v<i>_grasp_force`` and
    ``v<i>_grasp_torque`` are the magnitudes of weld i's reaction (its Lagrange multipliers), and
    ``v<i>_thrust_max`` the largest single-thruster command of vehicle i. The delivered thrust is a
    convex combination of the earlier commands (first-order lag from a start at the first command),
    so it never exceeds the largest command.
    """
    n = n_vehicles(df)
    m: dict[str, dict] = {}

    def max_rms(col):
        x = df[[f"v{i}_{col}" for i in range(1, n + 1)]].to_numpy()
        return {"max": float(x.max()), "rms": float(np.sqrt(np.mean(x ** 2)))}

    note = ("magnitude of the reaction {} of each grasp weld at the control instants: the largest, and the rms "
            "over every weld and instant")
    m["grasp_force"] = _m(max_rms("grasp_force"), "N", note.format("force"))
    m["grasp_torque"] = _m(max_rms("grasp_torque"), "N m", note.format("torque"))
    thrust = df[[f"v{i}_thrust_max" for i in range(1, n + 1)]].to_numpy()
    m["max_thruster_force"] = _m(float(np.abs(thrust).max()), "N",
                                 "largest single-thruster command of any vehicle over the run (the lagged "
                                 "thrust delivered never exceeds it)")
    return m


def compute(df: pd.DataFrame, scenario, parameters, network_log: pd.DataFrame | None = None) -> dict:
    """Every metric of one stored run, each as ``{"value": ..., "unit": ...}`` (the contents of ``metrics.json``)."""
    p = parameters
    n = n_vehicles(df)
    t = df.t.to_numpy()
    R = p.vehicle_vehicle.R
    gd_end = df[["gd_x", "gd_y", "gd_z"]].to_numpy()[-1]
    P = [positions(df, i) for i in range(1, n + 1)]
    m: dict[str, dict] = {}

    final = [float(np.linalg.norm(P[i][-1] - gd_end)) for i in range(n)]
    m["final_distance_to_gd"] = _m(final, "m", "each vehicle to G_d(t_end)")
    m["all_within_final_sphere"] = _m(bool(max(final) <= R), "bool", f"every final distance <= R = {R} m")

    dev, d_init, dmin = {}, {}, np.inf
    for key, d in pair_distances(df).items():
        dev[key] = float(np.max(np.abs(d - d[0])))
        d_init[key] = float(d[0])
        dmin = min(dmin, float(d.min()))
    m["max_inter_vehicle_distance_deviation"] = _m(dev, "m", "max |d_ij(t) - d_ij(0)| per pair")
    m["initial_inter_vehicle_distance"] = _m(d_init, "m", "d_ij(0) per pair")
    m["min_vehicle_vehicle_distance"] = _m(dmin, "m")

    r_hull = hull_bounding_radius(p)
    clear, hull, obj_clear, lat = {}, {}, {}, {}
    for k, o in enumerate(scenario.obstacles, start=1):
        c = [float(x) for x in obstacle_clearance_series(df, o.centre, o.radius).min(axis=0)]
        clear[f"obstacle{k}"] = c
        hull[f"obstacle{k}"] = [x - r_hull for x in c]
        obj_clear[f"obstacle{k}"] = float(object_obstacle_clearance(df, p, o.centre, o.radius).min())
        lat[f"obstacle{k}"] = lateral_deviation(df, scenario.trajectory, o.centre, window=10.0)
    m["min_vehicle_obstacle_clearance"] = _m(clear, "m", "vehicle frame origin to the sphere surface, per vehicle")
    m["min_hull_obstacle_clearance"] = _m(hull, "m", f"hull bounding sphere (radius {r_hull:.3f} m) to the sphere surface")
    m["min_object_obstacle_clearance"] = _m(obj_clear, "m", "object box (Table 8) to the sphere surface")
    m["max_lateral_deviation_near_obstacle"] = _m(lat, "m", "object centre from the straight path, within 10 m along the path of the obstacle centre")

    m["max_grasp_violation"] = _m(float(df.grasp_violation.max()), "m or rad", "largest weld position (m) or rotation (rad) error")
    m["max_ws_force"] = _m(max(float(np.linalg.norm(force(df, i, "ws"), axis=1).max()) for i in range(1, n + 1)), "N")
    m["max_racoll_force"] = _m(max(float(np.linalg.norm(force(df, i, "racoll"), axis=1).max()) for i in range(1, n + 1)), "N")
    m["max_collisions_force"] = _m(max(float(np.linalg.norm(force(df, i, "collisions"), axis=1).max()) for i in range(1, n + 1)), "N")

    names = contributions(df)

    def shares(i):
        means = {name: float(np.linalg.norm(force(df, i, name), axis=1).mean()) for name in names}
        total = sum(means.values())
        return means, {k: (v / total if total > 0 else float("nan")) for k, v in means.items()}

    means, share1 = shares(1)
    m["vehicle1_force_share"] = _m(share1, "1",
                                   "mean |f_name| over the run divided by the sum over contributions, vehicle 1")
    m["vehicle1_mean_force"] = _m(means, "N", "mean magnitude of each contribution on vehicle 1")
    m["force_share_by_vehicle"] = _m({f"vehicle{i}": shares(i)[1] for i in range(1, n + 1)}, "1",
                                     "the same share for every vehicle (leading and trailing vehicles differ)")
    # over the transport (from the trajectory's t_start): before it the vehicles wait for their first surface
    # beacon and their neighbours' first positions, and the polygon force is zero until those arrive
    poly = np.linalg.norm(force(df, 1, "polygon"), axis=1)
    moving = df["t"].to_numpy(float) >= float(getattr(scenario.trajectory, "t_start", 0.0))
    poly = poly[moving] if moving.any() else poly
    m["polygon_force_cv"] = _m(float(poly.std() / poly.mean()) if poly.mean() > 0 else float("nan"), "1",
                               "coefficient of variation of |f_polygon| on vehicle 1 during the transport "
                               "(t >= the trajectory's t_start)")

    tilt = max(float(df[[f"v{i}_roll", f"v{i}_pitch"]].abs().to_numpy().max()) for i in range(1, n + 1))
    m["max_roll_pitch"] = _m(tilt, "rad")
    dt = np.diff(t)
    t_mid = t[1:-1]
    moving = t_mid >= scenario.trajectory.t_start
    acc_all = acc_moving = 0.0
    for i in range(n):
        v = np.diff(P[i], axis=0) / dt[:, None]
        a = np.linalg.norm(np.diff(v, axis=0) / (0.5 * (dt[1:] + dt[:-1]))[:, None], axis=1)
        acc_all = max(acc_all, float(a.max()))
        if np.any(moving):
            acc_moving = max(acc_moving, float(a[moving].max()))
    m["max_vehicle_acceleration"] = _m(acc_moving, "m/s^2",
                                       "second differences of the true positions at the control rate, from the "
                                       "start of the desired motion (trajectory t_start) on")
    m["max_vehicle_acceleration_startup"] = _m(acc_all, "m/s^2",
                                               "the same over the whole run: includes the start-up transient of the "
                                               "arm servos taking up the object's weight")

    def err_stats(cols):
        x = df[cols].to_numpy().ravel()
        x = x[np.isfinite(x)]
        return {"rms": float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan"),
                "max": float(x.max()) if x.size else float("nan")}

    est = {"neighbour_vectors": err_stats([f"v{i}_dnb_rms" for i in range(1, n + 1)]),
           "vehicle_end_effector": err_stats([f"v{i}_dee_err" for i in range(1, n + 1)])}
    # NaN (as err_stats) while no neighbour position has arrived: a run shorter than the first beacon and slot
    dnb = df[[f"v{i}_dnb_err" for i in range(1, n + 1)]].to_numpy(float)
    est["neighbour_vectors"]["max"] = float(np.nanmax(dnb)) if np.isfinite(dnb).any() else float("nan")
    scols = [f"v{i}_dsw_err" for i in range(1, n + 1)]
    if all(c in df.columns for c in scols):       # runs stored before the swarm vector was recorded lack it
        est["swarm_vector"] = err_stats(scols)
    ocols = [f"v{i}_dobs{k}_err" for i in range(1, n + 1) for k in range(1, len(scenario.obstacles) + 1)]
    if ocols:
        est["obstacle_vectors"] = err_stats(ocols)
    perr = world_position_error_series(df).T.ravel()
    perr = perr[np.isfinite(perr)]
    # NaN (as err_stats) when no estimate exists yet: a run shorter than the first USBL fix
    est["world_position"] = {"rms": float(np.sqrt(np.mean(perr ** 2))) if perr.size else float("nan"),
                             "max": float(perr.max()) if perr.size else float("nan")}
    m["estimation_error"] = _m(est, "m", "estimated against true distance vectors (Table 4) and world positions")
    m["tilt_acceleration_slope"] = _m(tilt_acceleration_slope(df, p.environment.g, scenario.trajectory.t_start),
                                      "1, rad", "regression of the attitude filters' tilt error on -a_h/g over the "
                                      "transport (tilt_acceleration_slope): 1 = the filter levels on the "
                                      "accelerometer fully")
    if "v1_echo_object" in df.columns:          # the scanning head's clutter and what the agents made of it
        kinds = ("obstacle", "object", "neighbour", "seabed")
        heard = {k: float(np.mean([df[f"v{i}_echo_{k}"].mean() for i in range(1, n + 1)])) for k in kinds}
        lab_cols = [[c for c in df.columns if c.startswith(f"v{i}_track") and c.endswith("_obstacle")]
                    for i in range(1, n + 1)]
        frac = [float(np.any(df[c].to_numpy() == 0, axis=1).mean()) if c else 0.0 for c in lab_cols]
        last = [float(df.t.to_numpy()[np.any(df[c].to_numpy() == 0, axis=1)].max())
                if c and np.any(df[c].to_numpy() == 0) else 0.0 for c in lab_cols]
        fmax = [float(np.linalg.norm(force(df, i, "clutter"), axis=1).max()) for i in range(1, n + 1)]
        m["sonar_clutter"] = _m({"held_returns_by_source": heard, "clutter_track_fraction": frac,
                                 "last_clutter_track_time": last, "max_clutter_force": fmax}, "1, s, N",
                                "mean held returns per vehicle by true source (world side); per vehicle: fraction of "
                                "periods with a track the world labels clutter, its last time (s; 0: none), the largest "
                                "obstacle force of clutter tracks (N)")
    inside = np.all([np.linalg.norm(P[i] - gd_end, axis=1) <= R for i in range(n)], axis=0)
    outside = np.flatnonzero(~inside)
    if not inside[-1]:
        arrival = float("nan")
    else:
        arrival = float(t[outside[-1] + 1]) if outside.size else float(t[0])
    m["arrival_time"] = _m(arrival, "s", f"first time from which every vehicle stays within R = {R} m of G_d(t_end) "
                                         "(NaN if not inside at the end)")
    thrust = np.array([df[f"v{i}_thrust_max"].to_numpy() for i in range(1, n + 1)])
    effort = float(np.trapezoid(thrust, t, axis=1).mean() / (t[-1] - t[0])) if t[-1] > t[0] else float("nan")
    m["control_effort"] = _m(effort, "N", "time mean of the largest thruster command of a vehicle, averaged over "
                                          "the vehicles")
    m.update(load_metrics(df))
    if network_log is not None:
        m["acoustic_load"] = _m(acoustic_load(network_log, float(t[-1]), n), "byte/s")
    return m
