"""A node setting another node's parameters over DDS: ParameterClient (the DDS backend's service
client) against a node serving its parameters (the DDS backend's six services), in one process
on loopback: answers, refusals with the target's reasons, replies kept apart per client,
late replies dropped, no server."""

import random
import time

import pytest

from drillstring_common.errors import ParameterError
from drillstring_common.ros import msgs
from drillstring_common.ros.parameter_services import ParameterClient
from drillstring_common.ros.parameters import ParameterSpec, SetResult
from drillstring_common.ros.transport import create_transport

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]
# this module's own ROS domain ids (the range given for this work: 170-189)
DOMAIN = random.SystemRandom().randint(185, 189)


def spin_until(transports, done, timeout=10.0, what="an answer"):
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise AssertionError(f"no {what} within {timeout} s")
        for t in transports:
            t.spin_once(0.005)


@pytest.fixture
def pair():
    """A target node with parameters (vd, a read-only name) and a caller, two participants."""
    server, caller = create_transport("dds", DOMAIN), create_transport("dds", DOMAIN)
    target = server.create_node("target", "/pc")
    changes = []
    target.declare_parameters(
        [ParameterSpec("vd", 6.0, "desired speed (rad/s)"),
         ParameterSpec("law", "pd", "the law", read_only=True)],
        on_set=lambda v: None if v["vd"] >= 0 else f"vd = {v['vd']!r}: must be >= 0",
        on_change=changes.append)
    node = caller.create_node("caller", "/pc")
    yield server, caller, target, node, changes
    caller.close()
    server.close()


def test_set_parameters_answers_with_the_targets_own_rules(pair):
    server, caller, target, node, changes = pair
    pc = ParameterClient(node, "/pc/target")
    assert pc.client.name == "/pc/target/set_parameters"
    spin_until([server, caller], pc.ready, what="the target's service")
    got = []
    pc.set({"vd": 4.5}, got.append)
    pc.set({"vd": -1.0}, got.append)
    pc.set({"law": "pid", "vd": 5}, got.append)
    spin_until([server, caller], lambda: len(got) == 3, what="three answers")
    assert got[0] == [SetResult(True, "")]
    assert got[1] == [SetResult(False, "vd = -1.0: must be >= 0")]
    assert got[2] == [SetResult(False, "Trying to set a read-only parameter: law."),
                      SetResult(False, "Wrong parameter type, expected 'Type.DOUBLE' got "
                                       "'Type.INTEGER'")]
    assert changes == [{"vd": 4.5}] and target.parameters.values["vd"] == 4.5
    assert pc.client.pending == 0 and pc.client.response_count == 3


def test_two_clients_each_get_their_own_replies_and_a_forgotten_one_is_dropped(pair):
    server, caller, _target, node, _changes = pair
    a, b = ParameterClient(node, "/pc/target"), ParameterClient(node, "/pc/target")
    spin_until([server, caller], lambda: a.ready() and b.ready(), what="the service")
    got_a, got_b, late = [], [], []
    a.set({"vd": 1.0}, got_a.append)
    b.set({"vd": 2.0}, got_b.append)
    b.set({"vd": 3.0}, got_b.append)
    b.forget(b.set({"vd": 4.0}, late.append))  # given up on before its reply
    spin_until([server, caller], lambda: len(got_a) == 1 and len(got_b) == 2,
               what="both clients' answers")
    for _ in range(20):  # the forgotten request's reply comes, and goes nowhere
        server.spin_once(0.005)
        caller.spin_once(0.005)
    assert got_a == [[SetResult(True)]] and got_b == [[SetResult(True)]] * 2 and late == []
    assert a.client.response_count == 1 and b.client.response_count == 2
    assert _target.parameters.values["vd"] == 4.0  # the server did answer it


def test_no_server_and_bad_requests():
    with create_transport("dds", DOMAIN) as t:
        node = t.create_node("lonely", "/pc_none")
        pc = ParameterClient(node, "/pc_none/nobody")
        t.spin_once(0.2)
        assert not pc.ready()
        with pytest.raises(ParameterError, match="must be absolute"):
            ParameterClient(node, "nobody")
        with pytest.raises(ParameterError, match="SetParameters_Request"):
            pc.client.call_async(msgs.Float64(data=1.0), print)
        with pytest.raises(ParameterError):
            pc.set({"vd": {"not": "a parameter value"}}, print)
        assert pc.client.pending == 0
