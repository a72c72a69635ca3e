"""Acoustic network: parameter table, schedule, timing, losses, inbox isolation, bandwidth."""
from __future__ import annotations

import gc

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from study.parameters.network import (
    KINDS,
    SCHEMA,
    SURFACE,
    TABLE_FILE,
    NetworkParameters,
    load_network_parameters,
)
from study.world.channel import AcousticNetwork
from study.vehicle.protocol import Inbox, Message, Outbox
from study.parameters.schedule import Schedule, check_slots, lowest_bit_rate
from study.parameters import ParameterError, read_symbol_table
from study.paths import PARAMS_DIR

N = 4


@pytest.fixture(scope="module")
def net_params() -> NetworkParameters:
    return NetworkParameters.from_values(read_symbol_table(PARAMS_DIR / TABLE_FILE, SCHEMA))


def lossy(p: NetworkParameters, loss: float) -> NetworkParameters:
    return dataclasses.replace(p, packet_loss=loss)


def ideal(p: NetworkParameters) -> NetworkParameters:
    """The channel without the half-duplex rule, for tests that send overlapping messages on purpose."""
    return dataclasses.replace(p, half_duplex=0)


# Vehicles on a line 10 m apart at 20 m depth, the surface vehicle above vehicle 0.
POSITIONS = np.array([[0.0, 0.0, 20.0], [10.0, 0.0, 20.0], [20.0, 0.0, 20.0],
                      [30.0, 0.0, 20.0], [0.0, 0.0, 0.0]])


# --------------------------------------------------------------------------- table
def test_table_loads_and_values(net_params):
    p = net_params
    assert p.exchange_period >= 1.0          # the paper's 1 s cannot hold on a half-duplex channel
    assert p.half_duplex == 1
    assert 5.0 <= p.usbl_period <= 10.0
    assert p.gd_period > p.exchange_period
    assert p.usbl_vehicle == 1 and p.usbl_index == 0
    assert p.packet_loss == 0.0
    assert 0.1 <= p.processing_delay <= 0.5
    assert p.bit_rate <= 13900.0
    assert load_network_parameters() == p


def test_table_sources_never_claim_a_paper_table():
    import csv

    with open(PARAMS_DIR / TABLE_FILE, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["symbol"] for r in rows} == set(SCHEMA)
    for r in rows:
        assert r["source"].strip()
        assert not r["source"].lower().startswith("paper table")


def test_from_values_rejects_bad_values(net_params):
    values = dataclasses.asdict(net_params)
    with pytest.raises(ParameterError, match="packet_loss"):
        NetworkParameters.from_values({**values, "packet_loss": 1.0})
    with pytest.raises(ParameterError, match="header_bytes"):
        NetworkParameters.from_values({**values, "header_bytes": 2.5})
    missing = dict(values)
    del missing["bit_rate"]
    with pytest.raises(ParameterError, match="bit_rate"):
        NetworkParameters.from_values(missing)
    with pytest.raises(ParameterError, match="unknown"):
        NetworkParameters.from_values({**values, "foo": 1.0})


# --------------------------------------------------------------------------- schedule
TICK = 0.1


def test_schedule_one_slot_per_vehicle_vehicle_one_first(net_params):
    for n in (4, 6, 8):
        s = Schedule(net_params, n, TICK)
        pos = [sl for sl in s.slots if sl.kind == "position"]
        assert [sl.src for sl in pos] == list(range(n)), f"{n} vehicles: one slot each, vehicle 1 first"
        kinds = [sl.kind for sl in s.slots]
        assert kinds.count("surface") == 1 and kinds.count("usbl_ping") == 1 and kinds.count("usbl_reply") == 1
        for sl in s.slots:      # aligned with the control tick
            assert sl.start / TICK == pytest.approx(round(sl.start / TICK), abs=1e-9), sl
            assert sl.length / TICK == pytest.approx(round(sl.length / TICK), abs=1e-9), sl
        assert s.frame == pytest.approx(sum(sl.length for sl in s.slots))
    assert Schedule(net_params, 8, TICK).frame > Schedule(net_params, 4, TICK).frame


