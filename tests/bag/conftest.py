"""Fixtures for the bag tests: CDR built by ``rosbags`` (independent of the writer) and sample bags."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from drillstring_common.ros.qos import CLOCK, LATCHED, SENSOR_DATA
from drillstring_sim.bag.writer import BagWriter

JOINTS = ("rotary_table", "drill_pipe", "drill_collar", "bit")
JS = "sensor_msgs/msg/JointState"
F64 = "std_msgs/msg/Float64"
CLK = "rosgraph_msgs/msg/Clock"


class Cdr:
    """Serialize messages with ``rosbags``' Jazzy type store."""

    def __init__(self) -> None:
        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.t = self.store.types

    def _time(self, t_ns: int):
        return self.t["builtin_interfaces/msg/Time"](
            sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000
        )

    def joint_state(self, t_ns, position, velocity, effort, names=JOINTS) -> bytes:
        msg = self.t[JS](
            header=self.t["std_msgs/msg/Header"](stamp=self._time(t_ns), frame_id=""),
            name=list(names),
            position=np.asarray(position, dtype=float),
            velocity=np.asarray(velocity, dtype=float),
            effort=np.asarray(effort, dtype=float),
        )
        return bytes(self.store.serialize_cdr(msg, JS))

    def float64(self, x: float) -> bytes:
        return bytes(self.store.serialize_cdr(self.t[F64](data=float(x)), F64))

    def clock(self, t_ns: int) -> bytes:
        return bytes(self.store.serialize_cdr(self.t[CLK](clock=self._time(t_ns)), CLK))


@pytest.fixture(scope="session")
def cdr() -> Cdr:
    return Cdr()


@dataclass
class Sample:
    """What :func:`write_sample` wrote, for comparisons."""

    messages: list[tuple[str, bytes, int]]  # (topic, data, log_time_ns) in write order
    n_js: int
    wob: list[tuple[int, float]]


def write_sample(target, cdr: Cdr, n: int = 50, ns: str = "/drillstring", **kw) -> Sample:
    """A small rig recording: /clock, joint_states at 100 Hz, two WOB steps."""
    msgs: list[tuple[str, bytes, int]] = []
    wob = [(0, 40_000.0), (250_000_000, 60_000.0)]
    with BagWriter(target, **kw) as bag:
        bag.add_topic(f"{ns}/joint_states", JS, SENSOR_DATA)
        bag.add_topic(f"{ns}/wob", F64, LATCHED)
        bag.add_topic("/clock", CLK, CLOCK)
        w = 0
        for i in range(n):
            t = i * 10_000_000
            while w < len(wob) and wob[w][0] <= t:
                data = cdr.float64(wob[w][1])
                bag.write(f"{ns}/wob", data, wob[w][0])
                msgs.append((f"{ns}/wob", data, wob[w][0]))
                w += 1
            for topic, data in (
                ("/clock", cdr.clock(t)),
                (
                    f"{ns}/joint_states",
                    cdr.joint_state(
                        t,
                        [0.01 * i * k for k in range(4)],
                        [1.0 + 0.1 * k - 0.05 * i for k in range(4)],
                        [1000.0 + i, 0.0, 0.0, -500.0 - i],
                    ),
                ),
            ):
                bag.write(topic, data, t)
                msgs.append((topic, data, t))
    return Sample(msgs, n, wob)


@pytest.fixture()
def sample_bag(tmp_path: Path, cdr: Cdr) -> tuple[Path, Sample]:
    path = tmp_path / "run.mcap"
    return path, write_sample(path, cdr)


@pytest.fixture(autouse=True)
def _no_mcap_ros2_deprecation():
    # mcap_ros2.reader warns about its own (copied) module docstring at import.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module="mcap_ros2")
        yield


@pytest.fixture(scope="session")
def make_sample(cdr: Cdr):
    """``make_sample(target, n=50, ns="/drillstring", **writer_kwargs) -> Sample``."""

    def make(target, n: int = 50, ns: str = "/drillstring", **kw) -> Sample:
        return write_sample(target, cdr, n=n, ns=ns, **kw)

    return make
