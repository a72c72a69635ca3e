"""Acoustic network: parameter table, schedule, timing, losses, inbox isolation, bandwidth."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from study.network import (
    KINDS,
    SCHEMA,
    SURFACE,
    TABLE_FILE,
    AcousticNetwork,
    Inbox,
    Message,
    NetworkParameters,
    Outbox,
    Schedule,
    load_network_parameters,
)
from study.parameters import ParameterError, read_symbol_table
from study.paths import PARAMS_DIR

N = 4


@pytest.fixture(scope="module")
def net_params() -> NetworkParameters:
    return NetworkParameters.from_values(read_symbol_table(PARAMS_DIR / TABLE_FILE, SCHEMA))


def lossy(p: NetworkParameters, loss: float) -> NetworkParameters:
    return dataclasses.replace(p, packet_loss=loss)


# Vehicles on a line 10 m apart at 20 m depth, the surface vehicle above vehicle 0.
POSITIONS = np.array([[0.0, 0.0, 20.0], [10.0, 0.0, 20.0], [20.0, 0.0, 20.0],
                      [30.0, 0.0, 20.0], [0.0, 0.0, 0.0]])


# --------------------------------------------------------------------------- table
def test_table_loads_and_values(net_params):
    p = net_params
    assert p.exchange_period == 1.0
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
def test_schedule_round_robin_vehicle_one_first(net_params):
    s = Schedule(net_params, N)
    events = [e for e in s.due_timed(None, 10.0 - 1e-6) if e.kind == "position"]
    assert len(events) == 10 * N
    assert events[0].src == 0 and events[0].t == 0.0
    # each period holds every vehicle once, in order 0, 1, 2, 3
    for m in range(10):
        chunk = events[m * N:(m + 1) * N]
        assert [e.src for e in chunk] == list(range(N))
        assert [e.t for e in chunk] == pytest.approx([m + i / N for i in range(N)])
    # same vehicle exactly one period apart
    t0 = [e.t for e in events if e.src == 2]
    assert np.diff(t0) == pytest.approx(net_params.exchange_period)


def test_schedule_usbl_and_gd_periods(net_params):
    p = net_params
    s = Schedule(p, N)
    events = s.due_timed(None, 60.0)
    usbl = [e for e in events if e.kind == "usbl_fix"]
    gd = [e for e in events if e.kind == "gd"]
    assert all(e.src == SURFACE and e.dst == p.usbl_index for e in usbl)
    assert all(e.src == SURFACE and e.dst is None for e in gd)
    assert np.diff([e.t for e in usbl]) == pytest.approx(p.usbl_period)
    assert np.diff([e.t for e in gd]) == pytest.approx(p.gd_period)
    assert usbl[0].t == pytest.approx(p.usbl_offset)
    assert gd[0].t == pytest.approx(p.gd_offset)
    assert len(usbl) == math.floor((60.0 - p.usbl_offset) / p.usbl_period) + 1
    assert not any(e.kind == "relay_fix" for e in events)


def test_schedule_steps_give_each_event_once(net_params):
    s = Schedule(net_params, N)
    dt = 0.1
    stepped = list(s.due(None, 0.0))
    for k in range(1, 301):
        stepped += s.due((k - 1) * dt, k * dt)  # float steps, events on boundaries
    whole = s.due(None, 300 * dt)
    assert stepped == whole
    assert s.due(3.0, 3.0) == []
    # the boundary event belongs to the interval that ends on it
    assert ("position", 0) in s.due(0.9, 1.0)
    assert ("position", 0) not in s.due(1.0, 1.1)


def test_schedule_next_slot_and_checks(net_params):
    s = Schedule(net_params, N)
    assert s.next_slot(1, 0.0) == pytest.approx(0.25)
    assert s.next_slot(1, 0.25) == pytest.approx(0.25)
    assert s.next_slot(1, 0.3) == pytest.approx(1.25)
    assert s.next_slot(0, 5.12) == pytest.approx(6.0)
    with pytest.raises(ValueError, match="slot"):
        Schedule(dataclasses.replace(net_params, bit_rate=100.0), N)
    with pytest.raises(ValueError, match="usbl_vehicle"):
        Schedule(dataclasses.replace(net_params, usbl_vehicle=5), N)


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
    expected = distance / p.sound_speed + p.processing_delay + size * 8 / p.bit_rate
    assert msg.size_bytes == size
    assert msg.delay == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert msg.t_delivered == pytest.approx(t + expected, rel=1e-12, abs=1e-12)


def test_positions_callable_equals_array(net_params):
    a = AcousticNetwork(N, net_params, np.random.default_rng(1))
    b = AcousticNetwork(N, net_params, np.random.default_rng(1))
    ma = a.send(0.0, 1, None, "position", [0, 0, 0], POSITIONS)
    mb = b.send(0.0, 1, None, "position", [0, 0, 0], lambda i: POSITIONS[i])
    assert [m.t_delivered for m in ma] == [m.t_delivered for m in mb]


def test_message_is_read_only(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    (msg,) = net.send(0.0, 0, 1, "position", [1.5, -2.0, 3.25], POSITIONS)
    assert isinstance(msg, Message)
    np.testing.assert_array_equal(msg.payload, [1.5, -2.0, 3.25])
    with pytest.raises(ValueError):
        msg.payload[0] = 9.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        msg.t_sent = 1.0
    with pytest.raises(ValueError, match="payload"):
        net.send(0.0, 0, 1, "position", [1.0, 2.0, 3.0, 4.0], POSITIONS)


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
    assert set(KINDS) == {"position", "usbl_fix", "relay_fix", "gd"}


# --------------------------------------------------------------------------- losses
def test_no_loss_when_zero(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    for k in range(500):
        net.send(0.01 * k, k % N, None, "position", [0, 0, 0], POSITIONS)
    df = net.log_frame()
    assert not df["lost"].any()
    assert (df["event"] == "deliver").sum() == 500 * (N - 1)


def test_loss_rate_within_binomial_tolerance(net_params):
    loss = 0.3
    net = AcousticNetwork(N, lossy(net_params, loss), np.random.default_rng(7))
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
    net = AcousticNetwork(N, net_params, rng)
    # later-sent but closer message arrives first at vehicle 1
    net.send(0.00, 3, 1, "position", [3, 0, 0], POSITIONS)   # 20 m
    net.send(0.005, 0, 1, "position", [0, 0, 0], POSITIONS)  # 10 m
    net.send(0.00, 2, 1, "position", [2, 0, 0], POSITIONS)   # 10 m, earlier
    first = net.inbox(1).pop_due(0.0)
    assert first == []  # nothing has arrived yet
    due = net.deliver(1.0)[1]
    times = [m.t_delivered for m in due]
    assert times == sorted(times) and len(due) == 3
    assert [m.src for m in due] == [2, 0, 3]
    assert net.deliver(1.0)[1] == [] and net.inbox(1).pop_due(1e9) == []
    assert net.in_flight() == 0


def test_deliver_respects_time(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
    (m,) = net.send(0.0, 0, 1, "position", [0, 0, 0], POSITIONS)
    assert net.deliver(m.t_delivered - 1e-9)[1] == []
    assert net.deliver(m.t_delivered)[1] == [m]


# --------------------------------------------------------------------------- inbox isolation
def test_inbox_holds_only_its_own_queue(net_params, rng):
    net = AcousticNetwork(N, net_params, rng)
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
    got = box.pop_due(10.0)
    assert len(got) == 1 and got[0].payload[0] == 7.0  # not vehicle 2's relay
    assert len(net.inbox(2).pop_due(10.0)) == 2
    # queued items hold messages only (no back reference to the network)
    net.send(20.0, 0, 1, "position", [0, 0, 0], POSITIONS)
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
    s = Schedule(p, N)
    t_end = 60.0
    for e in s.due_timed(None, t_end - 1.0):  # all arrive before t_end
        size = p.payload_capacity(e.kind)
        net.send(e.t, e.src, e.dst, e.kind, np.zeros(size), POSITIONS)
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
    # a vehicle sends one position message per exchange period (59 s of rounds)
    n_pos = int(((sends["src"] == 1) & (sends["kind"] == "position")).sum())
    assert n_pos == 59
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
                                "size_bytes", "delay", "lost", "msg_id", "t_sent"]
    assert list(df["event"]) == ["send"] + ["deliver"] * (N - 1)
    assert df["dst"].isna().all()
    assert df["receiver"].iloc[1:].tolist() == [1, 2, 3]
    assert (df["delay"].iloc[1:] > 0).all()
