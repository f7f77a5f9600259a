"""Stick-slip maps: many runs of one scenario over a grid of WOB and desired speed, batched."""

from drillstring_sim.maps.batch import BatchResult, map_scenario, point_scenario, run_batch

__all__ = ["BatchResult", "map_scenario", "point_scenario", "run_batch"]
