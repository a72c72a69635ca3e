"""The registry of the parameter tables: which table groups exist, and :func:`load_parameters`, which
reads every table through :mod:`study.parameters.reader`, checks the relations between tables and
composes one frozen :class:`Parameters`.

Two kinds of table group are registered:

* the groups of :data:`GROUPS` (:mod:`~study.parameters.potentials`, :mod:`~study.parameters.hull`,
  :mod:`~study.parameters.arm`, :mod:`~study.parameters.payload`, :mod:`~study.parameters.water`,
  :mod:`~study.parameters.settings`): each declares ``TABLES`` (name -> schema) and ``build(values,
  derived)``, which turns validated values into its dataclasses;
* the typed tables of :data:`TYPED_TABLES`, whose module declares ``TABLE_FILE`` and ``SCHEMA`` and a
  class with ``from_values`` that checks its own relations (sensors, network, control, trim, the
  object-environment layer).

A new table group is one module of either kind, its entry in :data:`GROUPS` (with its tables in the
read order) or :data:`TYPED_TABLES`, and its fields in :class:`Parameters`.
"""
from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from mbs_models.arm import DHTable
from mbs_models.trim import TrimParameters
from mbs_models import trim as trim_table
from study.parameters import arm, control, faults, health, hull, network, object_environment, payload, potentials, sensors
from study.parameters import settings, water
from study.parameters.arm import N_JOINTS, ArmCharacteristics, ArmMounting, JointServo, LinkMassProperties
from study.parameters.arm import displaced_link_volume
from study.parameters.bounds import MIN_THRUST_MARGIN, N_PAPER_VEHICLES
from study.parameters.control import ControlParameters
from study.parameters.hull import N_THRUSTERS, Thrusters, VehicleCharacteristics, VehicleMassProperties
from study.parameters.network import NetworkParameters
from study.parameters.health import HealthParameters
from study.parameters.faults import DegradationParameters, FaultParameters
from study.parameters.object_environment import ObjectEnvironmentParameters
from study.parameters.payload import (GRASP_LAYOUT_SLOTS, N_GRASPS, Grasps, ObjectCharacteristics,
                                      ObjectMassProperties, check_object)
from study.parameters.potentials import (R2_TOLERANCE, VehicleEnvironmentPotential, VehicleObjectPotential,
                                         VehicleVehiclePotential)
from study.parameters.reader import HEADER, Collector, ParameterError, TableSchema, read_table, table_schema
from study.parameters.schedule import ScheduleError, check_parameters
from study.parameters.sensors import SensorParameters
from study.parameters.settings import InitialConfiguration, SimulationSettings
from study.parameters.water import OVERRIDE_FILE, Environment, HydroOverride, Hydrodynamics, read_overrides
from study.paths import PARAMS_DIR

#: Geometric tolerance (m) of "point inside a box" checks.
GEOMETRY_TOLERANCE = 1e-9

#: The table groups with a schema per table and a ``build`` for their dataclasses.
GROUPS = (potentials, hull, arm, payload, water, settings)

#: The order in which the tables are read (and their problems listed).
_READ_ORDER = ("vehicle_vehicle", "vehicle_object", "vehicle_environment", "vehicle", "dh", "arm", "object",
               "environment", "vehicle_mass", "link_mass", "arm_mounting", "grasps", "object_mass",
               "thrusters", "hydrodynamics", "joint_servo", "initial", "simulation")


def _schema() -> dict[str, TableSchema]:
    tables = {name: schema for group in GROUPS for name, schema in group.TABLES.items()}
    assert set(tables) == set(_READ_ORDER), "every group table has its place in the read order"
    return {name: tables[name] for name in _READ_ORDER}


#: Table attribute name -> file, paper table and symbol schema.
SCHEMA: Mapping[str, TableSchema] = _schema()


@dataclass(frozen=True)
class TypedTable:
    """A table whose module declares its file, its schema and a type that checks its own relations."""

    name: str                                    # field of :class:`Parameters`
    file: str
    symbols: Mapping[str, tuple[str, str]]       # symbol -> (unit, rule)
    kind: type                                   # has ``from_values(values) -> instance``

    @property
    def schema(self) -> TableSchema:
        return table_schema(self.file, self.symbols)