def test_schedule_events_each_frame_and_usbl_every_period(net_params):
    p = net_params
    s = Schedule(p, N, TICK)
    F = s.frame
    events = s.due_timed(None, 60.0)
    pos = [e for e in events if e.kind == "position"]
    n_frames = math.floor(60.0 / F + 1e-9)
    for m in range(n_frames):
        chunk = [e for e in pos if m * F - 1e-9 <= e.t < (m + 1) * F - 1e-9]
        assert [e.src for e in chunk] == list(range(N)), f"frame {m}"
    pings = [e for e in events if e.kind == "usbl_ping"]
    replies = [e for e in events if e.kind == "usbl_reply"]
    assert len(pings) == math.floor((60.0 - p.usbl_offset) / p.usbl_period) + 1
    assert len(pings) - 1 <= len(replies) <= len(pings)      # the last reply may fall after 60 s
    # one ping per USBL period, in the frame that holds the due time
    for j, e in enumerate(pings):
        due = p.usbl_offset + j * p.usbl_period
        assert due - F < e.t <= due + F, (j, e.t)
    surface = [e for e in events if e.kind == "surface"]
    assert all(e.src == SURFACE for e in surface) and len(surface) >= n_frames


def test_schedule_steps_give_each_event_once(net_params):
    s = Schedule(net_params, N, TICK)
    stepped = list(s.due(None, 0.0))
    for k in range(1, 301):
        stepped += s.due((k - 1) * TICK, k * TICK)  # float steps, events on boundaries
    whole = s.due(None, 300 * TICK)
    assert stepped == whole
    assert s.due(3.0, 3.0) == []
    t1 = s.next_slot(1, 0.0)
    assert ("position", 1) in s.due(t1 - TICK, t1)
    assert ("position", 1) not in s.due(t1, t1 + TICK)


def test_schedule_next_slot_and_checks(net_params):
    s = Schedule(net_params, N, TICK)
    t1 = s.next_slot(1, 0.0)
    assert s.next_slot(1, t1) == pytest.approx(t1)
    assert s.next_slot(1, t1 + 0.05) == pytest.approx(t1 + s.frame)
    with pytest.raises(ParameterError, match="bit_rate"):
        Schedule(dataclasses.replace(net_params, bit_rate=100.0), N, TICK)
    with pytest.raises(ValueError, match="usbl_vehicle"):
        Schedule(dataclasses.replace(net_params, usbl_vehicle=5), N, TICK)


def test_analytic_check_is_clean_for_default_and_catches_a_constructed_overlap(net_params):
    p = net_params
    for n in (4, 6, 8):
        s = Schedule(p, n, TICK)
        assert check_slots(s.slots, s.frame, p.max_range, p.sound_speed) == [], f"{n} vehicles"
    s = Schedule(p, N, TICK)
    # move vehicle 2's slot onto the end of vehicle 1's: the guard for max_range is gone
    slots = list(s.slots)
    i1 = next(i for i, sl in enumerate(slots) if sl.kind == "position" and sl.src == 1)
    prev = slots[i1 - 1]
    slots[i1] = slots[i1]._replace(start=prev.start + prev.airtime)
    problems = check_slots(slots, s.frame, p.max_range, p.sound_speed)
    assert problems and any("gap" in x for x in problems), problems


def test_schedule_that_does_not_fit_the_bit_rate_is_rejected_at_load_with_numbers(tmp_path):
    import shutil

    from study.parameters import load_parameters

    folder = tmp_path / "params"
    shutil.copytree(PARAMS_DIR, folder)
    path = folder / TABLE_FILE
    text = path.read_text().splitlines()
    text = [("bit_rate,300," + line.split(",", 2)[2]) if line.startswith("bit_rate,") else line for line in text]
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ParameterError) as info:
        load_parameters(folder)
    msg = str(info.value)
    assert "network.csv" in msg and "bit_rate" in msg, msg
    assert "300 bit/s" in msg and "exchange_period" in msg, msg
    assert "lowest bit rate that fits" in msg, msg
    low = lowest_bit_rate(load_network_parameters(PARAMS_DIR), N, TICK)
    assert f"{low:.0f} bit/s" in msg, msg


def test_lowest_bit_rate_is_the_threshold(net_params):
    low = lowest_bit_rate(net_params, N, TICK)
    assert low is not None and low < net_params.bit_rate
    Schedule(dataclasses.replace(net_params, bit_rate=low), N, TICK)
    with pytest.raises(ParameterError):
        Schedule(dataclasses.replace(net_params, bit_rate=low - 1.0), N, TICK)


