"""``python -m drillstring_sim.ros.dds``: print the rig's loopback Cyclone DDS configuration."""

from drillstring_sim.ros.dds.config import main

raise SystemExit(main())