#: The typed tables, in reading order.
TYPED_TABLES = (
    TypedTable("sensors", sensors.TABLE_FILE, sensors.SCHEMA, SensorParameters),
    TypedTable("network", network.TABLE_FILE, network.SCHEMA, NetworkParameters),
    TypedTable("control", control.TABLE_FILE, control.SCHEMA, ControlParameters),
    TypedTable("trim", trim_table.TABLE_FILE, trim_table.SCHEMA, TrimParameters),
    TypedTable("object_environment", object_environment.TABLE_FILE, object_environment.SCHEMA,
               ObjectEnvironmentParameters),
    TypedTable("health", health.TABLE_FILE, health.SCHEMA, HealthParameters),
    TypedTable("faults", faults.TABLE_FILE, faults.SCHEMA, FaultParameters),
    TypedTable("degradation", faults.DEGRADATION_FILE, faults.DEGRADATION_SCHEMA, DegradationParameters),
)


@dataclass(frozen=True, eq=False)
class Parameters:
    """All parameter tables of the study (paper Tables 1, 2, 3, 5, 6, 7, 8 and assumptions).

    Build it with :func:`load_parameters`.

    Attributes
    ----------
    vehicle_vehicle : VehicleVehiclePotential
        Table 1.
    vehicle_object : VehicleObjectPotential
        Table 2.
    vehicle_environment : VehicleEnvironmentPotential
        Table 3.
    vehicle : VehicleCharacteristics
        Table 5.
    dh : mbs_models.arm.DHTable
        Tables 6 and 7.
    arm : ArmCharacteristics
        Table 7.
    object : ObjectCharacteristics
        Table 8.
    environment : Environment
    vehicle_mass : VehicleMassProperties
    link_mass : LinkMassProperties
    arm_mounting : ArmMounting
    grasps : Grasps
    object_mass : ObjectMassProperties
    thrusters : Thrusters
    hydrodynamics : Hydrodynamics
    joint_servo : JointServo
    initial : InitialConfiguration
    simulation : SimulationSettings
    sensors : study.parameters.sensors.SensorParameters
        ``sensors.csv`` (sec. 3.3 devices).
    network : study.parameters.network.NetworkParameters
        ``network.csv`` (sec. 2.2 message schedule, acoustic modem).
    control : study.parameters.control.ControlParameters
        ``control.csv`` (sec. 3.2 controllers, Delta t).
    trim : mbs_models.trim.TrimParameters
        ``trim.csv`` (where the working-pose trim foam and lead sit).
    object_environment : study.parameters.object_environment.ObjectEnvironmentParameters
        ``object_environment.csv`` (gains of the optional sec. 2.1.4 layer).
    health : study.parameters.health.HealthParameters
        ``health.csv`` (limits of the mission-health check of a run).
    faults : study.parameters.faults.FaultParameters
        ``faults.csv`` (sizes of the faults a scenario injects).
    degradation : study.parameters.faults.DegradationParameters
        ``degradation.csv`` (thresholds of the vehicles' graceful degradation).
    hydro_overrides : tuple of HydroOverride
        Empty when ``hydro_overrides.csv`` is absent or header-only.
    folder : pathlib.Path
        Folder the tables were read from.
    files : tuple of str
        Names of the files read, sorted.
    """

    vehicle_vehicle: VehicleVehiclePotential
    vehicle_object: VehicleObjectPotential
    vehicle_environment: VehicleEnvironmentPotential
    vehicle: VehicleCharacteristics
    dh: DHTable
    arm: ArmCharacteristics
    object: ObjectCharacteristics
    environment: Environment
    vehicle_mass: VehicleMassProperties
    link_mass: LinkMassProperties
    arm_mounting: ArmMounting
    grasps: Grasps
    object_mass: ObjectMassProperties
    thrusters: Thrusters
    hydrodynamics: Hydrodynamics
    joint_servo: JointServo
    initial: InitialConfiguration
    simulation: SimulationSettings
    sensors: SensorParameters
    network: NetworkParameters
    control: ControlParameters
    trim: TrimParameters
    object_environment: ObjectEnvironmentParameters
    health: HealthParameters
    faults: FaultParameters
    degradation: DegradationParameters
    hydro_overrides: tuple[HydroOverride, ...]
    folder: Path
    files: tuple[str, ...]
    _digest: str = field(repr=False)
    #: (file, symbol) -> value applied over the tables by ``load_parameters(..., overrides=...)``.
    overrides: Mapping[tuple[str, str], Any] = field(default_factory=dict)

    def digest(self) -> str:
        """SHA-256 of the raw bytes of every file read, for provenance.

        Files are taken in name order; each contributes its name, its length and
        its bytes (so that moving bytes between files changes the digest).

        Returns
        -------
        str
            64 hexadecimal digits.
        """
        return self._digest



