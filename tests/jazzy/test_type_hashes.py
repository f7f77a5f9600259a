"""Every type hash the rig announces equals the one a native Jazzy node announces.

A native rclpy node publishes each of the rig's message types; its parameter services,
``/rosout``, ``/parameter_events`` and ``ros_discovery_info`` endpoints come with it. Their
``typehash=`` USER_DATA, read through DDS discovery in this process, must equal
:func:`drillstring_common.ros.typesupport.type_hash` for every type in ``RIG_TYPES``.
"""

from __future__ import annotations

import re
import time

import jazzy_env
from cyclonedds.builtin import (
    BuiltinDataReader,
    BuiltinTopicDcpsPublication,
    BuiltinTopicDcpsSubscription,
)
from cyclonedds.core import Policy
from cyclonedds.domain import DomainParticipant

from drillstring_common.ros import typesupport
from drillstring_common.ros.dds import config

pytestmark = jazzy_env.needs_jazzy

NATIVE = r'''
import time, rclpy
from rclpy.node import Node
from rosidl_runtime_py.utilities import get_message
rclpy.init()
n = Node("hash_probe", namespace="/probe")
for i, t in enumerate(%r):
    n.create_publisher(get_message(t), f"/probe/t{i}", 1)
end = time.time() + 40
while time.time() < end:
    rclpy.spin_once(n, timeout_sec=0.2)
'''

MESSAGE_TYPES = [t for t in typesupport.RIG_TYPES if "/msg/" in t
                 and t not in ("rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent",
                               "rmw_dds_common/msg/ParticipantEntitiesInfo")]


def test_all_rig_types_hash_as_jazzy(procs, domain):
    procs.rclpy(domain, "native", NATIVE % (MESSAGE_TYPES,))
    config.ensure_domain(domain)
    dp = DomainParticipant(domain)
    readers = [BuiltinDataReader(dp, BuiltinTopicDcpsPublication),
               BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)]
    hashes: dict[str, set[str]] = {}
    want = set(typesupport.RIG_TYPES)
    end = time.monotonic() + 40
    while time.monotonic() < end and not want <= set(hashes):
        for r in readers:
            for e in r.take(N=500):
                if e.type_name is None or "dds_::" not in e.type_name:
                    continue
                pkg, sub, _, name = e.type_name.split("::")
                ros_name = f"{pkg}/{sub}/{name[:-1]}"
                data = e.qos[Policy.Userdata].data.decode()
                found = re.search(r"typehash=(RIHS01_[0-9a-f]{64});", data)
                if found:
                    hashes.setdefault(ros_name, set()).add(found.group(1))
        time.sleep(0.2)
    missing = want - set(hashes)
    assert not missing, f"no native endpoint seen for {sorted(missing)}"
    for t in sorted(want):
        assert hashes[t] == {typesupport.type_hash(t)}, t
