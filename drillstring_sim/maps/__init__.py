"""Stick-slip maps: many runs of one scenario over a grid of WOB and desired speed, batched."""

from drillstring_sim.maps.batch import (
    BatchResult,
    map_point,
    map_scenario,
    point_scenario,
    run_batch,
    scenario_map,
)

__all__ = ["BatchResult", "map_point", "map_scenario", "point_scenario", "run_batch",
           "scenario_map"]
