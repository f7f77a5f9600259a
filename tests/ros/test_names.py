"""ROS name rules, expansion under a namespace, and the ROS -> DDS topic mapping."""

from __future__ import annotations

import pytest

from drillstring_common.errors import ParameterError
from drillstring_common.ros import names


@pytest.mark.parametrize(
    ("topic", "namespace", "node", "expected"),
    [
        ("joint_states", "/drillstring", "plant", "/drillstring/joint_states"),
        ("joint_states", "/", "plant", "/joint_states"),
        ("/clock", "/drillstring", "plant", "/clock"),
        ("a/b", "/rig1/sim", "plant", "/rig1/sim/a/b"),
        ("~", "/drillstring", "plant", "/drillstring/plant"),
        ("~/status", "/drillstring", "plant", "/drillstring/plant/status"),
        ("~/status", "/", "plant", "/plant/status"),
        ("{node}/cmd", "/drillstring", "pd", "/drillstring/pd/cmd"),
        ("{ns}/wob", "/drillstring", "pd", "/drillstring/wob"),
        ("{namespace}/wob", "/", "pd", "/wob"),
        ("/x/{node}", "/drillstring", "pd", "/x/pd"),
    ],
)
def test_resolve_topic_name(topic, namespace, node, expected):
    assert names.resolve_topic_name(topic, namespace, node) == expected


@pytest.mark.parametrize(
    ("topic", "rule"),
    [
        ("", "must not be empty"),
        ("joint states", "character ' '"),
        ("a-b", "character '-'"),
        ("a/", "must not end with '/'"),
        ("a//b", "repeated '/'"),
        ("2fast", "starts with a number"),
        ("a/9b", "starts with a number"),
        ("~x", "'~' must be followed by '/'"),
        ("a/~", "'~' is only allowed as the first character"),
        ("{node", "unbalanced"),
        ("{a{b}}", "unbalanced or nested"),
        ("{}", "substitution {} must be"),
    ],
)
def test_invalid_topic_names_name_the_rule(topic, rule):
    with pytest.raises(ParameterError) as err:
        names.resolve_topic_name(topic, "/drillstring", "plant")
    assert rule in str(err.value)
    assert repr(topic) in str(err.value)


def test_private_and_node_substitution_need_a_node_name():
    with pytest.raises(ParameterError, match="needs a node name"):
        names.resolve_topic_name("~/status", "/drillstring")
    with pytest.raises(ParameterError, match="needs a node name"):
        names.resolve_topic_name("{node}/x", "/drillstring")
    with pytest.raises(ParameterError, match=r"unknown substitution \{bogus\}"):
        names.resolve_topic_name("{bogus}/x", "/drillstring", "plant")


@pytest.mark.parametrize("name", ["plant", "pd_controller", "_hidden", "Node2", "a" * 255])
def test_valid_node_names(name):
    assert names.validate_node_name(name) == name


@pytest.mark.parametrize(
    ("name", "rule"),
    [
        ("", "must not be empty"),
        ("2plant", "must not start with a number"),
        ("my-node", "character '-'"),
        ("ns/node", "character '/'"),
        ("a" * 256, "longer than 255"),
    ],
)
def test_invalid_node_names(name, rule):
    with pytest.raises(ParameterError) as err:
        names.validate_node_name(name)
    assert rule in str(err.value) and "node name" in str(err.value)


@pytest.mark.parametrize("namespace", ["/", "/drillstring", "/rig1/sim", "/_x"])
def test_valid_namespaces(namespace):
    assert names.validate_namespace(namespace) == namespace


@pytest.mark.parametrize(
    ("namespace", "rule"),
    [
        ("", "must not be empty"),
        ("drillstring", "must be absolute"),
        ("/drillstring/", "must not end with '/'"),
        ("//x", "repeated '/'"),
        ("/1rig", "starts with a number"),
        ("/rig~", "character '~'"),
        ("/" + "a" * 245, "longer than 245"),
    ],
)
def test_invalid_namespaces(namespace, rule):
    with pytest.raises(ParameterError) as err:
        names.validate_namespace(namespace)
    assert rule in str(err.value)


@pytest.mark.parametrize(
    ("given", "normalized"), [(None, "/"), ("", "/"), ("rig1", "/rig1"), ("/rig1", "/rig1")]
)
def test_normalize_namespace_like_rcl(given, normalized):
    assert names.normalize_namespace(given) == normalized


def test_full_topic_name_length_limit_is_rmw_s():
    ok = "/" + "a" * (names.TOPIC_MAX_LENGTH - 1)
    assert names.validate_full_topic_name(ok) == ok
    with pytest.raises(ParameterError, match="longer than 247"):
        names.validate_full_topic_name(ok + "a")


def test_relative_topic_rejected_where_absolute_required():
    with pytest.raises(ParameterError, match="must be absolute"):
        names.dds_topic_name("joint_states")


@pytest.mark.parametrize(
    ("ros", "dds"),
    [
        ("/drillstring/bit_velocity", "rt/drillstring/bit_velocity"),
        ("/clock", "rt/clock"),
        ("/rig1/joint_states", "rt/rig1/joint_states"),
    ],
)
def test_dds_topic_mapping_round_trips(ros, dds):
    assert names.dds_topic_name(ros) == dds
    assert names.ros_topic_name(dds) == ros


def test_non_ros_dds_topic_is_rejected():
    with pytest.raises(ParameterError, match="is not a ROS topic"):
        names.ros_topic_name("ros_discovery_info")


def test_fully_qualified_node_name():
    assert names.fully_qualified_node_name("/", "plant") == "/plant"
    assert names.fully_qualified_node_name("/drillstring", "plant") == "/drillstring/plant"
