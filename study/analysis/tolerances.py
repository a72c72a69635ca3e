"""Tolerances of the paper's claims (sec. 4.1) and of the step-size check, defined once.

:mod:`study.analysis.claims` (which ``tests/test_paper.py`` and the report use) takes its limits from here.

``tests/test_paper.py`` judges the reproduced run with the claim limits below; the step-size check
(``python -m study stepcheck``) judges whether halving the solver step changes a metric by more than
its agreement tolerance. Every agreement tolerance is a tenth of the claim limit that judges the same
metric (so no step change within tolerance can move a value across a claim's limit unless it already
lies within 10 % of it), or, for metrics without a claim, the quantity's own resolution given beside it.
"""
from __future__ import annotations

# -- claim limits (tests/test_paper.py) ----------------------------------------------------------
#: "Formation nearly constant": inter-vehicle distance deviation below this fraction of the shortest
#: initial distance (2.1 m -> 6 cm separates servo compliance from a formation that opens or closes).
FORMATION_DEVIATION_FRACTION = 0.03
#: "Collision force nearly zero": below this fraction of the mean swarm force on vehicle 1.
COLLISION_FORCE_FRACTION = 0.01
#: "Polygon force quite constant": coefficient of variation below this.
POLYGON_FORCE_CV_MAX = 0.10
#: A measurable bend of the path near each obstacle [m].
LATERAL_DEVIATION_MIN = 0.3
#: Smooth transport: largest vehicle acceleration while moving [m/s^2] and largest roll/pitch [rad].
MAX_ACCELERATION = 0.1
MAX_TILT = 0.1
#: Rigid grasps: largest weld violation [m or rad].
MAX_GRASP_VIOLATION = 1e-8
#: Estimation accuracy [m]: neighbour vectors (rms, max) and world position (rms). The magnetometer is
#: compensated with a calibration estimate (residual hard and soft iron), so the heading error is of the
#: datasheet's 1 deg RMS (3 deg at most): about 0.09 m typical and 0.26 m at most over 5 m neighbour vectors.
NEIGHBOUR_RMS_MAX = 0.15
NEIGHBOUR_MAX_MAX = 0.3
WORLD_POSITION_RMS_MAX = 0.3

# -- agreement between two runs of one scenario at different solver steps ------------------------
#: Trajectories of the object and of every vehicle [m]: 1 cm over the whole run.
TRAJECTORY_AGREEMENT = 0.01

#: metric name -> (absolute tolerance applied to every numeric leaf of the metric, reason).
METRIC_AGREEMENT = {
    "final_distance_to_gd": (TRAJECTORY_AGREEMENT, "a position: the trajectory tolerance"),
    "max_inter_vehicle_distance_deviation": (0.1 * FORMATION_DEVIATION_FRACTION * 2.0,
                                             "a tenth of the formation limit at d_c = 2 m"),
    "min_vehicle_vehicle_distance": (TRAJECTORY_AGREEMENT, "a position difference: the trajectory tolerance"),
    "min_vehicle_obstacle_clearance": (TRAJECTORY_AGREEMENT, "a position difference: the trajectory tolerance"),
    "min_hull_obstacle_clearance": (TRAJECTORY_AGREEMENT, "a position difference: the trajectory tolerance"),
    "min_object_obstacle_clearance": (TRAJECTORY_AGREEMENT, "a position difference: the trajectory tolerance"),
    "max_lateral_deviation_near_obstacle": (0.1 * LATERAL_DEVIATION_MIN, "a tenth of the bend claim's limit"),
    "max_grasp_violation": (0.1 * MAX_GRASP_VIOLATION, "a tenth of the rigid-grasp limit"),
    "max_ws_force": (0.0, "the claim is exactly zero"),
    "max_racoll_force": (0.0, "the claim is exactly zero"),
    "max_collisions_force": (0.1, "N: a tenth of the nearly-zero limit (1 % of a swarm force of about 10 N)"),
    "vehicle1_force_share": (0.01, "a share: one percentage point"),
    "vehicle1_mean_force": (0.1, "N: 1 % of a swarm force of about 10 N"),
    "force_share_by_vehicle": (0.01, "a share: one percentage point"),
    "polygon_force_cv": (0.1 * POLYGON_FORCE_CV_MAX, "a tenth of the constancy limit"),
    "max_roll_pitch": (0.1 * MAX_TILT, "a tenth of the tilt limit"),
    "max_vehicle_acceleration": (0.1 * MAX_ACCELERATION, "a tenth of the smoothness limit"),
    "max_vehicle_acceleration_startup": (0.1 * MAX_ACCELERATION, "a tenth of the smoothness limit"),
    "estimation_error": (0.1 * NEIGHBOUR_RMS_MAX, "a tenth of the tightest estimation limit (neighbour rms)"),
    "acoustic_load": (1.0, "byte/s: one byte per second (the schedule does not depend on the solver step)"),
    "initial_inter_vehicle_distance": (TRAJECTORY_AGREEMENT, "a position difference: the trajectory tolerance "
                                                             "(the first row of the time series, before any step)"),
    # metrics of the study engine (no claim of the paper judges them)
    "arrival_time": (1.0, "s: the 1 cm trajectory tolerance crossed at 1 cm/s, a slow final approach to the "
                          "sphere; ten control periods of the sampled time series"),
    "control_effort": (0.1, "N: as vehicle1_mean_force, 1 % of a swarm force of about 10 N"),
    "tilt_acceleration_slope": (0.15, "a diagnostic of the attitude filter that no claim judges: it regresses "
                                      "tilt errors of about 1e-4 rad on accelerations of about 1.5e-4 g, whose "
                                      "high-frequency part the integrator (spectral radius 0) damps more at "
                                      "larger steps; measured 0.056 (h/2) and 0.090 (h/4) on a slope of 0.82, so "
                                      "0.15 bounds that and still catches a changed filter gain (0.74 -> 0.46 "
                                      "between k_P = 3 and 0.3 rad/s)"),
    "sonar_clutter": (0.5, "half a held return per vehicle; the clutter fractions, times (s) and forces (N) "
                           "are those of the few seconds before the neighbours' first positions"),
}

#: Loads (grasp weld force and torque, thruster force): agreement as a fraction of the larger of the two
#: values, leaf by leaf. No claim of the paper judges a load; 3 % is a few per cent of the load, well
#: inside the safety factors (1.5 and more) a structure or a thruster is sized with, and about 2 N of the
#: rms weld force of the paper run (a tenth of one vehicle's share of the object's 269 N weight in water).
LOAD_AGREEMENT = 0.03

#: metric name -> (relative tolerance of every numeric leaf, reason); judged by
#: :func:`study.analysis.stepcheck.metric_relative_difference`.
RELATIVE_AGREEMENT = {
    "grasp_force": (LOAD_AGREEMENT, "a load: a few per cent of its value"),
    "grasp_torque": (LOAD_AGREEMENT, "a load: a few per cent of its value"),
    "max_thruster_force": (LOAD_AGREEMENT, "a load: a few per cent of its value"),
}

#: Metrics that are flags: they must be equal.
FLAG_METRICS = ("all_within_final_sphere",)