# --------------------------------------------------------------------------- cross-checks
def _cross_check(v: dict[str, dict[str, float]], rows: dict[str, dict[str, int]],
                 paths: dict[str, Path], errs: Collector) -> dict[str, np.ndarray]:
    """Check relations within and between tables; return derived arrays.

    Each check runs as soon as the symbols it needs passed their row checks, so a
    faulty row elsewhere does not hide it.
    """
    derived: dict[str, np.ndarray] = {}

    def ok(*tables):
        return all(set(SCHEMA[t].symbols) <= set(v[t]) for t in tables)

    def has(table, *symbols):
        return all(s in v[table] for s in symbols)

    if has("vehicle_vehicle", "R", "R2"):
        t = v["vehicle_vehicle"]
        if abs(t["R2"] - 2.0 * t["R"]) > R2_TOLERANCE * max(1.0, abs(2.0 * t["R"])):
            errs.add(paths["vehicle_vehicle"], rows["vehicle_vehicle"]["R2"],
                     f"R2 = {t['R2']!r} m must equal 2*R = {2.0 * t['R']!r} m (Table 1 prints "
                     f"it as \"2R\"), to within a relative {R2_TOLERANCE:g}", "R2")

    if has("vehicle_object", "WS_min", "WS_max"):
        t = v["vehicle_object"]
        if not t["WS_min"] < t["WS_max"]:
            errs.add(paths["vehicle_object"], rows["vehicle_object"]["WS_min"],
                     f"WS_min = {t['WS_min']!r} m must be smaller than WS_max = "
                     f"{t['WS_max']!r} m", "WS_min")

    if ok("vehicle", "vehicle_mass"):
        half = 0.5 * np.array([v["vehicle"][k] for k in ("length", "breadth", "height")])
        for point in ("r_G", "r_B"):
            r = np.array([v["vehicle_mass"][f"{point}_{c}"] for c in "xyz"])
            if np.any(np.abs(r) > half + GEOMETRY_TOLERANCE):
                errs.add(paths["vehicle_mass"], rows["vehicle_mass"][f"{point}_x"],
                         f"{point} = {r.tolist()} m lies outside the hull box of "
                         f"{paths['vehicle'].name} (half sizes {half.tolist()} m)", point)

    if ok("object", "grasps"):
        half = 0.5 * np.array([v["object"][k] for k in ("length", "breadth", "height")])
        for k in range(1, N_GRASPS + 1):
            r = np.array([v["grasps"][f"g{k}_{c}"] for c in "xyz"])
            if np.any(np.abs(r) > half + GEOMETRY_TOLERANCE):
                errs.add(paths["grasps"], rows["grasps"][f"g{k}_x"],
                         f"grasp {k} at {r.tolist()} m lies outside the object envelope of "
                         f"{paths['object'].name} (half sizes {half.tolist()} m)", f"g{k}")

    if ok("grasps"):
        for n, slots in GRASP_LAYOUT_SLOTS.items():
            picked = [int(v["grasps"][f"n{n}_v{k}"]) for k in slots]
            for k, row in zip(slots, picked):
                if not 5 <= row <= N_GRASPS:
                    errs.add(paths["grasps"], rows["grasps"][f"n{n}_v{k}"],
                             f"vehicle {k} of the {n}-vehicle layout names grasp {row}: expected one of "
                             f"the long-face grasps 5..{N_GRASPS} (1-4 are the corners, always used)", f"n{n}_v{k}")
            if len(set(picked)) != len(picked):
                errs.add(paths["grasps"], rows["grasps"][f"n{n}_v{slots[0]}"],
                         f"the {n}-vehicle layout names grasp rows {picked}: each grasp at most once",
                         f"n{n}_v{slots[0]}")

    if ok("object", "object_mass") and has("environment", "rho_w"):
        check_object(v, rows, paths, errs, derived)

    t = v["thrusters"]
    dirs = np.full((N_THRUSTERS, 3), np.nan)
    for k in range(1, N_THRUSTERS + 1):
        names = [f"T{k}_d{c}" for c in "xyz"]
        if not has("thrusters", *names):
            continue
        d = np.array([t[n] for n in names])
        norm = float(np.linalg.norm(d))
        if not norm > 1e-12:
            errs.add(paths["thrusters"], rows["thrusters"][names[0]],
                     f"thruster {k} direction {d.tolist()} is a zero vector: expected a "
                     "non-zero direction", names[0])
            continue
        dirs[k - 1] = d / norm
    positions = [f"T{k}_{c}" for k in range(1, N_THRUSTERS + 1) for c in "xyz"]
    if not np.isnan(dirs).any() and has("thrusters", *positions) and has("vehicle", "dof"):
        derived["thruster_direction"] = dirs
        pos = np.array([t[n] for n in positions]).reshape(N_THRUSTERS, 3)
        rank = int(np.linalg.matrix_rank(np.vstack([dirs.T, np.cross(pos, dirs).T])))
        dof = int(v["vehicle"]["dof"])
        if rank != dof:
            errs.add(paths["thrusters"], None,
                     f"thruster configuration matrix H (columns [d; r x d]) has rank "
                     f"{rank}: expected {dof} (vehicle dof of {paths['vehicle'].name}) so "
                     "that every body DOF can be actuated")
    return derived


