"""rosbag2's ``offered_qos_profiles`` text: QoS profiles as a YAML list, both ways.

Jazzy's rosbag2 (metadata version 9, ``rosbag2_storage/src/rosbag2_storage/qos.cpp``) writes
every policy as the rmw string name (``keep_last``, ``reliable``, ``transient_local``,
``automatic``) and every duration as ``{sec, nsec}``; the MCAP storage plugin stores
``YAML::Dump`` of the list, block style, no trailing newline, in the channel metadata.
Older distros (metadata version <= 8, e.g. Humble) wrote the rmw enum *integers*; both forms
are parsed here, as Jazzy's and ``rosbags``' readers do.

A bare MCAP without a ``rosbag2`` metadata record is read by Jazzy with the current metadata
version (9), whose decoder reads reliability, durability and liveliness only as strings: an
integer there silently becomes ``unknown``. So the writer side emits the string form only.

Durations: a DDS endpoint with rmw-default deadline, lifespan and liveliness lease reports
them as *infinite*, ``RMW_DURATION_INFINITE`` = ``{sec: 9223372036, nsec: 854775807}``, which
is what ``ros2 bag record`` stores; ``{0, 0}`` (``RMW_DURATION_UNSPECIFIED``, "use the
default") is parsed but never written. The Foxy-era infinities of Cyclone, Fast DDS and Connext
are normalised to ``RMW_DURATION_INFINITE`` on parsing, as rosbag2 does.

History: a recorder only sees remote publishers through DDS discovery, which carries no
history, so ``ros2 bag record`` stores ``history: unknown, depth: 0``. This project's recorder
knows the publishers' profiles and writes the real history and depth; rosbag2's player ignores
both when it re-creates publishers (``adapt_offer_to_recorded_offers`` resets the history).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import yaml

from drillstring_common.errors import BagError
from drillstring_common.ros.qos import QosProfile

#: ``RMW_DURATION_INFINITE`` as ``(sec, nsec)``.
INFINITE: tuple[int, int] = (9223372036, 854775807)
#: ``RMW_DURATION_UNSPECIFIED`` ("the rmw default") as ``(sec, nsec)``.
UNSPECIFIED: tuple[int, int] = (0, 0)

#: rmw enum integers (``rmw/types.h``) -> names, for metadata versions <= 8.
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {
    0: "system_default",
    1: "reliable",
    2: "best_effort",
    3: "unknown",
    4: "best_available",
}
_DURABILITY = {
    0: "system_default",
    1: "transient_local",
    2: "volatile",
    3: "unknown",
    4: "best_available",
}
_LIVELINESS = {
    0: "system_default",
    1: "automatic",
    2: "manual_by_node",  # deprecated in rmw, still a valid enum value in old bags
    3: "manual_by_topic",
    4: "unknown",
    5: "best_available",
}
#: Durations rmw implementations reported as "infinite" before RMW_DURATION_INFINITE (Foxy).
_FOXY_INFINITIES = {
    divmod(0x7FFFFFFFFFFFFFFF, 1_000_000_000),  # Cyclone DDS: INT64_MAX ns
    (0x7FFFFFFF, 0xFFFFFFFF),  # Fast DDS
    (0x7FFFFFFF, 0x7FFFFFFF),  # Connext
}

_KEYS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)


@dataclass(frozen=True)
class OfferedQos:
    """One entry of ``offered_qos_profiles``: all nine rmw QoS fields, normalised.

    Attributes
    ----------
    history, reliability, durability, liveliness : str
        rmw policy names (``keep_last``, ``reliable``, ``volatile``, ``automatic``, ...);
        ``unknown`` for values the reader does not recognise.
    depth : int
        History depth, samples.
    deadline, lifespan, liveliness_lease_duration : (int, int)
        Durations as ``(sec, nsec)``; :data:`INFINITE` or :data:`UNSPECIFIED` for the defaults.
    avoid_ros_namespace_conventions : bool
    """

    history: str
    depth: int
    reliability: str
    durability: str
    deadline: tuple[int, int]
    lifespan: tuple[int, int]
    liveliness: str
    liveliness_lease_duration: tuple[int, int]
    avoid_ros_namespace_conventions: bool

    @classmethod
    def from_profile(cls, profile: QosProfile) -> OfferedQos:
        """What a publisher with ``profile`` offers (deadline etc. at their rmw defaults)."""
        return cls(
            history=profile.history,
            # rmw reports the depth as given even for keep_all; QosProfile keeps it too.
            depth=profile.depth,
            reliability=profile.reliability,
            durability=profile.durability,
            deadline=INFINITE,
            lifespan=_profile_duration(profile.lifespan),
            liveliness="automatic",
            liveliness_lease_duration=INFINITE,
            avoid_ros_namespace_conventions=False,
        )

    def to_profile(self) -> QosProfile:
        """The four policies :class:`QosProfile` carries; deadline and the like are dropped.

        ``system_default`` history/reliability/durability map to the DDS defaults of a writer
        (keep_last, reliable, volatile); ``unknown`` or unrecorded history maps to keep_last
        with rosbag2's playback depth (10) when ``depth`` is 0.

        Raises
        ------
        BagError
            If reliability or durability is ``unknown`` or ``best_available`` (a profile that
            no publisher can offer).
        """
        if self.history == "keep_all":
            history, depth = "keep_all", self.depth
        else:
            history, depth = "keep_last", (self.depth if self.depth >= 1 else 10)
        reliability = "reliable" if self.reliability == "system_default" else self.reliability
        durability = "volatile" if self.durability == "system_default" else self.durability
        if reliability not in ("reliable", "best_effort"):
            raise BagError(f"QoS reliability {self.reliability!r} cannot be offered by a publisher")
        if durability not in ("volatile", "transient_local"):
            raise BagError(f"QoS durability {self.durability!r} cannot be offered by a publisher")
        return QosProfile(history, depth, reliability, durability)  # type: ignore[arg-type]

    def summary(self) -> str:
        """Short human-readable form, e.g. ``reliable, transient_local, keep_last 1``."""
        hist = f"keep_last {self.depth}" if self.history == "keep_last" else self.history
        return f"{self.reliability}, {self.durability}, {hist}"


def _profile_duration(seconds: float) -> tuple[int, int]:
    """A :class:`QosProfile` duration (s, ``inf`` = infinite) as rosbag2's ``(sec, nsec)``."""
    if math.isinf(seconds):
        return INFINITE
    sec, nsec = divmod(round(seconds * 1e9), 1_000_000_000)
    return int(sec), int(nsec)