def test_schedule_is_collision_free_on_the_simulated_channel_for_random_geometries(net_params):
    """Every scheduled message of 60 s, sent through the half-duplex channel with nodes placed at
    random within max_range of each other (positions redrawn at every send): no collision."""
    p = net_params
    rng = np.random.default_rng(5)
    for n in (4, 8):
        s = Schedule(p, n, TICK)
        net = AcousticNetwork(n, p, np.random.default_rng(1))
        half = p.max_range / 2 / math.sqrt(3)      # nodes in a cube of diagonal max_range

        for e in s.due_timed(None, 60.0):
            pos = rng.uniform(-half, half, size=(n + 1, 3))
            if e.kind == "position":
                values = p.capacity("position") if e.src == p.usbl_index else 3      # with a relayed fix
                net.send(e.t, e.src, None, "position", np.zeros(values), pos)
            elif e.kind == "usbl_ping":
                net.send(e.t, SURFACE, p.usbl_index, "usbl_ping", [], pos)
            elif e.kind == "usbl_reply":
                net.send(e.t, p.usbl_index, SURFACE, "usbl_reply", [], pos)
            else:
                net.send(e.t, SURFACE, None, "gd", np.zeros(6), pos)
        df = net.log_frame()
        assert (df.event == "collision").sum() == 0, df[df.event == "collision"].head()
        assert (df.event == "deliver").sum() > 0


def test_deliberate_overlap_collides_both_messages_and_logs_the_cause(net_params, rng):
    p = net_params
    net = AcousticNetwork(N, p, rng)
    # vehicles 0 and 2 broadcast at the same time: at vehicle 1 (10 m from both) the two receptions
    # overlap completely, so both copies are lost there
    net.send(1.0, 0, None, "position", [1, 2, 3], POSITIONS)
    net.send(1.0, 2, None, "position", [4, 5, 6], POSITIONS)
    df = net.log_frame()
    at1 = df[(df.receiver == 1) & (df.event != "send")]
    assert list(at1.event) == ["collision", "collision"], at1
    assert at1.lost.all()
    causes = list(at1.cause)
    assert "overlap with msg 1" in causes[0] and "overlap with msg 0" in causes[1], causes
    assert net.deliver(10.0)[1] == [], "a collided copy must never reach the receiver"
    # vehicle 0 is transmitting while vehicle 2's message reaches it (20 m: 13 ms < airtime): half duplex
    at0 = df[(df.receiver == 0) & (df.event != "send")]
    assert list(at0.event) == ["collision"] and "half_duplex" in at0.cause.iloc[0], at0
    # the same traffic on the ideal channel (half_duplex = 0) arrives
    ideal = AcousticNetwork(N, dataclasses.replace(p, half_duplex=0), np.random.default_rng(0))
    ideal.send(1.0, 0, None, "position", [1, 2, 3], POSITIONS)
    ideal.send(1.0, 2, None, "position", [4, 5, 6], POSITIONS)
    assert len(ideal.deliver(10.0)[1]) == 2
    assert (ideal.log_frame().event == "collision").sum() == 0


def test_late_overlap_destroys_an_earlier_copy_in_flight(net_params, rng):
    p = net_params
    net = AcousticNetwork(N, p, rng)
    (first,) = net.send(0.0, 0, 3, "position", [1, 2, 3], POSITIONS)   # 30 m: heard at 3 from 20 ms
    air = p.airtime("position")
    net.send(0.5 * air, 2, 3, "position", [4, 5, 6], POSITIONS)        # 10 m: overlaps it at vehicle 3
    net.release(10.0)
    assert net.inbox(3).pop_due(10.0) == []
    df = net.log_frame()
    assert set(df[df.receiver == 3].event) == {"collision"}


def test_relayed_fix_rides_in_the_position_message(net_params, rng):
    p = net_params
    net = AcousticNetwork(N, p, rng)
    msgs = net.send(0.0, 0, None, "position", [1, 2, 3, 10, 20, 30, 4.5], POSITIONS)
    assert all(m.size_bytes == p.position_fix_bytes for m in msgs)
    assert p.position_fix_bytes == p.header_bytes + p.position_message_bytes + p.usbl_message_bytes


# --------------------------------------------------------------------------- timing
@pytest.mark.parametrize("kind,src,dst", [("position", 0, 3), ("usbl_fix", -1, 0),
                                          ("relay_fix", 2, 1), ("gd", -1, 2)])
