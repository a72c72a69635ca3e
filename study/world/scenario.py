"""Named scenarios (``params/scenarios/<name>.toml``): mission, environment and run settings.

A scenario file holds every number of one run that is not a property of the vehicles, the arms,
the object or the controllers: where the object starts, the desired swarm path G_d(t) given by the
surface vehicle, the obstacles, the duration, the seed and the estimation mode. Every value has
its reason in a comment of the file. The Makefile, the CLI and the tests refer to scenarios by
name.

Schema (all lengths in m, times in s, angles in rad, world frame NED)::

    name = "..."                 # must equal the file name
    description = "..."
    duration = 60.0              # simulated time
    seed = 1                     # numpy Generator seed of every random stream
    estimation = "decentralized" # or "ideal" (true distance vectors, paper sec. 2.2 comparison)
    noise = true                 # false: every sensor noiseless (SensorParameters.noiseless())
    object_environment = false   # true: the agents add the Object-Environment layer (sec. 2.1.4)
    vehicles = 4                 # number of I-AUVs (optional, default 4): 1-4, 6 or 8 (grasp layouts)
    seabed_depth = 30.0          # optional: depth of a flat seabed (world z, m); absent: none within reach

    [object]
    position = [x, y, z]
    yaw = 0.0

    [trajectory]                 # G_d(t) = start + speed * t * unit(end - start), held at end
    start = [x, y, z]
    end = [x, y, z]
    speed = 0.2
    t_start = 0.0                # G_d holds at start before t_start

    [surface_vehicle]
    offset = [x, y, z]           # ROSV position relative to G_d (eq. 20); z = its depth (0 at the surface)

    [[obstacles]]                # zero or more spheres
    centre = [x, y, z]
    radius = 2.0

    [[faults]]                   # zero or more faults the world injects (study.world.faults)
    kind = "thruster_loss"       # one of FAULT_KINDS (below)
    vehicle = 2                  # 1-based vehicle it hits (the per-vehicle kinds only)
    thruster = 3                 # thruster_loss only: 1-based column of the thruster matrix H
    mode = "zero"                # thruster_loss only: "zero" (no thrust) or "stuck" (held at its last command)
    start = 130.0                # onset [s of true time], >= 0
    duration = 60.0              # [s] > 0, or "permanent" (the default)

    [parameters."sensors.csv"]   # optional: rows of params/ this scenario sets (any table, any symbol),
    echo_scan_period = 0.0       # applied over the tables before anything simulates; a study's or the
                                 # caller's override of the same row wins

Fault kinds: ``channel_blackout`` (every acoustic message lost), ``usbl_outage`` (the surface USBL
measures no fix), and, for one ``vehicle``: ``modem_blackout`` (its modem neither sends nor hears),
``thruster_loss``, ``gyro_bias`` (a step of ``gyro_bias_step``, params/faults.csv), ``pressure_freeze``
(the pressure reading held at its value at the onset) and ``control_stop`` (its thrusters commanded to
zero; the others carry it). A fault of the whole channel names no vehicle; a vehicle's fault must
name one of the scenario's vehicles.

Validation (:func:`load_scenario`): every key at every depth must be one of the schema's (a top-level
key written after a ``[table]`` header lands in that table and is reported there), with the right
type, finite, and within the bounds below; the geometry must make the task meaningful (object and
desired path below the surface, surface vehicle not above it, no obstacle enclosing the object or
the start or end of the path, obstacles not overlapping each other); the name must be a plain
identifier equal to the file name. Errors name the file and the key path (``trajectory.speed``,
``obstacles[1].radius``) and what was expected.

A new key is one entry of :data:`SCHEMA` (type, bounds, default) and one field of :class:`Scenario`;
overrides (``load_scenario(name, {"trajectory.speed": 0.2})``) then reach it without further code.
"""
from __future__ import annotations

import copy
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from study.exits import InputError
from study.parameters import GRASP_LAYOUT_SLOTS
from study.paths import SCENARIOS_DIR


