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
    The desired swarm centre G_d^W (eq. 20) and its rate of change, broadcast by
    the surface vehicle at a low rate.
``'usbl_ping'``, ``'usbl_reply'``
    The USBL interrogation (surface vehicle to the USBL vehicle's modem) and the
    modem's reply, from which the USBL measures range and bearing (eq. 38). They
    are handled by the modems (the world), never by an agent: the ping goes to a
    vehicle's *transponder* queue, the reply to the surface vehicle's queue.

A relayed fix normally rides in the USBL vehicle's next own position message
(payload: 3 position values followed by the 4 values of the fix, size
``header + position + usbl`` bytes); the stand-alone ``'relay_fix'`` kind stays
available for a schedule that gives it a slot of its own.

Node numbering
--------------
Vehicles are numbered ``0 .. n_vehicles - 1`` in code (vehicle 1 of the paper is
index 0); the surface vehicle is :data:`SURFACE` (``-1``). The parameter
``usbl_vehicle`` of ``params/network.csv`` keeps the paper's 1-based numbering.

Timing model
------------
A message sent at time ``t`` by node ``s`` is on the air at the sender during
``[t, t + airtime]`` (``airtime = 8 * size_bytes / bit_rate``) and is heard at
every other node ``r`` during ``[t + d/c, t + d/c + airtime]``, ``d = |p_r - p_s|``,
``c = sound_speed``, with the positions taken at the send time (the nodes move by
millimetres during the flight). An addressed copy is handed to the receiver's
software ``processing_delay`` after its last bit, i.e. at::

    t + |p_r - p_s| / sound_speed + 8 * size_bytes / bit_rate + processing_delay

Each addressed copy is lost independently with probability ``packet_loss``,
drawn from the seeded generator given to the network (one draw per addressed
receiver, also when ``packet_loss`` is 0, so that the random stream does not
depend on its value).

Half-duplex channel (``half_duplex = 1``, the default). The modems share one
acoustic channel: every transmission is heard at every node, addressed or not.
At each node

* two receptions that overlap in time are both lost (``'collision'``, cause
  ``overlap``), and
* a reception that overlaps the node's own transmission is lost (cause
  ``half_duplex``: a modem cannot listen while it transmits).

Collisions are logged beside deliveries and random losses, with their cause and
the message they met. ``half_duplex = 0`` turns the rule off (the ideal channel
of the first version, for comparison). The :class:`Schedule` keeps
transmissions apart so that no collision happens, and proves it at load time
(:func:`check_slots`).

Clocks. Every message carries the sender's local clock at the send time in its
header (``Message.stamp``); ``t_sent`` and ``t_delivered`` are true (world)
times, for the log only. An agent compares time stamps only with its own clock
(see :class:`study.sensors.Clock`).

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
    "Slot",
    "Schedule",
    "check_slots",
    "check_parameters",
    "scenario_max_distance",
    "channel_summary",
    "lowest_bit_rate",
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
}

#: Message kinds, in the order used to break ties between simultaneous events.
KINDS = ("position", "usbl_fix", "relay_fix", "gd", "usbl_ping", "usbl_reply")
#: Node index of the surface vehicle (ROSV).
SURFACE = -1
#: Bytes of one encoded float (float32).
FLOAT_BYTES = 4

# Who may send each kind: 'vehicle' or 'surface'.
_SENDER = {"position": "vehicle", "usbl_fix": "surface", "relay_fix": "vehicle", "gd": "surface",
           "usbl_ping": "surface", "usbl_reply": "vehicle"}
# Which table row gives the payload size of each kind.
_PAYLOAD_SYMBOL = {
    "position": "position_message_bytes",
    "usbl_fix": "usbl_message_bytes",
    "relay_fix": "usbl_message_bytes",
    "gd": "gd_message_bytes",
}
# Kinds that are short modem signals (no header, no payload): their size is usbl_ping_bytes.
_PING_KINDS = ("usbl_ping", "usbl_reply")
_INT_SYMBOLS = ("usbl_vehicle", "header_bytes", "position_message_bytes",
                "usbl_message_bytes", "gd_message_bytes", "float_bytes", "usbl_ping_bytes", "half_duplex")
