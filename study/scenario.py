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
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from study.paths import SCENARIOS_DIR


class ScenarioError(ValueError):
    """A scenario file is missing or holds an inadmissible entry (names the file and the key)."""


@dataclass(frozen=True)
class Obstacle:
    """A spherical obstacle (paper sec. 4.1: spheres of 2 m radius)."""
    centre: np.ndarray
    radius: float


@dataclass(frozen=True)
class Trajectory:
    """Desired swarm centre G_d(t): a straight line at constant speed, held at its end point."""
    start: np.ndarray
    end: np.ndarray
    speed: float
    t_start: float = 0.0

    def __call__(self, t: float) -> np.ndarray:
        d = self.end - self.start
        length = float(np.linalg.norm(d))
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


def _vec3(doc, key, file, where):
    v = doc.get(key)
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                       and math.isfinite(x) for x in v)):
        raise ScenarioError(f"{file}: '{where}{key}' must be a list of 3 finite numbers, got {v!r}")
    return np.array(v, dtype=float)


def _num(doc, key, file, where, positive=False, nonneg=False, default=None):
    v = doc.get(key, default)
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise ScenarioError(f"{file}: '{where}{key}' must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise ScenarioError(f"{file}: '{where}{key}' must be > 0, got {v!r}")
    if nonneg and not v >= 0:
        raise ScenarioError(f"{file}: '{where}{key}' must be >= 0, got {v!r}")
    return float(v)


def _table(doc, key, file):
    t = doc.get(key)
    if not isinstance(t, dict):
        raise ScenarioError(f"{file}: missing table [{key}]")
    return t


def scenario_path(name: str) -> Path:
    """Path of the named scenario file."""
    return SCENARIOS_DIR / f"{name}.toml"


def available_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``params/scenarios/``."""
    return sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml"))


def load_scenario(name_or_path) -> Scenario:
    """Load and validate a scenario by name (``params/scenarios/<name>.toml``) or by path."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = scenario_path(str(name_or_path))
    if not path.is_file():
        raise ScenarioError(f"{path}: no such scenario; available: {available_scenarios()}")
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    known = {"name", "description", "duration", "seed", "estimation", "noise", "object", "trajectory",
             "surface_vehicle", "obstacles"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ScenarioError(f"{path}: unknown key(s) {unknown}; expected {sorted(known)}")
    name = doc.get("name")
    if name != path.stem:
        raise ScenarioError(f"{path}: 'name' must equal the file name {path.stem!r}, got {name!r}")
    estimation = doc.get("estimation", "decentralized")
    if estimation not in ("decentralized", "ideal"):
        raise ScenarioError(f"{path}: 'estimation' must be 'decentralized' or 'ideal', got {estimation!r}")
    noise = doc.get("noise", True)
    if not isinstance(noise, bool):
        raise ScenarioError(f"{path}: 'noise' must be true or false, got {noise!r}")
    seed = doc.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ScenarioError(f"{path}: 'seed' must be a non-negative integer, got {seed!r}")
    obj = _table(doc, "object", path)
    tr = _table(doc, "trajectory", path)
    sv = _table(doc, "surface_vehicle", path)
    obstacles = []
    for k, o in enumerate(doc.get("obstacles", [])):
        if not isinstance(o, dict):
            raise ScenarioError(f"{path}: obstacles[{k}] must be a table")
        obstacles.append(Obstacle(_vec3(o, "centre", path, f"obstacles[{k}]."),
                                  _num(o, "radius", path, f"obstacles[{k}].", positive=True)))
    return Scenario(
        name=name, description=str(doc.get("description", "")),
        duration=_num(doc, "duration", path, "", positive=True), seed=seed,
        estimation=estimation, noise=noise,
        object_position=_vec3(obj, "position", path, "object."),
        object_yaw=_num(obj, "yaw", path, "object.", default=0.0),
        trajectory=Trajectory(_vec3(tr, "start", path, "trajectory."), _vec3(tr, "end", path, "trajectory."),
                              _num(tr, "speed", path, "trajectory.", nonneg=True),
                              _num(tr, "t_start", path, "trajectory.", nonneg=True, default=0.0)),
        surface_offset=_vec3(sv, "offset", path, "surface_vehicle."),
        obstacles=tuple(obstacles), path=path)
