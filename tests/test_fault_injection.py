"""Faults as scenario data: validated at load, injected by the world, degraded around by the vehicles."""
from __future__ import annotations

import math

import numpy as np
import pytest

from study import exits
from study.cli import main
from study.parameters import load_parameters
from study.paths import SCENARIOS_DIR
from study.vehicle.degradation import ThrusterMonitor, reduced_allocator
from study.world.faults import FaultInjector, check_faults
from study.world.scenario import FAULT_KINDS, VEHICLE_FAULTS, ScenarioError, load_scenario

PAPER_TOML = (SCENARIOS_DIR / "paper.toml").read_text(encoding="utf-8")

#: one admissible entry of every kind
GOOD = {
    "channel_blackout": 'kind = "channel_blackout"\nstart = 100.0\nduration = 60.0',
    "usbl_outage": 'kind = "usbl_outage"\nstart = 100.0\nduration = 60.0',
    "modem_blackout": 'kind = "modem_blackout"\nvehicle = 2\nstart = 100.0\nduration = 60.0',
    "thruster_loss": 'kind = "thruster_loss"\nvehicle = 2\nthruster = 5\nmode = "stuck"\nstart = 100.0',
    "gyro_bias": 'kind = "gyro_bias"\nvehicle = 2\nstart = 100.0\nduration = "permanent"',
    "pressure_freeze": 'kind = "pressure_freeze"\nvehicle = 2\nstart = 100.0',
    "control_stop": 'kind = "control_stop"\nvehicle = 4\nstart = 100.0',
}


def scenario_with(tmp_path, *entries, name="faulty"):
    text = PAPER_TOML.replace('name = "paper"', f'name = "{name}"')
    # [[faults]] before the first obstacle table would be fine too; at the end they follow the last table
    text += "".join(f"\n[[faults]]\n{e}\n" for e in entries)
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def rejected(capsys, path, where, expected):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert str(path) in msg and f"'{where}'" in msg and expected in msg, msg
    code = main(["params", "--scenario", str(path)])
    err = capsys.readouterr().err
    assert code == exits.EXIT_BAD_INPUT and f"'{where}'" in err, (code, err)


def test_the_kinds_are_those_of_the_schema():
    assert set(GOOD) == set(FAULT_KINDS)


@pytest.mark.parametrize("kind", sorted(GOOD))
def test_each_kind_loads_with_its_window(tmp_path, kind):
    sc = load_scenario(scenario_with(tmp_path, GOOD[kind]))
    (f,) = sc.faults
    assert f.kind == kind and f.start == 100.0
    assert (f.end == 160.0) if "duration = 60" in GOOD[kind] else math.isinf(f.end)
    assert f.active(100.0) and not f.active(99.99)
    assert (f.vehicle is not None) == (kind in VEHICLE_FAULTS)


@pytest.mark.parametrize("kind", sorted(GOOD))
def test_negative_onset_is_rejected_naming_the_key(tmp_path, capsys, kind):
    rejected(capsys, scenario_with(tmp_path, GOOD[kind].replace("start = 100.0", "start = -5.0")),
             "faults[0].start", "0 <= value")


@pytest.mark.parametrize("kind", sorted(GOOD))
def test_bad_duration_is_rejected_naming_the_key(tmp_path, capsys, kind):
    entry = GOOD[kind].split("\nduration")[0] + '\nduration = "forever"'
    rejected(capsys, scenario_with(tmp_path, entry), "faults[0].duration", '"permanent"')
    entry = GOOD[kind].split("\nduration")[0] + "\nduration = 0.0"
    rejected(capsys, scenario_with(tmp_path, entry), "faults[0].duration", "0 < duration")


@pytest.mark.parametrize("kind", sorted(VEHICLE_FAULTS))
def test_vehicle_out_of_range_is_rejected_naming_the_key(tmp_path, capsys, kind):
    rejected(capsys, scenario_with(tmp_path, GOOD[kind].replace("vehicle = 2", "vehicle = 5").replace(
        "vehicle = 4", "vehicle = 5")), "faults[0].vehicle", "the scenario has 4 vehicle(s)")
    rejected(capsys, scenario_with(tmp_path, GOOD[kind].replace("vehicle = 2", "vehicle = 0").replace(
        "vehicle = 4", "vehicle = 0")), "faults[0].vehicle", "1 <= value")
    no_vehicle = "\n".join(line for line in GOOD[kind].split("\n") if not line.startswith("vehicle"))
    rejected(capsys, scenario_with(tmp_path, no_vehicle), "faults[0].vehicle", "hits one vehicle")