def _assemble(v: dict[str, dict[str, float]], derived: dict[str, np.ndarray]) -> dict[str, object]:
    out: dict[str, object] = {}
    for group in GROUPS:
        out.update(group.build(v, derived))
    return out


def _digest(raw: Mapping[str, bytes]) -> str:
    h = hashlib.sha256()
    for name in sorted(raw):
        data = raw[name]
        h.update(name.encode("utf-8") + b"\0" + str(len(data)).encode("ascii") + b"\0")
        h.update(data)
    return h.hexdigest()


def _resolve(folder: str | os.PathLike | None) -> Path:
    """Absolute folder: None or the bare name "params" is the shipped folder (:data:`PARAMS_DIR`,
    whatever the current directory holds); any other relative path is taken against the current
    directory."""
    if folder is None or (isinstance(folder, str) and folder == PARAMS_DIR.name):
        return PARAMS_DIR
    path = Path(folder).expanduser()
    return path if path.is_absolute() else Path.cwd() / path



def table_symbols() -> dict[str, set[str]]:
    """Every parameter table file and its symbols: what an override (a study factor, a scenario's
    ``[parameters."file.csv"]`` rows) may name."""
    out = {schema.file: set(schema.symbols) for schema in SCHEMA.values()}
    for table in TYPED_TABLES:
        out[table.file] = set(table.symbols)
    return out



