"""Scenario runner: builds the world, attaches the agents through a once-per-step hook, stores the time series.

The agents run every Delta t (zero-order hold) from the model's pre-step hook; the solver keeps its
own step. Before t = 0 the swarm takes up the object's weight (:meth:`study.world.world.World.settle`),
so the run starts from a loaded, resting configuration rather than applying the weight as a step. A run that diverges (solver failure, non-finite state, grasp constraint drift, absurd
speed) stops with a message naming the time and the cause and keeps the results up to that point.
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import exudyn as exu
import pandas as pd

from mbs_models.rotations import rpy_of
from study import exits
from study.parameters import ParameterError, load_parameters
from study.world import kernels
from study.world.recorder import Recorder
from study.world.scenario import Scenario, ScenarioError, check_duration, load_scenario
from study.world.timing import NO_TIMER
from study.world.world import ECHO_SOURCES, World
from study.world.health import health_line, mission_health

OVT = exu.OutputVariableType

FORCE_NAMES_FIXED = ("swarm", "polygon", "collisions", "ws", "racoll")

#: Divergence guards (numerical health of a run, not physics parameters).
MAX_GRASP_VIOLATION = 1e-3     # m: a weld drifting this far means the solver has lost the constraints
MAX_SPEED = 20.0               # m/s: two orders of magnitude above any speed of the mission


class SimulationDiverged(RuntimeError):
    """Raised by :func:`run_scenario` with ``raise_on_failure=True``; carries the partial result."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result


@dataclass
class RunResult:
    """What one scenario run produced."""
    scenario: Scenario
    timeseries: pd.DataFrame
    network_log: pd.DataFrame
    bandwidth: dict
    failure: str | None
    simulated_time: float
    wall_time: float
    world: World
    health: dict | None = None         #: the mission-health block (study.world.health.mission_health)

    @property
    def parameters(self):
        """The parameters the run used: the tables with the scenario's own rows and any overrides
        (:func:`scenario_parameters`); metrics of this run must be computed with these."""
        return self.world.p


def scenario_parameters(sc: Scenario, parameters=None):
    """The parameters a run of ``sc`` uses: ``parameters`` (default the shipped tables) with the
    scenario's own rows (``[parameters."FILE.csv"]``) applied.

    An override already carried by ``parameters`` (a study case, a caller) of the same row wins over the
    scenario's. The rows are validated like file rows (bounds, derived checks) by
    :func:`study.load_parameters`; an error names the scenario file, the table and the symbol, before
    anything simulates.
    """
    p = load_parameters() if parameters is None else parameters
    if not sc.parameters:
        return p
    if all(k in p.overrides for k in sc.parameters):
        return p                                           # applied already, or the caller's rows win
    merged = {**dict(sc.parameters), **dict(p.overrides)}
    try:
        return load_parameters(p.folder, overrides=merged)
    except ParameterError as exc:
        raise ScenarioError(f"{sc.path}: [parameters]: {exc}") from None


def track_obstacles(position, rows, centres, radii, n_obstacles: int | None = None,
                    seabed: float = np.inf) -> np.ndarray:
    """Which true obstacle each of a vehicle's obstacle rows belongs to (world side, truth allowed).

    ``rows`` (k, 3) are the agent's vectors obstacle surface point -> vehicle (world frame; NaN: no
    track); the point ``position - row`` is given to the body whose surface is nearest to it
    (``| |q - c| - r |`` over the spheres ``centres``, ``radii``; ``|q_z - seabed|`` for the seabed). The
    first ``n_obstacles`` spheres (default: all) are the obstacles; the rest (the carried object's and the
    neighbours' stand-ins, :meth:`study.world.world.World.echo_bodies`) and the seabed are clutter.
    Returns (k,) 1-based obstacle numbers as floats, 0 for a track of clutter, NaN for a row without a track
    (compiled: :func:`study.world.kernels.track_labels`).
    """
    rows = np.ascontiguousarray(np.asarray(rows, float).reshape(-1, 3))
    radii = np.ascontiguousarray(np.asarray(radii, float).reshape(-1))
    centres = np.ascontiguousarray(np.asarray(centres, float).reshape(-1, 3))
    m = len(radii) if n_obstacles is None else int(n_obstacles)
    return kernels.track_labels(np.asarray(position, float), rows, centres, radii, m, float(seabed))