def dump_offered_qos(qos: QosProfile | OfferedQos | Iterable[QosProfile | OfferedQos]) -> str:
    """Serialise profiles exactly as Jazzy's rosbag2 stores them in MCAP channel metadata.

    Parameters
    ----------
    qos : QosProfile, OfferedQos, or an iterable of them
        One entry per publisher that offered the topic.

    Returns
    -------
    str
        ``YAML::Dump`` output: a block sequence of nine-key maps, no trailing newline;
        ``[]`` for no profiles.
    """
    items = [qos] if isinstance(qos, (QosProfile, OfferedQos)) else list(qos)
    if not items:
        return "[]"
    lines: list[str] = []
    for item in items:
        o = item if isinstance(item, OfferedQos) else OfferedQos.from_profile(item)
        lines += [
            f"- history: {o.history}",
            f"  depth: {o.depth}",
            f"  reliability: {o.reliability}",
            f"  durability: {o.durability}",
            *_duration_lines("deadline", o.deadline),
            *_duration_lines("lifespan", o.lifespan),
            f"  liveliness: {o.liveliness}",
            *_duration_lines("liveliness_lease_duration", o.liveliness_lease_duration),
            f"  avoid_ros_namespace_conventions: {str(o.avoid_ros_namespace_conventions).lower()}",
        ]
    return "\n".join(lines)


