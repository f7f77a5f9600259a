"""The map's lanes of each string model: what a batch steps and what its controller reads.

One adapter per :data:`drillstring_sim.plant_models.MODELS` entry, each wrapping its model's
lanes stepper and giving, for all lanes at once, what a single run of that model gives its
controller (``PlantModel.measurement()``) and the map's figures (top and bit speed):

* ``lumped``: :class:`~drillstring_sim.physics.batched.BatchedStepper`; the measurement is
  ``Measurement.from_state`` with the first section's spring-damper as the torque sub, as
  ``Plant.measurement``;
* ``distributed``: :class:`~drillstring_sim.physics.distributed_lanes.DistributedLanes`;
  the measurement is :meth:`DistributedSample.measurement` of the lanes (top drive and bit
  joints by :func:`~drillstring_sim.wells.plant.at_depths`, the surface torque
  ``k_0 (φ_0 − φ_1)``).
"""

from __future__ import annotations

import numpy as np

from drillstring_common.errors import ConfigError
from drillstring_common.measurement import Measurement
from drillstring_sim.physics.batched import BATCHED_METHODS, BatchedStepper
from drillstring_sim.physics.distributed_lanes import DistributedLanes
from drillstring_sim.plant_models import model_of
from drillstring_sim.scenario import Scenario
from drillstring_sim.wells.plant import at_depths


class ChainLanes:
    """Lanes of the 4-disk chain (any chain of ``drillstring_plant`` parameters)."""

    def __init__(self, sc: Scenario, wob: np.ndarray) -> None:
        if sc.plant.integrator not in BATCHED_METHODS:
            raise ConfigError(
                f"scenario {sc.name!r}: the batched engine runs the chain with "
                f"{', '.join(BATCHED_METHODS)} (integrator = {sc.plant.integrator!r})")
        model = sc.plant.model()
        self._nd = model.n
        self.stepper = BatchedStepper(model, np.zeros((wob.size, 2 * model.n)), wob=wob,
                                      max_step=sc.plant.physics_step, method=sc.plant.integrator)
        # The surface torque sub reads the first section's torque, as in simulate's sampled runs.
        self._coupling = (model.chain.stiffness[0], model.chain.damping[0])

    def measurement(self) -> Measurement:
        return Measurement.from_state(self.stepper.x, self._coupling)

    def speeds(self) -> tuple[np.ndarray, np.ndarray]:
        """(table speed, bit speed) of every lane, rad/s."""
        x = self.stepper.x
        return x[:, self._nd], x[:, -1]

    def advance(self, t_end: float, u: np.ndarray) -> None:
        self.stepper.advance(t_end, u)

    def n_events(self) -> np.ndarray:
        """Stick/slip events of each lane, located by the single-run stepper."""
        return self.stepper.n_events.copy()


class StringLanes:
    """Lanes of the distributed string."""

    def __init__(self, sc: Scenario, wob: np.ndarray) -> None:
        cfg = sc.plant
        mesh = cfg.mesh
        self.lanes = DistributedLanes(mesh, wob=wob, max_step=cfg.physics_step)
        depths = cfg.string.joint_depths
        self._ji, self._jw = mesh.interpolation([depths[0], depths[-1]])

    def measurement(self) -> Measurement:
        ln = self.lanes
        a = at_depths(ln.phi, self._ji, self._jw)
        v = at_depths(ln.omega, self._ji, self._jw)
        return Measurement(a[:, 0], a[:, 1], v[:, 0], v[:, 1], ln.surface_torque())

    def speeds(self) -> tuple[np.ndarray, np.ndarray]:
        """(top-drive speed, bit speed) of every lane, rad/s (the first and last joints)."""
        v = at_depths(self.lanes.omega, self._ji, self._jw)
        return v[:, 0], v[:, 1]

    def advance(self, t_end: float, u: np.ndarray) -> None:
        self.lanes.advance(t_end, u)

    def n_events(self) -> np.ndarray:
        """Bit sticks and break-aways of each lane."""
        return self.lanes.n_bit_sticks + self.lanes.n_bit_slips


#: The lanes of each string model, by ``string_model`` name.
LANES = {"lumped": ChainLanes, "distributed": StringLanes}


def lanes_for(sc: Scenario, wob: np.ndarray):
    """The lanes of ``sc``'s string model from rest, one per WOB (N)."""
    name = model_of(sc.plant).name
    if name not in LANES:
        raise ConfigError(f"scenario {sc.name!r}: the {name} string has no batched form; "
                          f"maps run {', '.join(LANES)}")
    return LANES[name](sc, wob)
