"""The lockstep protocol (glider_sim.ros.lockstep) without DDS: events in, actions out."""
import math

import pytest

from glider_sim.ros import lockstep as ls

ACTUATORS = ("pump", "battery")


def kinds(actions):
    return [type(a).__name__ for a in actions]


def started(controllers=(), **kw):
    """A protocol past its start: both actuator nodes answered /clock = 0."""
    p = ls.Lockstep(1.0, ACTUATORS, controllers, **kw)
    p.graph(set(controllers), recorder_present=False, recorder_ready=False)   # they listen
    assert kinds(p.advance(0.0)) == ["Clock", "Log"]             # /clock = 0; "waiting for ..."
    for a in ACTUATORS:
        p.reported_at(a, 0.0)
    return p


def answer(p, t, now=0.0, controllers=()):
    """The nodes' answers to the tick at t: acks, then the positions at the next /clock."""
    for c in controllers:
        p.acked_at(c, t)
    out = p.advance(now)
    for a in p.external:
        p.reported_at(a, t + 1.0)
    return out + p.advance(now)


def test_one_tick_order_and_controller_acks():
    p = started(controllers=("mission_node",))
    out = p.advance(0.0)
    assert out == [ls.Tick(0.0)]                                 # the state at t = 0, then wait
    assert p.advance(0.0) == [] and p.waiting_for() == "tick acknowledgements from mission_node"
    p.acked_at("mission_node", 0.0)
    assert p.advance(0.0) == [ls.Clock(1.0)]
    assert "positions from battery_node, pump_node" == p.waiting_for()
    p.reported_at("pump", 1.0)
    assert p.advance(0.0) == []                                  # the battery has not reported yet
    p.reported_at("battery", 1.0)
    assert p.advance(0.0) == [ls.Integrate(1.0), ls.Tick(1.0)]
    assert p.t == 1.0 and p.ticks == 1


def test_flow_control_waits_for_the_recorder_window():
    p = started(window_ticks=3)
    p.graph({"recorder_node", "recorder_node_reader"}, recorder_present=True, recorder_ready=True)
    p.recorder_progress(0.0)
    clocks = []
    for k in range(10):
        out = answer(p, p.t)
        clocks += [a.t for a in out if isinstance(a, ls.Clock)]
    assert clocks == [1.0, 2.0, 3.0]                             # at most 3 ticks ahead of t = 0
    assert p.waiting_for().startswith("the recorder: it has written up to t = 0 s")
    p.recorder_progress(2.0)
    out = answer(p, p.t) + answer(p, p.t) + answer(p, p.t)
    assert [a.t for a in out if isinstance(a, ls.Clock)] == [4.0, 5.0]
    assert p.t - p.progress <= 3.0


def test_a_lagging_recorder_is_waited_for_past_max_wait_and_a_departed_one_is_not():
    p = started(window_ticks=2, max_wait_s=5.0)
    p.graph({"recorder_node_reader"}, True, True)
    p.recorder_progress(0.0)
    answer(p, 0.0)
    answer(p, 1.0)
    assert p.t == 2.0
    out = p.advance(60.0)                                        # a minute later: still waiting, and says so
    assert not any(isinstance(a, ls.Clock) for a in out)
    assert any(isinstance(a, ls.Log) and "waiting" in a.text and "recorder" in a.text for a in out)
    p.graph({"dynamics_node"}, recorder_present=False, recorder_ready=False)
    assert p.advance(61.0) == [ls.Clock(3.0)]


def test_without_a_recorder_nothing_waits():
    p = started(window_ticks=1)
    for _ in range(50):
        answer(p, p.t)
    assert p.t == 50.0 and p.progress == -math.inf


def test_silent_controller_is_logged_and_skipped_after_max_wait():
    p = started(controllers=("mission_node",), max_wait_s=5.0)
    p.advance(0.0)
    assert p.advance(4.0) == []
    out = p.advance(6.0)
    assert isinstance(out[0], ls.Log) and "mission_node" in out[0].text and out[0].level == "warning"
    assert ls.Clock(1.0) in out


def test_alone_it_says_what_it_waits_for_then_runs_internal_actuators():
    p = ls.Lockstep(1.0, ACTUATORS, actuator_wait_s=10.0)
    out = p.advance(0.0)
    logs = [a.text for a in out if isinstance(a, ls.Log)]
    assert len(logs) == 1
    assert "battery_node, pump_node" in logs[0] and "ros2 run glider_sim pump_node" in logs[0]
    assert "internal_actuators:=true" in logs[0]
    assert not any(isinstance(a, ls.Log) for a in p.advance(1.0))            # not every poll
    assert any(isinstance(a, ls.Log) for a in p.advance(5.5))                # again after 5 s
    p.graph({"dynamics_node", "battery_node"}, False, False)              # only the battery node started
    out = p.advance(10.5)
    assert ls.UseInternal(frozenset({"pump"})) in out
    assert any(isinstance(a, ls.Log) and "pump" in a.text and "emulators" in a.text for a in out)
    assert p.waiting_for() == "actuator nodes battery_node"                  # it is in the graph: wait
    p.reported_at("battery", 0.0)
    out = p.advance(11.0)
    assert out[0] == ls.Tick(0.0) and ls.Clock(1.0) in out
    p.reported_at("battery", 1.0)
    assert ls.Integrate(1.0) in p.advance(11.0)