class ScenarioError(InputError):
    """A scenario file is missing or holds an inadmissible entry (names the file and the key)."""


@dataclass(frozen=True)
class Obstacle:
    """A spherical obstacle (paper sec. 4.1: spheres of 2 m radius)."""
    centre: np.ndarray
    radius: float


#: Fault kinds that hit the whole channel or the surface vehicle (no ``vehicle`` key).
CHANNEL_FAULTS = ("channel_blackout", "usbl_outage")
#: Fault kinds that hit one vehicle (``vehicle`` required).
VEHICLE_FAULTS = ("modem_blackout", "thruster_loss", "gyro_bias", "pressure_freeze", "control_stop")
FAULT_KINDS = CHANNEL_FAULTS + VEHICLE_FAULTS
THRUSTER_MODES = ("zero", "stuck")


@dataclass(frozen=True)
class Fault:
    """One injected fault (see the module docstring): active on ``start <= t < end`` (true time)."""
    kind: str
    start: float
    end: float                      #: inf when permanent
    vehicle: int | None = None      #: 0-based index of the vehicle it hits (None: the channel)
    thruster: int | None = None     #: 0-based column of H (thruster_loss)
    mode: str = "zero"              #: thruster_loss: "zero" or "stuck"

    def active(self, t: float) -> bool:
        return self.start <= t < self.end

    @property
    def label(self) -> str:
        """Short text: kind, target and window (figures, tables)."""
        who = "" if self.vehicle is None else f" v{self.vehicle + 1}"
        if self.thruster is not None:
            who += f" T{self.thruster + 1} {self.mode}"
        until = "permanent" if math.isinf(self.end) else f"{self.end - self.start:g} s"
        return f"{self.kind}{who} at {self.start:g} s ({until})"


@dataclass(frozen=True)
class Trajectory:
    """Desired swarm centre G_d(t): a straight line at constant speed, held at its end point."""
    start: np.ndarray
    end: np.ndarray
    speed: float
    t_start: float = 0.0

    def __call__(self, t: float) -> np.ndarray:
        line = self.__dict__.get("_line")
        if line is None:                   # the fields are frozen: the direction and length once
            d = np.asarray(self.end, float) - np.asarray(self.start, float)
            line = self.__dict__["_line"] = (d, float(np.linalg.norm(d)))
        d, length = line
        if length == 0.0 or self.speed == 0.0:
            return self.start.copy()
        s = min(max(t - self.t_start, 0.0) * self.speed, length)
        return self.start + d * (s / length)

    @property
    def arrival_time(self) -> float:
        """Time at which G_d reaches its end point [s]."""
        length = float(np.linalg.norm(self.end - self.start))
        return self.t_start + (length / self.speed if self.speed > 0 else 0.0)


@dataclass(frozen=True)
class Scenario:
    """One run: see the module docstring for the file schema."""
    name: str
    description: str
    duration: float
    seed: int
    estimation: str
    noise: bool
    object_position: np.ndarray
    object_yaw: float
    trajectory: Trajectory
    surface_offset: np.ndarray
    obstacles: tuple
    path: Path
    overrides: Mapping[str, Any] = field(default_factory=dict)   # dotted key path -> value applied at load
    object_environment: bool = False                             # the agents add the sec. 2.1.4 layer
    vehicles: int = 4                #: number of I-AUVs (a count with a grasp layout in params/grasps.csv)
    #: (file, symbol) -> value: the scenario's own parameter rows (``[parameters."file.csv"]``), applied over
    #: the tables by :func:`study.world.runner.scenario_parameters` before anything simulates.
    parameters: Mapping[tuple[str, str], float] = field(default_factory=dict)
    #: depth of a flat seabed (world z) [m]: it echoes in the scanning sonar's beam, and the agents know it
    #: from the chart of the site; None: deep water, no seabed within reach of any sensor
    seabed_depth: float | None = None
    faults: tuple = ()               #: :class:`Fault` entries the world injects


