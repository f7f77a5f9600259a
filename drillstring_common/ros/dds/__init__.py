"""Cyclone DDS backend of :mod:`drillstring_common.ros.transport` (no ROS install needed).

See :mod:`drillstring_common.ros.dds.config` for the loopback-only default configuration and
:mod:`drillstring_common.ros.dds.transport` for the participant/node implementation.
"""

from drillstring_common.ros.dds.config import (
    LOOPBACK_XML,
    NETWORK_ENV,
    ConfigChoice,
    ensure_domain,
    select_config,
)
from drillstring_common.ros.dds.transport import (
    DdsNode,
    DdsPublisher,
    DdsService,
    DdsSubscription,
    DdsTransport,
    RawSample,
)

__all__ = [
    "LOOPBACK_XML",
    "NETWORK_ENV",
    "ConfigChoice",
    "DdsNode",
    "DdsPublisher",
    "DdsService",
    "DdsSubscription",
    "DdsTransport",
    "RawSample",
    "ensure_domain",
    "select_config",
]
