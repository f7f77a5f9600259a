"""Fixtures of the Jazzy tests: rig nodes on the DDS backend, met by the real ros2 CLI."""

from __future__ import annotations

import time
from collections.abc import Iterator

import jazzy_env
import pytest
from node_procs import NodeProc

from drillstring_common.ros.transport import create_transport

PAPER = str(jazzy_env.ROOT / "config" / "paper.yaml")


@pytest.fixture
def domain() -> Iterator[int]:
    """The test's domain; afterwards the ros2 daemons some CLI verbs start there are stopped
    (one per domain and RMW: they would outlive the test)."""
    d = jazzy_env.new_domain()
    yield d
    for rmw in ("rmw_cyclonedds_cpp", "rmw_fastrtps_cpp"):
        jazzy_env.ros2("daemon", "stop", domain=d, rmw=rmw, check=False)


@pytest.fixture
def procs(tmp_path) -> Iterator:
    """Start rig nodes (``start(domain, name, module, *args)``) or Jazzy processes
    (``ros2(name, *args)``, ``rclpy(name, code)``); all are killed at the end."""
    started: list = []

    class Starter:
        def rig(self, domain: int, name: str, module: str, *args: str) -> NodeProc:
            p = NodeProc(tmp_path, domain, name, module, *args)
            started.append(p)
            return p

        def ros2(self, domain: int, name: str, *args: str, rmw: str = "rmw_cyclonedds_cpp"):
            p = jazzy_env.ros2_bg(tmp_path, name, *args, domain=domain, rmw=rmw)
            started.append(p)
            return p

        def rclpy(self, domain: int, name: str, code: str, *args: str,
                  rmw: str = "rmw_cyclonedds_cpp"):
            p = jazzy_env.rclpy_script(tmp_path, name, code, *args, domain=domain, rmw=rmw)
            started.append(p)
            return p

        def rig_rclpy(self, domain: int, name: str, module: str, *args: str,
                      rmw: str = "rmw_cyclonedds_cpp"):
            p = jazzy_env.rig_on_rclpy(tmp_path, name, module, *args, domain=domain, rmw=rmw)
            started.append(p)
            return p

    yield Starter()
    for p in started:
        p.kill()


class Watch:
    """The project's DDS transport in the test process, collecting what the rig publishes."""

    def __init__(self, domain: int) -> None:
        self.transport = create_transport("dds", domain_id=domain)
        self.node = self.transport.create_node("jazzy_test_watch", "/")
        self.seen: dict[str, list] = {}

    def subscribe(self, topic: str, type_name: str, qos) -> list:
        got: list = self.seen.setdefault(topic, [])
        self.node.create_subscription(topic, type_name, qos, got.append)
        return got

    def until(self, predicate, timeout: float, what: str):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.transport.spin_once(0.05)
            value = predicate()
            if value:
                return value
        raise AssertionError(f"not within {timeout} s: {what}")

    def diagnostics(self) -> list[dict[str, str]]:
        """Plant status values received so far, oldest first."""
        return [{kv.key: kv.value for kv in m.status[0].values}
                for m in self.seen.get("/diagnostics", []) if m.status]

    def close(self) -> None:
        self.transport.close()


@pytest.fixture
def watch(domain) -> Iterator[Watch]:
    w = Watch(domain)
    yield w
    w.close()


@pytest.fixture
def start_rig(procs, domain):
    """``start_rig(*plant_args, controller=True)``: plant (wall mode, DDS backend, paper
    parameters) and, by default, the PD controller (on from t = 0); returns both procs."""
    return lambda *plant_args, controller=True: _start_rig(procs, domain, *plant_args,
                                                           controller=controller)


def _start_rig(procs, domain: int, *plant_args: str, controller: bool = True):
    ctrl = None
    if controller:
        ctrl = procs.rig(domain, "controller", "drillstring_control.nodes.controller",
                         "--backend", "dds", "--ros-args", "--params-file", PAPER,
                         "-p", "t_on:=0.0")
    plant = procs.rig(domain, "plant", "drillstring_sim.nodes.plant", "--backend", "dds",
                      "--time-mode", "wall", "--diagnostics-period", "0.1", *plant_args,
                      "--ros-args", "--params-file", PAPER)
    return plant, ctrl

