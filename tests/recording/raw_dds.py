"""An independent raw Cyclone DDS endpoint for the tests: own types, own QoS, own config.

Nothing here imports ``drillstring_sim.ros``. (No ``from __future__ import annotations``:
cyclonedds resolves the IdlStruct annotations at runtime.)
"""

import threading
import time
from dataclasses import dataclass, field

import numpy as np
from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import Listener, Policy, Qos
from cyclonedds.idl import IdlStruct, types
from cyclonedds.idl.annotations import final
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration
from rec_helpers import RAW_DOMAIN, RAW_PARTICIPANT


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


def raw_qos(*, reliable=True, transient_local=False) -> Qos:
    return Qos(
        Policy.History.KeepAll,
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        if reliable else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


class Receiver:
    """A raw reader that stamps every sample with time.monotonic() in its listener."""

    def __init__(self, raw, topic: str, cls, qos: Qos) -> None:
        self.got: list[tuple[float, object]] = []
        self.lock = threading.Lock()
        listener = Listener(on_data_available=self._on_data)
        self.reader = DataReader(raw.dp, raw.topic(topic, cls), qos, listener=listener)

    def _on_data(self, reader) -> None:
        now = time.monotonic()
        samples = reader.take(N=10_000)
        with self.lock:
            self.got.extend((now, s) for s in samples if not isinstance(s, InvalidSample))

    def samples(self) -> list[object]:
        with self.lock:
            return [s for _, s in self.got]

    def times(self) -> np.ndarray:
        with self.lock:
            return np.array([t for t, _ in self.got])


class RawParticipant:
    """The test process's participant on the claimed domain (one per process)."""

    def __init__(self) -> None:
        self.domain, self.dp = RAW_DOMAIN, RAW_PARTICIPANT  # made when DOMAIN was claimed
        self.topics: dict[str, Topic] = {}
        self.publications = BuiltinDataReader(self.dp, BuiltinTopicDcpsPublication)

    def topic(self, name: str, cls) -> Topic:
        if name not in self.topics:
            self.topics[name] = Topic(self.dp, name, cls)
        return self.topics[name]


def wait_count(receiver: "Receiver", n: int, timeout: float = 5.0) -> None:
    """Wait until ``receiver`` has ``n`` samples or ``timeout`` (s) passed."""
    deadline = time.monotonic() + timeout
    while len(receiver.samples()) < n and time.monotonic() < deadline:
        time.sleep(0.01)
