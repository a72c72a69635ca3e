"""Parameter tables of the study, read from ``params/*.csv`` and validated.

Every number used by the models lives in a CSV table under ``params/``: one row per
symbol, with columns ``symbol,value,unit,source,note``. This module holds the schema
of every table (symbol -> expected unit and admissible range), reads the files,
checks every row and the relations between tables, and returns one frozen
:class:`Parameters` object made of one frozen dataclass per table.

Conventions
-----------
* ``value`` is parsed with :func:`float` (never evaluated); NaN and infinities are
  rejected.
* ``unit`` must equal, character for character, the unit the schema expects.
  Angles that the paper prints as multiples of pi are stored with unit ``pi rad``
  (``0.5`` means pi/2) and converted to radians on load; every angle exposed by
  the dataclasses is in radians.
* ``source`` is ``paper Table <n>`` for the rows of the paper's tables (1, 2, 3, 5,
  6, 7, 8); the other tables hold assumptions (``assumed: <reason>``) or
  literature references and may not claim the paper as their source.
* Frames: the vehicle body frame has its origin at the geometric centre of the
  hull box (Table 5), x forward, y starboard, z down; the object frame has its
  origin at the centre of the object envelope (Table 8), x along the length,
  y along the breadth, z down; the world frame is NED. Orientations are roll,
  pitch, yaw with the ZYX convention ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
* Derived quantities (inertia tensors, displaced volume of the vehicle, added
  mass, linear damping coefficients) are computed by the models from these
  primaries and are therefore not typed into any table. The thruster
  configuration matrix ``H`` is derived here (:attr:`Thrusters.H`).

Errors
------
Every problem raises :class:`ParameterError`, naming the file, the row (1-based
data row, i.e. not counting the header) and/or the symbol, and what was expected.
All files are read and checked before anything is returned; when several problems
exist, the error describes the first and lists the others.
"""
from __future__ import annotations

import csv
import hashlib
import importlib
import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from mbs_models.arm import DHTable
from mbs_models.rotations import rpy_to_rotation as rpy_to_matrix  # noqa: F401 (public name kept)
from study.exits import InputError
from study.paths import PARAMS_DIR, PROJ_ROOT

__all__ = [
    "ParameterError",
    "Parameters",
    "VehicleVehiclePotential",
    "VehicleObjectPotential",
    "VehicleEnvironmentPotential",
    "VehicleCharacteristics",
    "DHParameters",
    "ArmCharacteristics",
    "ObjectCharacteristics",
    "Environment",
    "VehicleMassProperties",
    "LinkMassProperties",
    "ArmMounting",
    "Grasps",
    "ObjectMassProperties",
    "Thrusters",
    "Hydrodynamics",
    "HydroOverride",
    "load_parameters",
    "rpy_to_matrix",
    "HEADER",
    "OVERRIDE_HEADER",
    "OVERRIDE_BODIES",
    "OVERRIDE_DOFS",
]

#: Columns of every parameter table, in this order.
HEADER = ("symbol", "value", "unit", "source", "note")
#: Columns of the optional override table ``hydro_overrides.csv``.
OVERRIDE_HEADER = (
    "body", "dof", "added_mass", "linear_damping", "quadratic_damping", "unit_note", "source",
)
#: Bodies that ``hydro_overrides.csv`` may refer to.
OVERRIDE_BODIES = ("vehicle",) + tuple(f"link{i}" for i in range(1, 8)) + ("object",)
#: Degrees of freedom that ``hydro_overrides.csv`` may refer to (SNAME order).
OVERRIDE_DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
OVERRIDE_FILE = "hydro_overrides.csv"

N_JOINTS = 7
#: Grasp rows of ``grasps.csv``: g1-g4 the corners (every vehicle count uses them first),
#: g5-g10 points on the long faces for 6 and 8 vehicles (see :data:`GRASP_LAYOUT_SLOTS`).
N_GRASPS = 10
#: Vehicle counts with a grasp layout beyond the four corners, and the vehicles (5..n) whose grasp
#: row ``grasps.csv`` names with the symbol ``n{n}_v{k}``. Counts 1-4 use g1..gn.
GRASP_LAYOUT_SLOTS = {6: (5, 6), 8: (5, 6, 7, 8)}
#: The paper's swarm (sec. 4): four I-AUVs at the object's corners g1-g4. The thrust-margin check and
#: the bound of ``usbl_vehicle`` refer to it (more vehicles only raise the margin; fewer are a
#: scenario's choice, checked against ``usbl_vehicle`` when the run is set up).
N_PAPER_VEHICLES = 4
N_THRUSTERS = 8
#: Relative tolerance of the check R2 == 2 R (Table 1).
R2_TOLERANCE = 1e-12
#: Geometric tolerance (m) of "point inside a box" checks.
GEOMETRY_TOLERANCE = 1e-9


# --------------------------------------------------------------------------- errors
class ParameterError(InputError):
    """A parameter file is missing, malformed, or holds an inadmissible value.

    Parameters
    ----------
    file : str or os.PathLike
        Path of the offending file.
    row : int, str or None
        1-based data row (the header is row 0), or the symbol when the problem
        concerns a symbol rather than a row (e.g. a missing symbol), or None for
        a problem of the whole file.
    message : str
        What is wrong and what was expected.
    symbol : str, optional
        The symbol concerned, when ``row`` is a row number.
    others : sequence of ParameterError, optional
        Further problems found in the same load.

    Attributes
    ----------
    file, row, message, symbol : as above
    problems : tuple of ParameterError
        This problem followed by every other one found.
    """

    def __init__(self, file, row, message: str, *, symbol: str | None = None,
                 others: Iterable["ParameterError"] = ()):
        self.file = str(file)
        self.row = row
        self.message = message
        self.symbol = symbol
        self.problems = (self,) + tuple(others)
        super().__init__(self._describe())

    def _location(self) -> str:
        if isinstance(self.row, int):
            loc = f"{self.file}, row {self.row}"
            if self.symbol:
                loc += f" (symbol '{self.symbol}')"
            return loc
        if self.row is not None:
            return f"{self.file}, symbol '{self.row}'"
        return self.file

    def _describe(self) -> str:
        text = f"{self._location()}: {self.message}"
        rest = self.problems[1:]
        if rest:
            text += f"\n... and {len(rest)} more problem(s):"
            text += "".join(f"\n  {p._location()}: {p.message}" for p in rest)
        return text

    def __reduce__(self):  # keep pickling working despite the custom __init__
        return (_rebuild_error, (self.file, self.row, self.message, self.symbol))


def _rebuild_error(file, row, message, symbol):
    return ParameterError(file, row, message, symbol=symbol)


# --------------------------------------------------------------------------- schema
@dataclass(frozen=True)
class _Rule:
    """Admissible values of one symbol: a check and the words that describe it."""

    text: str
    check: Callable[[float], bool]


_RULES = {
    "pos": _Rule("a number > 0", lambda v: v > 0),
    "nonneg": _Rule("a number >= 0", lambda v: v >= 0),
    "finite": _Rule("any finite number", lambda v: True),
    "pos_int": _Rule("an integer >= 1", lambda v: v >= 1 and v == int(v)),
    "sign": _Rule("-1, 0 or +1", lambda v: v in (-1.0, 0.0, 1.0)),
}
_INTEGER_RULES = ("pos_int", "sign")


@dataclass(frozen=True)
class _Spec:
    unit: str
    rule: str


@dataclass(frozen=True)
class _TableSchema:
    file: str
    paper_table: int | None
    symbols: Mapping[str, _Spec]


def _s(unit: str, rule: str) -> _Spec:
    return _Spec(unit, rule)


def _xyz(prefix: str, unit: str, rule: str) -> dict[str, _Spec]:
    return {f"{prefix}{c}": _s(unit, rule) for c in "xyz"}