# --------------------------------------------------------------------------- bounds
# Validation constants: what a scenario may ask of this model. They are not physics (the physics is in
# params/); they reject inputs that cannot simulate meaningfully, each with its reason.

#: Longest simulated time [s]. The time series is preallocated at the control rate (192 float columns
#: with the paper's four vehicles and two obstacles, Delta t = 0.1 s: 6 h is 216 000 rows, about
#: 0.33 GB; 372 columns, about 0.64 GB, with 8 vehicles); the paper's mission takes 520 s.
MAX_DURATION_S = 21600.0
#: Largest |x|, |y| of any position [m]: the acoustic positioning of the paper (USBL, modems) works
#: over a few km; beyond 10 km the scenario is a typo.
MAX_HORIZONTAL_M = 10000.0
#: Deepest position [m]: small I-AUVs of the paper's class are rated for a few hundred metres; 6000 m
#: is the full ocean depth of work-class vehicles.
MAX_DEPTH_M = 6000.0
#: Fastest desired path speed [m/s]: I-AUVs transport at 0.1-1 m/s; 2 m/s is beyond any of them.
MAX_SPEED_MPS = 2.0
#: Largest obstacle radius [m] (the paper's spheres have 2 m).
MAX_OBSTACLE_RADIUS_M = 1000.0
#: Most obstacles: each adds columns per vehicle to the time series and a sensor query per step.
MAX_OBSTACLES = 50
#: Most faults of one scenario: each is checked by the world every control period.
MAX_FAULTS = 20
#: Largest 1-based thruster number a fault may name before the thruster table is read (the world checks
#: it against the columns of H before anything simulates).
MAX_THRUSTERS = 32
#: Largest seed (numpy Generator seeds are non-negative integers; TOML integers are 64-bit).
MAX_SEED = 2 ** 63 - 1
#: Plain identifier: scenario names become folder names under reports/.
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")
ESTIMATION_MODES = ("decentralized", "ideal")
#: Vehicle counts a scenario may ask for: those with a grasp layout in params/grasps.csv, the corners
#: g1..gn for 1-4 and the layouts of :data:`study.parameters.GRASP_LAYOUT_SLOTS` (6 and 8).
VEHICLE_COUNTS = tuple(range(1, 5)) + tuple(sorted(GRASP_LAYOUT_SLOTS))


# --------------------------------------------------------------------------- schema
@dataclass(frozen=True)
class _Key:
    kind: str                      # "number", "int", "bool", "str", "vec3", "table", "tables", "rows", "duration"
    required: bool = True
    default: Any = None
    lo: float | None = None        # bounds of a number (inclusive unless lo_open)
    hi: float | None = None
    lo_open: bool = False
    choices: tuple = ()
    children: Mapping[str, "_Key"] | None = None
    text: str = ""                 # what is expected, in words


_POS = _Key("vec3", text=f"[x, y, z] in m, |x|, |y| <= {MAX_HORIZONTAL_M:g}, z <= {MAX_DEPTH_M:g} (NED, z down)")

