"""Map the rig's ROS QoS profiles to Cyclone DDS QoS the way ``rmw_cyclonedds_cpp`` does.

Followed from rmw_cyclonedds (Jazzy) ``create_readwrite_qos``: history as given (KEEP_ALL
unlimited); RELIABLE with an infinite max blocking time, BEST_EFFORT otherwise;
TRANSIENT_LOCAL with a durability-service policy holding the same history (Cyclone takes the
late-joiner backlog from it); liveliness AUTOMATIC with an infinite lease; writer autodispose
off (a writer that goes away unregisters, it does not dispose). On top, as the Jazzy RMWs
need: classic CDR only, and ``typehash=RIHS01_...;`` in USER_DATA.
"""

from __future__ import annotations

import math

from cyclonedds.core import Policy, Qos
from cyclonedds.util import duration

from drillstring_common.ros.qos import QosProfile
from drillstring_common.ros.typesupport import type_hash

#: Cyclone's DDS_INFINITY (ns).
INFINITE = duration(infinite=True)
#: Cyclone's DDS_LENGTH_UNLIMITED.
UNLIMITED = -1
def participant_qos(enclave: str = "/") -> Qos:
    """Participant QoS: USER_DATA ``enclave=<enclave>;``, as rmw sets it (``/`` = default)."""
    return Qos(Policy.Userdata(f"enclave={enclave};".encode()))


def history_policy(profile: QosProfile) -> Policy.History.KeepLast | Policy.History.KeepAll:
    """KEEP_LAST(depth) or KEEP_ALL."""
    if profile.history == "keep_all":
        return Policy.History.KeepAll
    return Policy.History.KeepLast(profile.depth)


def endpoint_qos(profile: QosProfile, type_name: str, user_data: str = "") -> Qos:
    """Reader/writer QoS for ``profile`` on a topic of ROS type ``type_name``.

    Parameters
    ----------
    profile : QosProfile
        One of the profiles in :mod:`drillstring_common.ros.qos` (or an equivalent one).
    type_name : str
        ROS type name; its REP-2011 hash goes into USER_DATA.
    user_data : str
        USER_DATA entries before the type hash (a service endpoint's ``serviceid=...;``).
    """
    history = history_policy(profile)
    policies = [
        history,
        Policy.Reliability.Reliable(max_blocking_time=INFINITE)
        if profile.reliability == "reliable"
        else Policy.Reliability.BestEffort,
        Policy.Liveliness.Automatic(lease_duration=INFINITE),
        Policy.WriterDataLifecycle(autodispose=False),
        # XCDR1 only: Jazzy's RMWs never match an endpoint that offers XCDR2
        Policy.DataRepresentation(use_cdrv0_representation=True),
        Policy.Userdata(f"{user_data}typehash={type_hash(type_name)};".encode("ascii")),
    ]
    if math.isfinite(profile.lifespan):
        policies.append(Policy.Lifespan(lifespan=round(profile.lifespan * 1e9)))
    if profile.durability == "transient_local":
        policies += [
            Policy.Durability.TransientLocal,
            Policy.DurabilityService(
                cleanup_delay=0,
                history=history,
                max_samples=UNLIMITED,
                max_instances=UNLIMITED,
                max_samples_per_instance=UNLIMITED,
            ),
        ]
    else:
        policies.append(Policy.Durability.Volatile)
    return Qos(*policies)


def profile_of(q: Qos) -> QosProfile:
    """The rig's :class:`QosProfile` of a discovered endpoint's Cyclone QoS (DCPSPublication).

    TRANSIENT and PERSISTENT durability serve late joiners as TRANSIENT_LOCAL does, so they
    count as it; absent policies take the DDS writer defaults (keep last 1, reliable,
    volatile).
    """
    def get(policy: object) -> object:
        try:
            return q[policy]  # type: ignore[index]
        except KeyError:
            return None

    history = get(Policy.History)
    if history == Policy.History.KeepAll:
        hist, depth = "keep_all", 1
    else:
        hist, depth = "keep_last", max(1, getattr(history, "depth", 1))
    reliability = "best_effort" if get(Policy.Reliability) == Policy.Reliability.BestEffort \
        else "reliable"
    durability = get(Policy.Durability)
    latched = durability is not None and durability != Policy.Durability.Volatile
    span = getattr(get(Policy.Lifespan), "lifespan", INFINITE)
    return QosProfile(hist, depth, reliability, "transient_local" if latched else "volatile",
                      math.inf if span >= INFINITE else span / 1e9)