def by_obstacle(labels, track_forces, rows, n_obstacles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per true obstacle: the sum of the forces of the tracks labelled with it ((m, 3), zero if none),
    and one row of eq. 22 for it ((m, 3), NaN if no track: the row whose label it is; of several, the
    first); and the sum of the forces of the tracks of clutter (label 0), (3,)
    (compiled: :func:`study.world.kernels.forces_by_obstacle`)."""
    return kernels.forces_by_obstacle(np.asarray(labels, float), np.asarray(track_forces, float),
                                      np.asarray(rows, float).reshape(-1, 3), int(n_obstacles))


def columns(n_vehicles: int, n_obstacles: int, n_tracks: int | None = None) -> list[str]:
    """Time-series columns of a run with ``n_vehicles`` vehicles and ``n_obstacles`` obstacles, in order.

    ``v{i}_f_obstacle{o}_*`` is the obstacle force on vehicle ``i`` attributed to true obstacle ``o``
    (the sum over the tracks the world labels with it, :func:`track_obstacles`), ``v{i}_f_clutter_*``
    the obstacle force of the tracks the world labels as clutter (the carried object, a neighbour, the
    seabed); the agent's own rows are ``v{i}_f_track{k}_*`` (``n_tracks`` of them, default
    ``n_obstacles``) with their label ``v{i}_track{k}_obstacle`` (0: clutter, NaN: no track);
    ``v{i}_echo_{kind}`` counts the scanning head's held returns by their true source (world side)."""
    n_tracks = n_obstacles if n_tracks is None else n_tracks
    names = list(FORCE_NAMES_FIXED) + [f"obstacle{k + 1}" for k in range(n_obstacles)] + ["clutter", "total"]
    cols = ["t"]
    for i in range(1, n_vehicles + 1):
        cols += [f"v{i}_{c}" for c in ("x", "y", "z", "roll", "pitch", "yaw")]
    cols += [f"obj_{c}" for c in ("x", "y", "z", "roll", "pitch", "yaw")]
    cols += ["gd_x", "gd_y", "gd_z"]
    for i in range(1, n_vehicles + 1):
        for name in names:
            cols += [f"v{i}_f_{name}_{c}" for c in "xyz"]
    for i in range(1, n_vehicles + 1):
        cols += [f"v{i}_est_{c}" for c in "xyz"]
        cols += [f"v{i}_est_roll", f"v{i}_est_pitch", f"v{i}_est_yaw"]
        cols += [f"v{i}_dnb_err", f"v{i}_dnb_rms", f"v{i}_dee_err", f"v{i}_dsw_err"]
        cols += [f"v{i}_dobs{k + 1}_err" for k in range(n_obstacles)]
        cols += [f"v{i}_saturated", f"v{i}_thrust_max", f"v{i}_grasp_force", f"v{i}_grasp_torque"]
    for i in range(1, n_vehicles + 1):
        for k in range(1, n_tracks + 1):
            cols += [f"v{i}_f_track{k}_{c}" for c in "xyz"] + [f"v{i}_track{k}_obstacle"]
        cols += [f"v{i}_echo_{kind}" for kind in ECHO_SOURCES]
    cols += ["grasp_violation", "joint_violation"]
    for i in range(1, n_vehicles + 1):          # the true joint vector q (DH angle minus its offset), rad
        cols += [f"v{i}_q{k}" for k in range(1, 8)]
    for i in range(1, n_vehicles + 1):          # what the graceful degradation left in use (study.vehicle.degradation)
        cols += [f"v{i}_{name}" for name in STATUS_NAMES]
    return cols


#: Per-vehicle status columns (:class:`study.vehicle.agent.DegradationStatus`): neighbours driving the
#: potentials, swarm potential on (1/0), holding position (1/0), own position sigma [m], failed thrusters.
STATUS_NAMES = ("nb_used", "gd_used", "holding", "pos_sigma", "thr_failed")