#: Every key a scenario file may hold (key -> spec); nested tables through ``children``.
SCHEMA: Mapping[str, _Key] = {
    "name": _Key("str", text="a plain identifier ([a-z][a-z0-9_]*) equal to the file name"),
    "description": _Key("str", required=False, default="", text="one line of text"),
    "duration": _Key("number", lo=0.0, lo_open=True, hi=MAX_DURATION_S, text="simulated time in s"),
    "seed": _Key("int", lo=0, hi=MAX_SEED, text="a non-negative integer"),
    "estimation": _Key("str", required=False, default="decentralized", choices=ESTIMATION_MODES),
    "noise": _Key("bool", required=False, default=True, text="true or false"),
    "object_environment": _Key("bool", required=False, default=False, text="true or false"),
    "vehicles": _Key("int", required=False, default=4, choices=VEHICLE_COUNTS,
                     text="number of I-AUVs: a count with a grasp layout in params/grasps.csv"),
    "seabed_depth": _Key("number", required=False, default=None, lo=0.0, lo_open=True, hi=MAX_DEPTH_M,
                         text="m, world z of a flat seabed, below the object and the path"),
    "parameters": _Key("rows", required=False, default={},
                       text='[parameters."FILE.csv"] tables of SYMBOL = number: rows of params/ this scenario sets'),
    "object": _Key("table", children={
        "position": _POS,
        "yaw": _Key("number", required=False, default=0.0, lo=-2 * math.pi, hi=2 * math.pi, text="rad"),
    }),
    "trajectory": _Key("table", children={
        "start": _POS, "end": _POS,
        "speed": _Key("number", lo=0.0, hi=MAX_SPEED_MPS, text="m/s"),
        "t_start": _Key("number", required=False, default=0.0, lo=0.0, hi=MAX_DURATION_S, text="s"),
    }),
    "surface_vehicle": _Key("table", children={
        "offset": _Key("vec3", text="[x, y, z] in m: surface vehicle position relative to G_d"),
    }),
    "obstacles": _Key("tables", required=False, default=(), hi=MAX_OBSTACLES, children={
        "centre": _POS,
        "radius": _Key("number", lo=0.0, lo_open=True, hi=MAX_OBSTACLE_RADIUS_M, text="m"),
    }),
    "faults": _Key("tables", required=False, default=(), hi=MAX_FAULTS, children={
        "kind": _Key("str", choices=FAULT_KINDS),
        "vehicle": _Key("int", required=False, default=None, lo=1, hi=max(VEHICLE_COUNTS),
                        text="1-based number of the vehicle it hits"),
        "thruster": _Key("int", required=False, default=None, lo=1, hi=MAX_THRUSTERS,
                         text="1-based thruster number (column of H)"),
        "mode": _Key("str", required=False, default=None, choices=THRUSTER_MODES),
        "start": _Key("number", lo=0.0, hi=MAX_DURATION_S, text="onset in s"),
        "duration": _Key("duration", required=False, default=math.inf,
                         text=f'a number of seconds, 0 < duration <= {MAX_DURATION_S:g}, or "permanent"'),
    }),
}


