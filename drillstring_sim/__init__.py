"""drillstring-rig, plant side: the drill-string model, the offline simulator, the plant node,
recording and replay. Controllers live in :mod:`drillstring_control`."""

__version__ = "0.1.0"
