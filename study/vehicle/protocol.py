"""The message protocol a vehicle speaks: messages, its inbox and its outbox (sec. 2.2).
"""
from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass

import numpy as np

from study.parameters.network import _PING_KINDS, _SENDER, _check_kind

__all__ = [
    "Message",
    "Inbox",
    "Outbox",
]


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
