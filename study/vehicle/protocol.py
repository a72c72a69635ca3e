"""The message protocol a vehicle speaks: messages, its inbox and its outbox (sec. 2.2).
"""
from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass

import numpy as np

from study.parameters.network import PING_KINDS, SENDER, check_kind

__all__ = [
    "Message",
    "Inbox",
    "Outbox",
    "ScheduleClock",
]


# --------------------------------------------------------------------------- messages
@dataclass(frozen=True, eq=False)
class Message:
    """One receiver's copy of an acoustic message: what its header carries and what its own modem
    measured on reception. No true (world) time is in it: the world's log keeps those.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS` (header).
    src : int
        Sender (header): vehicle index, or :data:`SURFACE` (-1) for the surface vehicle.
    dst : int or None
        Addressee as sent (header; None for a broadcast).
    payload : numpy.ndarray
        Read-only float64 array (values rounded to float32, the encoding).
    size_bytes : int
        Header plus payload bytes (the receiving modem knows the length it decoded).
    msg_id : int
        Sequence number of the transmission (header), shared by every copy.
    stamp : float
        Header time stamp: the sender's own clock at the send time (s), rounded to the stamp
        resolution of the table.
    t_received : float
        The receiving modem's own clock (s) when it handed the message over (last bit decoded
        and processed): the only time of the receiver's clock domain in the message.
    """

    kind: str
    src: int
    dst: int | None
    payload: np.ndarray
    size_bytes: int
    msg_id: int = -1
    stamp: float = float("nan")
    t_received: float = float("nan")


class ScheduleClock:
    """A vehicle's estimate of the surface vehicle's clock, the reference of the TDMA schedule
    (beacon-synchronised TDMA, :class:`study.parameters.schedule.Schedule`).

    Every message from the surface vehicle is a beacon: its header stamp is the surface clock at
    the send time; adding the known airtime of its size, the modem processing and the travel
    time over the range the vehicle estimates gives the surface clock at the reception, which the
    own modem stamped on the own clock (``t_received``). The difference is the correction from
    the own clock to the surface clock, renewed at every beacon. The error that remains (the part
    of the range the vehicle does not know, the drift since the beacon, the stamp resolution) is
    what the schedule's guard is sized for.

    Parameters
    ----------
    network : NetworkParameters
    """

    def __init__(self, network):
        self._p = network
        self.correction: float | None = None      #: surface clock minus own clock (s), None before a beacon
        self.last_beacon: float | None = None     #: own clock at the last beacon (s)

    @property
    def synchronised(self) -> bool:
        """Whether a beacon has been received."""
        return self.correction is not None

    def beacon(self, m: Message, range_estimate: float) -> None:
        """Renew the correction from message ``m`` of the surface vehicle, received over about
        ``range_estimate`` metres (a lower bound of the slant range, e.g. the own depth)."""
        p = self._p
        delay = p.airtime_of(m.size_bytes) + p.processing_delay + max(0.0, float(range_estimate)) / p.sound_speed
        self.correction = float(m.stamp) + delay - float(m.t_received)
        self.last_beacon = float(m.t_received)

    def schedule_time(self, local: float) -> float:
        """The surface clock (s) at own clock ``local``."""
        return float(local) + self.correction

    def local_time(self, schedule_time: float) -> float:
        """The own clock (s) at surface clock ``schedule_time``."""
        return float(schedule_time) - self.correction


def pop_arrived(heap: list, t: float) -> list[Message]:
    """Remove and return the live messages of ``heap`` received by ``t`` (the receiver's clock), oldest
    first: the one reader of the arrival heaps of the inboxes and of the network's in-flight queues."""
    # heap entries are [t_received (receiver's clock), seq, Message, alive]; a copy destroyed by a later
    # overlapping transmission is marked not alive and skipped
    out = []
    while heap and heap[0][0] <= t:
        entry = heapq.heappop(heap)
        if entry[3]:
            out.append(entry[2])
    return out


class Inbox:
    """A vehicle's view of the network: its own incoming queue and nothing else.

    The only state is the vehicle's own queue of messages that have *arrived*; the inbox
    has no reference to the network, to the true positions, to the messages still in flight
    (the network keeps those in its own queue and moves each here once it has arrived,
    :meth:`study.world.channel.AcousticNetwork.release`) or to any other queue.

    Parameters
    ----------
    queue : list
        The vehicle's heap of ``(t_received, seq, Message, alive)`` keyed by the vehicle's own clock,
        which the network fills with arrived copies. (The world's own readers, the USBL transponder
        and the surface vehicle, use this class over their in-flight queues.)
    """

    def __init__(self, queue: list):
        self._queue = queue

    def pop_due(self, t: float) -> list[Message]:
        """Remove and return this vehicle's messages arrived by ``t``, oldest first.

        Parameters
        ----------
        t : float
            Current time (s) on the vehicle's own clock.

        Returns
        -------
        list of Message
            In arrival order (ties in send order); each message is returned once.
        """
        return pop_arrived(self._queue, t)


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

    def post(self, kind: str, payload, dst: int | None = None, at: float | None = None) -> None:
        """Request the transmission of a message ('position' or 'relay_fix').

        Parameters
        ----------
        kind : str
            'relay_fix' (the USBL vehicle forwarding its fix) or 'position'.
        payload : array_like of float
            Message contents, at most ``payload_capacity(kind)`` values.
        dst : int or None, default None
            Addressee vehicle, or None for a broadcast to every other vehicle.
        at : float or None, default None
            Send time on the vehicle's own clock (s): the modem transmits when its clock reads it
            (its slot), or at once if that has passed; None: at once.
        """
        check_kind(kind)
        if kind in PING_KINDS:
            raise ValueError(f"{kind!r} is a modem signal; the world sends it, not the agent")
        if SENDER[kind] != "vehicle":
            raise ValueError(f"a vehicle cannot send {kind!r} messages")
        self._queue.append((kind, dst, np.array(payload, dtype=float, copy=True), None if at is None else float(at)))
