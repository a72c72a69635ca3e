"""The TDMA schedule (sec. 2.2), derived from the network table and the vehicle count: checked at
load, followed by each vehicle's protocol and by the simulated channel.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

from study.parameters.reader import ParameterError
from study.parameters.network import SURFACE, TABLE_FILE, NetworkParameters

__all__ = [
    "Event",
    "Slot",
    "Schedule",
    "check_slots",
    "check_parameters",
    "lowest_bit_rate",
]


# Relative tolerance used to place events that fall nominally on a step boundary.
_EVENT_EPS = 1e-9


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
    early, late : float
        Bounds (s) of how much earlier and later than ``start`` (surface clock) the transmission
        may really begin: the synchronisation error of the sender's schedule clock (and, for the
        USBL reply, the range-dependent arrival of the ping it answers). 0 for the surface
        vehicle's own slots: its clock is the reference of the schedule.
    """

    start: float
    length: float
    kind: str
    src: int
    dst: int | None
    airtime: float
    early: float = 0.0
    late: float = 0.0


def _ceil_tick(x: float, tick: float) -> float:
    return max(1, math.ceil(x / tick - 1e-9)) * tick


def _round_tick(x: float, tick: float) -> float:
    return round(x / tick) * tick


def check_slots(slots: Sequence[Slot], frame: float, max_range: float, sound_speed: float) -> list[str]:
    """Every pair of slots that could overlap at some receiver, for any geometry within ``max_range``
    and any clock error within the slots' ``early`` / ``late`` bounds.

    A transmission in slot ``a`` really starts at ``s_a + e_a`` with ``-early_a <= e_a <= late_a``
    (the sender's synchronisation error, see :class:`Schedule`); with airtime ``A`` it is heard at a
    node at distance ``d`` during ``[s_a + e_a + d/c, s_a + e_a + d/c + A]`` and the transmitter
    itself is busy during ``[s_a + e_a, s_a + e_a + A]`` (``d = 0``). A later slot ``b`` is heard
    from ``s_b + e_b + d'/c``. With ``0 <= d, d' <= max_range`` the worst case is ``d = max_range``,
    ``e_a = late_a`` for ``a`` and ``d' = 0``, ``e_b = -early_b`` for ``b``, so no reception of ``a``
    can meet one of ``b`` at any node (and no node listens while it sends) iff
    ``s_b - s_a >= late_a + A + max_range / c + early_b``. This is checked for every ordered pair
    of slots of one frame and of the next one (the frame repeats).

    Returns
    -------
    list of str
        One description per violation (empty: the schedule is collision-free).
    """
    travel = max_range / sound_speed
    problems = []
    for sa in slots:
        for sb in slots:
            if sb is sa:
                gap = frame                          # the same slot in the next frame
            else:
                gap = (sb.start - sa.start) % frame
                if gap <= 0:
                    gap = frame
            need = sa.late + sa.airtime + travel + sb.early
            if gap < need - 1e-9:
                problems.append(f"{sa.kind} of node {sa.src} at {sa.start:.3f} s (airtime {sa.airtime:.3f} s, "
                                f"up to {sa.late * 1e3:.0f} ms late) and {sb.kind} of node {sb.src} at "
                                f"{sb.start:.3f} s (up to {sb.early * 1e3:.0f} ms early): gap {gap:.3f} s < "
                                f"late + airtime + travel over {max_range:g} m + early = {need:.3f} s")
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
    3. ``usbl_reply``: the USBL vehicle's modem answers a fixed ``turnaround`` after the ping
       has reached it and been processed (it goes between the position slots, or after them);
    4. ``surface``: the surface vehicle's own slot (a 'usbl_fix' when one is pending, else a
       due 'gd', else silent), at the first slot boundary at which the reply can have reached the
       surface vehicle and been processed (between the position slots, or after them), so that the
       fix reaches the USBL vehicle before its position slot of the next frame, which relays it: with
       the surface slot at the end of the frame the fix arrived a few ms after that slot had been
       prepared and waited a whole frame (2 s more lag of every relayed fix on the default table).

    Clocks: beacon-synchronised TDMA. Slot times are on the surface vehicle's clock, the reference
    of the schedule. A vehicle keeps its slots on its own clock corrected by the last message it
    received from the surface vehicle (a 'gd' broadcast, or its 'usbl_fix'): the header stamp plus
    the known airtime, modem processing and travel time over the range it estimates
    (:class:`study.vehicle.protocol.ScheduleClock`). It stays silent until its first such beacon.
    Guards sized from the clock table alone were the other choice; they must cover the whole
    clock offset and the drift over the mission, which at ``clock_offset_sigma = 0.05 s`` and
    ``clock_drift_sigma = 3e-4`` is 3 sigma x (0.05 + 3e-4 x 150 s) = 0.29 s per node, up to twice
    that between two nodes: more than half a second added to each of the eight slots would push
    the frame past ``exchange_period`` and the USBL period, and the guard grows without bound with
    the mission length. With beacons the offset cancels and only what the beacon cannot remove
    enters the guard (:meth:`sync_error`):

    * the range to the surface vehicle that the vehicle does not know (it corrects with its depth,
      a lower bound of the slant range): up to ``max_range / sound_speed`` late;
    * the drift between two beacons, ``sync_coverage * sqrt(2) * clock_drift_sigma * T_b`` either
      way, with ``T_b = gd_period + 2 exchange_period`` the longest time between two G_d broadcasts
      (the surface slot gives a pending USBL fix priority, delaying a due G_d by up to a frame);
    * half the header stamp's resolution, either way.

    Every transmission is sent by the modem at its slot time on its own (corrected) clock, not
    rounded to the control tick. Each slot holds its ``late`` bound, the airtime of its longest
    message, the travel over ``max_range`` and the largest ``early`` bound, rounded up to the
    control tick (``tick``, the agents' Delta t); :func:`check_slots` proves the layout. The
    frame is as long as its slots: it grows with the number of vehicles and shrinks with the bit
    rate; nothing about the number of vehicles is fixed here.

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
    drift_sigma : float, default 0.0
        ``clock_drift_sigma`` of the sensor table (1), which sizes the drift term of the guard.

    Raises
    ------
    ScheduleError (a ParameterError)
        If the frame is longer than ``exchange_period`` (the longest frame allowed), or than the
        USBL or G_d period, or the slots could overlap (:func:`check_slots`); the message gives
        the numbers and the lowest bit rate that fits.
    ValueError
        If the USBL vehicle is not in the swarm.
    """

    def __init__(self, params: NetworkParameters, n_vehicles: int, tick: float, drift_sigma: float = 0.0):
        if int(n_vehicles) != n_vehicles or n_vehicles < 1:
            raise ValueError(f"n_vehicles must be an integer >= 1, got {n_vehicles!r}")
        if not 0 <= params.usbl_index < n_vehicles:
            raise ValueError(f"usbl_vehicle {params.usbl_vehicle} is not one of the "
                             f"{n_vehicles} vehicles")
        if not tick > 0:
            raise ValueError(f"tick must be > 0, got {tick!r}")
        if not (math.isfinite(drift_sigma) and drift_sigma >= 0):
            raise ValueError(f"drift_sigma must be finite and >= 0, got {drift_sigma!r}")
        self.params = params
        self.n_vehicles = int(n_vehicles)
        self.tick = float(tick)
        self.drift_sigma = float(drift_sigma)
        self.slots, self.frame, self.turnaround = self._layout(params, self.n_vehicles, self.tick, self.drift_sigma)
        problems = self.problems()
        if problems:
            lowest = lowest_bit_rate(params, self.n_vehicles, self.tick, drift_sigma=self.drift_sigma)
            low = f"{lowest:.0f} bit/s" if lowest is not None else "none up to 1e6 bit/s"
            raise ScheduleError(TABLE_FILE, "bit_rate",
                                f"the schedule for {self.n_vehicles} vehicles does not fit at bit_rate = "
                                f"{params.bit_rate:g} bit/s: " + "; ".join(problems)
                                + f"; lowest bit rate that fits: {low}")

    @staticmethod
    def beacon_interval(p: NetworkParameters) -> float:
        """Longest time (s) between two G_d broadcasts: ``gd_period`` plus two frames of the longest
        allowed (``exchange_period``): the first free surface slot after a due time, which a pending
        USBL fix may take."""
        return p.gd_period + 2.0 * p.exchange_period

    @staticmethod
    def sync_error(p: NetworkParameters, drift_sigma: float) -> tuple[float, float]:
        """``(early, late)`` bounds (s) of a vehicle's send time against its slot on the surface clock
        (see the class notes): drift between beacons and half the stamp resolution either way, plus
        the unknown part of the range (up to ``max_range / sound_speed``) late."""
        drift = p.sync_coverage * math.sqrt(2.0) * drift_sigma * Schedule.beacon_interval(p)
        either = drift + 0.5 * p.stamp_resolution
        return either, either + p.max_range / p.sound_speed

    @staticmethod
    def _layout(p: NetworkParameters, n: int, tick: float, drift_sigma: float = 0.0
                ) -> tuple[list[Slot], float, float]:
        travel = p.max_range / p.sound_speed
        early_v, late_v = Schedule.sync_error(p, drift_sigma)
        k = p.usbl_index
        slots: list[Slot] = []
        t = 0.0

        def add(kind, src, dst, air, early, late):
            nonlocal t
            length = _ceil_tick(late + air + travel + early_v, tick)
            slots.append(Slot(_round_tick(t, tick), length, kind, src, dst, air, early, late))
            t = _round_tick(t + length, tick)

        ping_air = p.airtime("usbl_ping")
        add("usbl_ping", SURFACE, k, ping_air, 0.0, 0.0)
        # the reply leaves the transponder a fixed turnaround after the ping has been received and
        # processed; at least one tick so the world's modem sends it after it sees the ping, and no
        # earlier than the first slot boundary at which the ping has arrived at zero range
        reply_earliest = _ceil_tick(ping_air + p.processing_delay + tick, tick)
        # the ping arrives between zero range and max_range: the reply leaves up to travel later,
        # plus the drift of the transponder's clock over the turnaround
        reply_late = travel + p.sync_coverage * drift_sigma * reply_earliest

        reply_air = p.airtime("usbl_reply")
        surface_air = max(p.airtime("usbl_fix"), p.airtime("gd"))
        reply_start = surface_earliest = None
        surface_done = False

        def reply():
            nonlocal reply_start, surface_earliest
            reply_start = t
            add("usbl_reply", k, SURFACE, reply_air, 0.0, reply_late)
            # the fix can go once the reply has reached the surface vehicle from max_range and been processed,
            # one tick before the slot (the surface vehicle prepares the coming control period's slots)
            surface_earliest = _ceil_tick(reply_start + reply_late + reply_air + travel + p.processing_delay + tick,
                                          tick)

        def surface():
            nonlocal surface_done
            add("surface", SURFACE, None, surface_air, 0.0, 0.0)
            surface_done = True

        for i in range(n):
            if reply_start is None and t >= reply_earliest - 1e-9:
                reply()
            if reply_start is not None and not surface_done and t >= surface_earliest - 1e-9:
                surface()
            air = p.airtime_of(p.position_fix_bytes if i == k else p.message_bytes("position"))
            add("position", i, None, air, early_v, late_v)
        if reply_start is None:
            t = max(t, reply_earliest)
            reply()
        if not surface_done:
            t = max(t, surface_earliest)
            surface()
        turnaround = reply_start - ping_air - p.processing_delay
        return slots, t, turnaround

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
        frames, lo, hi = self._window(t_prev, t)
        slots = self.__dict__.get("_slot_rows")
        if slots is None:                 # per slot: start, Event fields, whether it needs a USBL frame
            slots = [(sl.start, sl.kind, sl.src, sl.dst, sl.kind in ("usbl_ping", "usbl_reply")) for sl in self.slots]
            self._slot_rows = slots
        usbl_frames = self.__dict__.setdefault("_usbl_frames", {})
        for m in frames:
            usbl = usbl_frames.get(m)
            if usbl is None:
                usbl = usbl_frames[m] = self._usbl_frame(m)
            t0 = m * F
            for start, kind, src, dst, needs_usbl in slots:
                if needs_usbl and not usbl:
                    continue
                te = t0 + start
                if lo < te <= hi:
                    out.append(Event(te, kind, src, dst))
        return out

    def count_due(self, kind: str, src: int, t_prev: float | None, t: float) -> int:
        """Number of ``kind`` events sent by ``src`` in ``(t_prev, t]`` (:meth:`times_due`)."""
        return len(self.times_due(kind, src, t_prev, t))

    def times_due(self, kind: str, src: int, t_prev: float | None, t: float) -> list[float]:
        """Slot times (surface clock, s) of the ``kind`` events sent by ``src`` in ``(t_prev, t]``, in
        order: those of :meth:`due_timed`, with the same frame window and comparisons, of one slot
        kind that needs no USBL frame."""
        starts = self.__dict__.setdefault("_starts", {})
        key = (kind, src)
        if key not in starts:
            if kind in ("usbl_ping", "usbl_reply"):
                raise ValueError(f"times_due: {kind!r} slots depend on the USBL frames; use due_timed")
            starts[key] = [sl.start for sl in self.slots if sl.kind == kind and sl.src == src]
        F = self.frame
        frames, lo, hi = self._window(t_prev, t)
        return [m * F + start for m in frames for start in starts[key] if lo < m * F + start <= hi]

    def _window(self, t_prev: float | None, t: float) -> tuple[range, float, float]:
        """Frames that may hold events in ``(t_prev, t]`` and the two bounds an event time is compared with
        (each widened by the event tolerance)."""
        F = self.frame
        m_lo = 0 if t_prev is None else max(0, math.floor(t_prev / F + _EVENT_EPS) - 1)
        m_hi = math.floor(t / F + _EVENT_EPS)
        hi = t + _EVENT_EPS * max(1.0, abs(t))
        lo = -math.inf if t_prev is None else t_prev + _EVENT_EPS * max(1.0, abs(t_prev))
        return range(m_lo, m_hi + 1), lo, hi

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
                    upper: float = 1e6, drift_sigma: float = 0.0) -> float | None:
    """Lowest whole bit rate (bit/s) at which the schedule still fits.

    The frame length only shrinks as the bit rate grows, so a bisection finds the threshold.
    None if it does not fit even at ``upper``.
    """
    import dataclasses

    def fits(b):
        q = dataclasses.replace(params, bit_rate=float(b))
        s = Schedule.__new__(Schedule)
        s.params, s.n_vehicles, s.tick, s.drift_sigma = q, n_vehicles, tick, drift_sigma
        s.slots, s.frame, s.turnaround = Schedule._layout(q, n_vehicles, tick, drift_sigma)
        return not s.problems()

    hi = int(math.ceil(upper))
    if not fits(hi):
        return None
    lo = 1
    if fits(lo):
        return float(lo)
    while hi - lo > 1:              # on whole bit rates: lo never fits, hi always does
        mid = (lo + hi) // 2
        if fits(mid):
            hi = mid
        else:
            lo = mid
    return float(hi)


def n_vehicles_of(parameters) -> int:
    """Vehicle count the parameter tables are checked for at load: the paper's swarm (4 corner grasps).

    ``grasps.csv`` also holds the long-face grasps of the 6- and 8-vehicle layouts, so its row count is not
    the swarm size. A scenario that asks for another count gets its own schedule, checked (and rejected
    with a :class:`ScheduleError`) when its world is built, before anything simulates.
    """
    from study.parameters.bounds import N_PAPER_VEHICLES
    return N_PAPER_VEHICLES


def check_parameters(parameters) -> Schedule:
    """Load-time check: the schedule for the model's vehicles fits the bit rate (raises ScheduleError)."""
    return Schedule(parameters.network, n_vehicles_of(parameters), parameters.control.dt,
                    drift_sigma=parameters.sensors.clock_drift_sigma)
