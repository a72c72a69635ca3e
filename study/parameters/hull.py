"""The vehicle itself: Table 5 (hull and mass), its mass properties and its thruster layout."""
from __future__ import annotations

import math

from dataclasses import dataclass

import numpy as np

from study.parameters.reader import TableSchema, read_only, spec, vector, xyz_specs

N_THRUSTERS = 8


def _thruster_specs() -> dict:
    thrusters = {}
    for k in range(1, N_THRUSTERS + 1):
        thrusters.update(xyz_specs(f"T{k}_", "m", "finite"))
        thrusters.update(xyz_specs(f"T{k}_d", "1", "finite"))
        thrusters[f"T{k}_max"] = spec("N", "pos")
        thrusters[f"T{k}_tau"] = spec("s", "pos")
    return thrusters


TABLES: dict[str, TableSchema] = {
    "vehicle": TableSchema("table5_vehicle.csv", 5, {
        "dof": spec("1", "pos_int"), "length": spec("m", "pos"), "breadth": spec("m", "pos"),
        "height": spec("m", "pos"), "mass": spec("kg", "pos"),
    }),
    "vehicle_mass": TableSchema("vehicle_mass_properties.csv", None, {
        **xyz_specs("r_G_", "m", "finite"), **xyz_specs("r_B_", "m", "finite"),
        "trim_ratio": spec("1", "pos"),
    }),
    "thrusters": TableSchema("thrusters.csv", None, _thruster_specs()),
}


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
        return read_only([self.length, self.breadth, self.height], (3,))

    @property
    def bounding_radius(self) -> float:
        """Radius of the sphere about the vehicle frame origin that holds the hull box, m: half its diagonal."""
        return 0.5 * math.sqrt(self.length ** 2 + self.breadth ** 2 + self.height ** 2)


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
        return read_only(np.vstack([self.direction.T, moments.T]), (6, self.count))

    @property
    def H_rank(self) -> int:
        """Numerical rank of :attr:`H` (6 means every body DOF is actuated)."""
        return int(np.linalg.matrix_rank(self.H))



def build(v, derived) -> dict:
    """The typed tables of this group from validated values (thruster directions normalised by the
    registry's checks, in ``derived``)."""
    th = v["thrusters"]
    tk = range(1, N_THRUSTERS + 1)
    return {
        "vehicle": VehicleCharacteristics(
            dof=int(v["vehicle"]["dof"]), length=v["vehicle"]["length"],
            breadth=v["vehicle"]["breadth"], height=v["vehicle"]["height"],
            mass=v["vehicle"]["mass"]),
        "vehicle_mass": VehicleMassProperties(
            r_G=vector(v["vehicle_mass"], (f"r_G_{c}" for c in "xyz")),
            r_B=vector(v["vehicle_mass"], (f"r_B_{c}" for c in "xyz")),
            trim_ratio=v["vehicle_mass"]["trim_ratio"]),
        "thrusters": Thrusters(
            position=read_only([[th[f"T{k}_{c}"] for c in "xyz"] for k in tk], (N_THRUSTERS, 3)),
            direction=read_only(derived["thruster_direction"], (N_THRUSTERS, 3)),
            max_thrust=vector(th, (f"T{k}_max" for k in tk)),
            time_constant=vector(th, (f"T{k}_tau" for k in tk))),
    }