def _build_schema() -> dict[str, _TableSchema]:
    dh: dict[str, _Spec] = {}
    for i in range(1, N_JOINTS + 1):
        dh[f"a_{i}"] = _s("m", "finite")
        dh[f"alpha_{i}"] = _s("pi rad", "finite")
        dh[f"theta_offset_{i}"] = _s("pi rad", "finite")
    for i in (2, 4, 6):
        dh[f"d_{i}"] = _s("m", "finite")

    grasps: dict[str, _Spec] = {}
    for k in range(1, N_GRASPS + 1):
        grasps.update(_xyz(f"g{k}_", "m", "finite"))
        for ang in ("roll", "pitch", "yaw"):
            grasps[f"g{k}_{ang}"] = _s("pi rad", "finite")
    for n, slots in GRASP_LAYOUT_SLOTS.items():
        for k in slots:
            grasps[f"n{n}_v{k}"] = _s("1", "pos_int")

    thrusters: dict[str, _Spec] = {}
    for k in range(1, N_THRUSTERS + 1):
        thrusters.update(_xyz(f"T{k}_", "m", "finite"))
        thrusters.update(_xyz(f"T{k}_d", "1", "finite"))
        thrusters[f"T{k}_max"] = _s("N", "pos")
        thrusters[f"T{k}_tau"] = _s("s", "pos")

    return {
        "vehicle_vehicle": _TableSchema("table1_vehicle_vehicle.csv", 1, {
            "R": _s("m", "pos"), "k_s": _s("N/m^2", "pos"), "R2": _s("m", "pos"),
            "k_p": _s("N m^2", "pos"), "d_c": _s("m", "pos"), "k_c": _s("N m^2", "pos"),
        }),
        "vehicle_object": _TableSchema("table2_vehicle_object.csv", 2, {
            "WS_max": _s("m", "pos"), "k_WS": _s("N/m^2", "pos"),
            "WS_min": _s("m", "pos"), "k_RA": _s("N m^2", "pos"),
        }),
        "vehicle_environment": _TableSchema("table3_vehicle_environment.csv", 3, {
            "d_O": _s("m", "pos"), "k_O": _s("N m^2", "pos"),
        }),
        "vehicle": _TableSchema("table5_vehicle.csv", 5, {
            "dof": _s("1", "pos_int"), "length": _s("m", "pos"), "breadth": _s("m", "pos"),
            "height": _s("m", "pos"), "mass": _s("kg", "pos"),
        }),
        "dh": _TableSchema("table6_dh.csv", 6, dh),
        "arm": _TableSchema("table7_arm.csv", 7, {
            "d_1": _s("m", "pos"), "d_3": _s("m", "pos"), "d_5": _s("m", "pos"),
            "d_7": _s("m", "pos"), "d_l": _s("m", "pos"), "m_l": _s("kg", "pos"),
        }),
        "object": _TableSchema("table8_object.csv", 8, {
            "length": _s("m", "pos"), "breadth": _s("m", "pos"), "height": _s("m", "pos"),
            "buoyancy_sign": _s("1", "sign"),
        }),
        "environment": _TableSchema("environment.csv", None, {
            "rho_w": _s("kg/m^3", "pos"), "g": _s("m/s^2", "pos"),
            **_xyz("current_", "m/s", "finite"),
        }),
        "vehicle_mass": _TableSchema("vehicle_mass_properties.csv", None, {
            **_xyz("r_G_", "m", "finite"), **_xyz("r_B_", "m", "finite"),
            "trim_ratio": _s("1", "pos"),
        }),
        "link_mass": _TableSchema("link_mass_properties.csv", None, {
            "even_link_length": _s("m", "pos"), "link_cg_offset": _s("m", "finite"),
        }),
        "arm_mounting": _TableSchema("arm_mounting.csv", None, {
            **_xyz("base_", "m", "finite"),
            "base_roll": _s("rad", "finite"), "base_pitch": _s("rad", "finite"),
            "base_yaw": _s("rad", "finite"),
        }),
        "grasps": _TableSchema("grasps.csv", None, grasps),
        "object_mass": _TableSchema("object_mass_properties.csv", None, {
            "construction": _s("1", "pos_int"), "box_density_ratio": _s("1", "pos"),
            "frame_member_diameter": _s("m", "pos"), "frame_member_wall": _s("m", "pos"),
            "frame_material_density": _s("kg/m^3", "pos"), "frame_member_Cd": _s("1", "nonneg"),
            "frame_member_CA": _s("1", "nonneg"),
        }),
        "thrusters": _TableSchema("thrusters.csv", None, thrusters),
        "hydrodynamics": _TableSchema("hydrodynamics.csv", None, {
            **_xyz("vehicle_Cd_", "1", "nonneg"), "vehicle_Cd_rot": _s("1", "nonneg"),
            "link_Cd_cross": _s("1", "nonneg"), "link_Cd_axial": _s("1", "nonneg"),
            **_xyz("object_Cd_", "1", "nonneg"), "object_Cd_rot": _s("1", "nonneg"),
            "linear_damping_time_constant": _s("s", "pos"),
        }),
        "joint_servo": _TableSchema("joint_servo.csv", None, {
            "stiffness": _s("N m/rad", "pos"), "damping": _s("N m s/rad", "nonneg"),
        }),
        "initial": _TableSchema("initial_configuration.csv", None, {
            "ws_margin": _s("m", "nonneg"), "separation_margin": _s("1", "nonneg"),
        }),
        "simulation": _TableSchema("simulation.csv", None, {
            "step": _s("s", "pos"), "spectral_radius": _s("1", "nonneg"),
        }),
    }


#: Table attribute name -> file, paper table and symbol schema.
SCHEMA: Mapping[str, _TableSchema] = _build_schema()


# --------------------------------------------------------------------------- plausible ranges
# Validation constants, not physics: the rules above say what a value may be (e.g. > 0); these
# bounds say what this model can simulate meaningfully, each with its reason. A value outside
# them is a typo or a different kind of vehicle, and is rejected at load with the range.
#: Largest water current component [m/s]: the strongest tidal streams reach about 3 m/s, far above
#: what an I-AUV can hold station in (about 1 m/s).
MAX_CURRENT_MPS = 3.0
#: Heave thrust capacity of the swarm over the static vertical load it must hold (object weight in
#: water plus each I-AUV's net weight): below this the vehicles cannot hold the object with 10 % of
#: their thrust left for control.
MIN_THRUST_MARGIN = 1.1