def _row_keys(world: World) -> dict:
    """Column names of one row, grouped as :func:`_row` fills them (built once per world)."""
    keys = getattr(world, "_row_keys", None)
    if keys is not None:
        return keys
    n, m = world.n, len(world.obstacle_radii)
    n_tracks = getattr(world, "n_tracks", m)
    forces = list(FORCE_NAMES_FIXED) + [f"obstacle{k + 1}" for k in range(m)] + ["clutter", "total"]
    keys = {"pose": [[f"v{i}_{c}" for c in ("x", "y", "z", "roll", "pitch", "yaw")] for i in range(1, n + 1)],
            "obj": [f"obj_{c}" for c in ("x", "y", "z", "roll", "pitch", "yaw")],
            "forces": [[f"v{i}_f_{name}_{c}" for name in forces for c in "xyz"] for i in range(1, n + 1)],
            "est": [[f"v{i}_est_{c}" for c in ("x", "y", "z", "roll", "pitch", "yaw")] for i in range(1, n + 1)],
            "dobs": [[f"v{i}_dobs{k + 1}_err" for k in range(m)] for i in range(1, n + 1)],
            "q": [[f"v{i}_q{k}" for k in range(1, 8)] for i in range(1, n + 1)],
            "tracks": [[f"v{i}_f_track{k + 1}_{c}" for k in range(n_tracks) for c in "xyz"] for i in range(1, n + 1)],
            "labels": [[f"v{i}_track{k + 1}_obstacle" for k in range(n_tracks)] for i in range(1, n + 1)],
            "echo": [[f"v{i}_echo_{kind}" for kind in ECHO_SOURCES] for i in range(1, n + 1)],
            "status": [[f"v{i}_{name}" for name in STATUS_NAMES] for i in range(1, n + 1)]}
    world._row_keys = keys
    return keys


def _row_layout(world: World, cols: list[str]) -> dict:
    """Where :func:`_row` writes in a row of ``cols``: per vehicle and number of track rows one index array
    in the order its values are gathered (:func:`_vehicle_columns`), one for its status and one for the
    shared columns (built once per world)."""
    layout = getattr(world, "_row_layout", None)
    if layout is not None and layout["columns"] is cols:
        return layout
    keys = _row_keys(world)
    at = {c: k for k, c in enumerate(cols)}
    shared = ["t", *keys["obj"], "gd_x", "gd_y", "gd_z", "grasp_violation", "joint_violation"]
    layout = {"columns": cols, "at": at, "keys": keys, "vehicle": {},
              "status": [np.array([at[k] for k in keys["status"][i]], dtype=np.intp) for i in range(world.n)],
              "shared": np.array([at[k] for k in shared], dtype=np.intp)}
    world._row_layout = layout
    return layout


def _vehicle_columns(layout: dict, i: int, n_rows: int) -> np.ndarray:
    """The columns of vehicle ``i``'s values in :func:`_row` when its agent reported ``n_rows`` obstacle rows:
    the first ``n_rows`` of its track columns (an ideal run reports one row per obstacle, however many track
    columns the scanning head's tracker has; the rest stay NaN), the others in full."""
    idx = layout["vehicle"].get((i, n_rows))
    if idx is None:
        keys, v = layout["keys"], f"v{i + 1}_"
        names = [*keys["pose"][i], *keys["q"][i], *keys["tracks"][i][:3 * n_rows], *keys["labels"][i][:n_rows]]
        names += [k for group in ("echo", "forces", "est") for k in keys[group][i]]
        names += [v + "dnb_err", v + "dnb_rms", v + "dee_err", v + "dsw_err"] + list(keys["dobs"][i])
        names += [v + "saturated", v + "thrust_max", v + "grasp_force", v + "grasp_torque"]
        idx = layout["vehicle"][(i, n_rows)] = np.array([layout["at"][k] for k in names], dtype=np.intp)
    return idx