@pytest.mark.parametrize("kind", ["channel_blackout", "usbl_outage"])
def test_a_channel_fault_names_no_vehicle(tmp_path, capsys, kind):
    rejected(capsys, scenario_with(tmp_path, GOOD[kind] + "\nvehicle = 1"), "faults[0].vehicle", "names no vehicle")


def test_unknown_kind_and_unknown_key_are_rejected(tmp_path, capsys):
    rejected(capsys, scenario_with(tmp_path, 'kind = "fire"\nstart = 1.0'), "faults[0].kind", "expected one of")
    rejected(capsys, scenario_with(tmp_path, GOOD["gyro_bias"] + "\nsize = 3.0"), "faults[0].size", "unknown key")
    rejected(capsys, scenario_with(tmp_path, GOOD["gyro_bias"], GOOD["gyro_bias"] + '\nmode = "zero"'),
             "faults[1].mode", "thruster_loss")


def test_thruster_loss_names_a_thruster_of_the_table(tmp_path, capsys):
    no_thruster = GOOD["thruster_loss"].replace("thruster = 5\n", "")
    rejected(capsys, scenario_with(tmp_path, no_thruster), "faults[0].thruster", "names its thruster")
    rejected(capsys, scenario_with(tmp_path, GOOD["thruster_loss"].replace('"stuck"', '"loose"')),
             "faults[0].mode", "expected one of")
    path = scenario_with(tmp_path, GOOD["thruster_loss"].replace("thruster = 5", "thruster = 9"))
    sc = load_scenario(path)                        # the scenario cannot know H: the world checks before running
    with pytest.raises(ScenarioError, match=r"faults\[0\]\.thruster.*8 columns"):
        check_faults(sc, load_parameters().thrusters.H.shape[1])
    code = main(["run", "--scenario", str(path), "--duration", "1"])
    err = capsys.readouterr().err
    assert code == exits.EXIT_BAD_INPUT and "'faults[0].thruster'" in err, err


def test_faults_are_an_override_key_like_any_other():
    sc = load_scenario("paper", {"faults": [{"kind": "usbl_outage", "start": 5.0, "duration": 10.0}]})
    assert [(f.kind, f.start, f.end) for f in sc.faults] == [("usbl_outage", 5.0, 15.0)]
    with pytest.raises(ScenarioError, match=r"'faults\[0\]\.start' \(override\)"):
        load_scenario("paper", {"faults": [{"kind": "usbl_outage", "start": -1.0}]})


# ----------------------------------------------------------------------------- the world's injection
def injector(*faults):
    sc = load_scenario("paper", {"faults": list(faults)})
    return FaultInjector(sc.faults, 4, gyro_bias_step=0.01)


def test_blackouts_silence_the_right_nodes_in_their_window():
    inj = injector({"kind": "modem_blackout", "vehicle": 3, "start": 10.0, "duration": 5.0},
                   {"kind": "channel_blackout", "start": 30.0, "duration": 1.0})
    assert inj.mute(9.9, 2) is None and inj.mute(10.0, 2) and inj.deaf(14.9, 2) and inj.mute(15.0, 2) is None
    assert inj.mute(12.0, 0) is None and inj.mute(12.0, -1) is None
    assert all(inj.mute(30.5, node) for node in (-1, 0, 1, 2, 3)) and inj.mute(31.0, 1) is None


