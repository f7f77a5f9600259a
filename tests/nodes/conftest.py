"""Helpers for the node tests: a random ROS domain per test run, child processes of the nodes."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest
from dds_peer import wait_for
from node_procs import NodeProc, node_env

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "config" / "paper.yaml")
# 201..232 stays clear of the transport tests' pid-derived 1..200; one id per test module.
# DRILLSTRING_TEST_DOMAINS=LO-HI narrows the pool (two suites running side by side).
_LO, _HI = (int(v) for v in os.environ.get("DRILLSTRING_TEST_DOMAINS", "201-232").split("-"))
if not 0 <= _LO <= _HI - 5 <= 232 - 5:
    raise pytest.UsageError(f"DRILLSTRING_TEST_DOMAINS={_LO}-{_HI}: need 0 <= LO, LO + 5 <= "
                            "HI <= 232 (six domains)")
_BASE = random.SystemRandom().randint(_LO, _HI - 5)
_next = [0]


def new_domain() -> int:
    """A domain id no other module of this test run uses."""
    d = _BASE + _next[0] % 6
    _next[0] += 1
    return d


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