_VEHICLE_DIM = (0.05, 20.0, "an I-AUV hull between 5 cm and 20 m")
_GAIN_CAP = 1e7
#: file -> symbol (or regular expression over symbols) -> (low, high, reason), in the file's unit.
BOUNDS: Mapping[str, Mapping[str, tuple[float, float, str]]] = {
    "table5_vehicle.csv": {
        "mass": (1.0, 10000.0, "I-AUVs from a 1 kg micro vehicle to a 10 t work-class vehicle"),
        "length": _VEHICLE_DIM, "breadth": _VEHICLE_DIM, "height": _VEHICLE_DIM,
        "dof": (6.0, 6.0, "the vehicles are 6-DOF rigid bodies in this model"),
    },
    "table7_arm.csv": {
        r"d_[1357]": (0.01, 5.0, "arm links between 1 cm and 5 m"),
        "d_l": (0.01, 1.0, "link diameters between 1 cm and 1 m"),
        "m_l": (0.01, 1000.0, "link masses between 10 g and 1 t"),
    },
    "table8_object.csv": {
        r"length|breadth|height": (0.01, 100.0, "an object between 1 cm and 100 m"),
    },
    "object_mass_properties.csv": {
        "box_density_ratio": (0.5, 8.0, "a closed box between half the density of water (a float) and solid "
                                        "steel (7.85 times water)"),
        "frame_member_diameter": (0.005, 2.0, "frame tubes between 5 mm and 2 m across"),
        "frame_member_wall": (0.0005, 0.2, "tube walls between 0.5 mm and 20 cm (the wall must also fit "
                                           "inside the radius, checked with the construction)"),
        "frame_material_density": (500.0, 20000.0, "structural materials from timber (about 500 kg/m^3) to "
                                                   "tungsten alloys (about 19 000 kg/m^3)"),
        "frame_member_Cd": (0.0, 10.0, "drag coefficients of bluff bodies are of order 1; 10 is already extreme"),
        "frame_member_CA": (0.0, 10.0, "added-mass coefficients of cylinders and boxes are of order 1 "
                                       "(DNV-RP-H103 App. A); 10 is already extreme"),
    },
    "environment.csv": {
        "rho_w": (990.0, 1100.0, "fresh water (998 kg/m^3) to dense brine; sea water is 1020-1030 kg/m^3"),
        "g": (9.7, 9.9, "gravity at the Earth's surface is 9.78-9.83 m/s^2"),
        r"current_[xyz]": (-MAX_CURRENT_MPS, MAX_CURRENT_MPS,
                           "the strongest tidal streams reach about 3 m/s (MAX_CURRENT_MPS)"),
    },
    "vehicle_mass_properties.csv": {
        r"r_[GB]_[xyz]": (-10.0, 10.0, "points inside a hull of at most 20 m"),
        "trim_ratio": (0.5, 2.0, "buoyancy over weight of a working I-AUV is close to 1; outside 0.5-2 the "
                                 "vehicle is a float or an anchor"),
    },
    "link_mass_properties.csv": {
        "even_link_length": (0.01, 5.0, "arm links between 1 cm and 5 m"),
        "link_cg_offset": (-5.0, 5.0, "an offset within a link of at most 5 m"),
    },
    "thrusters.csv": {
        r"T\d+_max": (1.0, 10000.0, "thrusters between 1 N and 10 kN"),
        r"T\d+_tau": (0.001, 10.0, "thrust time constants between 1 ms and 10 s"),
        r"T\d+_[xyz]": (-20.0, 20.0, "thrusters on a hull of at most 20 m"),
    },
    "hydrodynamics.csv": {
        r".*_Cd_.*": (0.0, 10.0, "drag coefficients of bluff bodies are of order 1; 10 is already extreme"),
        "linear_damping_time_constant": (0.1, 1.0e5, "a time constant between 0.1 s and about a day"),
    },
    "joint_servo.csv": {
        "stiffness": (1.0, _GAIN_CAP, "a servo gain between 1 and 1e7 N m/rad"),
        "damping": (0.0, _GAIN_CAP, "a servo gain of at most 1e7 N m s/rad"),
    },
    "simulation.csv": {
        "step": (1e-5, 1.0, "a solver step between 10 us and 1 s (it must also divide the control period)"),
        "spectral_radius": (0.0, 1.0, "generalized-alpha is defined for 0 <= rho_inf <= 1"),
    },
    "control.csv": {
        "dt": (0.001, 10.0, "a control period between 1 ms and 10 s (paper sec. 2.2: 0.1 s)"),
        "setpoint_weight": (0.0, 1.0, "a set-point weight b in (0, 1]"),
        "weight_compensation": (0.0, 2.0, "a fraction of the object's weight in water; 2 is already a "
                                          "doubled feed-forward"),
        r"k[pid]_.*": (0.0, _GAIN_CAP, "gains above 1e7 are typos at this model's masses and inertias"),
    },
    "network.csv": {
        "usbl_vehicle": (1.0, float(N_PAPER_VEHICLES), "1-based number of one of the 4 corner vehicles (present "
                         "in every layout of 4 or more vehicles)"),
        "sound_speed": (1400.0, 1600.0, "sound in sea water travels at 1450-1550 m/s"),
        "packet_loss": (0.0, 0.999, "a probability below 1 (1 would cut every link)"),
        r".*_period": (0.01, 3600.0, "message periods between 10 ms and 1 h"),
        r".*_offset": (0.0, 3600.0, "first messages within the first hour"),
        "bit_rate": (1.0, 1.0e9, "a bit rate between 1 bit/s and 1 Gbit/s"),
        "processing_delay": (0.0, 60.0, "a modem delay of at most a minute"),
    },
    "sensors.csv": {
        "echo_max_range": (0.01, 10000.0, "echosounder ranges up to 10 km"),
        "p_atm": (50000.0, 200000.0, "atmospheric pressure at sea level is about 101 kPa"),
        "echo_fov_half_angle": (0.0, 180.0, "a half angle of at most 180 deg (a full sphere)"),
    },
}


def _bound(file: str, symbol: str):
    """(low, high, reason) for ``symbol`` of ``file``, or None."""
    table = BOUNDS.get(file)
    if not table:
        return None
    if symbol in table:
        return table[symbol]
    for pattern, bound in table.items():
        if re.fullmatch(pattern, symbol):
            return bound
    return None


# --------------------------------------------------------------------------- helpers
def _ro(values, shape: tuple[int, ...]) -> np.ndarray:
    """Return a read-only float copy of ``values`` with the given shape."""
    arr = np.array(values, dtype=float).reshape(shape)
    arr.setflags(write=False)
    return arr


# --------------------------------------------------------------------------- tables
@dataclass(frozen=True)
class VehicleVehiclePotential:
    """Vehicle-Vehicle potential parameters (paper Table 1, eqs. 4, 6, 8).

    Attributes
    ----------
    R : float
        Radius of the swarm sphere, m.
    k_s : float
        Slope parameter of the swarm potential, N/m^2.
    R2 : float
        Upper bound of the polygon potential, m; printed as "2R" and checked to
        equal ``2 * R``.
    k_p : float
        Slope parameter of the polygon potential, N m^2.
    d_c : float
        Threshold of the collision potential, m.
    k_c : float
        Slope parameter of the collision potential, N m^2.
    """

    R: float
    k_s: float
    R2: float
    k_p: float
    d_c: float
    k_c: float


@dataclass(frozen=True)
class VehicleObjectPotential:
    """Vehicle-Object potential parameters (paper Table 2, eqs. 11, 13).

    Attributes
    ----------
    WS_max : float
        Outer workspace bound (attraction beyond it), m.
    k_WS : float
        Slope parameter of the workspace potential, N/m^2.
    WS_min : float
        Inner workspace bound (repulsion below it), m; ``WS_min < WS_max``.
    k_RA : float
        Slope parameter of the arm-collision potential, N m^2.
    """

    WS_max: float
    k_WS: float
    WS_min: float
    k_RA: float


@dataclass(frozen=True)
class VehicleEnvironmentPotential:
    """Vehicle-Environment (obstacle) potential parameters (paper Table 3, eq. 15).

    Attributes
    ----------
    d_O : float
        Distance below which an obstacle repels a vehicle, m.
    k_O : float
        Slope parameter of the obstacle potential, N m^2.
    """

    d_O: float
    k_O: float


@dataclass(frozen=True, eq=False)
class VehicleCharacteristics:
    """I-AUV vehicle characteristics (paper Table 5; dimensions and mass approximate).

    Attributes
    ----------
    dof : int
        Degrees of freedom of the vehicle body.
    length, breadth, height : float
        Hull box along body x, y, z, m.
    mass : float
        Mass in air of the vehicle without its arm, kg.
    """

    dof: int
    length: float
    breadth: float
    height: float
    mass: float

    @property
    def dimensions(self) -> np.ndarray:
        """Hull box dimensions ``[length, breadth, height]``, m, shape (3,)."""
        return _ro([self.length, self.breadth, self.height], (3,))


