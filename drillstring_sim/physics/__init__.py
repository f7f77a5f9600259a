"""Pure physics: parameters, friction laws, the chain's equations of motion, the hybrid stepper
and its batched lanes (``batched``).

Nothing in this package does I/O, reads a clock or knows about ROS.
"""

from drillstring_sim.physics.friction import FRICTION_LAWS, FrictionParams, get_friction_law
from drillstring_sim.physics.model import DrillStringModel, rhs
from drillstring_sim.physics.params import (
    PAPER_DISK_NAMES,
    ChainParams,
    paper_chain,
    paper_friction,
)

__all__ = [
    "FRICTION_LAWS",
    "PAPER_DISK_NAMES",
    "ChainParams",
    "DrillStringModel",
    "FrictionParams",
    "get_friction_law",
    "paper_chain",
    "paper_friction",
    "rhs",
]
