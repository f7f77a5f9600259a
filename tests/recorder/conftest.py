"""Fixtures for the recording tests (helpers live in ``rec_helpers``).

Importing ``rec_helpers`` claims a random ROS domain id that no other participant on this
host uses (probed for 0.5 s), passed to every child as ``ROS_DOMAIN_ID``.
"""

from __future__ import annotations

import pytest
from rec_helpers import ProcGroup


@pytest.fixture(scope="session")
def raw():
    """The test process's raw Cyclone participant (one per process: one Domain per id)."""
    from raw_dds import RawParticipant

    return RawParticipant()


@pytest.fixture
def procs():
    """Start children with ``procs(args, ...)``; any still running at teardown is killed."""
    group = ProcGroup()
    yield group
    group.close()