#: The arm's Denavit-Hartenberg table (paper Table 6, d_1, d_3, d_5, d_7 from Table 7). One type serves the
#: parameter layer and the kinematics: :class:`mbs_models.arm.DHTable` (``DHParameters`` is its old name here).
DHParameters = DHTable


@dataclass(frozen=True)
class ArmCharacteristics:
    """Robotic arm characteristics (paper Table 7).

    Attributes
    ----------
    d_1, d_3, d_5, d_7 : float
        Lengths of the odd links (DH offsets of Table 6), m.
    d_l : float
        Diameter of every link, m.
    m_l : float
        Mass of each link, kg (the paper prints "≈ 10" without a unit).
    """

    d_1: float
    d_3: float
    d_5: float
    d_7: float
    d_l: float
    m_l: float


@dataclass(frozen=True, eq=False)
class ObjectCharacteristics:
    """Transported object envelope (paper Table 8).

    Attributes
    ----------
    length, breadth, height : float
        Envelope along object x, y, z, m.
    buoyancy_sign : int
        Sign of (buoyancy - weight): -1 sinks (the paper's "Negative"), 0 neutral,
        +1 floats. Checked against :class:`ObjectMassProperties`.
    """

    length: float
    breadth: float
    height: float
    buoyancy_sign: int

    @property
    def dimensions(self) -> np.ndarray:
        """Envelope dimensions ``[length, breadth, height]``, m, shape (3,)."""
        return _ro([self.length, self.breadth, self.height], (3,))


@dataclass(frozen=True, eq=False)
class Environment:
    """Water and gravity (not from the paper: ``environment.csv``, all assumed).

    Attributes
    ----------
    rho_w : float
        Water density, kg/m^3.
    g : float
        Gravitational acceleration, m/s^2 (along +z of the NED world frame).
    current : numpy.ndarray, shape (3,)
        Constant water current in the world NED frame, m/s.
    """

    rho_w: float
    g: float
    current: np.ndarray


@dataclass(frozen=True, eq=False)
class VehicleMassProperties:
    """Vehicle mass properties not given by the paper (``vehicle_mass_properties.csv``).

    Complements Table 5. Inertia follows from Table 5 (uniform cuboid) and the
    displaced volume from ``trim_ratio``; both are derived by the model.

    Attributes
    ----------
    r_G : numpy.ndarray, shape (3,)
        Centre of gravity in the vehicle body frame, m.
    r_B : numpy.ndarray, shape (3,)
        Centre of buoyancy in the vehicle body frame, m.
    trim_ratio : float
        Buoyancy of the whole I-AUV (vehicle plus arm) over its weight.
    """

    r_G: np.ndarray
    r_B: np.ndarray
    trim_ratio: float


@dataclass(frozen=True)
class LinkMassProperties:
    """Arm link geometry not given by the paper (``link_mass_properties.csv``).

    Complements Table 7.

    Attributes
    ----------
    even_link_length : float
        Cylinder length of links 2, 4, 6 (zero DH length, modelled as joint
        housings), m.
    link_cg_offset : float
        Offset of CoG and CoB from the cylinder centre along its axis, m.
    """

    even_link_length: float
    link_cg_offset: float


@dataclass(frozen=True, eq=False)
class ArmMounting:
    """Arm base frame in the vehicle body frame (``arm_mounting.csv``, assumed).

    The paper places the arm on the bow, in the middle of the lower part of the
    vehicle (Section 3.1); this is its vector d_V^V of eq. 16.

    Attributes
    ----------
    base_position : numpy.ndarray, shape (3,)
        Origin of the arm base frame in the vehicle body frame, m.
    base_rpy : numpy.ndarray, shape (3,)
        Roll, pitch, yaw of the base frame relative to the body frame, rad (ZYX).
    """

    base_position: np.ndarray
    base_rpy: np.ndarray

    @property
    def base_rotation(self) -> np.ndarray:
        """Rotation matrix base frame -> vehicle body frame, shape (3, 3)."""
        return _ro(rpy_to_matrix(self.base_rpy), (3, 3))


@dataclass(frozen=True, eq=False)
class Grasps:
    """End-effector grasp frames in the object frame (``grasps.csv``, assumed).

    The paper places the four I-AUVs at the four corners of the object (Section
    4); the frames themselves are assumed. Rows 0-3 are the corners, used by
    vehicles 1-4 whatever their number; rows 4-9 lie on the long faces and serve
    6 and 8 vehicles through :attr:`layout`.

    Attributes
    ----------
    position : numpy.ndarray, shape (10, 3)
        Grasp frame origins in the object frame, m.
    rpy : numpy.ndarray, shape (10, 3)
        Roll, pitch, yaw of the grasp frames relative to the object frame, rad
        (ZYX).
    layout : mapping n -> tuple of 0-based rows, one per vehicle (n in 6, 8).
    """

    position: np.ndarray
    rpy: np.ndarray
    layout: Mapping[int, tuple] = field(default_factory=dict)

    @property
    def rotation(self) -> np.ndarray:
        """Rotation matrices grasp frame -> object frame, shape (10, 3, 3)."""
        return _ro(np.stack([rpy_to_matrix(r) for r in self.rpy]), (len(self.rpy), 3, 3))

    @property
    def vehicle_counts(self) -> tuple:
        """The vehicle counts that have a grasp layout: 1-4 and those of :attr:`layout`."""
        return tuple(range(1, 5)) + tuple(sorted(self.layout))

    def rows(self, n_vehicles: int) -> tuple:
        """0-based grasp rows of vehicles 1..n (vehicle k grips row ``rows(n)[k-1]``)."""
        if n_vehicles in self.layout:
            return tuple(self.layout[n_vehicles])
        if isinstance(n_vehicles, (int, np.integer)) and 1 <= n_vehicles <= 4:
            return tuple(range(int(n_vehicles)))
        raise ValueError(f"no grasp layout for {n_vehicles!r} vehicles in grasps.csv: "
                         f"vehicle counts with a layout are {list(self.vehicle_counts)}")


#: Object construction presets of ``object_mass_properties.csv`` (symbol ``construction``).
OBJECT_CONSTRUCTIONS = {1: "closed box", 2: "open frame"}


def object_mass_and_volume(om: Mapping[str, float], obj: Mapping[str, float], rho_w: float) -> tuple[float, float]:
    """Mass [kg] and displaced volume [m^3] of the object from its construction (never typed in).

    Closed box (1): the Table 8 envelope, sealed, ``volume = l b h``, ``mass = box_density_ratio *
    rho_w * volume``. Open frame (2): the sealed tubular members of
    :func:`mbs_models.hydro_coefficients.frame_members` (``frame_mass_volume``).
    """
    from mbs_models.hydro_coefficients import frame_mass_volume
    l, b, h = obj["length"], obj["breadth"], obj["height"]
    if int(om["construction"]) == 1:
        volume = l * b * h
        return float(om["box_density_ratio"] * rho_w * volume), float(volume)
    return frame_mass_volume(l, b, h, om["frame_member_diameter"], om["frame_member_wall"],
                             om["frame_material_density"])


