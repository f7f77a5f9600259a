"""Shared fixtures: the paper's model and small helpers."""

from __future__ import annotations

import os
import tempfile

import pytest

from drillstring_sim.physics import DrillStringModel, paper_chain, paper_friction

# Every node writes a ROS log file, as rcl does; the tests' go to a temporary folder, not ~/.ros.
os.environ.setdefault("ROS_LOG_DIR", os.path.join(tempfile.gettempdir(), "drillstring-test-logs"))


@pytest.fixture(scope="session")
def paper_model() -> DrillStringModel:
    return DrillStringModel(paper_chain(), paper_friction())
