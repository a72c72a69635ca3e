"""Agents see only their own sensors and inbox (structural isolation), and follow the protocol."""
from __future__ import annotations

import math

import numpy as np
import pytest
import exudyn as exu

from mbs_models.system import Model
from study.vehicle.agent import VehicleAgent
from study.world.channel import AcousticNetwork
from study.world.scenario import load_scenario
from study.world.world import World


def _reachable(root, limit=20000, arrays=None):
    """Every object reachable from ``root`` through attributes, slots, dict values and sequences
    (the numpy arrays on the way are appended to ``arrays`` when given)."""
    seen, stack, out = set(), [root], []
    while stack and len(out) < limit:
        o = stack.pop()
        if isinstance(o, np.ndarray) and arrays is not None and id(o) not in seen:
            seen.add(id(o))
            arrays.append(o)
        if id(o) in seen or isinstance(o, (str, bytes, int, float, bool, type(None), np.ndarray, np.generic)):
            continue
        seen.add(id(o))
        out.append(o)
        if isinstance(o, dict):
            stack.extend(o.values())
            stack.extend(o.keys())
        elif isinstance(o, (list, tuple, set, frozenset)) or type(o).__name__ == "deque":
            stack.extend(o)
        if hasattr(o, "__dict__") and not isinstance(o, type):
            stack.extend(vars(o).values())
        for slot in getattr(type(o), "__slots__", ()):
            if hasattr(o, slot):
                stack.append(getattr(o, slot))
    return out


@pytest.fixture(scope="module")
def world(params):
    return World(params, load_scenario("hold"))


def test_agent_cannot_reach_truth_network_or_other_agents(world):
    forbidden = (Model, World, AcousticNetwork, exu.MainSystem, exu.SystemContainer)
    for i, agent in enumerate(world.agents):
        objs = _reachable(agent)
        bad = [type(o).__name__ for o in objs if isinstance(o, forbidden)]
        assert not bad, f"agent {i+1} reaches {sorted(set(bad))}"
        others = [o for o in objs if isinstance(o, VehicleAgent) and o is not agent]
        assert not others, f"agent {i+1} reaches another agent"
        inboxes = [o for o in objs if type(o).__name__ == "Inbox"]
        assert len(inboxes) == 1 and inboxes[0] is world.network.inbox(i), f"agent {i+1} must hold exactly its own inbox"


def _model_arrays(model):
    return [v for v in vars(model).values() if isinstance(v, np.ndarray)]


def test_agent_holds_no_truth_at_run_time(params):
    """After 3 s of control periods (filters started, messages received) the objects each agent holds
    still come only from its own software: no class of the world, the multibody model or Exudyn,
    no array sharing memory with the model's, and its magnetometer table is its calibration estimate."""
    w = World(params, load_scenario("hold"))
    truth = w.read_truth()
    for k in range(30):
        w.control_step(k * params.control.dt, truth)
    model_arrays = _model_arrays(w.model)
    assert any(np.shares_memory(a, w.model.base_in_vehicle) for a in model_arrays), "oracle: the model's arm base"
    true_W, true_H_d = params.sensors.W, params.sensors.H_d
    for i, agent in enumerate(w.agents):
        arrays = []
        objs = _reachable(agent, arrays=arrays)
        worldly = sorted({type(o).__module__ + "." + type(o).__qualname__ for o in objs
                          if type(o).__module__.startswith(("study.world", "mbs_models.system", "exudyn"))})
        assert not worldly, f"agent {i + 1} holds objects of the world or the model at run time: {worldly}"
        shared = [a.shape for a in arrays for m in model_arrays if np.shares_memory(a, m)]
        assert not shared, f"agent {i + 1} holds arrays sharing memory with the model: {shared}"
        k = agent.k
        assert not np.shares_memory(k.T_vehicle_base, w.model.base_in_vehicle), "T_vehicle_base is the model's array"
        np.testing.assert_array_equal(k.T_vehicle_base, w.model.base_in_vehicle)
        for name in ("T_vehicle_base", "T_object_grasp", "rpy_setpoint", "H", "max_thrust", "mag_W", "mag_H_d"):
            assert not getattr(k, name).flags.writeable, f"agent {i + 1}: knowledge.{name} is writable"
        assert not np.allclose(k.sensors.W, true_W, atol=1e-9, rtol=0), f"agent {i + 1}: knowledge.sensors carries the true W"
        assert not np.allclose(k.sensors.H_d, true_H_d, atol=1e-9, rtol=0), f"agent {i + 1}: knowledge.sensors carries the true H_d"
        np.testing.assert_array_equal(k.sensors.W, k.mag_W, err_msg="the table's W is the calibration estimate")
        np.testing.assert_array_equal(k.sensors.H_d, k.mag_H_d, err_msg="the table's H_d is the calibration estimate")