def _duration_lines(key: str, value: tuple[int, int]) -> list[str]:
    return [f"  {key}:", f"    sec: {value[0]}", f"    nsec: {value[1]}"]


def parse_offered_qos(text: str | Sequence[Mapping]) -> list[OfferedQos]:
    """Parse ``offered_qos_profiles`` in the string-enum (Jazzy) or integer-enum form.

    Parameters
    ----------
    text : str or list of dict
        The channel metadata value (YAML text), or an already-loaded list (the form of a
        version-9 ``metadata.yaml``). ``""`` and ``[]`` mean no profiles.

    Returns
    -------
    list of OfferedQos
        Unrecognised enum values become ``unknown``, as in rosbag2 and ``rosbags``.

    Raises
    ------
    BagError
        If the text is not YAML, not a list of maps, or an entry lacks one of the nine keys
        or has a value of the wrong type (Jazzy's reader throws on these too).
    """
    if isinstance(text, str):
        if not text.strip():
            return []
        try:
            loaded = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise BagError(f"offered_qos_profiles is not valid YAML: {exc}") from None
    else:
        loaded = text
    if loaded is None:
        return []
    if not isinstance(loaded, list):
        raise BagError(
            f"offered_qos_profiles must be a YAML list of QoS maps, got {type(loaded).__name__}"
        )
    return [_parse_entry(i, entry) for i, entry in enumerate(loaded)]


def profiles_from_yaml(text: str) -> list[QosProfile]:
    """:func:`parse_offered_qos`, then :meth:`OfferedQos.to_profile` on each entry."""
    return [o.to_profile() for o in parse_offered_qos(text)]


def _parse_entry(index: int, entry: object) -> OfferedQos:
    if not isinstance(entry, Mapping):
        raise BagError(f"offered_qos_profiles[{index}] must be a map, got {entry!r}")
    missing = [k for k in _KEYS if k not in entry]
    if missing:
        raise BagError(f"offered_qos_profiles[{index}] lacks key(s) {', '.join(missing)}")
    depth = entry["depth"]
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise BagError(f"offered_qos_profiles[{index}].depth {depth!r}: must be an integer >= 0")
    avoid = entry["avoid_ros_namespace_conventions"]
    if not isinstance(avoid, bool):
        raise BagError(
            f"offered_qos_profiles[{index}].avoid_ros_namespace_conventions {avoid!r}: "
            "must be true or false"
        )
    return OfferedQos(
        history=_policy(entry["history"], _HISTORY),
        depth=depth,
        reliability=_policy(entry["reliability"], _RELIABILITY),
        durability=_policy(entry["durability"], _DURABILITY),
        deadline=_duration(index, "deadline", entry["deadline"]),
        lifespan=_duration(index, "lifespan", entry["lifespan"]),
        liveliness=_policy(entry["liveliness"], _LIVELINESS),
        liveliness_lease_duration=_duration(
            index, "liveliness_lease_duration", entry["liveliness_lease_duration"]
        ),
        avoid_ros_namespace_conventions=avoid,
    )


def _policy(value: object, table: dict[int, str]) -> str:
    if isinstance(value, bool):
        return "unknown"
    if isinstance(value, int):
        return table.get(value, "unknown")
    if isinstance(value, str) and value.lower() in table.values():
        return value.lower()
    return "unknown"


def _duration(index: int, key: str, value: object) -> tuple[int, int]:
    ok = isinstance(value, Mapping) and all(
        isinstance(value.get(k), int) and not isinstance(value.get(k), bool) and value[k] >= 0
        for k in ("sec", "nsec")
    )
    if not ok:
        raise BagError(
            f"offered_qos_profiles[{index}].{key} {value!r}: must be {{sec: int, nsec: int}}"
        )
    pair = (value["sec"], value["nsec"])  # type: ignore[index]
    return INFINITE if pair in _FOXY_INFINITIES else pair