def test_internal_actuators_run_at_once_tick_by_tick():
    p = ls.Lockstep(1.0, ACTUATORS, internal_actuators=True, duration_s=100.0)
    out = p.advance(0.0)
    assert out[:2] == [ls.UseInternal(frozenset(ACTUATORS)), ls.Log("warning", out[1].text)]
    assert out[2:] == [ls.Tick(0.0), ls.Clock(1.0), ls.Integrate(1.0), ls.Tick(1.0)]   # one tick a call
    integrated = [1.0]
    while not p.done:
        integrated += [a.t for a in p.advance(0.0, max_ticks=7) if isinstance(a, ls.Integrate)]
    assert integrated == [float(k) for k in range(1, 101)]


def test_real_time_factor_paces_the_clock():
    p = started(real_time_factor=2.0)
    assert ls.Clock(1.0) in p.advance(0.0)                       # the first tick goes at once
    p.reported_at("pump", 1.0)
    p.reported_at("battery", 1.0)
    out = p.advance(0.1)
    assert ls.Integrate(1.0) in out and not any(isinstance(a, ls.Clock) for a in out)
    assert ls.Clock(2.0) in p.advance(0.5)                        # dt / rtf = 0.5 s later


def test_waits_for_the_recorder_to_subscribe_when_asked():
    p = started(wait_for_recorder=True)
    out = p.advance(0.0)
    assert ls.Tick(0.0) not in out
    assert p.waiting_for() == "the recorder (wait_for_recorder is true)"
    p.graph({"recorder_node_reader"}, True, True)
    p.recorder_progress(0.0)
    assert p.advance(0.1)[0] == ls.Tick(0.0)


@pytest.mark.parametrize("kw", [{"window_ticks": 0}, {"dt": 0.0}, {"dt": math.nan}])
def test_bad_settings_are_refused(kw):
    kw = {"dt": 1.0, **kw}
    with pytest.raises(ValueError):
        ls.Lockstep(kw.pop("dt"), ACTUATORS, **kw)


def test_a_controller_that_left_the_graph_is_no_longer_waited_for():
    """In a fleet one glider's mission ends first: its mission node exits, the others go on."""
    ctl = ("glider1/mission_node", "glider2/mission_node")
    p = ls.Lockstep(1.0, ["glider1/pump", "glider2/pump"], ctl)
    out = p.advance(0.0)
    assert "ros2 run glider_sim pump_node --ros-args -r __ns:=/glider1" in out[-1].text
    p.graph(set(ctl) | {"glider1/pump_node", "glider2/pump_node"}, False, False)
    for a in ("glider1/pump", "glider2/pump"):
        p.reported_at(a, 0.0)
    assert p.advance(0.0) == [ls.Tick(0.0)]
    p.acked_at("glider2/mission_node", 0.0)
    assert p.advance(0.0) == [] and "glider1/mission_node" in p.waiting_for()
    p.graph({"glider2/mission_node", "glider1/pump_node", "glider2/pump_node"}, False, False)
    assert p.advance(0.1) == [ls.Clock(1.0)]


def test_the_first_tick_waits_until_every_controller_listens():
    """A controller whose subscriptions have not matched yet would miss the state at t = 0 and
    answer a tick late, and the graph's run would leave the engine's."""
    p = started(controllers=("mission_node",))
    p.graph({"mission_node"}, False, False, listening=set())
    assert p.advance(0.0) == [] and p.waiting_for() == "controllers mission_node"
    p.graph({"mission_node"}, False, False, listening={"mission_node"})
    assert p.advance(0.0) == [ls.Tick(0.0)]


def test_a_controller_absent_at_the_start_is_not_waited_for_until_it_joins():
    p = ls.Lockstep(1.0, ACTUATORS, ("mission_node",), actuator_wait_s=10.0)
    p.graph({"dynamics_node", "pump_node", "battery_node"}, False, False)
    for a in ACTUATORS:
        p.reported_at(a, 0.0)
    assert kinds(p.advance(5.0)) == ["Clock", "Log"] and p.waiting_for() == "controllers mission_node"
    out = p.advance(10.0)
    # the state at t = 0, then /clock = 1 at once: no ack is awaited from it
    assert out[1:] == [ls.Tick(0.0), ls.Clock(1.0)] and "going on without mission_node" in out[0].text
    p.graph({"dynamics_node", "mission_node"}, False, False)
    assert p.waited_controllers == {"mission_node"}              # it joined: from now on it is