def _row(world: World, t: float, truth: dict, row: np.ndarray, cols: list[str]) -> float:
    """Fill ``row`` (one preallocated time-series row of the columns ``cols``, :func:`columns`) from the
    truth and the agents' outputs; columns without a value stay as they are (NaN). Returns the grasp
    weld violation the run's health check reads."""
    layout = _row_layout(world, cols)
    poses = truth["poses"]
    grasp = world.model.grasp_load_norms()                # force and torque of each weld
    scanning = bool(getattr(world, "scanning", False))
    positions = truth["positions"]
    centres, radii, max_range = world.obstacle_centres, world.obstacle_radii, world.sensor_params.echo_max_range
    m = len(radii)
    gd = world.scenario.trajectory(t)
    for i, out in enumerate(world.outputs):
        f = out.forces
        rows = np.asarray(out.d_obstacles, float).reshape(-1, 3)
        # which true obstacle each track belongs to (0: clutter, the object, a neighbour or the seabed); with
        # the plain echosounder (or ideal vectors) row o is obstacle o
        if scanning:
            bodies = world.echo_bodies(i, truth)
            labels = track_obstacles(positions[i], rows, *bodies, n_obstacles=m, seabed=world.seabed)
        else:
            labels = np.where(np.all(np.isfinite(rows), axis=1), np.arange(1.0, m + 1), np.nan)
        f_obs, d_obs, f_clutter = by_obstacle(labels, f.obstacles, rows, m)
        nb = out.d_neighbours
        d_nb = np.array(list(nb.values()), dtype=float).reshape(-1, 3)
        # estimation errors against the truth (ideal obstacle vectors as World.ideal_obstacle_vectors), compiled
        dnb_err, dnb_rms, dee_err, dobs, thrust_max = kernels.estimation_errors(
            positions, i, np.array(list(nb), dtype=np.int64), d_nb, np.asarray(out.d_ee, float),
            truth["ee"][i][:3, 3], d_obs, centres, radii, max_range, False, out.thrust)      # rows by identity
        # the swarm vector eta_i - G_d the agent used against the true one (G_d: the planned path, where the
        # surface vehicle keeps station by eq. 20); NaN while the swarm potential did not act
        ds = out.d_swarm
        dsw_err = (math.nan if ds is None else
                   math.sqrt(sum((ds[c] - (positions[i][c] - gd[c])) ** 2 for c in range(3))))
        T = poses[i]
        k = min(len(rows), len(layout["keys"]["labels"][i]))          # the track rows that have columns
        row[_vehicle_columns(layout, i, k)] = np.concatenate([
            T[:3, 3], rpy_of(T[:3, :3]), truth["q"][i], f.obstacles[:k].ravel(), labels[:k],
            world.echo_source_counts(i), f.swarm, f.polygon, f.collisions, f.ws, f.racoll, f_obs.ravel(), f_clutter,
            f.total, out.position_est, rpy_of(out.R_est), (dnb_err, dnb_rms, dee_err, dsw_err), dobs,
            (float(out.saturated), thrust_max), grasp[i]])
        st = out.status
        if st is not None:
            row[layout["status"][i]] = (float(st.neighbours_used), float(st.gd_used), float(st.holding),
                                        st.position_sigma, float(st.failed_thrusters))
    To = truth["object"]
    viol = world.model.constraint_violation()
    grasp_violation = max(viol["grasp_position"], viol["grasp_rotation"])
    row[layout["shared"]] = np.concatenate([
        (t,), To[:3, 3], rpy_of(To[:3, :3]), gd[:3],
        (grasp_violation, max(viol["joint_position"], viol["joint_axis"]))])
    return grasp_violation


def _health(truth: dict, grasp_violation: float) -> str | None:
    for key in ("poses", "vel"):
        for x in truth[key]:
            if not np.all(np.isfinite(x)):
                return f"non-finite vehicle {key}"
    if not grasp_violation < MAX_GRASP_VIOLATION:
        return f"grasp constraint violated by {grasp_violation:.3g} (> {MAX_GRASP_VIOLATION} m)"
    speed = max(np.linalg.norm(v) for v in truth["vel"])
    if not speed < MAX_SPEED:
        return f"vehicle speed {speed:.3g} m/s (> {MAX_SPEED} m/s)"
    return None


def control_instant(mbs, state: dict, dt: float) -> float | None:
    """The time of the solver state if a control instant is due, else None (advances ``state``).

    Exudyn 1.13.6 calls the pre-step function with ``t = t_start + h`` while the state it exposes
    is still the state at ``t_start``. Sampling the truth and stamping the agents' actions with
    that ``t`` would label everything one solver step late, so the instant is the state's own
    time, the start of the step: ``mbs.systemData.GetTime(ConfigurationType.StartOfStep)``
    (measured with 1.13.6: inside the pre-step function ``GetTime()`` of the current
    configuration already returns ``t_start + h`` as well). The commands computed there act from
    that instant on (zero-order hold). ``state`` holds ``'k'`` (control instants done) and
    ``'next'`` (time of the next one, ``k * dt``).
    """
    t = float(mbs.systemData.GetTime(exu.ConfigurationType.StartOfStep))
    if t + 1e-9 < state["next"]:
        return None
    state["k"] += 1
    state["next"] = state["k"] * dt
    return t


