"""Acoustic network of the swarm: message timing, losses, schedule and traffic log.

The network belongs to the simulated *world*, not to the vehicles. It knows the
true positions of every node when a message is sent (to compute the acoustic
travel time) and decides whether each copy of a message is lost. A vehicle agent
only ever sees its own :class:`Inbox` (messages addressed or broadcast to it,
popped once due) and, if it wants to transmit on its own initiative (the relay of
the USBL fix, eq. 19), its own :class:`Outbox`. Neither object holds a reference
to the network, to the true positions, or to another vehicle's queue.

Messages of paper sec. 2.2
--------------------------
``'position'``
    A vehicle's position in the object frame, eta_OV^obj of eq. 16, broadcast to
    every other vehicle (they build d_ij^obj, eq. 17).
``'usbl_fix'``
    The world position of one vehicle measured by the USBL of the surface
    vehicle, sent by the surface vehicle to that vehicle (input of eq. 19).
``'relay_fix'``
    That vehicle forwarding its world position (the fix) to the rest of the
    swarm, so that each of them can apply eq. 19.
``'gd'``
    The desired swarm centre G_d^W (eq. 20), broadcast by the surface vehicle at
    a low rate.

Node numbering
--------------
Vehicles are numbered ``0 .. n_vehicles - 1`` in code (vehicle 1 of the paper is
index 0); the surface vehicle is :data:`SURFACE` (``-1``). The parameter
``usbl_vehicle`` of ``params/network.csv`` keeps the paper's 1-based numbering.

Timing model
------------
A copy of a message sent at time ``t`` from node ``s`` to receiver ``r`` arrives
at::

    t + |p_r - p_s| / sound_speed + processing_delay + 8 * size_bytes / bit_rate

with the positions ``p`` taken at the send time (the nodes move by millimetres
during the few milliseconds of flight). Each receiver's copy is lost
independently with probability ``packet_loss``, drawn from the seeded generator
given to the network (one draw per receiver, also when ``packet_loss`` is 0, so
that the random stream does not depend on its value). Channel contention and
collisions are not modelled: the :class:`Schedule` keeps transmissions apart in
time instead (time-division slots), and it checks that a position message fits
in its slot.

Payloads are stored as float32 values (the encoding whose size the table
declares: see ``params/network.csv``), converted back to float64, and made
read-only.
"""
from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from pathlib import Path
from dataclasses import dataclass
from typing import Callable, Mapping, NamedTuple, Sequence

import numpy as np

from study.parameters import ParameterError, read_symbol_table, rule_holds
from study.paths import PARAMS_DIR

__all__ = [
    "TABLE_FILE",
    "SCHEMA",
    "KINDS",
    "SURFACE",
    "NetworkParameters",
    "load_network_parameters",
    "Message",
    "Inbox",
    "Outbox",
    "LogRecord",
    "Bandwidth",
    "AcousticNetwork",
    "Event",
    "Schedule",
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
}

#: Message kinds, in the order used to break ties between simultaneous events.
KINDS = ("position", "usbl_fix", "relay_fix", "gd")
#: Node index of the surface vehicle (ROSV).
SURFACE = -1
#: Bytes of one encoded float (float32).
FLOAT_BYTES = 4

# Who may send each kind: 'vehicle' or 'surface'.
_SENDER = {"position": "vehicle", "usbl_fix": "surface", "relay_fix": "vehicle", "gd": "surface"}
# Which table row gives the payload size of each kind.
_PAYLOAD_SYMBOL = {
    "position": "position_message_bytes",
    "usbl_fix": "usbl_message_bytes",
    "relay_fix": "usbl_message_bytes",
    "gd": "gd_message_bytes",
}
_INT_SYMBOLS = ("usbl_vehicle", "header_bytes", "position_message_bytes",
                "usbl_message_bytes", "gd_message_bytes", "float_bytes")