class _Checker:
    """Validates a parsed TOML document against :data:`SCHEMA`; errors name file and key path."""

    def __init__(self, path: Path, overridden=()):
        self.path = path
        self.overridden = set(overridden)

    def fail(self, where: str, message: str):
        direct = any(o == where or o.startswith(where + ".") or o.startswith(where + "[")
                     or where.startswith(o + ".") or where.startswith(o + "[") for o in self.overridden)
        tag = " (override)" if direct else ""
        if self.overridden and not direct:
            message += f" [overrides applied: {sorted(self.overridden)}]"
        raise ScenarioError(f"{self.path}: '{where}'{tag}: {message}")

    def unknown_keys(self, doc, schema: Mapping[str, _Key], prefix: str = "") -> None:
        """Reject the first unknown key at any depth (before anything else: a misplaced key often
        shows up first as a missing one)."""
        if not isinstance(doc, dict):
            return
        self._reject_unknown(doc, schema, prefix)
        for key, spec in schema.items():
            v = doc.get(key)
            if spec.kind == "table" and isinstance(v, dict):
                self.unknown_keys(v, spec.children, prefix + key + ".")
            elif spec.kind == "tables" and isinstance(v, list):
                for k, x in enumerate(v):
                    self.unknown_keys(x, spec.children, f"{prefix}{key}[{k}].")

    def _reject_unknown(self, doc: dict, schema: Mapping[str, _Key], prefix: str) -> None:
        unknown = sorted(set(doc) - set(schema))
        if unknown:
            where = prefix + unknown[0]
            hint = ""
            if prefix and unknown[0] in SCHEMA:
                table = prefix.rstrip(".").split("[")[0]
                header = f"[[{table}]]" if "[" in prefix else f"[{table}]"
                hint = (f" ('{unknown[0]}' is a top-level key: written after the {header} "
                        "header it belongs to that table; move it above the first table)")
            self.fail(where, f"unknown key{hint}; expected one of {sorted(schema)}")

    def table(self, doc: dict, schema: Mapping[str, _Key], prefix: str) -> dict:
        self._reject_unknown(doc, schema, prefix)
        out = {}
        for key, spec in schema.items():
            where = prefix + key
            if key not in doc:
                if spec.required:
                    what = f"[{where}] table" if spec.kind == "table" else f"key ({self.expected(spec)})"
                    raise ScenarioError(f"{self.path}: missing {what} '{where}'")
                out[key] = spec.default
                continue
            out[key] = self.value(doc[key], spec, where)
        return out

    @staticmethod
    def expected(spec: _Key) -> str:
        if spec.kind in ("number", "int") and spec.choices:
            return f"one of {list(spec.choices)}" + (f" ({spec.text})" if spec.text else "")
        if spec.kind in ("number", "int"):
            fmt = (lambda x: str(int(x))) if spec.kind == "int" else (lambda x: f"{x:g}")
            lo = "" if spec.lo is None else f"{fmt(spec.lo)} {'<' if spec.lo_open else '<='} "
            hi = "" if spec.hi is None else f" <= {fmt(spec.hi)}"
            kind = "an integer" if spec.kind == "int" else "a finite number"
            unit = f" ({spec.text})" if spec.text and spec.kind == "number" else ""
            return f"{kind}, {lo}value{hi}{unit}"
        if spec.choices:
            return f"one of {list(spec.choices)}"
        return spec.text or spec.kind

    def rows(self, v, where: str) -> dict[tuple[str, str], float]:
        """``[parameters."FILE.csv"]`` tables: a known table file -> its symbols -> finite numbers.

        The symbols are checked against the tables' schemas here; the values against the rows' bounds
        and the derived checks when the parameters are loaded with them (``load_parameters(overrides=)``).
        """
        from study.parameters import table_symbols
        if not isinstance(v, dict):
            self.fail(where, f'expected tables [{where}."FILE.csv"] of SYMBOL = number, got {v!r}')
        known = table_symbols()
        out = {}
        for fname, rows in v.items():
            at = f'{where}."{fname}"'
            if fname not in known:
                self.fail(at, f"unknown parameter table; expected one of {sorted(known)}")
            if not isinstance(rows, dict) or not rows:
                self.fail(at, f"expected a table of SYMBOL = number (at least one), got {rows!r}")
            for sym, x in rows.items():
                if sym not in known[fname]:
                    self.fail(f"{at}.{sym}", f"unknown symbol of {fname}; expected one of {sorted(known[fname])}")
                if not _is_number(x):
                    self.fail(f"{at}.{sym}", f"expected a finite number, got {x!r}")
                out[(fname, sym)] = float(x)
        return out

    def value(self, v, spec: _Key, where: str):
        if spec.kind == "table":
            if not isinstance(v, dict):
                self.fail(where, f"expected a table [{where}], got {v!r}")
            return self.table(v, spec.children, where + ".")
        if spec.kind == "tables":
            if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
                self.fail(where, f"expected an array of tables ([[{where}]] sections), got {v!r}")
            if spec.hi is not None and len(v) > spec.hi:
                self.fail(where, f"{len(v)} entries: at most {int(spec.hi)}")
            return tuple(self.table(x, spec.children, f"{where}[{k}].") for k, x in enumerate(v))
        if spec.kind == "rows":
            return self.rows(v, where)
        if spec.kind == "duration":
            if v == "permanent":
                return math.inf
            if not _is_number(v) or not 0 < v <= MAX_DURATION_S:
                self.fail(where, f"expected {spec.text}, got {v!r}")
            return float(v)
        if spec.kind == "bool":
            if not isinstance(v, bool):
                self.fail(where, f"expected true or false, got {v!r}")
            return v
        if spec.kind == "str":
            if not isinstance(v, str):
                self.fail(where, f"expected a string ({self.expected(spec)}), got {v!r}")
            if spec.choices and v not in spec.choices:
                self.fail(where, f"expected one of {list(spec.choices)}, got {v!r}")
            if "\n" in v:
                self.fail(where, "expected one line of text")
            return v
        if spec.kind == "vec3":
            if not (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)):
                self.fail(where, f"expected a list of 3 finite numbers ({spec.text}), got {v!r}")
            return np.array(v, dtype=float)
        if spec.kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(where, f"expected {self.expected(spec)}, got {v!r}")
        elif not _is_number(v):
            self.fail(where, f"expected {self.expected(spec)}, got {v!r}")
        if spec.choices and v not in spec.choices:
            self.fail(where, f"expected {self.expected(spec)}, got {v!r}")
        lo_bad = spec.lo is not None and (v <= spec.lo if spec.lo_open else v < spec.lo)
        hi_bad = spec.hi is not None and v > spec.hi
        if lo_bad or hi_bad:
            self.fail(where, f"{v!r} out of range: expected {self.expected(spec)}")
        return int(v) if spec.kind == "int" else float(v)


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def check_duration(duration, what: str = "duration") -> float:
    """A run duration [s] as float: finite, > 0 and at most :data:`MAX_DURATION_S`, else ScenarioError."""
    if isinstance(duration, np.generic):
        duration = duration.item()
    if not _is_number(duration) or not 0 < duration <= MAX_DURATION_S:
        raise ScenarioError(f"{what} = {duration!r}: expected a finite number of seconds, "
                            f"0 < duration <= {MAX_DURATION_S:g}")
    return float(duration)


