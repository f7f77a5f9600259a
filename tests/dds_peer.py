"""The tests' own raw Cyclone DDS peer: ROS 2 DDS types, QoS and loopback config, by hand.

Independent of the project on purpose: nothing here imports ``drillstring_sim``. Tests use
these to check, from the outside, what a Jazzy node would see of the rig (``rt/`` names,
type names, XCDR1 bytes, QoS) and to inject traffic. (No ``from __future__ import
annotations``: cyclonedds resolves the IdlStruct annotations at runtime.)
"""

import time
from dataclasses import dataclass, field

from cyclonedds._clayer import ddspy_take
from cyclonedds.core import InstanceState, Policy, Qos, SampleState, ViewState
from cyclonedds.idl import IdlStruct, types
from cyclonedds.idl.annotations import final
from cyclonedds.sub import DataReader
from cyclonedds.util import duration

INFINITE = duration(infinite=True)
ANY = SampleState.Any | ViewState.Any | InstanceState.Any
NS = 1_000_000_000
# REP-2011 hashes as a Jazzy install publishes them (interop design doc), not computed here
FLOAT64_HASH = "RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a"
JOINT_STATE_HASH = "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
RAW_LOOPBACK = """<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">
<General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Discovery><ParticipantIndex>auto</ParticipantIndex>
<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"""


@final
@dataclass
class RawTime(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


@final
@dataclass
class RawHeader(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: RawTime = field(default_factory=RawTime)
    frame_id: str = ""


@final
@dataclass
class RawFloat64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: types.float64 = 0.0


@final
@dataclass
class RawJointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: RawHeader = field(default_factory=RawHeader)
    name: types.sequence[str] = field(default_factory=list)
    position: types.sequence[types.float64] = field(default_factory=list)
    velocity: types.sequence[types.float64] = field(default_factory=list)
    effort: types.sequence[types.float64] = field(default_factory=list)


@final
@dataclass
class RawClock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: RawTime = field(default_factory=RawTime)


@final
@dataclass
class RawKeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@final
@dataclass
class RawStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: types.byte = 0  # ROS byte: an octet (XTypes BYTE)
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: types.sequence[RawKeyValue] = field(default_factory=list)


@final
@dataclass
class RawDiagnostics(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: RawHeader = field(default_factory=RawHeader)
    status: types.sequence[RawStatus] = field(default_factory=list)


@final
@dataclass
class RawGid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: types.array[types.uint8, 16] = field(default_factory=lambda: bytes(16))


@final
@dataclass
class RawNodeInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    # string<=256 in rmw_dds_common: the bound is part of the XTypes type both sides announce
    node_namespace: types.bounded_str[256] = ""
    node_name: types.bounded_str[256] = ""
    reader_gid_seq: types.sequence[RawGid] = field(default_factory=list)
    writer_gid_seq: types.sequence[RawGid] = field(default_factory=list)


@final
@dataclass
class RawParticipantInfo(
    IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"
):
    gid: RawGid = field(default_factory=RawGid)
    node_entities_info_seq: types.sequence[RawNodeInfo] = field(default_factory=list)


def raw_qos(*, depth=10, keep_all=False, transient_local=False, reliable=True) -> Qos:
    """What a ROS endpoint asks for, built by hand; XCDR1 is the only representation."""
    return Qos(
        Policy.History.KeepAll if keep_all else Policy.History.KeepLast(depth),
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        if reliable
        else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def take_raw_bytes(reader: DataReader) -> list[bytes]:
    """The serialized samples (CDR header included) as they arrived, data-less ones skipped."""
    ret = ddspy_take(reader._ref, ANY, 1000)
    assert not isinstance(ret, int), f"take failed: {ret}"
    return [data for data, info in ret if info.valid_data]


def wait_for(predicate, timeout: float, what: str, poll: float = 0.01):
    """Poll ``predicate`` until truthy (returned) or fail after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
