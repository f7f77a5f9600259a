"""Helpers for the node tests: a random ROS domain per test run, child processes of the nodes."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dds_peer import wait_for

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "config" / "paper.yaml")
# 201..232 stays clear of the transport tests' pid-derived 1..200; one id per test module
_BASE = random.SystemRandom().randint(201, 226)
_next = [0]


def new_domain() -> int:
    """A domain id no other module of this test run uses."""
    d = _BASE + _next[0] % 6
    _next[0] += 1
    return d


def node_env(domain: int) -> dict[str, str]:
    """Environment of a node process: the domain, and no user Cyclone config (loopback)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("CYCLONEDDS_URI", "DRILLSTRING_DDS_NETWORK")}
    env["ROS_DOMAIN_ID"] = str(domain)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


class NodeProc:
    """A node started as ``python -m MODULE ARGS`` with its output in files."""

    def __init__(self, tmp: Path, domain: int, name: str, module: str, *args: str) -> None:
        self.name = name
        self.out = tmp / f"{name}-{time.monotonic_ns()}.out"
        self.err = self.out.with_suffix(".err")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", module, *args], env=node_env(domain), cwd=tmp,
            stdout=self.out.open("w"), stderr=self.err.open("w"),
        )

    def output(self) -> str:
        return self.out.read_text() + self.err.read_text()

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"{self.name} did not stop within {timeout} s") from None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def nodes(tmp_path):
    """Start node processes; every one still running at the end is killed."""
    started: list[NodeProc] = []

    def start(domain: int, name: str, module: str, *args: str) -> NodeProc:
        p = NodeProc(tmp_path, domain, name, module, *args)
        started.append(p)
        return p

    yield start
    for p in started:
        p.kill()


@pytest.fixture
def domain() -> int:
    """A fresh ROS domain id for this test's processes."""
    return new_domain()


class _Helpers:
    root = ROOT
    paper = PAPER
    node_env = staticmethod(node_env)
    wait_for = staticmethod(wait_for)
    new_domain = staticmethod(new_domain)


@pytest.fixture(scope="session")
def helpers() -> type[_Helpers]:
    """Module-free access to the helpers above (the test folders are not packages)."""
    return _Helpers


@pytest.fixture
def h(helpers) -> type[_Helpers]:
    return helpers