def scenario_path(name: str) -> Path:
    """Path of the named scenario file."""
    return SCENARIOS_DIR / f"{name}.toml"


def available_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``params/scenarios/``."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml"))


_PATH_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


def _split_key_path(key: str) -> list:
    """``'obstacles[1].radius'`` or ``'obstacles.1.radius'`` -> ``['obstacles', 1, 'radius']``."""
    parts: list = []
    for chunk in str(key).split("."):
        if chunk.isdigit():
            parts.append(int(chunk))
            continue
        m = _PATH_PART.match(chunk)
        if not m:
            return []
        parts.append(m.group(1))
        if m.group(2) is not None:
            parts.append(int(m.group(2)))
    return parts


def _canonical(parts: list) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (("." if out else "") + p)
    return out


def _plain(value):
    """numpy scalars and arrays, tuples -> plain Python values as TOML would give them."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (np.ndarray, tuple)):
        return [_plain(x) for x in list(value)]
    if isinstance(value, list):
        return [_plain(x) for x in value]
    return value


def _apply_overrides(doc: dict, overrides: Mapping[str, Any], path: Path) -> dict[str, Any]:
    """Set each dotted key path of ``overrides`` in ``doc``; returns canonical path -> value."""
    applied = {}
    for key, value in overrides.items():
        parts = _split_key_path(key)
        if not parts or not isinstance(parts[0], str):
            raise ScenarioError(f"{path}: override '{key}': not a key path (expected e.g. 'trajectory.speed' "
                                "or 'obstacles[0].radius')")
        where = _canonical(parts)
        node, spec_map = doc, SCHEMA
        for depth, part in enumerate(parts[:-1]):
            sofar = _canonical(parts[:depth + 1])
            if isinstance(part, int):
                if not isinstance(node, list) or not 0 <= part < len(node):
                    n = len(node) if isinstance(node, list) else 0
                    raise ScenarioError(f"{path}: override '{where}': index {part} out of range: the file has "
                                        f"{n} entr{'y' if n == 1 else 'ies'} in '{_canonical(parts[:depth])}'")
                node = node[part]
                continue
            spec = spec_map.get(part) if spec_map is not None else None
            if spec is None or spec.kind not in ("table", "tables"):
                raise ScenarioError(f"{path}: override '{where}': '{sofar}' is not a table of the scenario "
                                    f"schema; expected a path through {sorted(k for k, s in SCHEMA.items() if s.children)}")
            if spec.kind == "tables" and not (depth + 1 < len(parts) - 1 or isinstance(parts[depth + 1], int)):
                raise ScenarioError(f"{path}: override '{where}': '{sofar}' is an array: give an index, "
                                    f"e.g. '{sofar}[0].radius'")
            node = node.setdefault(part, {} if spec.kind == "table" else [])
            spec_map = spec.children
        last = parts[-1]
        if isinstance(last, int) or not isinstance(node, dict):
            raise ScenarioError(f"{path}: override '{where}': must end in a key, not an index")
        if spec_map is not None and last not in spec_map:
            raise ScenarioError(f"{path}: override '{where}': unknown key; expected one of {sorted(spec_map)}")
        node[last] = _plain(value)
        applied[where] = _plain(value)
    return applied


def load_scenario(name_or_path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Load and validate a scenario by name (``params/scenarios/<name>.toml``) or by path.

    Parameters
    ----------
    name_or_path : str or path
        A plain identifier (a shipped scenario) or a path to a ``.toml`` file.
    overrides : mapping, optional
        Dotted TOML key path -> value (``{"trajectory.speed": 0.2, "obstacles[0].radius": 3.0}``),
        applied to the file's document before validation and validated exactly like the file's keys
        (errors say "(override)"). Recorded in :attr:`Scenario.overrides`.

    Raises
    ------
    ScenarioError
        Naming the file and the key path and what was expected (see the module docstring).
    """
    text = str(name_or_path)
    is_path = isinstance(name_or_path, Path) or text.endswith(".toml") or "/" in text or "\\" in text
    if is_path:
        path = Path(name_or_path)
    else:
        if not NAME_PATTERN.fullmatch(text):
            raise ScenarioError(f"scenario name {text!r} is not a plain identifier ([a-z][a-z0-9_]*); "
                                f"available: {available_scenarios()} (or give a path to a .toml file)")
        path = scenario_path(text)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario file; available: {available_scenarios()}")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read the file ({exc})") from None
    applied = {}
    if overrides:
        doc = copy.deepcopy(doc)
        applied = _apply_overrides(doc, overrides, path)
    chk = _Checker(path, applied)
    chk.unknown_keys(doc, SCHEMA)
    v = chk.table(doc, SCHEMA, "")
    if not NAME_PATTERN.fullmatch(v["name"]):
        chk.fail("name", f"{v['name']!r} is not a plain identifier ([a-z][a-z0-9_]*)")
    if v["name"] != path.stem:
        chk.fail("name", f"must equal the file name {path.stem!r}, got {v['name']!r}")
    _check_geometry(chk, v)
    obj, tr, sv = v["object"], v["trajectory"], v["surface_vehicle"]
    return Scenario(
        name=v["name"], description=v["description"], duration=v["duration"], seed=v["seed"],
        estimation=v["estimation"], noise=v["noise"],
        object_position=obj["position"], object_yaw=obj["yaw"],
        trajectory=Trajectory(tr["start"], tr["end"], tr["speed"], tr["t_start"]),
        surface_offset=sv["offset"],
        obstacles=tuple(Obstacle(o["centre"], o["radius"]) for o in v["obstacles"]),
        path=path, overrides=applied, object_environment=v["object_environment"], vehicles=v["vehicles"],
        parameters=v["parameters"], seabed_depth=v["seabed_depth"], faults=_faults(chk, v))