def test_delay_is_travel_plus_processing_plus_serialisation(net_params, rng, kind, src, dst):
    p = net_params
    net = AcousticNetwork(N, p, rng)
    t = 12.3
    (msg,) = net.send(t, src, dst, kind, [1.0, 2.0, 3.0], POSITIONS)
    distance = np.linalg.norm(POSITIONS[dst] - POSITIONS[src])
    size = p.header_bytes + p.payload_bytes(kind)
    expected = (distance / p.sound_speed + p.processing_delay + p.preamble_time + p.acquisition_time
                + size * 8 / p.bit_rate)
    assert p.preamble_time > 0 and p.acquisition_time > 0, "the table's modem overhead enters the airtime"
    assert msg.size_bytes == size
    # the default clocks are true time: the receiver's stamp of the arrival is the true arrival
    assert msg.t_received == pytest.approx(t + expected, rel=1e-12, abs=1e-12)
    (rec,) = [r for r in net.log if r.event == "deliver"]
    assert rec.delay == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_positions_callable_equals_array(net_params):
    a = AcousticNetwork(N, net_params, np.random.default_rng(1))
    b = AcousticNetwork(N, net_params, np.random.default_rng(1))
    ma = a.send(0.0, 1, None, "position", [0, 0, 0], POSITIONS)
    mb = b.send(0.0, 1, None, "position", [0, 0, 0], lambda i: POSITIONS[i])
    assert [m.t_received for m in ma] == [m.t_received for m in mb]


