"""The field-scale string: well presets, the distributed plant, its runs, scenarios, figures and
the bit-speed observer (the physics itself is in :mod:`drillstring_sim.physics`)."""
