"""common.LatchedState without DDS: a latched (depth 1) state writer whose reader has not acknowledged
the previous state holds the next one, and the tick acknowledgement after it, until the reader has it;
nothing waits inside a call, and a reader that never answers is given up after STATE_ACK_TIMEOUT_S."""
import time

import pytest

from glider_sim.ros.nodes import common


class Writer:
    """A reliable keep-last-1 writer as the reader sees it: `delivered` is what the reader got; a
    message published before the reader acknowledged the previous one replaces it unseen."""

    def __init__(self, topic):
        self.topic_name, self.delivered, self.in_flight, self.asked = topic, [], None, []

    def wait_for_all_acked(self, timeout):
        self.asked.append(timeout.nanoseconds)
        return self.in_flight is None

    def publish(self, msg):
        self.in_flight = msg                     # depth 1: an unacknowledged one is dropped

    def ack(self):
        if self.in_flight is not None:
            self.delivered.append(self.in_flight)
            self.in_flight = None


class Timer:
    def __init__(self, callback):
        self.callback, self.running = callback, True

    def cancel(self):
        self.running = False

    def reset(self):
        self.running = True


class Node:
    def __init__(self):
        self.timers, self.writers = [], []

    def create_timer(self, period, callback, clock=None):
        self.timers.append(Timer(callback))
        return self.timers[-1]

    def create_publisher(self, msg_type, topic, qos):
        assert qos.depth == 1 and qos.durability.name == "TRANSIENT_LOCAL"     # latched
        self.writers.append(Writer(topic))
        return self.writers[-1]


def poll(node, times=1):
    for _ in range(times):
        for timer in node.timers:
            if timer.running:
                timer.callback()


@pytest.fixture
def state():
    node = Node()
    latched = common.LatchedState(node)
    return node, latched, latched.publisher(str, "mission/state")


def test_a_state_goes_out_at_once_when_the_reader_has_the_previous_one(state):
    node, latched, pub = state
    acks = []
    latched.publish(pub, "IDLE")
    assert pub.in_flight == "IDLE" and not latched.busy
    assert latched.then(lambda: acks.append(0))               # the tick is acknowledged at once
    assert acks == [0] and not node.timers[0].running          # no polling while nothing waits
    assert all(ns == 0 for ns in pub.asked)                    # asked without waiting


def test_the_next_state_and_the_tick_ack_wait_until_the_reader_has_the_previous_state(state):
    node, latched, pub = state
    acks = []
    latched.publish(pub, "PRE_DIVE")
    latched.publish(pub, "DIVE")                               # the reader has not acknowledged PRE_DIVE
    assert pub.in_flight == "PRE_DIVE" and latched.busy
    assert not latched.then(lambda: acks.append(1))
    poll(node, 5)
    assert acks == [] and node.timers[0].running               # still waiting, no call blocked
    pub.ack()
    poll(node)
    assert pub.in_flight == "DIVE" and acks == [1] and not node.timers[0].running
    pub.ack()
    assert pub.delivered == ["PRE_DIVE", "DIVE"]               # nothing lost
    # without the queue the writer would have replaced PRE_DIVE unseen
    bare = Writer("mission/state")
    bare.publish("PRE_DIVE")
    bare.publish("DIVE")
    bare.ack()
    assert bare.delivered == ["DIVE"]


def test_a_reader_that_never_acknowledges_is_given_up_after_the_timeout(state, monkeypatch):
    node, latched, pub = state
    monkeypatch.setattr(common, "STATE_ACK_TIMEOUT_S", 0.05)
    acks = []
    latched.publish(pub, "DIVE")
    latched.publish(pub, "BRAKE")
    latched.then(lambda: acks.append(2))
    poll(node)
    assert acks == []
    time.sleep(0.06)
    poll(node)
    assert pub.in_flight == "BRAKE" and acks == [2] and not latched.busy


def test_finish_sends_what_still_waits_and_runs_the_held_acknowledgements(state):
    node, latched, pub = state
    acks = []
    latched.publish(pub, "ASCEND")
    latched.publish(pub, "COMPLETE")
    latched.then(lambda: acks.append(3))
    latched.finish()
    assert pub.in_flight == "COMPLETE" and acks == [3] and not latched.busy
    assert not node.timers[0].running