def _read_one(path: Path, schema, errs, raw: dict, overrides):
    """Values and rows of one table file (its bytes kept in ``raw`` for the digest), or None when the
    file is missing or unreadable (the problem then added to ``errs``)."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        errs.add(path, None, "missing file: expected a table with header "
                 f"{','.join(HEADER)} and symbols {list(schema.symbols)}")
        return None
    except OSError as exc:
        errs.add(path, None, f"cannot read file ({exc})")
        return None
    raw[schema.file] = data
    return read_table(path, data, schema, errs, overrides)


def load_parameters(folder: str | os.PathLike | None = None,
                    overrides: Mapping[tuple[str, str], Any] | None = None) -> Parameters:
    """Read and validate every parameter table.

    Parameters
    ----------
    folder : str or os.PathLike, optional
        Folder holding the tables. The default (None, or the bare string ``"params"``) is the
        shipped folder, ``study.paths.PARAMS_DIR``, found inside the package and never through the
        current directory; any other relative path is taken relative to the current directory
        (``"./params"`` names a folder there).
    overrides : mapping (file name, symbol) -> value, optional
        Values that replace the file's ``value`` cell of those rows, in the file's unit (e.g.
        ``{("table5_vehicle.csv", "mass"): 180.0}``). Each is validated exactly like the row it
        replaces (number, rule, plausible range, cross-checks); errors name the file, the symbol
        and "override". They enter :meth:`Parameters.digest` and :attr:`Parameters.overrides`.

    Returns
    -------
    Parameters
        Frozen object with one frozen dataclass per table; arrays are read-only.

    Raises
    ------
    ParameterError
        If the folder does not exist (one error), a file is missing or unreadable, a header
        column is missing, a symbol is missing, unknown or repeated, a value is not a finite
        number, out of its rule or of its plausible range (:data:`BOUNDS`) or has the wrong unit,
        or a cross-check fails (R2 == 2R, WS_min < WS_max, object buoyancy matching Table 8,
        points inside their boxes, thruster directions non-zero, rank of H equal to the vehicle
        dof, solver step dividing the control period, derived displaced volumes inside the hull,
        thrust margin of the swarm over its static load at least :data:`MIN_THRUST_MARGIN`).
        All files are checked before raising; the error lists every problem found.
    """
    root = _resolve(folder)
    if not root.is_dir():
        raise ParameterError(root, None, "no such folder: expected a folder holding the parameter tables "
                             f"(like the project's {PARAMS_DIR})")
    errs = Collector([k for k in dict(overrides or {}) if isinstance(k, tuple)])
    by_file: dict[str, dict[str, Any]] = {}
    known_files = {sch.file for sch in SCHEMA.values()} | {table.file for table in TYPED_TABLES}
    for key, value in dict(overrides or {}).items():
        if not (isinstance(key, tuple) and len(key) == 2 and all(isinstance(k, str) for k in key)):
            raise ParameterError(root, None, f"override key {key!r}: expected a (file name, symbol) pair, "
                                 "e.g. ('table5_vehicle.csv', 'mass')")
        fname, sym = key
        if fname not in known_files:
            errs.add(root / fname, sym, f"override of an unknown table; expected one of {sorted(known_files)}")
            continue
        by_file.setdefault(fname, {})[sym] = value
    raw: dict[str, bytes] = {}
    values: dict[str, dict[str, float]] = {}
    rows: dict[str, dict[str, int]] = {}
    paths: dict[str, Path] = {}
    for name, schema in SCHEMA.items():
        path = root / schema.file
        paths[name] = path
        read = _read_one(path, schema, errs, raw, by_file.get(schema.file))
        values[name], rows[name] = ({}, {}) if read is None else read

    hydro: tuple[HydroOverride, ...] | None = ()
    opath = root / OVERRIDE_FILE
    if opath.is_file():
        data = opath.read_bytes()
        raw[OVERRIDE_FILE] = data
        hydro = read_overrides(opath, data, errs)

    extra_values: dict[str, dict[str, float]] = {}
    extra_rows: dict[str, dict[str, int]] = {}
    for table in TYPED_TABLES:
        name, schema = table.name, table.schema
        path = root / schema.file
        paths[name] = path
        read = _read_one(path, schema, errs, raw, by_file.get(schema.file))
        if read is not None:
            extra_values[name], extra_rows[name] = read

    derived = _cross_check(values, rows, paths, errs)
    _check_step(values, rows, extra_values, extra_rows, paths, errs)
    errs.raise_if_any()
    extra = {}
    for table in TYPED_TABLES:
        name = table.name
        path = paths[name]
        try:
            extra[name] = table.kind.from_values(extra_values[name])
        except ParameterError as exc:
            raise ParameterError(root / exc.file if not Path(exc.file).is_absolute() else exc.file,
                                 exc.row, exc.message, symbol=exc.symbol, others=exc.problems[1:]) from None
        except (ValueError, TypeError) as exc:       # a relation the table's own class checks
            raise ParameterError(path, None, str(exc)) from None

    tables = _assemble(values, derived)  # every table complete: no problem was found
    applied = {k: (v.item() if isinstance(v, np.generic) else v) for k, v in dict(overrides or {}).items()}
    digest_input = dict(raw)
    if applied:
        digest_input["<overrides>"] = repr(sorted((f"{f}:{s}", repr(v)) for (f, s), v in applied.items())).encode()
    params = Parameters(**tables, **extra, hydro_overrides=hydro, folder=root,
                        files=tuple(sorted(raw)), _digest=_digest(digest_input), overrides=applied)
    _check_derived(params, rows, paths, errs.overridden)
    _check_schedule(params, paths, extra_rows)
    _warn_integrator(params)
    return params


def _warn_integrator(p: Parameters) -> None:
    """Warn when the step, the spectral radius, the servo gains or the thruster lag lie outside what the
    step check covered (:mod:`study.parameters.integrator`); overrides are judged against the folder's
    own servo and thruster tables (those the check ran with)."""
    from study.parameters import integrator
    touched = {f for f, _ in p.overrides}
    reference = p
    if touched & {"joint_servo.csv", "thrusters.csv", "table7_arm.csv"}:
        reference = load_parameters(p.folder)
    integrator.warn(p, reference)


def _check_schedule(p: Parameters, paths, extra_rows) -> None:
    """The acoustic TDMA schedule for the model's vehicles (one per grasp) fits the bit rate.

    :func:`study.parameters.schedule.check_parameters` raises a ``ScheduleError`` naming the symbol; here it
    is raised again (still a ``ScheduleError``, a :class:`ParameterError`) naming the file's path and
    the symbol's data row, like every other load-time problem (exit status 2 on the command line).
    """
    path = paths["network"]
    net_rows = extra_rows.get("network", {})
    try:
        check_parameters(p)
    except ScheduleError as exc:
        sym = exc.symbol or (exc.row if isinstance(exc.row, str) else None)
        row = net_rows.get(sym, exc.row) if sym else exc.row
        raise ScheduleError(path, row, exc.message, symbol=sym) from None
    except ValueError as exc:                      # e.g. the USBL vehicle is not one of the swarm
        raise ParameterError(path, net_rows.get("usbl_vehicle", "usbl_vehicle"), str(exc),
                             symbol="usbl_vehicle") from None


def _check_step(values, rows, extra_values, extra_rows, paths, errs: Collector) -> None:
    """The solver step must not exceed the control period and must divide it (the hook samples on steps)."""
    step = values.get("simulation", {}).get("step")
    dt = extra_values.get("control", {}).get("dt")
    if step is None or dt is None:
        return
    ratio = dt / step
    if step > dt or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
        errs.add(paths["simulation"], rows["simulation"]["step"],
                 f"step = {step!r} s must be at most the control period dt = {dt!r} s of "
                 f"{paths['control'].name} and divide it (dt/step = {ratio:.6g} is not an integer), so "
                 "that every control instant falls on a solver step", "step")


def _check_derived(p: Parameters, rows, paths, overridden=()) -> None:
    """Quantities the model derives from the tables, checked now rather than when the model is built."""
    from mbs_models.system import displaced_volumes
    from mbs_models.thrusters import max_pure_wrench
    errs = Collector(overridden)
    rho, g = p.environment.rho_w, p.environment.g
    m_total = p.vehicle.mass + N_JOINTS * p.arm.m_l
    try:
        vol = displaced_volumes(p)
    except ValueError:
        vol = None
        box = p.vehicle.length * p.vehicle.breadth * p.vehicle.height
        links = displaced_link_volume(p)
        lo, hi = links * rho / m_total, (box + links) * rho / m_total
        errs.add(paths["vehicle_mass"], rows["vehicle_mass"]["trim_ratio"],
                 f"trim_ratio = {p.vehicle_mass.trim_ratio!r} makes the derived vehicle displaced volume "
                 f"trim*(m_v + 7 m_l)/rho_w - V_links = "
                 f"{p.vehicle_mass.trim_ratio * m_total / rho - links:.4g} m^3, outside (0, {box:.4g}] m^3 "
                 f"(the hull box of {paths['vehicle'].name}): expected {lo:.3g} < trim_ratio <= {hi:.3g} "
                 "with these masses", "trim_ratio")
    if vol is not None:
        w_obj = p.object_mass.weight_in_water(rho, g)                    # > 0 sinks
        w_veh = (1.0 - p.vehicle_mass.trim_ratio) * m_total * g          # > 0 sinks
        n = N_PAPER_VEHICLES
        load = w_obj + n * w_veh
        direction = [0, 0, -1 if load > 0 else 1, 0, 0, 0]               # NED: up is -z
        capacity = n * max_pure_wrench(p.thrusters.H, p.thrusters.max_thrust, direction)
        if abs(load) > 0 and capacity < MIN_THRUST_MARGIN * abs(load):
            key = "box_density_ratio" if p.object_mass.construction == 1 else "frame_member_wall"
            errs.add(paths["object_mass"], rows["object_mass"][key],
                     f"thrust margin {capacity / abs(load):.3g}: the {n} vehicles' pure heave thrust "
                     f"({capacity:.4g} N, {paths['thrusters'].name}) must be at least {MIN_THRUST_MARGIN:g} x "
                     f"the static vertical load {abs(load):.4g} N (object weight in water {w_obj:.4g} N + "
                     f"{n} x I-AUV net weight {w_veh:.4g} N)", key)
    errs.raise_if_any()