def test_thruster_commands_zero_or_stuck_and_control_stop():
    inj = injector({"kind": "thruster_loss", "vehicle": 2, "thruster": 5, "mode": "zero", "start": 1.0},
                   {"kind": "thruster_loss", "vehicle": 2, "thruster": 1, "mode": "stuck", "start": 1.0},
                   {"kind": "control_stop", "vehicle": 4, "start": 2.0})
    cmd = np.arange(1.0, 9.0)
    assert np.array_equal(inj.commands(0.5, 1, cmd), cmd)
    out = inj.commands(1.0, 1, cmd)
    assert out[4] == 0.0 and out[0] == 1.0 and np.array_equal(out[[1, 2, 3, 5, 6, 7]], cmd[[1, 2, 3, 5, 6, 7]])
    later = inj.commands(1.5, 1, 10 * cmd)
    assert later[0] == 1.0, "a stuck thruster keeps the command it had at the onset"
    assert inj.dead_thrusters(1.5, 1) == [4] and inj.dead_thrusters(1.5, 0) == []
    assert np.array_equal(inj.commands(1.9, 3, cmd), cmd) and not inj.commands(2.0, 3, cmd).any()
    q = np.ones(7)
    assert inj.joint_references(2.0, 3, q) is not q and np.array_equal(inj.joint_references(3.0, 3, 2 * q), q)


def test_sensor_faults_bias_the_gyro_and_freeze_the_pressure():
    inj = injector({"kind": "gyro_bias", "vehicle": 1, "start": 1.0},
                   {"kind": "pressure_freeze", "vehicle": 1, "start": 2.0})
    g = np.array([0.1, 0.2, 0.3])
    assert np.array_equal(inj.gyro(0.9, 0, g), g)
    assert np.allclose(inj.gyro(1.0, 0, g) - g, [0.0, 0.0, 0.01]) and np.array_equal(inj.gyro(1.0, 1, g), g)
    assert inj.pressure(1.9, 0, 1.0) == 1.0 and inj.pressure(2.0, 0, 2.0) == 2.0 and inj.pressure(9.0, 0, 7.0) == 2.0


def test_the_channel_loses_every_copy_of_a_silent_modem(rng):
    from study.world.channel import AcousticNetwork
    inj = injector({"kind": "modem_blackout", "vehicle": 2, "start": 1.0, "duration": 1.0})
    net = AcousticNetwork(3, load_parameters().network, rng, faults=inj)
    pos = np.array([[0.0, 0, 20], [5.0, 0, 20], [0, 5.0, 20], [0, 0, 0]])
    assert net.send(1.5, 1, None, "position", [1.0, 2.0, 3.0], pos) == []            # sender silent
    heard = net.send(1.5, 0, None, "position", [1.0, 2.0, 3.0], pos)                 # receiver 2 deaf
    assert [m.dst for m in heard] == [None] and len(heard) == 1
    assert len(net.send(2.5, 1, None, "position", [1.0, 2.0, 3.0], pos)) == 2        # after the window
    log = net.log_frame()
    lost = log[log.cause.astype(str).str.startswith("fault")]
    assert set(lost.event) == {"loss"} and len(lost) == 3


# ------------------------------------------------------------------------------ the vehicle's side
def test_thruster_monitor_declares_a_dead_thruster_and_not_a_healthy_lag():
    tau, dt = np.full(8, 0.15), 0.1
    mon = ThrusterMonitor(tau, dt, residual=2.0, fault_time=1.0)
    a = np.exp(-dt / tau)
    S = np.zeros(8)
    rng = np.random.default_rng(1)
    for k in range(100):                    # a healthy first-order lag following varying commands
        cmd = 30.0 * rng.standard_normal(8)
        assert not mon.update(k * dt, S, cmd)
        S = a * S + (1 - a) * cmd
    assert not mon.failed.any()
    declared = []
    for k in range(100, 130):               # thruster 5 gives nothing from k = 100 on
        cmd = np.full(8, 20.0)
        S[4] = 0.0
        if mon.update(k * dt, S, cmd):
            declared.append(k)
        S = a * S + (1 - a) * cmd
        S[4] = 0.0
    assert mon.failed.tolist() == [False] * 4 + [True] + [False] * 3
    assert declared and (declared[0] - 100) * dt == pytest.approx(1.0, abs=1.5 * dt), declared


