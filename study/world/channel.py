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
``[t, t + airtime]`` (``airtime = preamble_time + acquisition_time + 8 * size_bytes / bit_rate``)
and is heard at
every other node ``r`` during ``[t + d/c, t + d/c + airtime]``, ``d = |p_r - p_s|``,
``c = sound_speed``, with the positions taken at the send time (the nodes move by
millimetres during the flight). An addressed copy is handed to the receiver's
software ``processing_delay`` after its last bit, i.e. at::

    t + |p_r - p_s| / sound_speed + airtime + processing_delay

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

Clocks. One clock domain per node. Every message carries the sender's local clock
at the send time in its header (``Message.stamp``, rounded to ``stamp_resolution``)
and the receiver's local clock at its delivery (``Message.t_received``, what the
receiving modem stamps); each node's queue is keyed by its own clock and popped with
it. True (world) times stay in the log. A request posted with a send time on the
sender's clock (``Outbox.post(..., at=)``, the modem's slot) is transmitted at the
true time that clock reads it (see :class:`study.world.sensors.Clock`); the
positions are those given to :meth:`AcousticNetwork.flush` (the control period's,
at most one period earlier: millimetres at the vehicles' speeds).

Payloads are stored as float32 values (the encoding whose size the table
declares: see ``params/network.csv``), converted back to float64, and made
read-only.
"""
from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from typing import Callable, NamedTuple, Sequence

import numpy as np

from study.parameters.network import (
    _FLOAT_DTYPES,
    SENDER,
    SURFACE,
    TABLE_FILE,
    NetworkParameters,
    check_kind,
)
from study.parameters.schedule import (
    Schedule,
    ScheduleError,
    lowest_bit_rate,
    n_vehicles_of,
)
from study.vehicle.protocol import Inbox, Message, Outbox, pop_arrived

__all__ = [
    "LogRecord",
    "Bandwidth",
    "AcousticNetwork",
    "scenario_max_distance",
    "channel_summary",
]


# Intervals that merely touch (one ends as the next begins) do not overlap.
_OVERLAP_EPS = 1e-9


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
                 clock: Callable[[int, float], float] | None = None,
                 true_time: Callable[[int, float], float] | None = None, faults=None):
        if int(n_vehicles) != n_vehicles or n_vehicles < 1:
            raise ValueError(f"n_vehicles must be an integer >= 1, got {n_vehicles!r}")
        if not 0 <= params.usbl_index < n_vehicles:
            raise ValueError(f"usbl_vehicle {params.usbl_vehicle} is not one of the "
                             f"{n_vehicles} vehicles")
        self.n_vehicles = int(n_vehicles)
        self.params = params
        self._rng = rng
        self._clock = clock if clock is not None else (lambda node, t: t)
        self._true_time = true_time if true_time is not None else (lambda node, local: local)
        #: injected faults (study.world.faults.FaultInjector) or None: ``mute(t, node)`` and ``deaf(t, node)``
        #: say why a node cannot transmit or receive (cause 'fault: ...' in the log, event 'loss')
        self._faults = faults
        # copies in flight to each vehicle, keyed by its clock: the network's own, never the agent's
        self._queues: list[list] = [[] for _ in range(self.n_vehicles)]
        # copies that have arrived (moved by release): the only queue a vehicle's inbox holds
        self._arrived: list[list] = [[] for _ in range(self.n_vehicles)]
        self._transponder_queues: list[list] = [[] for _ in range(self.n_vehicles)]
        self._surface_queue: list = []
        self._requests: list[deque] = [deque() for _ in range(self.n_vehicles)]
        self._inboxes = [Inbox(q) for q in self._arrived]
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
        if p.shape != (3,) or not all(map(math.isfinite, p.tolist())):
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
        check_kind(kind)
        if SENDER[kind] == "surface":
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
        if data.size > p.capacity(kind) or not all(map(math.isfinite, data.tolist())):
            raise ValueError(f"{kind!r} payload must hold at most {p.capacity(kind)} "
                             f"finite values, got {data!r}")
        data = data.astype(_FLOAT_DTYPES[p.float_bytes]).astype(float)
        data.setflags(write=False)
        size = p.size_of(kind, data.size)
        air = p.airtime_of(size)
        msg_id = next(self._ids)
        stamp = float(self._clock(src, t))
        if p.stamp_resolution > 0:                     # the header's integer count of the sender's clock
            stamp = round(stamp / p.stamp_resolution) * p.stamp_resolution
        nan = float("nan")
        self.log.append(LogRecord("send", t, kind, src, dst, None, size, nan, False, msg_id, t))
        p_src = self._position(positions, src)
        mute = self._faults.mute(t, src) if self._faults is not None else None
        if mute:                        # nothing leaves the sender's modem: no copy, no channel time
            for r in self.receivers(src, dst):
                self._rng.random()      # the loss draw all the same: the stream does not shift
                v = self._position(positions, r) - p_src
                delay = p.delay(kind, math.sqrt(float(v @ v)), size)
                self.log.append(LogRecord("loss", t + delay, kind, src, dst, r, size, delay, True, msg_id, t, mute))
            return []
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
            v = self._position(positions, r) - p_src
            distance = math.sqrt(float(v @ v))            # np.linalg.norm's arithmetic, without its overhead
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
                deaf = self._faults.deaf(t_arr, r) if self._faults is not None and not cause else None
                if deaf:                # the receiver's modem is out: the copy is lost (it still occupies the water)
                    cause = deaf
                event = "deliver" if not cause else ("loss" if cause == "random" or cause.startswith("fault")
                                                     else "collision")
                idx = len(self.log)
                self.log.append(LogRecord(event, t_arr, kind, src, dst, r, size, delay, bool(cause),
                                          msg_id, t, cause))
                if not cause:
                    t_local = float(self._clock(r, t_arr))          # the receiver's modem stamps its own clock
                    msg = Message(kind, src, dst, data, size, msg_id, stamp, t_local)
                    entry = [t_local, next(self._seq), msg, True]
                    heapq.heappush(self._queue_of(kind, r), entry)
                    out.append(msg)
            if duplex:
                self._rx[r].append([start, end, msg_id, kind, src, entry, idx])
        return out

    def relay(self, t: float, src: int, payload, positions: PositionSource) -> list[Message]:
        """Broadcast a 'relay_fix' from vehicle ``src`` (shortcut of :meth:`send`)."""
        return self.send(t, src, None, "relay_fix", payload, positions)

    def flush(self, t: float, positions: PositionSource) -> list[Message]:
        """Send every request posted to the vehicles' outboxes: at time ``t``, or at the true time
        the sender's clock reads the request's send time if that is later.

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
                kind, dst, payload, at = q.popleft()
                t_send = t if at is None else max(float(t), float(self._true_time(src, at)))
                out.extend(self.send(t_send, src, dst, kind, payload, positions))
        return out

    def collisions(self) -> int:
        """Number of addressed copies lost to collisions (overlap or half duplex) so far."""
        return sum(1 for r in self.log if r.event == "collision")

    def release(self, t: float) -> None:
        """Hand every copy that has arrived by true time ``t`` to its vehicle's inbox.

        A copy in flight stays in the network's own queue, which no inbox references: an agent can
        reach a message only once it has arrived (on the receiver's clock at ``t``). A copy that has
        arrived is final: any later transmission starts at or after ``t`` and can no longer overlap
        a reception that ended by then. The world calls this before the agents' step.
        """
        for i, (q, box) in enumerate(zip(self._queues, self._arrived)):
            local = float(self._clock(i, t))
            while q and q[0][0] <= local:
                entry = heapq.heappop(q)
                if entry[3]:                                    # not destroyed by a collision
                    heapq.heappush(box, [entry[0], entry[1], entry[2], True])

    def deliver(self, t: float) -> dict[int, list[Message]]:
        """Pop every message arrived by ``t``, per receiver.

        Parameters
        ----------
        t : float
            Current true time (s); each queue is released and popped with its vehicle's clock at ``t``.

        Returns
        -------
        dict int -> list of Message
            Every vehicle index (empty list if nothing is due), messages in
            arrival order. This drains the same queues as the inboxes: a message
            is returned once, by whichever is called first.
        """
        self.release(t)
        return {i: pop_arrived(q, float(self._clock(i, t))) for i, q in enumerate(self._arrived)}

    def in_flight(self) -> int:
        """Number of message copies sent but not yet popped (in flight, or arrived and not yet read)."""
        return sum(1 for qs in (self._queues, self._arrived) for q in qs for e in q if e[3])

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


def channel_summary(parameters, n_vehicles: int | None = None) -> list[str]:
    """Lines for ``python -m study params``: the frame, the channel load and the lowest bit rate."""
    p = parameters.network
    n = n_vehicles_of(parameters) if n_vehicles is None else n_vehicles
    drift = parameters.sensors.clock_drift_sigma
    s = Schedule(p, n, parameters.control.dt, drift_sigma=drift)
    low = lowest_bit_rate(p, n, parameters.control.dt, drift_sigma=drift)
    early, late = Schedule.sync_error(p, drift)
    lines = [
        f"  acoustic frame ({n} vehicles)   {s.frame:.1f} s at {p.bit_rate:g} bit/s (limit exchange_period "
        f"{p.exchange_period:g} s; half duplex {'on' if p.half_duplex else 'off'}; guard "
        f"{p.max_range / p.sound_speed * 1e3:.0f} ms for {p.max_range:g} m)",
        f"  airtime overhead              {p.overhead_time * 1e3:.0f} ms per message (preamble "
        f"{p.preamble_time * 1e3:.0f} ms + acquisition {p.acquisition_time * 1e3:.0f} ms)",
        f"  beacon synchronisation        a vehicle sends up to {early * 1e3:.1f} ms early / {late * 1e3:.1f} ms late "
        f"(drift {drift:g} over {Schedule.beacon_interval(p):g} s between beacons, k = {p.sync_coverage:g}); "
        f"USBL turnaround {s.turnaround:.2f} s",
        "  slots                         " + ", ".join(
            f"{sl.kind}{'' if sl.src < 0 else sl.src + 1}@{sl.start:.1f}+{sl.length:.1f}" for sl in s.slots),
        f"  channel load                  {s.bits_per_second():.0f} bit/s = {100 * s.load():.1f} % of {p.bit_rate:g} bit/s",
        f"  lowest bit rate that fits     {low:.0f} bit/s" if low is not None else
        "  lowest bit rate that fits     none up to 1e6 bit/s",
    ]
    return lines