@dataclass(frozen=True)
class ObjectMassProperties:
    """Object construction, mass and displaced volume (``object_mass_properties.csv``, assumed).

    Complements Table 8, whose negative buoyancy it must reproduce. ``mass`` and ``volume`` are
    derived from the construction (:func:`object_mass_and_volume`); the rest of the object model
    (inertia, added mass, drag) is built from the same construction by
    :func:`mbs_models.system.object_model`.

    Attributes
    ----------
    construction : int
        1 = closed box, 2 = open frame (:data:`OBJECT_CONSTRUCTIONS`).
    box_density_ratio : float
        Closed box: mean density over water density.
    frame_member_diameter, frame_member_wall : float
        Open frame: outer diameter and wall of the sealed tubular members, m.
    frame_material_density : float
        Open frame: density of the member material, kg/m^3.
    frame_member_Cd, frame_member_CA : float
        Open frame: cross-flow drag and 2-D added-mass coefficient of a member.
    mass : float
        Mass in air, kg (derived).
    volume : float
        Displaced volume, m^3 (derived).
    """

    construction: int
    box_density_ratio: float
    frame_member_diameter: float
    frame_member_wall: float
    frame_material_density: float
    frame_member_Cd: float
    frame_member_CA: float
    mass: float
    volume: float

    @property
    def construction_name(self) -> str:
        """'closed box' or 'open frame'."""
        return OBJECT_CONSTRUCTIONS[self.construction]

    def weight_in_water(self, rho_w: float, g: float) -> float:
        """Weight minus buoyancy, N (positive: the object sinks).

        Parameters
        ----------
        rho_w : float
            Water density, kg/m^3.
        g : float
            Gravitational acceleration, m/s^2.

        Returns
        -------
        float
        """
        return (self.mass - rho_w * self.volume) * g


@dataclass(frozen=True, eq=False)
class Thrusters:
    """Thruster layout of the vehicle (``thrusters.csv``, assumed).

    The paper maps the vehicle generalised forces to thrusts through a matrix H,
    ``tau = H S`` (Section 3.2), without giving the layout; the layout here is
    assumed and H is derived from it.

    Attributes
    ----------
    position : numpy.ndarray, shape (8, 3)
        Thruster positions in the vehicle body frame, m.
    direction : numpy.ndarray, shape (8, 3)
        Unit thrust directions (for positive thrust) in the body frame.
    max_thrust : numpy.ndarray, shape (8,)
        Thrust saturation, N (``|S_k| <= max_thrust[k]``).
    time_constant : numpy.ndarray, shape (8,)
        First-order thrust time constants, s.
    """

    position: np.ndarray
    direction: np.ndarray
    max_thrust: np.ndarray
    time_constant: np.ndarray

    @property
    def count(self) -> int:
        """Number of thrusters."""
        return int(self.position.shape[0])

    @property
    def H(self) -> np.ndarray:
        """Thruster configuration matrix, shape (6, n), ``tau = H @ S``.

        Column k is ``[d_k; r_k x d_k]``: the force and the moment about the body
        frame origin (hull box centre) of a unit thrust of thruster k.
        """
        moments = np.cross(self.position, self.direction)
        return _ro(np.vstack([self.direction.T, moments.T]), (6, self.count))

    @property
    def H_rank(self) -> int:
        """Numerical rank of :attr:`H` (6 means every body DOF is actuated)."""
        return int(np.linalg.matrix_rank(self.H))


@dataclass(frozen=True)
class Hydrodynamics:
    """Drag and linear damping primaries (``hydrodynamics.csv``, assumed/literature).

    The paper took its coefficients from CFD look-up tables (Section 3.1) and,
    for the object, from the literature with high drag (Table 8 discussion);
    these primaries stand in for them. Added mass is derived from geometry.

    Attributes
    ----------
    vehicle_Cd_x, vehicle_Cd_y, vehicle_Cd_z : float
        Quadratic drag coefficients of the vehicle box along body x, y, z.
    vehicle_Cd_rot : float
        Rotational quadratic drag coefficient of the vehicle box.
    link_Cd_cross : float
        Drag coefficient of a link cylinder in crossflow.
    link_Cd_axial : float
        Drag coefficient of a link cylinder end-on.
    object_Cd_x, object_Cd_y, object_Cd_z : float
        Quadratic drag coefficients of the object box along object x, y, z.
    object_Cd_rot : float
        Rotational quadratic drag coefficient of the object box.
    linear_damping_time_constant : float
        Time constant (m + m_A) / d_lin of the linear damping on every axis, s.
    """

    vehicle_Cd_x: float
    vehicle_Cd_y: float
    vehicle_Cd_z: float
    vehicle_Cd_rot: float
    link_Cd_cross: float
    link_Cd_axial: float
    object_Cd_x: float
    object_Cd_y: float
    object_Cd_z: float
    object_Cd_rot: float
    linear_damping_time_constant: float

    @property
    def vehicle_Cd(self) -> np.ndarray:
        """``[vehicle_Cd_x, vehicle_Cd_y, vehicle_Cd_z]``, shape (3,)."""
        return _ro([self.vehicle_Cd_x, self.vehicle_Cd_y, self.vehicle_Cd_z], (3,))

    @property
    def object_Cd(self) -> np.ndarray:
        """``[object_Cd_x, object_Cd_y, object_Cd_z]``, shape (3,)."""
        return _ro([self.object_Cd_x, self.object_Cd_y, self.object_Cd_z], (3,))


@dataclass(frozen=True)
class JointServo:
    """Joint servo of every arm joint (``joint_servo.csv``, assumed).

    Each joint is driven by a torsional spring-damper around the reference angle that the arm
    controller sets each control period (a PD position servo).

    Attributes
    ----------
    stiffness : float
        Proportional gain, N m/rad.
    damping : float
        Derivative gain, N m s/rad.
    """

    stiffness: float
    damping: float


@dataclass(frozen=True)
class InitialConfiguration:
    """Margins of the initial inverse-kinematics configuration (``initial_configuration.csv``).

    Attributes
    ----------
    ws_margin : float
        Distance kept inside [WS_min, WS_max] (Table 2) by the end-effector to vehicle distance, m.
    separation_margin : float
        Relative margin over d_c (Table 1) of the initial vehicle separation.
    """

    ws_margin: float
    separation_margin: float


@dataclass(frozen=True)
class SimulationSettings:
    """Solver settings of the project (``simulation.csv``).

    Attributes
    ----------
    step : float
        Fixed step of the generalized-alpha integrator, s.
    spectral_radius : float
        Spectral radius at infinity of generalized-alpha (numerical damping).
    """

    step: float
    spectral_radius: float


@dataclass(frozen=True)
class HydroOverride:
    """One row of the optional ``hydro_overrides.csv`` (stands in for the paper's CFD tables).

    A None field keeps the value the model derives. Values are SI for the given
    dof: kg or kg m^2 (added mass), N s/m or N m s/rad (linear damping),
    N s^2/m^2 or N m s^2/rad^2 (quadratic damping).

    Attributes
    ----------
    body : str
        One of :data:`OVERRIDE_BODIES`.
    dof : str
        One of :data:`OVERRIDE_DOFS`.
    added_mass, linear_damping, quadratic_damping : float or None
        Replacement diagonal coefficients, >= 0.
    unit_note : str
        Free text on the units.
    source : str
        Where the numbers come from.
    """

    body: str
    dof: str
    added_mass: float | None
    linear_damping: float | None
    quadratic_damping: float | None
    unit_note: str = ""
    source: str = ""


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
    sensors: Any
    network: Any
    control: Any
    trim: Any
    object_environment: Any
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


# --------------------------------------------------------------------------- reading
class _Collector:
    """Accumulates problems so that a whole load reports all of them."""

    def __init__(self, overridden=()):
        self.errors: list[ParameterError] = []
        #: (file name, symbol) pairs whose value came from an override, not from the file
        self.overridden = set(overridden)

    def add(self, file, row, message, symbol=None):
        sym = symbol if symbol is not None else (row if isinstance(row, str) else None)
        if sym is not None and (Path(str(file)).name, sym) in self.overridden:
            row = sym                       # the value was not the file's row: name the symbol
            if not message.startswith("override"):
                message = "override: " + message
        self.errors.append(ParameterError(file, row, message, symbol=symbol))

    def raise_if_any(self):
        if self.errors:
            first, *rest = self.errors
            raise ParameterError(first.file, first.row, first.message,
                                 symbol=first.symbol, others=rest)