def test_reduced_allocation_gives_a_failed_thruster_nothing():
    p = load_parameters()
    failed = np.zeros(8, bool)
    failed[4] = True
    alloc = reduced_allocator(p.thrusters.H, p.thrusters.max_thrust, failed)
    from study.vehicle.controllers import allocate_direct
    tau = np.array([20.0, -5.0, -60.0, 2.0, -1.0, 0.5])
    S, achieved, feasible, finite = allocate_direct(alloc.arrays, tau)
    S, achieved = alloc.resolve(tau, S, achieved, feasible, finite)
    assert abs(S[4]) < 1e-6 and np.allclose(p.thrusters.H @ S, tau, atol=1e-6)


# ------------------------------------------------------------------------------ a short faulty run
ONSET_THRUSTER = 5.0       # vehicle 2 loses its vertical thruster 5
ONSET_MODEM = 8.0          # vehicle 3's modem goes silent and deaf for good


@pytest.fixture(scope="module")
def faulty_run():
    from study.world.runner import run_scenario
    sc = load_scenario("paper", {"faults": [
        {"kind": "thruster_loss", "vehicle": 2, "thruster": 5, "mode": "zero", "start": ONSET_THRUSTER},
        {"kind": "modem_blackout", "vehicle": 3, "start": ONSET_MODEM}]})
    r = run_scenario(sc, duration=30.0)
    assert r.failure is None, r.failure
    return r


@pytest.mark.slow
def test_a_lost_thruster_delivers_nothing_and_is_left_out_of_the_allocation(faulty_run):
    r = faulty_run
    w = r.world
    p = r.parameters
    assert w.thrusters[1].thrust[4] == 0.0 and w.commands[1][4] == 0.0, "the lost thruster delivers no force"
    assert np.any(np.abs(w.thrusters[1].thrust[[0, 1, 2, 3, 5, 6, 7]]) > 1.0), "the others work on"
    mon = w.agents[1]._monitor
    assert mon.failed.tolist() == [False] * 4 + [True] + [False] * 3, mon.failed
    # declared from the telemetry within the persistence time (plus a period) of the onset
    assert ONSET_THRUSTER < mon.failed_at[4] <= ONSET_THRUSTER + p.degradation.thruster_fault_time + 2 * p.control.dt
    ts = r.timeseries
    after = ts.t > mon.failed_at[4] + p.control.dt
    assert (ts.loc[after, "v2_thr_failed"] == 1).all() and (ts.loc[ts.t < ONSET_THRUSTER, "v2_thr_failed"] == 0).all()
    for i in (1, 3, 4):
        assert (ts[f"v{i}_thr_failed"] == 0).all(), f"vehicle {i} declared a thruster failed"
        assert not w.agents[i - 1]._monitor.failed.any()
    # the allocation of the last period gave the failed thruster nothing
    assert abs(w.outputs[1].thrust[4]) < 1e-6


@pytest.mark.slow
def test_a_silent_vehicle_stops_driving_its_neighbours_after_the_stated_age(faulty_run):
    r = faulty_run
    age = r.parameters.degradation.neighbour_max_age
    dt = r.parameters.control.dt
    log = r.network_log
    heard = log[(log.event == "deliver") & (log.src == 2) & (log.kind == "position")]
    ts = r.timeseries
    for i in (1, 2, 4):
        last = float(heard[heard.receiver == i - 1].time.max())      # the last position of vehicle 3 it got
        assert last <= ONSET_MODEM + 1.0
        nb = ts.set_index("t")[f"v{i}_nb_used"]
        assert (nb[(nb.index > last + dt) & (nb.index < last + age - dt)] == 3).all(), \
            f"vehicle {i} dropped vehicle 3 before {age} s"
        assert (nb[nb.index > last + age + dt] == 2).all(), f"vehicle {i} still used vehicle 3 after {age} s"
    # the silent vehicle hears nobody: no neighbour drives it after the age, and G_d stops after its own age
    nb3 = ts.set_index("t")["v3_nb_used"]
    assert (nb3[nb3.index > ONSET_MODEM + age + 4.0] == 0).all()
    sent = log[(log.event == "send") & (log.src == 2) & (log.time >= ONSET_MODEM)]
    assert len(sent) and not ((log.event == "deliver") & (log.src == 2) & (log.time >= ONSET_MODEM + 1.0)).any()
