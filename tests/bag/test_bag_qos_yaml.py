"""offered_qos_profiles YAML: Jazzy's exact text, the integer form of older distros, round trips."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from rosbags.rosbag2.metadata import parse_qos as rosbags_parse_qos

from drillstring_common.errors import BagError
from drillstring_common.ros import qos as rig_qos
from drillstring_common.ros.qos import QosProfile
from drillstring_sim.bag.qos_yaml import (
    INFINITE,
    UNSPECIFIED,
    OfferedQos,
    dump_offered_qos,
    parse_offered_qos,
    profiles_from_yaml,
)

# The channel-metadata value from ros2/rosbag2 PR #1476 (which introduced the string form for
# metadata version 9, i.e. Jazzy), quoted in that thread from the temporary file of the
# rosbag2_storage test `metadata_reads_v4_fills_offered_qos_profiles`: YAML::Dump output.
JAZZY_LITERAL = (
    "- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: volatile\n"
    "  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n"
    "  liveliness: system_default\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
    "  avoid_ros_namespace_conventions: false"
)
# rosbag2_storage/test/rosbag2_storage/test_qos.cpp, TEST(TestQoS, supports_version_4).
ROSBAG2_V4_LITERAL = (
    "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 0\n"
    "    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 0\n"
    "  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n"
    "  avoid_ros_namespace_conventions: false\n"
)
# What `ros2 bag record` (Humble, v8) stores for a discovered publisher: history unknown (3).
HUMBLE_RECORDED = (
    "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n  deadline:\n"
    "    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n"
    "    nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n"
    "    nsec: 854775807\n  avoid_ros_namespace_conventions: false"
)
RIG_PROFILES = {
    name: getattr(rig_qos, name)
    for name in ("DEFAULT", "SENSOR_DATA", "CLOCK", "LATCHED", "DISCOVERY_WRITER",
                 "DISCOVERY_READER")
}


def test_dump_matches_jazzy_text_byte_for_byte():
    offered = OfferedQos(
        "keep_last", 1, "reliable", "volatile", UNSPECIFIED, UNSPECIFIED, "system_default",
        UNSPECIFIED, False,
    )
    assert dump_offered_qos(offered) == JAZZY_LITERAL
    assert parse_offered_qos(JAZZY_LITERAL) == [offered]


def test_rig_default_profile_text():
    # What a Cyclone/Fast DDS publisher with the rclcpp default profile reports in Jazzy.
    assert dump_offered_qos(rig_qos.DEFAULT) == (
        "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n"
        "  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  liveliness: automatic\n"
        "  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n"
        "  avoid_ros_namespace_conventions: false"
    )


def test_integer_form_of_rosbag2_v4():
    [o] = parse_offered_qos(ROSBAG2_V4_LITERAL)
    assert (o.history, o.depth, o.reliability, o.durability) == (
        "keep_last", 10, "reliable", "volatile",
    )
    assert o.liveliness == "system_default"
    assert o.deadline == o.lifespan == o.liveliness_lease_duration == UNSPECIFIED
    assert o.to_profile() == rig_qos.DEFAULT


def test_humble_recorded_history_unknown():
    [o] = parse_offered_qos(HUMBLE_RECORDED)
    assert o.history == "unknown" and o.depth == 0
    assert o.liveliness == "automatic" and o.deadline == INFINITE
    # rosbag2's player resets the history to keep_last 10 as well.
    assert o.to_profile() == QosProfile("keep_last", 10, "reliable", "volatile")


def test_version9_metadata_yaml_list_form():
    # A v9 metadata.yaml holds the list itself, not a string (rosbags' test fixture QOS_V9).
    text = """
offered_qos_profiles:
  - history: unknown
    depth: 0
    reliability: reliable
    durability: volatile
    deadline:
      sec: 9223372036
      nsec: 854775807
    lifespan:
      sec: 9223372036
      nsec: 854775807
    liveliness: automatic
    liveliness_lease_duration:
      sec: 9223372036
      nsec: 854775807
    avoid_ros_namespace_conventions: false