_FLOAT_DTYPES = {4: np.float32, 8: np.float64}
# Relative tolerance used to place events that fall nominally on a step boundary.
_EVENT_EPS = 1e-9
# Intervals that merely touch (one ends as the next begins) do not overlap.
_OVERLAP_EPS = 1e-9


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
        _check_kind(kind)
        if kind in _PING_KINDS:
            return 0
        return getattr(self, _PAYLOAD_SYMBOL[kind])

    def payload_capacity(self, kind: str) -> int:
        """Number of encoded numbers the payload of ``kind`` holds (a position message without fix)."""
        return self.payload_bytes(kind) // self.float_bytes

    def message_bytes(self, kind: str) -> int:
        """Total bytes (header + payload) of a message of ``kind``; ``usbl_ping_bytes`` for ping and reply."""
        _check_kind(kind)
        if kind in _PING_KINDS:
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

    def airtime_of(self, size_bytes: int) -> float:
        """Serialisation time (s) of ``size_bytes``: 8 * bytes / bit_rate."""
        return 8.0 * size_bytes / self.bit_rate

    def airtime(self, kind: str) -> float:
        """Serialisation time (s) of a message of ``kind``: 8 * bytes / bit_rate."""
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
    stamp : float
        Header time stamp: the sender's local clock at the send time (s). Agents compare
        time stamps with this, never with ``t_sent`` (true time, for the log).
    """

    kind: str
    src: int
    dst: int | None
    t_sent: float
    t_delivered: float
    payload: np.ndarray
    size_bytes: int
    msg_id: int = -1
    stamp: float = float("nan")

    @property
    def delay(self) -> float:
        """Arrival time minus send time (s)."""
        return self.t_delivered - self.t_sent


def _pop_due(heap: list, t: float) -> list[Message]:
    # heap entries are [t_delivered, seq, Message, alive]; a copy destroyed by a later
    # overlapping transmission is marked not alive and skipped
    out = []
    while heap and heap[0][0] <= t:
        entry = heapq.heappop(heap)
        if entry[3]:
            out.append(entry[2])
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
        if kind in _PING_KINDS:
            raise ValueError(f"{kind!r} is a modem signal; the world sends it, not the agent")
        if _SENDER[kind] != "vehicle":
            raise ValueError(f"a vehicle cannot send {kind!r} messages")
        self._queue.append((kind, dst, np.array(payload, dtype=float, copy=True)))


class LogRecord(NamedTuple):
    """One entry of the network log.

    Attributes
    ----------
    event : str
        'send' (one per transmission), 'deliver', 'loss' (random) or 'collision' (one per
        addressed receiver).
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
    cause : str
        Why a copy was lost: 'random' (packet_loss), 'overlap with msg N (kind from S)' (two
        receptions overlapped at the receiver), 'half_duplex: receiver transmitting msg N'
        (the receiver was sending); '' otherwise.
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
    cause: str = ""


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

    def __init__(self, n_vehicles: int, params: NetworkParameters, rng: np.random.Generator,
                 clock: Callable[[int, float], float] | None = None):
        if int(n_vehicles) != n_vehicles or n_vehicles < 1:
            raise ValueError(f"n_vehicles must be an integer >= 1, got {n_vehicles!r}")
        if not 0 <= params.usbl_index < n_vehicles:
            raise ValueError(f"usbl_vehicle {params.usbl_vehicle} is not one of the "
                             f"{n_vehicles} vehicles")
        self.n_vehicles = int(n_vehicles)
        self.params = params
        self._rng = rng
        self._clock = clock if clock is not None else (lambda node, t: t)
        self._queues: list[list] = [[] for _ in range(self.n_vehicles)]
        self._transponder_queues: list[list] = [[] for _ in range(self.n_vehicles)]
        self._surface_queue: list = []
        self._requests: list[deque] = [deque() for _ in range(self.n_vehicles)]
        self._inboxes = [Inbox(q) for q in self._queues]
        self._transponders = [Inbox(q) for q in self._transponder_queues]
        self._surface_inbox = Inbox(self._surface_queue)
        self._outboxes = [Outbox(q) for q in self._requests]
        self._seq = itertools.count()
        self._ids = itertools.count()
        self.log: list[LogRecord] = []
        # channel occupation per node: receptions [start, end, msg_id, kind, src, entry|None, log index|None]
        # and own transmissions [start, end, msg_id, kind]
        self._rx: dict[int, list] = {k: [] for k in self.nodes}
        self._tx: dict[int, list] = {k: [] for k in self.nodes}

    # ------------------------------------------------------------------ views
    @property
    def nodes(self) -> tuple[int, ...]:
        """Every node: the vehicles ``0 .. n_vehicles - 1`` and the surface vehicle (-1)."""
        return tuple(range(self.n_vehicles)) + (SURFACE,)

    def inbox(self, i: int) -> Inbox:
        """The :class:`Inbox` of vehicle ``i`` (always the same object)."""
        return self._inboxes[self._vehicle(i, "vehicle")]

    def transponder(self, i: int) -> Inbox:
        """The USBL pings that reached vehicle ``i``'s modem (read by the world, not the agent)."""
        return self._transponders[self._vehicle(i, "vehicle")]

    def surface_inbox(self) -> Inbox:
        """Messages addressed to the surface vehicle (the USBL replies)."""
        return self._surface_inbox

    def outbox(self, i: int) -> Outbox:
        """The :class:`Outbox` of vehicle ``i`` (always the same object)."""
        return self._outboxes[self._vehicle(i, "vehicle")]

    def _vehicle(self, i, what: str) -> int:
        if isinstance(i, bool) or int(i) != i or not 0 <= i < self.n_vehicles:
            raise ValueError(f"{what} {i!r} is not a vehicle index in 0..{self.n_vehicles - 1}")
        return int(i)

    def receivers(self, src: int, dst: int | None) -> tuple[int, ...]:
        """Vehicles that get a copy: ``(dst,)``, or every vehicle but ``src`` if None."""
        if dst == SURFACE:
            return (SURFACE,)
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

    def _queue_of(self, kind: str, r: int) -> list:
        if r == SURFACE:
            return self._surface_queue
        return self._transponder_queues[r] if kind == "usbl_ping" else self._queues[r]

    # ------------------------------------------------------------------ collisions
    def _destroy(self, rec: list, cause: str) -> None:
        """Mark an earlier reception lost (its copy leaves the queue; its log record says why)."""
        entry, idx = rec[5], rec[6]
        if entry is not None and entry[3]:
            entry[3] = False
            old = self.log[idx]
            self.log[idx] = old._replace(event="collision", lost=True, cause=cause)

    def _prune(self, t: float) -> None:
        horizon = t - 10.0                      # no message lasts 10 s on the air
        for lists in (self._rx, self._tx):
            for k, lst in lists.items():
                if lst and lst[0][1] < horizon:
                    lists[k] = [x for x in lst if x[1] >= horizon]

    # ------------------------------------------------------------------ traffic
    def send(self, t: float, src: int, dst: int | None, kind: str, payload,
             positions: PositionSource) -> list[Message]:
        """Transmit a message at time ``t``.

        Parameters
        ----------
        t : float
            Send time (s).
        src : int
            Sender: a vehicle index for 'position', 'relay_fix' and 'usbl_reply', -1 (surface
            vehicle) for 'usbl_fix', 'gd' and 'usbl_ping'.
        dst : int or None
            Addressee vehicle (or -1 for a 'usbl_reply'), or None to broadcast (every vehicle but
            the sender). A 'usbl_fix' and a 'usbl_ping' must be addressed.
        kind : str
            One of :data:`KINDS`.
        payload : array_like of float
            At most ``params.capacity(kind)`` finite values (a 'position' message longer than
            ``payload_capacity('position')`` carries a relayed fix and is longer on the air).
        positions : array or callable
            True world positions of all nodes at ``t`` (see the class notes).

        Returns
        -------
        list of Message
            The copies queued for their receivers (random losses and collisions with earlier
            transmissions excluded). A copy may still be destroyed by a later overlapping
            transmission before it arrives; the log then records it as a collision.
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
        if kind == "usbl_reply":
            if dst != SURFACE:
                raise ValueError("a 'usbl_reply' is addressed to the surface vehicle (-1)")
        elif dst is not None:
            dst = self._vehicle(dst, "dst")
            if dst == src:
                raise ValueError(f"vehicle {src} cannot send a message to itself")
        elif kind in ("usbl_fix", "usbl_ping"):
            raise ValueError(f"a {kind!r} is addressed to one vehicle: dst cannot be None")
        p = self.params
        data = np.array(payload, dtype=float, copy=True).ravel()
        if data.size > p.capacity(kind) or not np.all(np.isfinite(data)):
            raise ValueError(f"{kind!r} payload must hold at most {p.capacity(kind)} "
                             f"finite values, got {data!r}")
        data = data.astype(_FLOAT_DTYPES[p.float_bytes]).astype(float)
        data.setflags(write=False)
        size = p.size_of(kind, data.size)
        air = p.airtime_of(size)
        msg_id = next(self._ids)
        stamp = float(self._clock(src, t))
        nan = float("nan")
        self.log.append(LogRecord("send", t, kind, src, dst, None, size, nan, False, msg_id, t))
        p_src = self._position(positions, src)
        duplex = bool(p.half_duplex)
        if duplex:
            self._prune(t)
            # the sender stops listening while it transmits: its receptions in [t, t + air] are lost
            for rec in self._rx[src]:
                if rec[0] < t + air - _OVERLAP_EPS and t < rec[1] - _OVERLAP_EPS:
                    self._destroy(rec, f"half_duplex: receiver transmitting msg {msg_id} ({kind})")
            self._tx[src].append([t, t + air, msg_id, kind])
        addressed = set(self.receivers(src, dst))
        out = []
        for r in self.nodes:
            if r == src:
                continue
            distance = float(np.linalg.norm(self._position(positions, r) - p_src))
            start = t + distance / p.sound_speed
            end = start + air
            is_addressed = r in addressed
            lost = bool(self._rng.random() < p.packet_loss) if is_addressed else False
            cause = "random" if lost else ""
            if duplex:
                for tx in self._tx[r]:
                    if tx[0] < end - _OVERLAP_EPS and start < tx[1] - _OVERLAP_EPS:
                        cause = cause or f"half_duplex: receiver transmitting msg {tx[2]} ({tx[3]})"
                for rec in self._rx[r]:
                    if rec[0] < end - _OVERLAP_EPS and start < rec[1] - _OVERLAP_EPS:
                        cause = cause or f"overlap with msg {rec[2]} ({rec[3]} from {rec[4]})"
                        self._destroy(rec, f"overlap with msg {msg_id} ({kind} from {src})")
            entry, idx = None, None
            if is_addressed:
                delay = p.delay(kind, distance, size)
                t_arr = t + delay
                event = "deliver" if not cause else ("loss" if cause == "random" else "collision")
                idx = len(self.log)
                self.log.append(LogRecord(event, t_arr, kind, src, dst, r, size, delay, bool(cause),
                                          msg_id, t, cause))
                if not cause:
                    msg = Message(kind, src, dst, t, t_arr, data, size, msg_id, stamp)
                    entry = [t_arr, next(self._seq), msg, True]
                    heapq.heappush(self._queue_of(kind, r), entry)
                    out.append(msg)
            if duplex:
                self._rx[r].append([start, end, msg_id, kind, src, entry, idx])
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
            Every copy queued.
        """
        out = []
        for src, q in enumerate(self._requests):
            while q:
                kind, dst, payload = q.popleft()
                out.extend(self.send(t, src, dst, kind, payload, positions))
        return out

    def collisions(self) -> int:
        """Number of addressed copies lost to collisions (overlap or half duplex) so far."""
        return sum(1 for r in self.log if r.event == "collision")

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
        return sum(1 for q in self._queues for e in q if e[3])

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
                         ("lost", "bool"), ("cause", "object")):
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
        'position' (vehicle ``src``), 'usbl_ping' (surface to the USBL vehicle), 'usbl_reply'
        (USBL vehicle to the surface) or 'surface' (the surface vehicle's own slot: the world
        sends a pending 'usbl_fix', else a due 'gd', else nothing).
    src : int
    dst : int or None
    """

    t: float
    kind: str
    src: int
    dst: int | None


class Slot(NamedTuple):
    """One slot of the TDMA frame.

    Attributes
    ----------
    start : float
        Offset (s) of the slot in the frame, a multiple of the control tick.
    length : float
        Length (s), a multiple of the control tick.
    kind : str
        As :class:`Event`.
    src : int
        Sender (-1 for the surface vehicle).
    dst : int or None
    airtime : float
        Airtime (s) of the longest message the slot carries.
    """

    start: float
    length: float
    kind: str
    src: int
    dst: int | None
    airtime: float


def _ceil_tick(x: float, tick: float) -> float:
    return max(1, math.ceil(x / tick - 1e-9)) * tick


def _round_tick(x: float, tick: float) -> float:
    return round(x / tick) * tick


def check_slots(slots: Sequence[Slot], frame: float, max_range: float, sound_speed: float) -> list[str]:
    """Every pair of slots that could overlap at some receiver, for any geometry within ``max_range``.

    A transmission in slot ``a`` (send time ``s_a``, airtime ``A``) is heard at a node at distance
    ``d`` during ``[s_a + d/c, s_a + d/c + A]``; the transmitter itself is busy during
    ``[s_a, s_a + A]`` (``d = 0``). A later slot ``b`` (send time ``s_b``) is heard from
    ``s_b + d'/c``. With ``0 <= d, d' <= max_range`` the worst case is ``d = max_range`` for
    ``a`` and ``d' = 0`` for ``b``, so no reception of ``a`` can meet one of ``b`` at any node
    (and no node listens while it sends) iff ``s_b - s_a >= A + max_range / c``. This is checked
    for every ordered pair of slots of one frame and of the next one (the frame repeats).

    Returns
    -------
    list of str
        One description per violation (empty: the schedule is collision-free).
    """
    guard = max_range / sound_speed
    problems = []
    for sa in slots:
        for sb in slots:
            if sb is sa:
                gap = frame                          # the same slot in the next frame
            else:
                gap = (sb.start - sa.start) % frame
                if gap <= 0:
                    gap = frame
            need = sa.airtime + guard
            if gap < need - 1e-9:
                problems.append(f"{sa.kind} of node {sa.src} at {sa.start:.3f} s (airtime {sa.airtime:.3f} s) "
                                f"and {sb.kind} of node {sb.src} at {sb.start:.3f} s: gap {gap:.3f} s < airtime "
                                f"+ travel over {max_range:g} m = {need:.3f} s")
    return problems


class ScheduleError(ParameterError):
    """The message schedule does not fit the channel (names ``network.csv`` and the numbers)."""


class Schedule:
    """Time-division schedule of the half-duplex acoustic channel (paper sec. 2.2).

    One TDMA frame holds, in this order and each in a slot of its own:

    1. ``usbl_ping``: the surface vehicle interrogates the USBL vehicle's modem;
    2. ``position`` of every vehicle, vehicle 1 first ("starting from the 1st vehicle");
       the USBL vehicle's slot is long enough for its position plus one relayed fix
       (the relay rides in its next own message);
    3. ``usbl_reply``: the USBL vehicle's modem answers, placed at the first slot boundary
       after the ping can have been received and processed at any range up to ``max_range``
       (it goes between the position slots, or after them);
    4. ``surface``: the surface vehicle's own slot (a 'usbl_fix' when one is pending, else a
       due 'gd', else silent).

    Every slot starts and ends on the control tick (``tick``, the agents' Delta t): its length is
    the airtime of its longest message plus the travel time over ``max_range`` (the guard that
    keeps transmissions apart at every receiver for every geometry within that range), rounded
    up to the tick. The frame is as long as its slots: it grows with the number of vehicles and
    shrinks with the bit rate; nothing about the number of vehicles is fixed here.

    Every vehicle sends one position message per frame. The USBL ping and reply slots are used
    in the frames that contain a USBL due time ``usbl_offset + m * usbl_period`` (so one fix per
    ``usbl_period``); G_d is due at ``gd_offset + m * gd_period`` and goes in the first free
    surface slot at or after it.

    Intervals of :meth:`due_timed` are half open, ``(t_prev, t]``: consecutive calls return each
    event once.

    Parameters
    ----------
    params : NetworkParameters
    n_vehicles : int
        Number of vehicles of the model (one position slot each).
    tick : float
        Control period (s) the slots are aligned with.

    Raises
    ------
    ScheduleError (a ParameterError)
        If the frame is longer than ``exchange_period`` (the longest frame allowed), or than the
        USBL or G_d period, or the slots could overlap (:func:`check_slots`); the message gives
        the numbers and the lowest bit rate that fits.
    ValueError
        If the USBL vehicle is not in the swarm.
    """

    def __init__(self, params: NetworkParameters, n_vehicles: int, tick: float):
        if int(n_vehicles) != n_vehicles or n_vehicles < 1:
            raise ValueError(f"n_vehicles must be an integer >= 1, got {n_vehicles!r}")
        if not 0 <= params.usbl_index < n_vehicles:
            raise ValueError(f"usbl_vehicle {params.usbl_vehicle} is not one of the "
                             f"{n_vehicles} vehicles")
        if not tick > 0:
            raise ValueError(f"tick must be > 0, got {tick!r}")
        self.params = params
        self.n_vehicles = int(n_vehicles)
        self.tick = float(tick)
        self.slots, self.frame = self._layout(params, self.n_vehicles, self.tick)
        problems = self.problems()
        if problems:
            lowest = lowest_bit_rate(params, self.n_vehicles, self.tick)
            low = f"{lowest:.0f} bit/s" if lowest is not None else "none up to 1e6 bit/s"
            raise ScheduleError(TABLE_FILE, "bit_rate",
                                f"the schedule for {self.n_vehicles} vehicles does not fit at bit_rate = "
                                f"{params.bit_rate:g} bit/s: " + "; ".join(problems)
                                + f"; lowest bit rate that fits: {low}")

    @staticmethod
    def _layout(p: NetworkParameters, n: int, tick: float) -> tuple[list[Slot], float]:
        guard = p.max_range / p.sound_speed
        k = p.usbl_index
        slots: list[Slot] = []
        t = 0.0

        def add(kind, src, dst, air):
            nonlocal t
            length = _ceil_tick(air + guard, tick)
            slots.append(Slot(_round_tick(t, tick), length, kind, src, dst, air))
            t = _round_tick(t + length, tick)

        ping_air = p.airtime("usbl_ping")
        add("usbl_ping", SURFACE, k, ping_air)
        # the reply may start once the ping has arrived (travel up to max_range) and been processed
        reply_earliest = _ceil_tick(ping_air + guard + p.processing_delay, tick)
        reply_done = False
        for i in range(n):
            if not reply_done and t >= reply_earliest - 1e-9:
                add("usbl_reply", k, SURFACE, p.airtime("usbl_reply"))
                reply_done = True
            air = p.airtime_of(p.position_fix_bytes if i == k else p.message_bytes("position"))
            add("position", i, None, air)
        if not reply_done:
            t = max(t, reply_earliest)
            add("usbl_reply", k, SURFACE, p.airtime("usbl_reply"))
        add("surface", SURFACE, None, max(p.airtime("usbl_fix"), p.airtime("gd")))
        return slots, t

    def problems(self) -> list[str]:
        """Why the schedule does not fit (empty list: it fits)."""
        p = self.params
        out = []
        if self.frame > p.exchange_period + 1e-9:
            out.append(f"its frame of {self.frame:.2f} s is longer than exchange_period = "
                       f"{p.exchange_period:g} s (slots: " + ", ".join(
                           f"{s.kind}{'' if s.src < 0 else s.src + 1} {s.length:.1f} s" for s in self.slots) + ")")
        if self.frame > p.usbl_period + 1e-9:
            out.append(f"its frame of {self.frame:.2f} s is longer than usbl_period = {p.usbl_period:g} s")
        if self.frame > p.gd_period + 1e-9:
            out.append(f"its frame of {self.frame:.2f} s is longer than gd_period = {p.gd_period:g} s")
        out += check_slots(self.slots, self.frame, p.max_range, p.sound_speed)
        return out

    # ------------------------------------------------------------------ timing
    def _usbl_frame(self, m: int) -> bool:
        """Whether frame ``m`` holds a USBL due time (its ping and reply slots are used)."""
        p = self.params
        lo, hi = m * self.frame, (m + 1) * self.frame
        j = max(0, math.ceil((lo - p.usbl_offset) / p.usbl_period - _EVENT_EPS))
        return p.usbl_offset + j * p.usbl_period < hi - _EVENT_EPS * max(1.0, hi)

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
        """
        out = []
        F = self.frame
        m_lo = 0 if t_prev is None else max(0, math.floor(t_prev / F + _EVENT_EPS) - 1)
        m_hi = math.floor(t / F + _EVENT_EPS)
        for m in range(m_lo, m_hi + 1):
            usbl = self._usbl_frame(m)
            for s in self.slots:
                if s.kind in ("usbl_ping", "usbl_reply") and not usbl:
                    continue
                te = m * F + s.start
                if te > t + _EVENT_EPS * max(1.0, abs(t)):
                    continue
                if t_prev is not None and te <= t_prev + _EVENT_EPS * max(1.0, abs(t_prev)):
                    continue
                out.append(Event(te, s.kind, s.src, s.dst))
        return out

    def due(self, t_prev: float | None, t: float) -> list[tuple[str, int]]:
        """``(kind, src)`` of the events in ``(t_prev, t]``, as :meth:`due_timed`."""
        return [(e.kind, e.src) for e in self.due_timed(t_prev, t)]

    def next_slot(self, i: int, t: float) -> float:
        """Earliest position slot of vehicle ``i`` at or after ``t`` (s)."""
        if not 0 <= i < self.n_vehicles:
            raise ValueError(f"vehicle {i!r} is not in 0..{self.n_vehicles - 1}")
        offset = next(s.start for s in self.slots if s.kind == "position" and s.src == i)
        m = max(0, math.ceil((t - offset) / self.frame - _EVENT_EPS))
        return offset + m * self.frame

    # ------------------------------------------------------------------ load
    def bits_per_second(self) -> float:
        """Long-run average of the bits sent on the channel (s^-1)."""
        p = self.params
        per_frame = 8 * (self.n_vehicles * p.message_bytes("position"))
        per_usbl = 8 * (p.message_bytes("usbl_ping") + p.message_bytes("usbl_reply")
                        + p.message_bytes("usbl_fix") + p.usbl_message_bytes)
        return per_frame / self.frame + per_usbl / p.usbl_period + 8 * p.message_bytes("gd") / p.gd_period

    def load(self) -> float:
        """Channel load: fraction of the time the channel carries bits (bits/s over bit_rate)."""
        return self.bits_per_second() / self.params.bit_rate


def lowest_bit_rate(params: NetworkParameters, n_vehicles: int, tick: float,
                    upper: float = 1e6) -> float | None:
    """Lowest bit rate (bit/s, rounded up to 1 bit/s) at which the schedule still fits.

    The frame length only shrinks as the bit rate grows, so a bisection finds the threshold.
    None if it does not fit even at ``upper``.
    """
    import dataclasses

    def fits(b):
        q = dataclasses.replace(params, bit_rate=float(b))
        s = Schedule.__new__(Schedule)
        s.params, s.n_vehicles, s.tick = q, n_vehicles, tick
        s.slots, s.frame = Schedule._layout(q, n_vehicles, tick)
        return not s.problems()

    if not fits(upper):
        return None
    lo, hi = 1.0, float(upper)
    if fits(lo):
        return lo
    while hi - lo > 0.5:
        mid = 0.5 * (lo + hi)
        if fits(mid):
            hi = mid
        else:
            lo = mid
    return float(math.ceil(hi))


def scenario_max_distance(params: NetworkParameters, node_offsets: np.ndarray, surface_offset) -> float:
    """Largest distance between two nodes that a scenario allows (m).

    ``node_offsets`` are the vehicles' positions relative to the swarm centre (rows), taken from
    the model's initial configuration (the grasps are rigid, so they hold throughout);
    ``surface_offset`` is the surface vehicle's offset from G_d. The vehicles may deviate from
    G_d by ``range_margin`` (tracking lag, obstacle bends), so the bound is the larger of the
    largest vehicle-vehicle distance and ``|surface_offset| + max |node_offset| + range_margin``.
    """
    off = np.atleast_2d(np.asarray(node_offsets, float))
    pair = max((float(np.linalg.norm(a - b)) for a in off for b in off), default=0.0)
    reach = float(np.linalg.norm(surface_offset)) + float(np.max(np.linalg.norm(off, axis=1))) + params.range_margin
    return max(pair, reach)


def check_geometry(params: NetworkParameters, max_distance: float, where: str = "scenario") -> None:
    """Reject a geometry whose largest node distance exceeds the schedule's ``max_range``."""
    if max_distance > params.max_range + 1e-9:
        raise ScheduleError(TABLE_FILE, "max_range",
                            f"the {where} allows node distances up to {max_distance:.1f} m (incl. range_margin "
                            f"{params.range_margin:g} m), beyond max_range = {params.max_range:g} m, the range "
                            f"whose travel time ({params.max_range / params.sound_speed * 1e3:.0f} ms) the slots "
                            "are guarded for")


def n_vehicles_of(parameters) -> int:
    """Vehicle count the parameter tables are checked for at load: the paper's swarm (4 corner grasps).

    ``grasps.csv`` also holds the long-face grasps of the 6- and 8-vehicle layouts, so its row count is not
    the swarm size. A scenario that asks for another count gets its own schedule, checked (and rejected
    with a :class:`ScheduleError`) when its world is built, before anything simulates.
    """
    from study.parameters import N_PAPER_VEHICLES
    return N_PAPER_VEHICLES


def check_parameters(parameters) -> Schedule:
    """Load-time check: the schedule for the model's vehicles fits the bit rate (raises ScheduleError)."""
    return Schedule(parameters.network, n_vehicles_of(parameters), parameters.control.dt)


def channel_summary(parameters, n_vehicles: int | None = None) -> list[str]:
    """Lines for ``python -m study params``: the frame, the channel load and the lowest bit rate."""
    p = parameters.network
    n = n_vehicles_of(parameters) if n_vehicles is None else n_vehicles
    s = Schedule(p, n, parameters.control.dt)
    low = lowest_bit_rate(p, n, parameters.control.dt)
    lines = [
        f"  acoustic frame ({n} vehicles)   {s.frame:.1f} s at {p.bit_rate:g} bit/s (limit exchange_period "
        f"{p.exchange_period:g} s; half duplex {'on' if p.half_duplex else 'off'}; guard "
        f"{p.max_range / p.sound_speed * 1e3:.0f} ms for {p.max_range:g} m)",
        "  slots                         " + ", ".join(
            f"{sl.kind}{'' if sl.src < 0 else sl.src + 1}@{sl.start:.1f}+{sl.length:.1f}" for sl in s.slots),
        f"  channel load                  {s.bits_per_second():.0f} bit/s = {100 * s.load():.1f} % of {p.bit_rate:g} bit/s",
        f"  lowest bit rate that fits     {low:.0f} bit/s" if low is not None else
        "  lowest bit rate that fits     none up to 1e6 bit/s",
    ]
    return lines
