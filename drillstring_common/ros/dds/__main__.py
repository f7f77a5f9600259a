"""``python -m drillstring_common.ros.dds``: print the rig's loopback Cyclone DDS configuration."""

from drillstring_common.ros.dds.config import main

raise SystemExit(main())