def run_scenario(scenario, parameters=None, n_vehicles: int | None = None, duration: float | None = None,
                 progress: bool = False, raise_on_failure: bool = False, timer=None) -> RunResult:
    """Run a named scenario (or a :class:`Scenario`) and return its stored results.

    Parameters
    ----------
    scenario : str, path or Scenario
    parameters : Parameters, optional (default ``load_parameters()``)
    n_vehicles : int, optional; overrides the scenario's number of vehicles (``vehicles``, default 4).
    duration : float, optional; overrides the scenario's duration [s].
    progress : bool; print a progress line (simulated time, estimated time left) to stderr.
    raise_on_failure : bool; raise :class:`SimulationDiverged` (with the partial result) on divergence.
    timer : :class:`study.world.timing.PartTimer`, optional; wall time by part of the run (the model's
        fluid loads included), for the benchmark. Default: nothing is timed.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if duration is not None:
        duration = check_duration(duration, "run_scenario(duration)")
    p = scenario_parameters(sc, parameters)
    n_vehicles = sc.vehicles if n_vehicles is None else int(n_vehicles)
    if p.network.usbl_vehicle > n_vehicles:
        raise exits.InputError(f"{p.folder / 'network.csv'}: usbl_vehicle = {p.network.usbl_vehicle}, but scenario "
                               f"'{sc.name}' ({sc.path}) has {n_vehicles} vehicle(s): expected usbl_vehicle <= "
                               f"{n_vehicles}, or a larger 'vehicles'")
    world = World(p, sc, n_vehicles=n_vehicles)
    model = world.model
    clock = NO_TIMER if timer is None else timer
    if timer is not None:
        model.timer = world.timer = timer
    T = float(sc.duration if duration is None else duration)
    dt = p.control.dt
    n_ctrl = int(np.floor(T / dt + 1e-9)) + 1
    rec = Recorder(columns(n_vehicles, len(sc.obstacles), world.n_tracks), n_ctrl + 1)
    state = {"next": 0.0, "k": 0, "failure": None, "h": p.simulation.step, "t_print": 0.0}
    wall0 = time.perf_counter()
    state["t_print"] = wall0             # the first progress line after 2 s, not at the first period

    def hook(mbs, _t_solver):
        # a stop signal that arrives during the control period is raised at its end (exits.critical): numba
        # boxes a NamedTuple result of a compiled function by calling Python, and the signal handler's
        # exception raised in there ends the process with SIGSEGV instead of stopping the run
        with clock("hook"), exits.critical():
            return control_hook(mbs)

    def control_hook(mbs):
        t = control_instant(mbs, state, dt)           # the state's own time, not Exudyn's t_start + h
        if t is not None:
            with clock("truth"):
                truth = world.read_truth()
            with clock("agents"):
                world.control_step(t, truth)
            if state["k"] == 1:                       # start in equilibrium: thrusters already at their command
                for dyn, cmd in zip(world.thrusters, world.commands):
                    dyn.reset(cmd)
            with clock("store"):
                row = rec.next_row()
            with clock("row"):
                grasp_violation = _row(world, t, truth, row, rec.columns)
                rec.commit()
            cause = _health(truth, grasp_violation)
            if cause is not None:
                state["failure"] = f"diverged at t = {t:.2f} s: {cause}"
                # a pre-step function returning False does not stop Exudyn; an exception does
                raise RuntimeError(state["failure"])
            if progress and t > 0 and time.perf_counter() - state["t_print"] > 2.0:
                state["t_print"] = time.perf_counter()
                el = state["t_print"] - wall0
                left = el * (T - t) / t if t > 0 else float("nan")
                print(f"\r  simulated {t:7.1f} / {T:.1f} s, about {left:5.0f} s left   ", end="", file=sys.stderr)
        with clock("thrusters"):
            world.advance_thrusters(state["h"])
        return True

    with clock("solve"):                               # the settling is solver work (and its fluid loads)
        world.settle()                                 # the object's weight carried before t = 0
    model.add_prestep(hook)
    settings = model.simulation_settings(T)
    interrupted = False
    solver_log = ""
    try:
        with clock("solve"):                           # so that every hook call nests in "solve"
            hook(model.mbs, 0.0)                       # the first control period acts on the initial state
        with _solver_output() as log, clock("solve"):
            exu.SolveDynamic(model.mbs, settings)
        solver_log = log.text
    except KeyboardInterrupt:                          # Ctrl-C outside the solver (or not wrapped)
        interrupted = True
    except Exception as exc:                           # the solver gave up: keep what was stored
        # Exudyn wraps whatever the pre-step hook raised (ModelError/SystemError): a Ctrl-C that
        # arrived in the hook is recognised through the SIGINT flag or the exception chain
        if exits.caused_by_interrupt(exc):
            interrupted = True
        elif state["failure"] is None:
            state["failure"] = f"solver failed at t = {model.mbs.systemData.GetTime():.2f} s: {_one_line(exc)}"
    t_end = model.mbs.systemData.GetTime()
    if interrupted:
        if progress:
            print(file=sys.stderr)
        result = RunResult(scenario=sc, timeseries=rec.frame(), network_log=world.network.log_frame(),
                           bandwidth=_bandwidth(world, t_end), failure=None,
                           simulated_time=t_end, wall_time=time.perf_counter() - wall0, world=world)
        result.failure = f"{exits.interrupt_reason()} at t = {t_end:.2f} s"
        raise exits.Interrupted(result.failure, result=result)
    if state["failure"] is None and t_end < T - 1e-6:
        state["failure"] = f"solver stopped at t = {t_end:.2f} s before the end ({T} s)"
    if state["failure"] is None and state["next"] <= T + 1e-9:
        # the last control instant (t = T) falls after the last solver step: sample it
        with clock("truth"):
            truth = world.read_truth()
        with clock("agents"):
            world.control_step(t_end, truth)
        with clock("store"):
            row = rec.next_row()
        with clock("row"):
            _row(world, t_end, truth, row, rec.columns)
            rec.commit()
    wall = time.perf_counter() - wall0
    if progress:
        print(file=sys.stderr)
    result = RunResult(scenario=sc, timeseries=rec.frame(), network_log=world.network.log_frame(),
                       bandwidth=_bandwidth(world, t_end), failure=state["failure"],
                       simulated_time=t_end, wall_time=wall, world=world)
    result.health = mission_health(result.timeseries, result.network_log, n_vehicles, p.health,
                                   float(p.vehicle_vehicle.R), p.network.position_fix_bytes)
    if solver_log.strip() and result.failure is None:
        print(solver_log.rstrip(), file=sys.stderr)   # the solver's own warnings, if any
    if result.failure and raise_on_failure:
        raise SimulationDiverged(result.failure, result)
    return result


def _bandwidth(world, t_end: float) -> dict:
    """Acoustic load over the run; an empty window (a run stopped at t = 0) carries none."""
    if t_end > 0:
        return world.network.bandwidth(t_end)
    from study.parameters.network import SURFACE
    from study.world.channel import Bandwidth
    return {k: Bandwidth(0.0, 0.0) for k in [*range(world.n), SURFACE]}


def _one_line(exc: BaseException) -> str:
    """The cause of a solver exception on one line (the hook's own exception if it wrapped one)."""
    inner = exc.__cause__ or exc
    text = f"{type(inner).__name__}: {inner}" if inner is not exc else str(exc)
    return " ".join(text.split("\n")[0].split()) or type(exc).__name__


class _SolverLog:
    text = ""


@contextlib.contextmanager
def _solver_output():
    """Collect what Exudyn prints while solving (its failure banner would bury the one-line cause).

    The text is kept in the returned object; the runner prints it after a completed run (so warnings
    stay visible) and drops it when the run stopped, whose cause it reports itself.
    """
    log = _SolverLog()
    fd, name = tempfile.mkstemp(prefix="iauv-exudyn-", suffix=".log")
    os.close(fd)
    config = getattr(exu, "config", None)
    try:
        console = config.printToConsole
        config.printToConsole = False
        exu.SetWriteToFile(name, True, False, True)
    except Exception:                                 # older Exudyn: leave its console output alone
        os.unlink(name)
        yield log
        return
    try:
        yield log
    finally:
        exu.SetWriteToFile("", False)
        config.printToConsole = console
        try:
            log.text = Path(name).read_text(errors="replace")
        finally:
            os.unlink(name)


def run_and_write(scenario, duration: float | None = None, parameters=None) -> RunResult:
    """Run a scenario with a progress line and write ``reports/runs/<name>/`` atomically.

    Files: ``timeseries.csv`` (control rate), ``network_log.csv`` (every send, delivery and loss),
    ``summary.json`` (completed, failure, command, provenance, timing, acoustic load).

    The folder is ``runs/NAME/`` for the scenario's own duration and ``runs/NAME-<d>s/`` when
    ``duration`` differs, so a shortened run never replaces the full one. It is written aside and
    renamed into place only when complete (:class:`study.outputs.AtomicOutputs`), and the previous
    folder it replaced is named on the console. A diverged run raises :class:`study.exits.RunFailed`
    and Ctrl-C raises :class:`study.exits.Interrupted`; both keep the previous folder untouched and
    leave what was computed in ``runs/NAME[-<d>s].partial-<time>/`` with ``completed: false``.
    """
    from study.outputs import AtomicOutputs
    from study.paths import run_dir
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    p = load_parameters() if parameters is None else parameters
    if duration is not None and abs(float(duration) - sc.duration) < 1e-9:
        duration = None
    target = run_dir(sc.name, duration)
    T = sc.duration if duration is None else float(duration)
    print(f"scenario '{sc.name}': {sc.description}; {T:g} s simulated -> {target}")
    with AtomicOutputs(target) as out:
        result, summary = run_into(out, sc, p, duration)
        replaced = out.commit(summary)
    print(f"  completed; {result.simulated_time:.1f} s simulated in {result.wall_time:.1f} s wall")
    print(health_line(result.health))
    if replaced:
        print(f"  replaced the previous results in {target}")
    print(f"  files: {target / 'timeseries.csv'}, {target / 'network_log.csv'}, {target / 'summary.json'}")
    return result


def run_into(out, sc, p, duration=None, extra_summary=None):
    """Run ``sc`` into the open :class:`study.outputs.AtomicOutputs` ``out`` and return ``(result, summary)``.

    Writes the time series and network log into ``out.path``. Ctrl-C (:class:`study.exits.Interrupted`)
    and a failed run (:class:`study.exits.RunFailed`) leave what was computed in a partial folder marked
    incomplete; ``extra_summary(result)`` adds keys to the summary of a run that returned.
    """
    from study.outputs import provenance
    try:
        result = run_scenario(sc, parameters=p, duration=duration, progress=True)
    except exits.Interrupted as exc:
        if exc.result is not None:
            _write_run(out.path, exc.result)
            exc.folder = out.abandon(exc.message, _run_summary(exc.result, p, sc, provenance))
        raise
    _write_run(out.path, result)
    summary = _run_summary(result, p, sc, provenance)
    if extra_summary is not None:
        summary.update(extra_summary(result))
    if result.failure is not None:
        raise exits.RunFailed(result.failure, out.abandon(result.failure, summary))
    return result, summary


def _write_run(folder: Path, result: RunResult) -> None:
    result.timeseries.to_csv(folder / "timeseries.csv", index=False)
    result.network_log.to_csv(folder / "network_log.csv", index=False)


def _faults_summary(world) -> list:
    """The injected faults of a run (empty without a world, as in a run stopped before one was built)."""
    faults = getattr(world, "faults", None)
    return faults.summary() if faults is not None else []


def _run_summary(result: RunResult, p, sc, provenance) -> dict:
    return {
        "scenario": sc.name, "simulated_time": result.simulated_time,
        "wall_time": result.wall_time,
        "real_time_factor": result.simulated_time / result.wall_time if result.wall_time > 0 else None,
        "rows": int(len(result.timeseries)),
        "acoustic_bytes_per_second": {("surface" if k < 0 else f"vehicle{k + 1}"): {"sent": b.sent, "received": b.received}
                                      for k, b in result.bandwidth.items()},
        "parameters_sha256": p.digest(), "seed": sc.seed, "estimation": sc.estimation, "noise": sc.noise,
        "health": result.health,
        "faults": _faults_summary(result.world),
        "provenance": provenance(p, sc, result),
    }
