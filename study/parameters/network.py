"""Schema and typed object of ``params/network.csv`` (sec. 2.2 schedule and the acoustic modem), shared by
the vehicle's protocol and the world's channel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from study.parameters.reader import ParameterError, read_symbol_table, rule_holds
from study.paths import PARAMS_DIR

__all__ = [
    "TABLE_FILE",
    "SCHEMA",
    "KINDS",
    "SURFACE",
    "NetworkParameters",
    "load_network_parameters",
]


#: File name of the network table under ``params/``.
TABLE_FILE = "network.csv"


#: Schema of ``params/network.csv``: symbol -> (unit, rule).
SCHEMA: dict[str, tuple[str, str]] = {
    "exchange_period": ("s", "pos"),
    "usbl_period": ("s", "pos"),
    "usbl_offset": ("s", "nonneg"),
    "gd_period": ("s", "pos"),
    "gd_offset": ("s", "nonneg"),
    "usbl_vehicle": ("1", "pos_int"),
    "sound_speed": ("m/s", "pos"),
    "processing_delay": ("s", "nonneg"),
    "bit_rate": ("bit/s", "pos"),
    "packet_loss": ("1", "nonneg"),
    "header_bytes": ("byte", "pos_int"),
    "position_message_bytes": ("byte", "pos_int"),
    "usbl_message_bytes": ("byte", "pos_int"),
    "gd_message_bytes": ("byte", "pos_int"),
    "float_bytes": ("byte", "pos_int"),
    "usbl_ping_bytes": ("byte", "pos_int"),
    "half_duplex": ("1", "nonneg"),
    "max_range": ("m", "pos"),
    "range_margin": ("m", "nonneg"),
    "preamble_time": ("s", "nonneg"),
    "acquisition_time": ("s", "nonneg"),
    "stamp_resolution": ("s", "nonneg"),
    "sync_coverage": ("1", "pos"),
}


#: Message kinds, in the order used to break ties between simultaneous events.
KINDS = ("position", "usbl_fix", "relay_fix", "gd", "usbl_ping", "usbl_reply")


#: Node index of the surface vehicle (ROSV).
SURFACE = -1


#: Bytes of one encoded float (float32).
FLOAT_BYTES = 4


# Who may send each kind: 'vehicle' or 'surface'.
SENDER = {"position": "vehicle", "usbl_fix": "surface", "relay_fix": "vehicle", "gd": "surface",
           "usbl_ping": "surface", "usbl_reply": "vehicle"}


# Which table row gives the payload size of each kind.
_PAYLOAD_SYMBOL = {
    "position": "position_message_bytes",
    "usbl_fix": "usbl_message_bytes",
    "relay_fix": "usbl_message_bytes",
    "gd": "gd_message_bytes",
}


# Kinds that are short modem signals (no header, no payload): their size is usbl_ping_bytes.
PING_KINDS = ("usbl_ping", "usbl_reply")


_INT_SYMBOLS = ("usbl_vehicle", "header_bytes", "position_message_bytes",
                "usbl_message_bytes", "gd_message_bytes", "float_bytes", "usbl_ping_bytes", "half_duplex")


_FLOAT_DTYPES = {4: np.float32, 8: np.float64}


def check_kind(kind: str) -> None:
    """Raise ValueError unless ``kind`` is one of :data:`KINDS`."""
    if kind not in KINDS:
        raise ValueError(f"unknown message kind {kind!r}; expected one of {KINDS}")


# --------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class NetworkParameters:
    """Parameters of the acoustic network and of its message schedule.

    Attributes
    ----------
    exchange_period : float
        Period (s) of the round of position messages (every vehicle once).
    usbl_period : float
        Period Delta T (s) of the USBL fix sent to the USBL vehicle.
    usbl_offset : float
        Time (s) of the first USBL fix.
    gd_period : float
        Period (s) of the G_d broadcast from the surface vehicle.
    gd_offset : float
        Time (s) of the first G_d broadcast.
    usbl_vehicle : int
        1-based number of the vehicle that receives the USBL fix.
    sound_speed : float
        Sound speed (m/s) of the travel time.
    processing_delay : float
        Modem processing time (s) added to every message.
    bit_rate : float
        Effective acoustic bit rate (bit/s) of the serialisation time.
    packet_loss : float
        Probability in [0, 1) that one receiver's copy of a message is lost.
    header_bytes : int
        Bytes of the header of every message.
    position_message_bytes, usbl_message_bytes, gd_message_bytes : int
        Payload bytes of the 'position', 'usbl_fix' / 'relay_fix' and 'gd' messages.
    float_bytes : int
        Bytes of one encoded number: 4 (float32, the shipped encoding) or 8 (float64, lossless;
        for checks that must reproduce the ideal distances to round-off).
    usbl_ping_bytes : int
        Size of the USBL interrogation and of the modem's reply (short signals, no header).
    half_duplex : int
        1: half-duplex modems on one shared channel, overlapping receptions collide (default);
        0: ideal channel (no collisions), for comparison.
    max_range : float
        Largest distance (m) between two nodes that the schedule is designed for: every slot
        holds its message's airtime plus the travel time over ``max_range``.
    range_margin : float
        Margin (m) added to a scenario's nominal geometry (swarm around G_d, surface vehicle at
        its offset) for the tracking deviations; the result must not exceed ``max_range``.
    preamble_time : float
        Duration (s) of the modem's synchronisation preamble sent before the first bit of every
        transmission (part of the airtime).
    acquisition_time : float
        Time (s) the receiving modem needs to acquire the signal (gain, Doppler, timing lock)
        before it decodes the first bit; the transmitter keeps the channel busy for it (part of
        the airtime).
    stamp_resolution : float
        Resolution (s) of the header time stamp (the sender's clock as an integer count).
    sync_coverage : float
        Coverage factor k of the clock-drift bound of the beacon-synchronised schedule
        (k standard deviations of the drift between two nodes; see
        :class:`study.parameters.schedule.Schedule`).
    """

    exchange_period: float
    usbl_period: float
    usbl_offset: float
    gd_period: float
    gd_offset: float
    usbl_vehicle: int
    sound_speed: float
    processing_delay: float
    bit_rate: float
    packet_loss: float
    header_bytes: int
    position_message_bytes: int
    usbl_message_bytes: int
    gd_message_bytes: int
    float_bytes: int = FLOAT_BYTES
    usbl_ping_bytes: int = 4
    half_duplex: int = 1
    max_range: float = 50.0
    range_margin: float = 20.0
    preamble_time: float = 0.0
    acquisition_time: float = 0.0
    stamp_resolution: float = 0.0
    sync_coverage: float = 3.0

    @classmethod
    def from_values(cls, values: Mapping[str, float]) -> "NetworkParameters":
        """Build the parameters from a symbol -> value mapping.

        Parameters
        ----------
        values : mapping str -> float
            Exactly the symbols of :data:`SCHEMA`, e.g. the output of
            ``read_symbol_table(PARAMS_DIR / TABLE_FILE, SCHEMA)``.

        Returns
        -------
        NetworkParameters

        Raises
        ------
        ParameterError
            On a missing or unknown symbol, a value outside its rule, or a packet
            loss probability of 1 or more.
        """
        problems: list[tuple[str, str]] = []
        for sym in SCHEMA:
            if sym not in values:
                problems.append((sym, "missing symbol"))
        for sym in values:
            if sym not in SCHEMA:
                problems.append((sym, f"unknown symbol; expected one of {sorted(SCHEMA)}"))
        kwargs = {}
        for sym, (unit, rule) in SCHEMA.items():
            if sym not in values:
                continue
            try:
                v = float(values[sym])
            except (TypeError, ValueError):
                problems.append((sym, f"value {values[sym]!r} is not a number"))
                continue
            ok = math.isfinite(v) and rule_holds(rule, v)
            if not ok:
                problems.append((sym, f"value {v} {unit} violates rule {rule!r}"))
                continue
            kwargs[sym] = int(v) if sym in _INT_SYMBOLS else v
        if "float_bytes" in kwargs and kwargs["float_bytes"] not in _FLOAT_DTYPES:
            problems.append(("float_bytes", f"value {kwargs['float_bytes']} must be 4 (float32) or 8 (float64)"))
        if "half_duplex" in kwargs and kwargs["half_duplex"] not in (0, 1):
            problems.append(("half_duplex", f"value {kwargs['half_duplex']} must be 0 (ideal channel) or 1 "
                                            "(half-duplex modems, collisions)"))
        if "packet_loss" in kwargs and not kwargs["packet_loss"] < 1.0:
            problems.append(("packet_loss", f"value {kwargs['packet_loss']} must be < 1"))
        if problems:
            errs = [ParameterError(TABLE_FILE, s, m) for s, m in problems]
            raise ParameterError(TABLE_FILE, problems[0][0], problems[0][1], others=errs[1:])
        return cls(**kwargs)

    @property
    def usbl_index(self) -> int:
        """0-based index of the USBL vehicle."""
        return self.usbl_vehicle - 1

    def payload_bytes(self, kind: str) -> int:
        """Payload bytes of a message of ``kind`` (header excluded; 0 for the USBL ping and reply)."""
        check_kind(kind)
        if kind in PING_KINDS:
            return 0
        return getattr(self, _PAYLOAD_SYMBOL[kind])

    def payload_capacity(self, kind: str) -> int:
        """Number of encoded numbers the payload of ``kind`` holds (a position message without fix)."""
        return self.payload_bytes(kind) // self.float_bytes

    def message_bytes(self, kind: str) -> int:
        """Total bytes (header + payload) of a message of ``kind``; ``usbl_ping_bytes`` for ping and reply."""
        check_kind(kind)
        if kind in PING_KINDS:
            return self.usbl_ping_bytes
        return self.header_bytes + self.payload_bytes(kind)

    @property
    def position_fix_bytes(self) -> int:
        """Bytes of a position message carrying a relayed fix (header + position + fix)."""
        return self.message_bytes("position") + self.usbl_message_bytes

    def size_of(self, kind: str, n_values: int) -> int:
        """Bytes of a message of ``kind`` with ``n_values`` payload numbers (a position message
        longer than its own capacity carries a relayed fix)."""
        if kind == "position" and n_values > self.payload_capacity("position"):
            return self.position_fix_bytes
        return self.message_bytes(kind)

    def capacity(self, kind: str) -> int:
        """Largest number of payload values a message of ``kind`` may carry."""
        if kind == "position":
            return (self.position_message_bytes + self.usbl_message_bytes) // self.float_bytes
        return self.payload_capacity(kind)

    @property
    def overhead_time(self) -> float:
        """Time (s) a transmission occupies the channel before its first bit: preamble + acquisition."""
        return self.preamble_time + self.acquisition_time

    def airtime_of(self, size_bytes: int) -> float:
        """Time on the air (s) of ``size_bytes``: preamble + acquisition + 8 * bytes / bit_rate."""
        return self.overhead_time + 8.0 * size_bytes / self.bit_rate

    def airtime(self, kind: str) -> float:
        """Time on the air (s) of a message of ``kind`` (:meth:`airtime_of` its size)."""
        return self.airtime_of(self.message_bytes(kind))

    def delay(self, kind: str, distance: float, size_bytes: int | None = None) -> float:
        """End-to-end delay (s) of a message of ``kind`` over ``distance`` (m)."""
        air = self.airtime(kind) if size_bytes is None else self.airtime_of(size_bytes)
        return distance / self.sound_speed + self.processing_delay + air


def load_network_parameters(folder=PARAMS_DIR) -> NetworkParameters:
    """Read and validate ``network.csv`` in ``folder`` (default ``params/``).

    Parameters
    ----------
    folder : str or os.PathLike, default :data:`study.paths.PARAMS_DIR`

    Returns
    -------
    NetworkParameters
    """
    return NetworkParameters.from_values(read_symbol_table(Path(folder) / TABLE_FILE, SCHEMA))