def test_message_is_read_only(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    (msg,) = net.send(0.0, 0, 1, "position", [1.5, -2.0, 3.25], POSITIONS)
    assert isinstance(msg, Message)
    np.testing.assert_array_equal(msg.payload, [1.5, -2.0, 3.25])
    with pytest.raises(ValueError):
        msg.payload[0] = 9.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        msg.stamp = 1.0
    # a message carries what a real header carries and the receiver's own reception stamp, no true time
    assert {f.name for f in dataclasses.fields(msg)} == {"kind", "src", "dst", "payload", "size_bytes", "msg_id",
                                                          "stamp", "t_received"}
    with pytest.raises(ValueError, match="payload"):
        net.send(0.0, 0, 1, "position", np.zeros(p_cap := net_params.capacity("position") + 1), POSITIONS)


def test_send_validates_roles(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    with pytest.raises(ValueError):
        net.send(0.0, 0, 1, "gd", [0, 0, 0], POSITIONS)  # only the surface sends G_d
    with pytest.raises(ValueError):
        net.send(0.0, -1, 1, "position", [0, 0, 0], POSITIONS)
    with pytest.raises(ValueError):
        net.send(0.0, -1, None, "usbl_fix", [0, 0, 0], POSITIONS)
    with pytest.raises(ValueError):
        net.send(0.0, 2, 2, "position", [0, 0, 0], POSITIONS)
    with pytest.raises(ValueError):
        net.send(0.0, 0, 1, "hello", [0, 0, 0], POSITIONS)
    assert set(KINDS) == {"position", "usbl_fix", "relay_fix", "gd", "usbl_ping", "usbl_reply"}


# --------------------------------------------------------------------------- losses
def test_no_loss_when_zero(net_params, rng):
    net = AcousticNetwork(N, ideal(net_params), rng)
    for k in range(500):
        net.send(0.01 * k, k % N, None, "position", [0, 0, 0], POSITIONS)
    df = net.log_frame()
    assert not df["lost"].any()
    assert (df["event"] == "deliver").sum() == 500 * (N - 1)


def test_loss_rate_within_binomial_tolerance(net_params):
    loss = 0.3
    net = AcousticNetwork(N, ideal(lossy(net_params, loss)), np.random.default_rng(7))
    n_send = 2000
    for k in range(n_send):
        net.send(0.01 * k, k % N, None, "position", [0, 0, 0], POSITIONS)
    copies = n_send * (N - 1)  # a broadcast draws loss per receiver
    lost = sum(r.event == "loss" for r in net.log)
    sigma = math.sqrt(copies * loss * (1 - loss))
    assert abs(lost - copies * loss) < 4 * sigma
    delivered = sum(len(v) for v in net.deliver(1e9).values())
    assert delivered == copies - lost


def test_same_seed_same_losses(net_params):
    def run(seed):
        net = AcousticNetwork(N, lossy(net_params, 0.5), np.random.default_rng(seed))
        for k in range(100):
            net.send(float(k), -1, None, "gd", [0, 0, 0], POSITIONS)
        return [r.lost for r in net.log if r.event != "send"]

    assert run(3) == run(3)
    assert run(3) != run(4)


# --------------------------------------------------------------------------- delivery
def test_broadcast_reaches_every_other_vehicle_not_sender(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    out = net.send(1.0, 2, None, "position", [1, 2, 3], POSITIONS)
    assert len(out) == N - 1 and {m.msg_id for m in out} == {out[0].msg_id}
    got = net.deliver(100.0)
    assert set(got) == set(range(N))
    assert got[2] == []
    for i in (0, 1, 3):
        assert len(got[i]) == 1 and got[i][0].src == 2 and got[i][0].dst is None
    # the surface vehicle's broadcast reaches every vehicle
    net.send(2.0, SURFACE, None, "gd", [5, 5, 5], POSITIONS)
    got = net.deliver(100.0)
    assert all(len(got[i]) == 1 and got[i][0].kind == "gd" for i in range(N))


def test_unicast_reaches_only_its_addressee(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    net.send(0.0, SURFACE, 0, "usbl_fix", [1, 2, 3, 0], POSITIONS)
    got = net.deliver(10.0)
    assert len(got[0]) == 1 and all(got[i] == [] for i in (1, 2, 3))


def test_deliver_pops_once_in_time_order(net_params, rng):
    net = AcousticNetwork(N, ideal(net_params), rng)
    # later-sent but closer message arrives first at vehicle 1
    net.send(0.00, 3, 1, "position", [3, 0, 0], POSITIONS)   # 20 m
    net.send(0.005, 0, 1, "position", [0, 0, 0], POSITIONS)  # 10 m
    net.send(0.00, 2, 1, "position", [2, 0, 0], POSITIONS)   # 10 m, earlier
    first = net.inbox(1).pop_due(0.0)
    assert first == []  # nothing has arrived yet
    due = net.deliver(1.0)[1]
    times = [m.t_received for m in due]
    assert times == sorted(times) and len(due) == 3
    assert [m.src for m in due] == [2, 0, 3]
    assert net.deliver(1.0)[1] == [] and net.inbox(1).pop_due(1e9) == []
    assert net.in_flight() == 0


def test_deliver_respects_time(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    (m,) = net.send(0.0, 0, 1, "position", [0, 0, 0], POSITIONS)
    assert net.deliver(m.t_received - 1e-9)[1] == []
    assert net.deliver(m.t_received)[1] == [m]


# --------------------------------------------------------------------------- inbox isolation
def test_inbox_holds_only_its_own_queue(net_params, rng):
    net = AcousticNetwork(N, ideal(net_params), rng)
    box = net.inbox(1)
    assert isinstance(box, Inbox)
    assert net.inbox(1) is box
    state = vars(box)
    assert list(state) == ["_queue"]
    assert isinstance(state["_queue"], list)
    assert all(v is not net for v in state.values())
    public = [a for a in dir(box) if not a.startswith("_")]
    assert public == ["pop_due"]
    net.send(0.0, 0, None, "position", [7, 7, 7], POSITIONS)
    net.send(0.0, 0, 2, "relay_fix", [1, 1, 1, 0], POSITIONS)
    # in flight, a message is nowhere the inbox can reach: its queue stays empty until the copy has arrived
    assert state["_queue"] == [] and box.pop_due(10.0) == []
    seen, todo = set(), [box]
    while todo:                                    # everything the inbox object refers to, transitively
        obj = todo.pop()
        if id(obj) in seen or isinstance(obj, type):
            continue
        seen.add(id(obj))
        assert not isinstance(obj, Message), "a message in flight is reachable from the inbox"
        todo.extend(gc.get_referents(obj))
    net.release(10.0)
    got = box.pop_due(10.0)
    assert len(got) == 1 and got[0].payload[0] == 7.0  # not vehicle 2's relay
    net.release(10.0)
    assert len(net.inbox(2).pop_due(10.0)) == 2
    # queued items hold messages only (no back reference to the network)
    net.send(20.0, 0, 1, "position", [0, 0, 0], POSITIONS)
    net.release(30.0)
    assert len(state["_queue"]) == 1
    for item in state["_queue"]:
        assert all(not isinstance(x, AcousticNetwork) for x in item)
        assert all(not isinstance(v, AcousticNetwork) for v in vars(item[2]).values())


def test_outbox_relay_hook(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    out = net.outbox(0)
    assert isinstance(out, Outbox) and list(vars(out)) == ["_queue"]
    with pytest.raises(ValueError):
        out.post("gd", [0, 0, 0])
    net.send(0.0, SURFACE, 0, "usbl_fix", [1.0, 2.0, 3.0, 0.0], POSITIONS)
    net.release(5.0)
    (fix,) = net.inbox(0).pop_due(5.0)
    out.post("relay_fix", fix.payload)
    sent = net.flush(5.0, POSITIONS)
    assert len(sent) == N - 1 and all(m.kind == "relay_fix" and m.src == 0 for m in sent)
    got = net.deliver(10.0)
    assert got[0] == [] and all(len(got[i]) == 1 for i in (1, 2, 3))
    np.testing.assert_array_equal(got[3][0].payload, fix.payload)
    assert net.flush(6.0, POSITIONS) == []


# --------------------------------------------------------------------------- accounting
def test_bandwidth_is_sum_of_sizes_over_time(net_params):
    p = lossy(net_params, 0.2)
    net = AcousticNetwork(N, p, np.random.default_rng(11))
    s = Schedule(p, N, TICK)
    t_end = 60.0
    for e in s.due_timed(None, t_end - 1.0):  # all arrive before t_end
        if e.kind == "position":
            net.send(e.t, e.src, e.dst, e.kind, np.zeros(p.payload_capacity(e.kind)), POSITIONS)
    bw = net.bandwidth(t_end)
    assert set(bw) == set(range(N)) | {SURFACE}
    df = net.log_frame()
    sends = df[df["event"] == "send"]
    arrivals = df[df["event"] == "deliver"]
    for node in bw:
        sent = sends.loc[sends["src"] == node, "size_bytes"].sum()
        received = arrivals.loc[arrivals["receiver"] == node, "size_bytes"].sum()
        assert bw[node].sent == pytest.approx(sent / t_end)
        assert bw[node].received == pytest.approx(received / t_end)
    # a vehicle sends one position message per frame
    n_pos = int(((sends["src"] == 1) & (sends["kind"] == "position")).sum())
    assert n_pos == len([e for e in s.due_timed(None, t_end - 1.0) if e.kind == "position" and e.src == 1])
    assert bw[1].sent == pytest.approx(n_pos * p.message_bytes("position") / t_end)
    # lost copies are not received
    n_copies = sum(1 if not pd.isna(d) else (N if src == SURFACE else N - 1)
                   for src, d in zip(sends["src"], sends["dst"]))
    assert len(arrivals) + int((df["event"] == "loss").sum()) == n_copies
    assert (df["event"] == "loss").sum() > 0


def test_log_frame_columns(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    net.send(0.0, 0, None, "position", [0, 0, 0], POSITIONS)
    df = net.log_frame()
    assert list(df.columns) == ["event", "time", "kind", "src", "dst", "receiver",
                                "size_bytes", "delay", "lost", "msg_id", "t_sent", "cause"]
    assert list(df["event"]) == ["send"] + ["deliver"] * (N - 1)
    assert df["dst"].isna().all()
    assert df["receiver"].iloc[1:].tolist() == [1, 2, 3]
    assert (df["delay"].iloc[1:] > 0).all()


@pytest.mark.parametrize("n", [4, 6, 8])
def test_count_due_counts_the_events_of_due_timed(net_params, n):
    """The agent's count of its own position slots (Schedule.count_due) equals the events of due_timed."""
    sched = Schedule(net_params, n, 0.1)
    rng = np.random.default_rng(n)
    t_prev, total = None, 0
    for k in range(600):
        t = round(0.1 * k, 10) if k % 50 else 0.1 * k + rng.uniform(0, 3 * sched.frame)   # periods and jumps
        events = sched.due_timed(t_prev, t)
        for i in range(n):
            want = sum(1 for e in events if e.kind == "position" and e.src == i)
            assert sched.count_due("position", i, t_prev, t) == want, f"vehicle {i}, window ({t_prev}, {t}]"
            total += want
        t_prev = t
    assert total > n * 10, "the windows should hold position slots"
    with pytest.raises(ValueError, match="USBL"):
        sched.count_due("usbl_ping", -1, None, 1.0)