def _faults(chk: _Checker, v: dict) -> tuple:
    """The ``[[faults]]`` entries as :class:`Fault`: each kind's own keys present, the others absent,
    the vehicle one of the scenario's."""
    out = []
    for k, f in enumerate(v["faults"]):
        at = f"faults[{k}]"
        kind = f["kind"]
        if kind in VEHICLE_FAULTS:
            if f["vehicle"] is None:
                chk.fail(f"{at}.vehicle", f"a '{kind}' fault hits one vehicle: expected vehicle = 1..{v['vehicles']}")
            if f["vehicle"] > v["vehicles"]:
                chk.fail(f"{at}.vehicle", f"{f['vehicle']} out of range: the scenario has {v['vehicles']} "
                         f"vehicle(s); expected 1..{v['vehicles']}")
        elif f["vehicle"] is not None:
            chk.fail(f"{at}.vehicle", f"a '{kind}' fault hits the whole channel or the surface vehicle: "
                     "it names no vehicle (remove the key)")
        if kind == "thruster_loss":
            if f["thruster"] is None:
                chk.fail(f"{at}.thruster", "a 'thruster_loss' fault names its thruster: expected thruster = 1..8 "
                         "(a column of H, params/thrusters.csv)")
        else:
            for key in ("thruster", "mode"):
                if f[key] is not None:
                    chk.fail(f"{at}.{key}", f"belongs to 'thruster_loss' faults only, not to '{kind}'")
        out.append(Fault(kind=kind, start=f["start"], end=f["start"] + f["duration"],
                         vehicle=None if f["vehicle"] is None else f["vehicle"] - 1,
                         thruster=None if f["thruster"] is None else f["thruster"] - 1,
                         mode=f["mode"] or "zero"))
    return tuple(out)