_FLOAT_DTYPES = {4: np.float32, 8: np.float64}
# Relative tolerance used to place events that fall nominally on a step boundary.
_EVENT_EPS = 1e-9


def _check_kind(kind: str) -> None:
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
        """Payload bytes of a message of ``kind`` (header excluded)."""
        _check_kind(kind)
        return getattr(self, _PAYLOAD_SYMBOL[kind])

    def payload_capacity(self, kind: str) -> int:
        """Number of encoded numbers the payload of ``kind`` holds."""
        return self.payload_bytes(kind) // self.float_bytes

    def message_bytes(self, kind: str) -> int:
        """Total bytes (header + payload) of a message of ``kind``."""
        return self.header_bytes + self.payload_bytes(kind)

    def airtime(self, kind: str) -> float:
        """Serialisation time (s) of a message of ``kind``: 8 * bytes / bit_rate."""
        return 8.0 * self.message_bytes(kind) / self.bit_rate

    def delay(self, kind: str, distance: float) -> float:
        """End-to-end delay (s) of a message of ``kind`` over ``distance`` (m)."""
        return distance / self.sound_speed + self.processing_delay + self.airtime(kind)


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


# --------------------------------------------------------------------------- messages
@dataclass(frozen=True, eq=False)
class Message:
    """One receiver's copy of an acoustic message.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    src : int
        Sender: vehicle index, or :data:`SURFACE` (-1) for the surface vehicle.
    dst : int or None
        Addressee as sent (None for a broadcast).
    t_sent, t_delivered : float
        Send time and arrival time (s) at this receiver.
    payload : numpy.ndarray
        Read-only float64 array (values rounded to float32, the encoding).
    size_bytes : int
        Header plus payload bytes.
    msg_id : int
        Identifier shared by every copy of one transmission.
    """

    kind: str
    src: int
    dst: int | None
    t_sent: float
    t_delivered: float
    payload: np.ndarray
    size_bytes: int
    msg_id: int = -1

    @property
    def delay(self) -> float:
        """Arrival time minus send time (s)."""
        return self.t_delivered - self.t_sent


def _pop_due(heap: list, t: float) -> list[Message]:
    out = []
    while heap and heap[0][0] <= t:
        out.append(heapq.heappop(heap)[2])
    return out


class Inbox:
    """A vehicle's view of the network: its own incoming queue and nothing else.

    The only state is the vehicle's own queue of messages in flight; the inbox has
    no reference to the network, to the true positions or to any other queue.
    Messages still in flight are not visible (there is no length or peek).

    Parameters
    ----------
    queue : list
        The vehicle's heap of ``(t_delivered, seq, Message)``, shared with the
        network that fills it.
    """

    def __init__(self, queue: list):
        self._queue = queue

    def pop_due(self, t: float) -> list[Message]:
        """Remove and return this vehicle's messages arrived by ``t``, oldest first.

        Parameters
        ----------
        t : float
            Current time (s).

        Returns
        -------
        list of Message
            In arrival order (ties in send order); each message is returned once.
        """
        return _pop_due(self._queue, t)


class Outbox:
    """A vehicle's transmit request queue: post a message, the world sends it.

    The world calls :meth:`AcousticNetwork.flush` at each step, which sends every
    posted request at that time. The outbox only holds the vehicle's own queue of
    requests.

    Parameters
    ----------
    queue : collections.deque
        The vehicle's request queue, shared with the network that drains it.
    """

    def __init__(self, queue: deque):
        self._queue = queue

    def post(self, kind: str, payload, dst: int | None = None) -> None:
        """Request the transmission of a message ('position' or 'relay_fix').

        Parameters
        ----------
        kind : str
            'relay_fix' (the USBL vehicle forwarding its fix) or 'position'.
        payload : array_like of float
            Message contents, at most ``payload_capacity(kind)`` values.
        dst : int or None, default None
            Addressee vehicle, or None for a broadcast to every other vehicle.
        """
        _check_kind(kind)
        if _SENDER[kind] != "vehicle":
            raise ValueError(f"a vehicle cannot send {kind!r} messages")
        self._queue.append((kind, dst, np.array(payload, dtype=float, copy=True)))


