"""Schema and typed object of ``params/object_environment.csv``: the gains of the optional
Object-Environment layer (sec. 2.1.4), used by the vehicles' potentials (:mod:`study.vehicle.potentials`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


#: Table of the Object-Environment layer's gains (read by :func:`study.load_parameters`).
TABLE_FILE = "object_environment.csv"

#: Schema of :data:`TABLE_FILE`: symbol -> (unit, rule).
SCHEMA: dict[str, tuple[str, str]] = {"d_OE": ("m", "pos"), "k_OE": ("N m^2", "pos")}


@dataclass(frozen=True)
class ObjectEnvironmentParameters:
    """Gains of the optional Object-Environment layer (``params/object_environment.csv``).

    Attributes
    ----------
    d_OE : float
        Clearance from which the force vanishes, m.
    k_OE : float
        Slope of the repulsion, N m^2 (per vehicle).
    """

    d_OE: float
    k_OE: float

    @classmethod
    def from_values(cls, values: Mapping[str, float]) -> "ObjectEnvironmentParameters":
        """Build from symbol -> value (``study.parameters.read_symbol_table`` output)."""
        return cls(d_OE=float(values["d_OE"]), k_OE=float(values["k_OE"]))