def _check_geometry(chk: _Checker, v: dict) -> None:
    """Positions inside the bounds, below the surface, and obstacles that leave the task meaningful."""
    points = {"object.position": v["object"]["position"], "trajectory.start": v["trajectory"]["start"],
              "trajectory.end": v["trajectory"]["end"]}
    for k, o in enumerate(v["obstacles"]):
        points[f"obstacles[{k}].centre"] = o["centre"]
    for where, p in points.items():
        if np.any(np.abs(p[:2]) > MAX_HORIZONTAL_M) or p[2] > MAX_DEPTH_M:
            chk.fail(where, f"{p.tolist()} out of range: expected |x|, |y| <= {MAX_HORIZONTAL_M:g} m and "
                     f"z <= {MAX_DEPTH_M:g} m")
    for where in ("object.position", "trajectory.start", "trajectory.end"):
        if not points[where][2] > 0:
            chk.fail(where, f"z = {points[where][2]:g} m is at or above the surface (NED: z down, the "
                     "surface is z = 0): expected z > 0")
    off = v["surface_vehicle"]["offset"]
    for end in ("start", "end"):
        z = v["trajectory"][end][2] + off[2]
        if z < -1e-9:
            chk.fail("surface_vehicle.offset", f"puts the surface vehicle {-z:g} m above the surface at the "
                     f"path {end} (its z = trajectory.{end} z + offset z = {z:g} m): expected z >= 0")
    seabed = v["seabed_depth"]
    if seabed is not None:
        for where in ("object.position", "trajectory.start", "trajectory.end"):
            if not points[where][2] < seabed:
                chk.fail("seabed_depth", f"{seabed:g} m is not below {where} (z = {points[where][2]:g} m): "
                         "expected the seabed deeper than the object and the path")
    obstacles = v["obstacles"]
    for k, o in enumerate(obstacles):
        for what in ("object.position", "trajectory.start", "trajectory.end"):
            d = float(np.linalg.norm(points[what] - o["centre"]))
            if d <= o["radius"]:
                chk.fail(f"obstacles[{k}]", f"sphere (centre {o['centre'].tolist()}, radius {o['radius']:g} m) "
                         f"encloses {what} {points[what].tolist()} (distance {d:.3g} m): expected every "
                         "obstacle clear of the object and of the start and end of the path")
        for j in range(k):
            d = float(np.linalg.norm(obstacles[j]["centre"] - o["centre"]))
            if d < obstacles[j]["radius"] + o["radius"]:
                chk.fail(f"obstacles[{k}]", f"overlaps obstacles[{j}]: centres {d:.3g} m apart, radii sum "
                         f"{obstacles[j]['radius'] + o['radius']:g} m: expected separate spheres")