def _decode(path: Path, raw: bytes, errs: _Collector) -> list[list[str]] | None:
    """Split CSV bytes into non-blank records (header first); None if unreadable."""
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        errs.add(path, None, f"not UTF-8 text ({exc})")
        return None
    try:
        records = list(csv.reader(io.StringIO(text, newline=""), strict=True))
    except csv.Error as exc:
        errs.add(path, None, f"malformed CSV ({exc})")
        return None
    records = [r for r in records if any(cell.strip() for cell in r)]  # drop blank lines
    if not records:
        errs.add(path, None, "empty file: expected a header line")
        return None
    return records


def _check_header(path: Path, header: list[str], expected: tuple[str, ...],
                  errs: _Collector) -> bool:
    missing = [c for c in expected if c not in header]
    extra = [c for c in header if c not in expected]
    repeated = sorted({c for c in header if header.count(c) > 1})
    if missing or extra or repeated:
        parts = []
        if missing:
            parts.append(f"missing column(s) {missing}")
        if extra:
            parts.append(f"unexpected column(s) {extra}")
        if repeated:
            parts.append(f"repeated column(s) {repeated}")
        errs.add(path, 0, "header: " + "; ".join(parts)
                 + f"; expected exactly the columns {','.join(expected)}")
        return False
    return True


def _read_rows(path: Path, raw: bytes, expected: tuple[str, ...],
               errs: _Collector) -> list[tuple[int, dict[str, str]]] | None:
    """Return (1-based data row number, stripped cells by column) pairs.

    None if the file cannot be used at all (unreadable, bad header).
    """
    records = _decode(path, raw, errs)
    if records is None:
        return None
    header = [h.strip() for h in records[0]]
    if not _check_header(path, header, expected, errs):
        return None
    out = []
    for n, record in enumerate(records[1:], start=1):
        if len(record) != len(header):
            errs.add(path, n, f"has {len(record)} field(s), expected {len(header)} "
                     f"({','.join(expected)}); quote fields that contain commas")
            continue
        out.append((n, {k: cell.strip() for k, cell in zip(header, record)}))
    return out


_NUMBER_RE = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def _parse_number(text: str) -> tuple[float | None, str | None]:
    """Parse a decimal number; return (value, None) or (None, reason)."""
    if text == "":
        return None, "empty value: expected a number"
    try:
        value = float(text)
    except ValueError:
        return None, f"value {text!r} is not a number"
    if math.isnan(value):
        return None, f"value {text!r} is NaN: expected a finite number"
    if math.isinf(value):
        return None, f"value {text!r} is infinite: expected a finite number"
    if not _NUMBER_RE.fullmatch(text):
        return None, f"value {text!r} is not a plain decimal number (e.g. 0.5, -2, 1e-3)"
    return value, None


def _read_table(path: Path, raw: bytes, schema: _TableSchema, errs: _Collector,
                overrides: Mapping[str, Any] | None = None) -> tuple[dict[str, float], dict[str, int]]:
    """Validate one symbol table; return the valid values (angles in rad) and row numbers.

    Problems are collected in ``errs``; the values returned are those of the rows
    that passed every row check (so that cross-checks can still run on them).
    """
    values: dict[str, float] = {}
    row_of: dict[str, int] = {}
    rows = _read_rows(path, raw, HEADER, errs)
    if rows is None:
        return values, row_of
    overrides = dict(overrides or {})
    for sym in overrides:
        if sym not in schema.symbols:
            errs.add(path, sym, f"override of an unknown symbol; expected one of {sorted(schema.symbols)}")
    for n, cells in rows:
        sym = cells["symbol"]
        if sym == "":
            errs.add(path, n, "empty symbol")
            continue
        if sym in overrides:
            cells = dict(cells, value=_override_text(overrides[sym]))
        spec = schema.symbols.get(sym)
        if spec is None:
            errs.add(path, n, f"unknown symbol; expected one of {sorted(schema.symbols)}", sym)
            continue
        if sym in row_of:
            errs.add(path, n, f"duplicate symbol, already defined in row {row_of[sym]}", sym)
            continue
        row_of[sym] = n
        bad = False
        if cells["unit"] != spec.unit:
            errs.add(path, n, f"unit {cells['unit']!r}, expected {spec.unit!r}", sym)
            bad = True
        source = cells["source"]
        if source == "":
            errs.add(path, n, "empty source: say where the value comes from "
                     "('paper Table n', 'assumed: <reason>' or a reference)", sym)
            bad = True
        elif schema.paper_table is not None:
            want = f"paper Table {schema.paper_table}"
            if not source.startswith(want):
                errs.add(path, n, f"source {source!r} must start with {want!r}", sym)
                bad = True
        elif source.lower().startswith("paper table"):
            errs.add(path, n, f"source {source!r}: this table is not one of the paper's tables; "
                     "cite the paper's text ('paper sec. 2.2'), write 'assumed: <reason>' "
                     "or a literature reference", sym)
            bad = True
        where = (sym, "override ") if sym in overrides else (n, "")
        value, reason = _parse_number(cells["value"])
        if reason is not None:
            errs.add(path, where[0], where[1] + reason, sym)
            continue
        rule = _RULES[spec.rule]
        if not rule.check(value):
            errs.add(path, where[0], f"{where[1]}value {cells['value']} {spec.unit} out of range: expected "
                     f"{rule.text}", sym)
            continue
        bound = _bound(schema.file, sym)
        if bound is not None and not bound[0] <= value <= bound[1]:
            unit = "" if spec.unit == "1" else f" {spec.unit}"
            errs.add(path, where[0], f"{where[1]}value {cells['value']}{unit} out of the plausible range "
                     f"[{bound[0]:g}, {bound[1]:g}]{unit}: {bound[2]}", sym)
            continue
        if not bad:
            values[sym] = value * math.pi if spec.unit == "pi rad" else value
    for sym in schema.symbols:
        if sym not in row_of:
            errs.add(path, sym, f"missing required symbol (unit {schema.symbols[sym].unit!r})")
    return values, row_of


