"""Shared fixtures: the paper's model and small helpers."""

from __future__ import annotations

import pytest

from drillstring_sim.physics import DrillStringModel, paper_chain, paper_friction


@pytest.fixture(scope="session")
def paper_model() -> DrillStringModel:
    return DrillStringModel(paper_chain(), paper_friction())