class LogRecord(NamedTuple):
    """One entry of the network log.

    Attributes
    ----------
    event : str
        'send' (one per transmission), 'deliver' or 'loss' (one per receiver).
    time : float
        Send time for 'send'; arrival time (would-be arrival for 'loss') otherwise.
    kind : str
    src : int
    dst : int or None
        Addressee as sent (None for a broadcast).
    receiver : int or None
        The receiver of this copy (None for 'send').
    size_bytes : int
    delay : float
        Arrival minus send time (NaN for 'send').
    lost : bool
    msg_id : int
    t_sent : float
    """

    event: str
    time: float
    kind: str
    src: int
    dst: int | None
    receiver: int | None
    size_bytes: int
    delay: float
    lost: bool
    msg_id: int
    t_sent: float


class Bandwidth(NamedTuple):
    """Average traffic of one node (bytes/s)."""

    sent: float
    received: float


PositionSource = Callable[[int], Sequence[float]] | np.ndarray | Sequence[Sequence[float]]


# --------------------------------------------------------------------------- network
class AcousticNetwork:
    """The acoustic channel between the vehicles and the surface vehicle (world side).

    Parameters
    ----------
    n_vehicles : int
        Number of vehicles (nodes ``0 .. n_vehicles - 1``; the surface vehicle is -1).
    params : NetworkParameters
    rng : numpy.random.Generator
        Seeded generator of the packet losses.

    Attributes
    ----------
    n_vehicles : int
    params : NetworkParameters
    log : list of LogRecord
        Every send, delivery and loss, appended when the message is sent (the
        arrival time is known then; delivery records carry it).

    Notes
    -----
    ``positions`` arguments give the true world positions of all nodes at send
    time: either an array of shape ``(n_vehicles + 1, 3)`` whose last row is the
    surface vehicle (so that row -1 is the surface vehicle), or a callable
    ``positions(node) -> (3,)`` taking a vehicle index or -1.
    """

    def __init__(self, n_vehicles: int, params: NetworkParameters, rng: np.random.Generator):
        if int(n_vehicles) != n_vehicles or n_vehicles < 1:
            raise ValueError(f"n_vehicles must be an integer >= 1, got {n_vehicles!r}")
        if not 0 <= params.usbl_index < n_vehicles:
            raise ValueError(f"usbl_vehicle {params.usbl_vehicle} is not one of the "
                             f"{n_vehicles} vehicles")
        self.n_vehicles = int(n_vehicles)
        self.params = params
        self._rng = rng
        self._queues: list[list] = [[] for _ in range(self.n_vehicles)]
        self._requests: list[deque] = [deque() for _ in range(self.n_vehicles)]
        self._inboxes = [Inbox(q) for q in self._queues]
        self._outboxes = [Outbox(q) for q in self._requests]
        self._seq = itertools.count()
        self._ids = itertools.count()
        self.log: list[LogRecord] = []

    # ------------------------------------------------------------------ views
    def inbox(self, i: int) -> Inbox:
        """The :class:`Inbox` of vehicle ``i`` (always the same object)."""
        return self._inboxes[self._vehicle(i, "vehicle")]

    def outbox(self, i: int) -> Outbox:
        """The :class:`Outbox` of vehicle ``i`` (always the same object)."""
        return self._outboxes[self._vehicle(i, "vehicle")]

    def _vehicle(self, i, what: str) -> int:
        if isinstance(i, bool) or int(i) != i or not 0 <= i < self.n_vehicles:
            raise ValueError(f"{what} {i!r} is not a vehicle index in 0..{self.n_vehicles - 1}")
        return int(i)

    def receivers(self, src: int, dst: int | None) -> tuple[int, ...]:
        """Vehicles that get a copy: ``(dst,)``, or every vehicle but ``src`` if None."""
        if dst is not None:
            return (self._vehicle(dst, "dst"),)
        return tuple(i for i in range(self.n_vehicles) if i != src)

    def _position(self, positions: PositionSource, node: int) -> np.ndarray:
        if callable(positions):
            p = np.asarray(positions(node), dtype=float)
        else:
            arr = np.asarray(positions, dtype=float)
            if arr.shape != (self.n_vehicles + 1, 3):
                raise ValueError(f"positions must have shape ({self.n_vehicles + 1}, 3) "
                                 f"(vehicles then the surface vehicle), got {arr.shape}")
            p = arr[node]
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"position of node {node} must be 3 finite numbers, got {p!r}")
        return p

    # ------------------------------------------------------------------ traffic
    def send(self, t: float, src: int, dst: int | None, kind: str, payload,
             positions: PositionSource) -> list[Message]:
        """Transmit a message at time ``t``.

        Parameters
        ----------
        t : float
            Send time (s).
        src : int
            Sender: a vehicle index for 'position' and 'relay_fix', -1 (surface
            vehicle) for 'usbl_fix' and 'gd'.
        dst : int or None
            Addressee vehicle, or None to broadcast (every vehicle but the sender).
            A 'usbl_fix' must be addressed.
        kind : str
            One of :data:`KINDS`.
        payload : array_like of float
            At most ``params.payload_capacity(kind)`` finite values.
        positions : array or callable
            True world positions of all nodes at ``t`` (see the class notes).

        Returns
        -------
        list of Message
            The copies that will arrive (lost copies excluded), one per receiver.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"send time must be finite, got {t}")
        _check_kind(kind)
        if _SENDER[kind] == "surface":
            if src != SURFACE:
                raise ValueError(f"{kind!r} messages are sent by the surface vehicle (-1), "
                                 f"not {src!r}")
        else:
            src = self._vehicle(src, "src")
        if dst is not None:
            dst = self._vehicle(dst, "dst")
            if dst == src:
                raise ValueError(f"vehicle {src} cannot send a message to itself")
        elif kind == "usbl_fix":
            raise ValueError("a 'usbl_fix' is addressed to one vehicle: dst cannot be None")
        p = self.params
        data = np.array(payload, dtype=float, copy=True).ravel()
        if data.size > p.payload_capacity(kind) or not np.all(np.isfinite(data)):
            raise ValueError(f"{kind!r} payload must hold at most {p.payload_capacity(kind)} "
                             f"finite values, got {data!r}")
        data = data.astype(_FLOAT_DTYPES[p.float_bytes]).astype(float)
        data.setflags(write=False)
        size = p.message_bytes(kind)
        msg_id = next(self._ids)
        nan = float("nan")
        self.log.append(LogRecord("send", t, kind, src, dst, None, size, nan, False, msg_id, t))
        p_src = self._position(positions, src)
        out = []
        for r in self.receivers(src, dst):
            distance = float(np.linalg.norm(self._position(positions, r) - p_src))
            delay = p.delay(kind, distance)
            lost = bool(self._rng.random() < p.packet_loss)
            t_arr = t + delay
            self.log.append(LogRecord("loss" if lost else "deliver", t_arr, kind, src, dst, r,
                                      size, delay, lost, msg_id, t))
            if lost:
                continue
            msg = Message(kind, src, dst, t, t_arr, data, size, msg_id)
            heapq.heappush(self._queues[r], (t_arr, next(self._seq), msg))
            out.append(msg)
        return out

    def relay(self, t: float, src: int, payload, positions: PositionSource) -> list[Message]:
        """Broadcast a 'relay_fix' from vehicle ``src`` (shortcut of :meth:`send`)."""
        return self.send(t, src, None, "relay_fix", payload, positions)

    def flush(self, t: float, positions: PositionSource) -> list[Message]:
        """Send, at time ``t``, every request posted to the vehicles' outboxes.

        Requests are sent vehicle by vehicle (index order), each vehicle's in
        posting order.

        Returns
        -------
        list of Message
            Every copy that will arrive.
        """
        out = []
        for src, q in enumerate(self._requests):
            while q:
                kind, dst, payload = q.popleft()
                out.extend(self.send(t, src, dst, kind, payload, positions))
        return out

    def deliver(self, t: float) -> dict[int, list[Message]]:
        """Pop every message arrived by ``t``, per receiver.

        Parameters
        ----------
        t : float
            Current time (s).

        Returns
        -------
        dict int -> list of Message
            Every vehicle index (empty list if nothing is due), messages in
            arrival order. This drains the same queues as the inboxes: a message
            is returned once, by whichever is called first.
        """
        return {i: _pop_due(q, t) for i, q in enumerate(self._queues)}

    def in_flight(self) -> int:
        """Number of message copies sent but not yet popped."""
        return sum(len(q) for q in self._queues)

    # ------------------------------------------------------------------ accounting
    def bandwidth(self, t_end: float, t_start: float = 0.0) -> dict[int, Bandwidth]:
        """Average bytes per second sent and received by every node.

        A broadcast counts once for its sender (one acoustic transmission) and
        once for each receiver whose copy arrives; lost copies are not received.

        Parameters
        ----------
        t_end : float
            End of the window (s), inclusive.
        t_start : float, default 0.0
            Start of the window (s), inclusive; must be < ``t_end``.

        Returns
        -------
        dict int -> Bandwidth
            Keys: the vehicles ``0 .. n_vehicles - 1`` and -1 (surface vehicle).
        """
        span = float(t_end) - float(t_start)
        if not span > 0:
            raise ValueError(f"t_end ({t_end}) must be > t_start ({t_start})")
        nodes = list(range(self.n_vehicles)) + [SURFACE]
        sent = dict.fromkeys(nodes, 0)
        received = dict.fromkeys(nodes, 0)
        for rec in self.log:
            if not t_start <= rec.time <= t_end:
                continue
            if rec.event == "send":
                sent[rec.src] += rec.size_bytes
            elif rec.event == "deliver":
                received[rec.receiver] += rec.size_bytes
        return {k: Bandwidth(sent[k] / span, received[k] / span) for k in nodes}

    def log_frame(self):
        """The log as a pandas DataFrame (one row per :class:`LogRecord`).

        Returns
        -------
        pandas.DataFrame
            Columns as the fields of :class:`LogRecord`; ``dst`` and ``receiver``
            are nullable integers (``<NA>`` for broadcast / send rows).
        """
        import pandas as pd

        cols = list(LogRecord._fields)
        data = {c: [getattr(r, c) for r in self.log] for c in cols}
        df = pd.DataFrame({c: data[c] for c in cols}, columns=cols)
        for c in ("dst", "receiver"):
            df[c] = pd.array(data[c], dtype="Int64")
        for c, dtype in (("src", "int64"), ("size_bytes", "int64"), ("msg_id", "int64"),
                         ("time", "float64"), ("delay", "float64"), ("t_sent", "float64"),
                         ("lost", "bool")):
            df[c] = df[c].astype(dtype)
        return df


# --------------------------------------------------------------------------- schedule
class Event(NamedTuple):
    """One scheduled transmission.

    Attributes
    ----------
    t : float
        Nominal send time (s).
    kind : str
    src : int
    dst : int or None
    """

    t: float
    kind: str
    src: int
    dst: int | None


class Schedule:
    """The message timetable of paper sec. 2.2.

    * Position messages: "the communication protocol exchanges vehicle positions
      every second, starting from the 1st vehicle". The acoustic channel is
      shared and half duplex, so the vehicles take turns: the exchange period is
      split into ``n_vehicles`` slots and vehicle ``i`` (0-based) broadcasts at
      ``m * exchange_period + i * exchange_period / n_vehicles``. Every vehicle
      thus sends once per period, vehicle 1 first.
    * USBL fix: from the surface vehicle to the USBL vehicle at
      ``usbl_offset + m * usbl_period``. The relay ('relay_fix') is not
      scheduled: the USBL vehicle decides when to send it once the fix arrives
      (e.g. in its next own slot, :meth:`next_slot`, through its outbox).
    * G_d: broadcast by the surface vehicle at ``gd_offset + m * gd_period``.

    Events are counted for ``m >= 0``; an event on a boundary ``t`` of two calls
    ``due(a, t)`` and ``due(t, b)`` is returned by the first one only (intervals
    are half open, ``(t_prev, t]``), so consecutive calls return each event once.

    Parameters
    ----------
    params : NetworkParameters
    n_vehicles : int

    Raises
    ------
    ValueError
        If the USBL vehicle is not in the swarm, or a position message does not
        fit in its slot (airtime longer than ``exchange_period / n_vehicles``).
    """

    def __init__(self, params: NetworkParameters, n_vehicles: int):
        if int(n_vehicles) != n_vehicles or n_vehicles < 1:
            raise ValueError(f"n_vehicles must be an integer >= 1, got {n_vehicles!r}")
        if not 0 <= params.usbl_index < n_vehicles:
            raise ValueError(f"usbl_vehicle {params.usbl_vehicle} is not one of the "
                             f"{n_vehicles} vehicles")
        self.params = params
        self.n_vehicles = int(n_vehicles)
        self.slot = params.exchange_period / self.n_vehicles
        if params.airtime("position") > self.slot:
            raise ValueError(f"a position message takes {params.airtime('position'):.3f} s on air, "
                             f"longer than its slot of {self.slot:.3f} s")
        # (offset, period, kind, src, dst), in tie-breaking order
        self._streams = [(i * self.slot, params.exchange_period, "position", i, None)
                         for i in range(self.n_vehicles)]
        self._streams.append((params.usbl_offset, params.usbl_period, "usbl_fix", SURFACE,
                              params.usbl_index))
        self._streams.append((params.gd_offset, params.gd_period, "gd", SURFACE, None))

    @staticmethod
    def _last_index(t: float, offset: float, period: float) -> int:
        # index of the last event at or before t (-1 if none)
        return math.floor((t - offset) / period + _EVENT_EPS)

    def due_timed(self, t_prev: float | None, t: float) -> list[Event]:
        """Events with nominal time in ``(t_prev, t]``, in time order.

        Parameters
        ----------
        t_prev : float or None
            Exclusive start; None means from the beginning (time 0 included).
        t : float
            Inclusive end.

        Returns
        -------
        list of Event
            Sorted by time; simultaneous events in the order positions (vehicle
            order), USBL fix, G_d.
        """
        out = []
        for rank, (offset, period, kind, src, dst) in enumerate(self._streams):
            lo = 0 if t_prev is None else max(0, self._last_index(t_prev, offset, period) + 1)
            hi = self._last_index(t, offset, period)
            for m in range(lo, hi + 1):
                out.append((offset + m * period, rank, Event(offset + m * period, kind, src, dst)))
        out.sort(key=lambda e: (e[0], e[1]))
        return [e[2] for e in out]

    def due(self, t_prev: float | None, t: float) -> list[tuple[str, int]]:
        """``(kind, src)`` of the events in ``(t_prev, t]``, as :meth:`due_timed`."""
        return [(e.kind, e.src) for e in self.due_timed(t_prev, t)]

    def next_slot(self, i: int, t: float) -> float:
        """Earliest position slot of vehicle ``i`` at or after ``t`` (s)."""
        if not 0 <= i < self.n_vehicles:
            raise ValueError(f"vehicle {i!r} is not in 0..{self.n_vehicles - 1}")
        offset, period = i * self.slot, self.params.exchange_period
        m = max(0, math.ceil((t - offset) / period - _EVENT_EPS))
        return offset + m * period