def _override_text(value) -> str:
    """An override value as the text of a table cell, so that it is parsed like one."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        return repr(value)              # rejected by _parse_number as "not a number"
    return value if isinstance(value, str) else repr(value)


def _parse_optional_nonneg(text: str) -> tuple[float | None, str | None]:
    if text == "":
        return None, None
    value, reason = _parse_number(text)
    if reason is None and value < 0:
        reason = f"value {text} out of range: expected a number >= 0"
    return value, reason


def _read_overrides(path: Path, raw: bytes, errs: _Collector) -> tuple[HydroOverride, ...] | None:
    rows = _read_rows(path, raw, OVERRIDE_HEADER, errs)
    if rows is None:
        return None
    n_before = len(errs.errors)
    seen: dict[tuple[str, str], int] = {}
    records = []
    for n, cells in rows:
        body, dof = cells["body"], cells["dof"]
        label = f"{body}/{dof}"
        bad = False
        if body not in OVERRIDE_BODIES:
            errs.add(path, n, f"body {body!r}, expected one of {list(OVERRIDE_BODIES)}", label)
            bad = True
        if dof not in OVERRIDE_DOFS:
            errs.add(path, n, f"dof {dof!r}, expected one of {list(OVERRIDE_DOFS)}", label)
            bad = True
        if (body, dof) in seen:
            errs.add(path, n, f"duplicate body/dof, already given in row {seen[(body, dof)]}", label)
            bad = True
        seen.setdefault((body, dof), n)
        nums = {}
        for col in ("added_mass", "linear_damping", "quadratic_damping"):
            value, reason = _parse_optional_nonneg(cells[col])
            if reason is not None:
                errs.add(path, n, f"{col}: {reason}", label)
                bad = True
            nums[col] = value
        if not bad and all(v is None for v in nums.values()):
            errs.add(path, n, "overrides nothing: give at least one of added_mass, "
                     "linear_damping, quadratic_damping", label)
            bad = True
        if cells["source"] == "":
            errs.add(path, n, "empty source: say where the numbers come from", label)
            bad = True
        if not bad:
            records.append(HydroOverride(body, dof, nums["added_mass"], nums["linear_damping"],
                                         nums["quadratic_damping"], cells["unit_note"],
                                         cells["source"]))
    if len(errs.errors) > n_before:
        return None
    return tuple(records)


# --------------------------------------------------------------------------- cross-checks
def with_object_construction(p: "Parameters", construction: int) -> "Parameters":
    """The same parameters with another object construction preset (mass and volume re-derived).

    Parameters
    ----------
    p : Parameters
    construction : int, a key of :data:`OBJECT_CONSTRUCTIONS`.
    """
    if construction not in OBJECT_CONSTRUCTIONS:
        raise ValueError(f"with_object_construction: construction must be one of {sorted(OBJECT_CONSTRUCTIONS)}, "
                         f"got {construction!r}")
    import dataclasses
    om = dataclasses.replace(p.object_mass, construction=int(construction))
    obj = {"length": p.object.length, "breadth": p.object.breadth, "height": p.object.height}
    mass, volume = object_mass_and_volume(dataclasses.asdict(om), obj, p.environment.rho_w)
    return dataclasses.replace(p, object_mass=dataclasses.replace(om, mass=mass, volume=volume))


def _check_object(v, rows, paths, errs, derived) -> None:
    """Object construction: a known preset, members that fit, buoyancy as Table 8 says."""
    obj, om, env = v["object"], v["object_mass"], v["environment"]
    if int(om["construction"]) not in OBJECT_CONSTRUCTIONS:
        errs.add(paths["object_mass"], rows["object_mass"]["construction"],
                 f"construction = {om['construction']!r}: expected one of "
                 f"{', '.join(f'{k} ({n})' for k, n in OBJECT_CONSTRUCTIONS.items())}", "construction")
        return
    try:
        mass, volume = object_mass_and_volume(om, obj, env["rho_w"])
    except ValueError as exc:
        errs.add(paths["object_mass"], rows["object_mass"]["frame_member_diameter"],
                 f"open-frame members do not fit the envelope of {paths['object'].name}: {exc}",
                 "frame_member_diameter")
        return
    derived["object_mass_volume"] = np.array([mass, volume])
    key = "box_density_ratio" if int(om["construction"]) == 1 else "frame_member_wall"
    net = env["rho_w"] * volume - mass  # buoyancy - weight, in kg
    actual = 0 if abs(net) <= 1e-9 * mass else int(math.copysign(1, net))
    if actual != int(obj["buoyancy_sign"]):
        words = {-1: "negatively buoyant (sinks)", 0: "neutrally buoyant",
                 1: "positively buoyant (floats)"}
        errs.add(paths["object_mass"], rows["object_mass"][key],
                 f"the {OBJECT_CONSTRUCTIONS[int(om['construction'])]} construction gives mass {mass!r} kg "
                 f"and volume {volume!r} m^3, with rho_w = {env['rho_w']!r} kg/m^3 the object is "
                 f"{words[actual]}, but {paths['object'].name} buoyancy_sign = {int(obj['buoyancy_sign'])} "
                 f"requires it {words[int(obj['buoyancy_sign'])]}: mass must be "
                 f"{'>' if obj['buoyancy_sign'] < 0 else '<' if obj['buoyancy_sign'] > 0 else '='}"
                 f" rho_w*volume = {env['rho_w'] * volume!r} kg", key)


def _cross_check(v: dict[str, dict[str, float]], rows: dict[str, dict[str, int]],
                 paths: dict[str, Path], errs: _Collector) -> dict[str, np.ndarray]:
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
        _check_object(v, rows, paths, errs, derived)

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


# --------------------------------------------------------------------------- assembly
def _vec(t: Mapping[str, float], names: Iterable[str]) -> np.ndarray:
    names = list(names)
    return _ro([t[n] for n in names], (len(names),))


def _assemble(v: dict[str, dict[str, float]], derived: dict[str, np.ndarray]) -> dict[str, object]:
    t = v["dh"]
    arm = v["arm"]
    d_full = [arm["d_1"], t["d_2"], arm["d_3"], t["d_4"], arm["d_5"], t["d_6"], arm["d_7"]]
    idx = range(1, N_JOINTS + 1)
    g = v["grasps"]
    th = v["thrusters"]
    tk = range(1, N_THRUSTERS + 1)
    return {
        "vehicle_vehicle": VehicleVehiclePotential(**v["vehicle_vehicle"]),
        "vehicle_object": VehicleObjectPotential(**v["vehicle_object"]),
        "vehicle_environment": VehicleEnvironmentPotential(**v["vehicle_environment"]),
        "vehicle": VehicleCharacteristics(
            dof=int(v["vehicle"]["dof"]), length=v["vehicle"]["length"],
            breadth=v["vehicle"]["breadth"], height=v["vehicle"]["height"],
            mass=v["vehicle"]["mass"]),
        "dh": DHTable(
            a=_vec(t, (f"a_{i}" for i in idx)),
            alpha=_vec(t, (f"alpha_{i}" for i in idx)),
            d=d_full,
            theta_offset=_vec(t, (f"theta_offset_{i}" for i in idx))),
        "arm": ArmCharacteristics(**arm),
        "object": ObjectCharacteristics(
            length=v["object"]["length"], breadth=v["object"]["breadth"],
            height=v["object"]["height"], buoyancy_sign=int(v["object"]["buoyancy_sign"])),
        "environment": Environment(
            rho_w=v["environment"]["rho_w"], g=v["environment"]["g"],
            current=_vec(v["environment"], (f"current_{c}" for c in "xyz"))),
        "vehicle_mass": VehicleMassProperties(
            r_G=_vec(v["vehicle_mass"], (f"r_G_{c}" for c in "xyz")),
            r_B=_vec(v["vehicle_mass"], (f"r_B_{c}" for c in "xyz")),
            trim_ratio=v["vehicle_mass"]["trim_ratio"]),
        "link_mass": LinkMassProperties(**v["link_mass"]),
        "arm_mounting": ArmMounting(
            base_position=_vec(v["arm_mounting"], (f"base_{c}" for c in "xyz")),
            base_rpy=_vec(v["arm_mounting"], ("base_roll", "base_pitch", "base_yaw"))),
        "grasps": Grasps(
            position=_ro([[g[f"g{k}_{c}"] for c in "xyz"] for k in range(1, N_GRASPS + 1)],
                         (N_GRASPS, 3)),
            rpy=_ro([[g[f"g{k}_{a}"] for a in ("roll", "pitch", "yaw")]
                     for k in range(1, N_GRASPS + 1)], (N_GRASPS, 3)),
            layout={n: tuple(range(4)) + tuple(int(g[f"n{n}_v{k}"]) - 1 for k in slots)
                    for n, slots in GRASP_LAYOUT_SLOTS.items()}),
        "object_mass": ObjectMassProperties(
            **{k: v["object_mass"][k] for k in v["object_mass"] if k != "construction"},
            construction=int(v["object_mass"]["construction"]),
            mass=float(derived["object_mass_volume"][0]), volume=float(derived["object_mass_volume"][1])),
        "thrusters": Thrusters(
            position=_ro([[th[f"T{k}_{c}"] for c in "xyz"] for k in tk], (N_THRUSTERS, 3)),
            direction=_ro(derived["thruster_direction"], (N_THRUSTERS, 3)),
            max_thrust=_vec(th, (f"T{k}_max" for k in tk)),
            time_constant=_vec(th, (f"T{k}_tau" for k in tk))),
        "hydrodynamics": Hydrodynamics(**v["hydrodynamics"]),
        "joint_servo": JointServo(**v["joint_servo"]),
        "initial": InitialConfiguration(**v["initial"]),
        "simulation": SimulationSettings(**v["simulation"]),
    }


def _digest(raw: Mapping[str, bytes]) -> str:
    h = hashlib.sha256()
    for name in sorted(raw):
        data = raw[name]
        h.update(name.encode("utf-8") + b"\0" + str(len(data)).encode("ascii") + b"\0")
        h.update(data)
    return h.hexdigest()


def _resolve(folder: str | os.PathLike) -> Path:
    """Absolute folder: relative paths against the current directory; "params" alone is the project's
    ``params/`` unless the current directory has its own."""
    path = Path(folder).expanduser()
    if path.is_absolute():
        return path
    here = Path.cwd() / path
    if path == Path(PARAMS_DIR.name) and not here.is_dir():
        return PARAMS_DIR
    return here


RULE_NAMES = tuple(_RULES)


def rule_holds(rule: str, value: float) -> bool:
    """Whether ``value`` satisfies the named rule of :data:`RULE_NAMES` (e.g. 'pos': > 0)."""
    return _RULES[rule].check(value)

#: Tables whose schema and typed object live with the module that uses them:
#: (Parameters field, module, class with ``from_values``); the module holds TABLE_FILE and SCHEMA.
_EXTRA_TABLES = (
    ("sensors", "study.parameters.sensors", "SensorParameters"),
    ("network", "study.parameters.network", "NetworkParameters"),
    ("control", "study.parameters.control", "ControlParameters"),
    ("trim", "mbs_models.trim", "TrimParameters"),
    ("object_environment", "study.parameters.object_environment", "ObjectEnvironmentParameters"),
)


def read_symbol_table(path: str | os.PathLike, symbols: Mapping[str, tuple[str, str]],
                      paper_table: int | None = None) -> dict[str, float]:
    """Read and validate one ``symbol,value,unit,source,note`` table against a schema.

    The same checks as :func:`load_parameters` applies to its own tables: header, every
    required symbol present once, no unknown symbol, unit exactly as expected, a source on
    every row, a finite plain number within its rule. Angles with unit ``pi rad`` are
    returned in rad.

    Parameters
    ----------
    path : path of the CSV file.
    symbols : mapping symbol -> (unit, rule), rule one of :data:`RULE_NAMES`
        ('pos', 'nonneg', 'finite', 'pos_int', 'sign').
    paper_table : int, optional
        If the table is one of the paper's, every source must start with 'paper Table n'.

    Returns
    -------
    dict symbol -> float

    Raises
    ------
    ParameterError
        Naming the file, the row (or symbol) and what was expected; every problem is listed.
    """
    for sym, (unit, rule) in symbols.items():
        if rule not in _RULES:
            raise ValueError(f"read_symbol_table: rule {rule!r} of symbol {sym!r} is not one of {RULE_NAMES}")
    path = Path(path)
    schema = _TableSchema(path.name, paper_table, {k: _Spec(u, r) for k, (u, r) in symbols.items()})
    errs = _Collector()
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        errs.add(path, None, "missing file: expected a table with header "
                 f"{','.join(HEADER)} and symbols {list(symbols)}")
        errs.raise_if_any()
    except OSError as exc:
        errs.add(path, None, f"cannot read file ({exc})")
        errs.raise_if_any()
    values, _ = _read_table(path, raw, schema, errs)
    errs.raise_if_any()
    return values


def table_symbols() -> dict[str, set[str]]:
    """Every parameter table file and its symbols: what an override (a study factor, a scenario's
    ``[parameters."file.csv"]`` rows) may name."""
    out = {schema.file: set(schema.symbols) for schema in SCHEMA.values()}
    for _name, module, _cls in _EXTRA_TABLES:
        mod = importlib.import_module(module)
        out[mod.TABLE_FILE] = set(mod.SCHEMA)
    return out


def load_parameters(folder: str | os.PathLike = "params",
                    overrides: Mapping[tuple[str, str], Any] | None = None) -> Parameters:
    """Read and validate every parameter table.

    Parameters
    ----------
    folder : str or os.PathLike, default "params"
        Folder holding the tables. A relative path is taken relative to the current directory;
        the default ``"params"`` means the project's ``params/`` (``study.paths.PARAMS_DIR``)
        unless the current directory has a ``params/`` folder of its own.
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
    errs = _Collector([k for k in dict(overrides or {}) if isinstance(k, tuple)])
    by_file: dict[str, dict[str, Any]] = {}
    known_files = {sch.file for sch in SCHEMA.values()} | {
        importlib.import_module(m).TABLE_FILE for _n, m, _c in _EXTRA_TABLES}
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
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            errs.add(path, None, "missing file: expected a table with header "
                     f"{','.join(HEADER)} and symbols {list(schema.symbols)}")
            values[name], rows[name] = {}, {}
            continue
        except OSError as exc:
            errs.add(path, None, f"cannot read file ({exc})")
            values[name], rows[name] = {}, {}
            continue
        raw[schema.file] = data
        values[name], rows[name] = _read_table(path, data, schema, errs, by_file.get(schema.file))

    hydro: tuple[HydroOverride, ...] | None = ()
    opath = root / OVERRIDE_FILE
    if opath.is_file():
        data = opath.read_bytes()
        raw[OVERRIDE_FILE] = data
        hydro = _read_overrides(opath, data, errs)

    extra_values: dict[str, dict[str, float]] = {}
    extra_rows: dict[str, dict[str, int]] = {}
    for name, module, _cls in _EXTRA_TABLES:
        mod = importlib.import_module(module)
        schema = _TableSchema(mod.TABLE_FILE, None, {k: _Spec(u, r) for k, (u, r) in mod.SCHEMA.items()})
        path = root / schema.file
        paths[name] = path
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            errs.add(path, None, "missing file: expected a table with header "
                     f"{','.join(HEADER)} and symbols {list(schema.symbols)}")
            continue
        raw[schema.file] = data
        extra_values[name], extra_rows[name] = _read_table(path, data, schema, errs, by_file.get(schema.file))

    derived = _cross_check(values, rows, paths, errs)
    _check_step(values, rows, extra_values, extra_rows, paths, errs)
    errs.raise_if_any()
    extra = {}
    for name, module, cls in _EXTRA_TABLES:
        path = paths[name]
        try:
            extra[name] = getattr(importlib.import_module(module), cls).from_values(extra_values[name])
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
    return params


def _check_schedule(p: Parameters, paths, extra_rows) -> None:
    """[channel] The acoustic TDMA schedule for the model's vehicles (one per grasp) fits the bit rate.

    :func:`study.parameters.schedule.check_parameters` raises a ``ScheduleError`` naming the symbol; here it
    is raised again (still a ``ScheduleError``, a :class:`ParameterError`) naming the file's path and
    the symbol's data row, like every other load-time problem (exit status 2 on the command line).
    """
    from study.parameters.schedule import ScheduleError, check_parameters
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


def _check_step(values, rows, extra_values, extra_rows, paths, errs: _Collector) -> None:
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
    errs = _Collector(overridden)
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


def displaced_link_volume(p) -> float:
    """Sum of the arm links' cylinder volumes [m^3] (as :func:`mbs_models.system.displaced_volumes`)."""
    d = p.dh.d
    lengths = np.where(d > 0, d, p.link_mass.even_link_length)
    return float(np.sum(np.pi * (p.arm.d_l / 2.0) ** 2 * lengths))