def test_magnetometer_carries_the_grasped_frame_and_the_agent_a_declination_error(world, params):
    """Each vehicle's true magnetometer offset is the table's H_d plus the frame's field of norm
    mag_object_disturbance, which its calibration estimate does not contain; every agent's Earth-field
    model is the true H^N turned about down by mag_declination_error (horizontal angle between them)."""
    sp = params.sensors
    true_H = np.asarray(sp.H_N, float)
    for i, (imu, agent) in enumerate(zip(world.imu, world.agents)):
        extra = np.asarray(imu.params.H_d) - np.asarray(sp.H_d)
        assert np.linalg.norm(extra) == pytest.approx(sp.mag_object_disturbance, rel=1e-12), \
            f"vehicle {i + 1}: frame field {np.linalg.norm(extra):.3f} uT"
        cal_error = np.asarray(agent.k.mag_H_d) - np.asarray(imu.params.H_d)
        assert np.linalg.norm(cal_error) > 0.5 * sp.mag_object_disturbance, \
            f"vehicle {i + 1}: the calibration knows the frame's field (residual {np.linalg.norm(cal_error):.3f} uT)"
        model = np.asarray(agent.k.sensors.H_N, float)
        angle = math.degrees(math.atan2(model[1], model[0]) - math.atan2(true_H[1], true_H[0]))
        assert angle == pytest.approx(sp.mag_declination_error, abs=1e-9), f"vehicle {i + 1}: declination error {angle}"
        assert model[2] == true_H[2] and np.linalg.norm(model) == pytest.approx(np.linalg.norm(true_H), rel=1e-12)


def test_knowledge_arrays_are_read_only_copies():
    """A caller's array changed after the knowledge was built does not reach the agent, and the
    knowledge's arrays cannot be written."""
    import dataclasses
    from study.vehicle.agent import AgentKnowledge
    base = np.eye(4)
    k = AgentKnowledge(**{f.name: None for f in dataclasses.fields(AgentKnowledge)
                          if f.default is dataclasses.MISSING} | {"T_vehicle_base": base, "H": np.ones((6, 8))})
    base[0, 3] = 5.0
    assert k.T_vehicle_base[0, 3] == 0.0, "T_vehicle_base follows the caller's array"
    with pytest.raises(ValueError):
        k.T_vehicle_base[0, 3] = 1.0
    with pytest.raises(ValueError):
        k.H[0, 0] = 2.0


def test_agents_broadcast_positions_on_their_slots_and_receive_them(params):
    w = World(params, load_scenario("hold"))
    truth = w.read_truth()
    dt = params.control.dt
    # 6.5 s: the first beacons the vehicles synchronise on (vehicle 1's USBL fix at about 2.2 s, the G_d the
    # others hear at about 4.2 s: the first surface slot carries the fix), then every position slot once and
    # its message delivered (about 0.6 s)
    for k in range(65):
        w.control_step(k * dt, truth)
    log = w.network.log_frame()
    sent = log[(log.event == "send") & (log.kind == "position")]
    first = sent.groupby("src").time.min().sort_index()
    assert list(first.index) == [0, 1, 2, 3], f"every vehicle sends its position: {first.to_dict()}"
    beacon = log[(log.event == "deliver") & (log.kind.isin(["gd", "usbl_fix"]))].groupby("receiver").time.min()
    for i, t in first.items():
        assert t > beacon[i], f"vehicle {i + 1} sent at {t:.2f} s, before its first beacon at {beacon[i]:.2f} s"
    sched = w.schedule
    for i, t in sent.groupby("src").time:
        start = next(sl.start for sl in sched.slots if sl.kind == "position" and sl.src == i)
        # on its slot (default clocks: true time), up to the travel time the vehicle does not know late
        lag = ((t - start) % sched.frame).to_numpy()
        assert np.all(lag < params.network.max_range / params.network.sound_speed), f"vehicle {i + 1}: {lag}"
    for i, agent in enumerate(w.agents):
        assert set(agent._others_obj) == set(range(4)) - {i}, f"agent {i+1} knows {sorted(agent._others_obj)}"


def test_gps_error_shared_by_fix_and_its_gd_cancels_in_the_swarm_vector(world):
    """Eq. 19-20: a USBL fix carries G_d formed with the surface position of the fix instant, so a GPS
    error of that instant (absent from the last G_d broadcast) moves eta_i and G_d alike."""
    import copy
    rate = np.array([0.1, 0.02, 0.0])
    broadcast = (0.0, np.array([1.0, 2.0, 20.0]), rate)       # G_d broadcast at t = 0, GPS error of t = 0
    gps_error = np.array([0.7, -0.4, 0.0])                     # the GPS error of the fix instants
    a, b = copy.deepcopy(world.agents[0]), copy.deepcopy(world.agents[0])
    for agent, e in ((a, np.zeros(3)), (b, gps_error)):
        agent._gd, agent._gd_seen = broadcast, 0.0
        for t_fix in (2.0, 7.0, 12.0):
            true_gd = broadcast[1] + rate * t_fix
            eta = true_gd + np.array([3.0, -1.0, 0.0]) + 0.05 * t_fix * np.array([1.0, 0.0, 0.0])
            agent._prop.predict(t_fix + 0.5, np.zeros(2))
            agent._use_fix(t_fix + 0.5, eta + e, true_gd + e, t_fix)
        agent._prop.predict(14.0, np.zeros(2))
    d_a = a._prop.position()[:2] - a._desired_position(14.0)[:2]
    d_b = b._prop.position()[:2] - b._desired_position(14.0)[:2]
    shift = b._prop.position()[:2] - a._prop.position()[:2]
    assert np.allclose(shift, gps_error[:2], atol=1e-9), "the world estimate carries the fixes' GPS error"
    assert np.allclose(d_b, d_a, atol=1e-9), \
        f"swarm vector eta_i - G_d moved by {d_b - d_a} m with a GPS error common to the fixes and their G_d"