"""
    loaded = yaml.safe_load(text)["offered_qos_profiles"]
    assert parse_offered_qos(loaded) == parse_offered_qos(HUMBLE_RECORDED)


@pytest.mark.parametrize(
    ("sec", "nsec"),
    [(9223372036, 854775807), (0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)],
    ids=["cyclone-foxy", "fastrtps-foxy", "connext-foxy"],
)
def test_foxy_infinities_normalised(sec, nsec):
    # rosbag2 test_qos.cpp translates_bad_infinity_values, as a one-entry list.
    text = (
        f"- history: system_default\n  depth: 10\n  reliability: reliable\n"
        f"  durability: volatile\n  deadline:\n    sec: {sec}\n    nsec: {nsec}\n"
        f"  lifespan:\n    sec: {sec}\n    nsec: {nsec}\n  liveliness: system_default\n"
        f"  liveliness_lease_duration:\n    sec: {sec}\n    nsec: {nsec}\n"
        "  avoid_ros_namespace_conventions: false\n"
    )
    [o] = parse_offered_qos(text)
    assert o.deadline == o.lifespan == o.liveliness_lease_duration == INFINITE


@pytest.mark.parametrize("name", sorted(RIG_PROFILES))
def test_rig_profiles_round_trip(name):
    profile = RIG_PROFILES[name]
    text = dump_offered_qos(profile)
    [entry] = yaml.safe_load(text)
    assert list(entry) == [
        "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
        "liveliness_lease_duration", "avoid_ros_namespace_conventions",
    ]
    assert profiles_from_yaml(text) == [profile]
    # An independent parser (rosbags) reads the same values.
    [theirs] = rosbags_parse_qos(text)
    assert theirs.history.name.lower() == profile.history
    assert theirs.reliability.name.lower() == profile.reliability
    assert theirs.durability.name.lower() == profile.durability
    assert theirs.depth == profile.depth
    assert (theirs.deadline.sec, theirs.deadline.nsec) == INFINITE


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("history", 2, "keep_all"),
        ("history", 42, "unknown"),
        ("reliability", 2, "best_effort"),
        ("reliability", 4, "best_available"),
        ("reliability", "Reliable", "reliable"),
        ("durability", 1, "transient_local"),
        ("durability", "bogus", "unknown"),
        ("liveliness", 3, "manual_by_topic"),
        ("liveliness", 5, "best_available"),
    ],
)
def test_enum_table(field, value, expected):
    entry = yaml.safe_load(dump_offered_qos(rig_qos.DEFAULT))[0]
    entry[field] = value
    [o] = parse_offered_qos([entry])
    assert getattr(o, field) == expected


def test_empty_forms():
    assert dump_offered_qos([]) == "[]"
    assert parse_offered_qos("[]") == []
    assert parse_offered_qos("") == []
    assert parse_offered_qos([]) == []


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("{a: [", "not valid YAML"),
        ("history: keep_last", "list"),
        ("- 3", "must be a map"),
        ("- history: keep_last\n  depth: 1", "lacks key(s) reliability"),
    ],
)
def test_malformed_rejected(text, needle):
    with pytest.raises(BagError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        parse_offered_qos(text)


@pytest.mark.parametrize(
    ("field", "value"),
    [("depth", -1), ("depth", "ten"), ("deadline", {"sec": 1}),
     ("lifespan", {"sec": -1, "nsec": 0}), ("avoid_ros_namespace_conventions", "no")],
)
def test_bad_values_name_the_field(field, value):
    entry = yaml.safe_load(dump_offered_qos(rig_qos.DEFAULT))[0]
    entry[field] = value
    with pytest.raises(BagError, match=field):
        parse_offered_qos([entry])


@pytest.mark.parametrize(("policy", "value"), [("reliability", "unknown"),
                                               ("durability", "best_available")])
def test_unofferable_profile_rejected(policy, value):
    entry = yaml.safe_load(dump_offered_qos(rig_qos.DEFAULT))[0]
    entry[policy] = value
    [o] = parse_offered_qos([entry])
    with pytest.raises(BagError, match=policy):
        o.to_profile()


profiles = st.builds(
    QosProfile,
    history=st.sampled_from(["keep_last", "keep_all"]),
    depth=st.integers(1, 10_000),
    reliability=st.sampled_from(["reliable", "best_effort"]),
    durability=st.sampled_from(["volatile", "transient_local"]),
)
durations = st.tuples(st.integers(0, 2**63 // 10**9), st.integers(0, 999_999_999))
offered = st.builds(
    OfferedQos,
    history=st.sampled_from(["system_default", "keep_last", "keep_all", "unknown"]),
    depth=st.integers(0, 2**31),
    reliability=st.sampled_from(["system_default", "reliable", "best_effort", "best_available"]),
    durability=st.sampled_from(["system_default", "transient_local", "volatile", "unknown"]),
    deadline=durations,
    lifespan=durations,
    liveliness=st.sampled_from(["system_default", "automatic", "manual_by_topic"]),
    liveliness_lease_duration=durations,
    avoid_ros_namespace_conventions=st.booleans(),
)


@given(st.lists(profiles, max_size=4))
def test_profile_lists_round_trip(ps):
    assert profiles_from_yaml(dump_offered_qos(ps)) == ps


@given(st.lists(offered, min_size=1, max_size=3))
def test_offered_round_trip(os_):
    # Foxy infinities are normalised on parsing, so compare against the normalised form.
    def norm(o: OfferedQos) -> OfferedQos:
        fix = {(9223372036, 854775807), (0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}
        return OfferedQos(
            o.history, o.depth, o.reliability, o.durability,
            INFINITE if o.deadline in fix else o.deadline,
            INFINITE if o.lifespan in fix else o.lifespan,
            o.liveliness,
            INFINITE if o.liveliness_lease_duration in fix else o.liveliness_lease_duration,
            o.avoid_ros_namespace_conventions,
        )

    assert parse_offered_qos(dump_offered_qos(os_)) == [norm(o) for o in os_]
