"""An independent raw Cyclone DDS endpoint for the tests: own types, own QoS, own config.

Nothing here imports ``drillstring_common.ros``. (No ``from __future__ import annotations``:
cyclonedds resolves the IdlStruct annotations at runtime.)
"""

import threading
import time

import numpy as np
from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import Listener, Qos
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from dds_peer import RawClock, RawFloat64, RawHeader, RawJointState, RawTime, raw_qos
from rec_helpers import RAW_DOMAIN, RAW_PARTICIPANT

__all__ = [
    "RawClock", "RawFloat64", "RawHeader", "RawJointState", "RawParticipant", "RawTime",
    "Receiver", "raw_qos", "wait_count",
]


class Receiver:
    """A raw reader that stamps every sample with time.monotonic() in its listener."""

    def __init__(self, raw, topic: str, cls, qos: Qos) -> None:
        self.got: list[tuple[float, object]] = []
        self.lock = threading.Lock()
        listener = Listener(on_data_available=self._on_data)
        self.reader = DataReader(raw.dp, raw.topic(topic, cls), qos, listener=listener)

    def _on_data(self, reader) -> None:
        now = time.monotonic()
        if reader is None:  # a callback racing the reader's deletion at the end of a test
            return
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
