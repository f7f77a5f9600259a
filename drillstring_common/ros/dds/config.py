"""Which Cyclone DDS configuration the rig's participants use: loopback-only unless told otherwise.

Without ``CYCLONEDDS_URI`` Cyclone picks the first multicast-capable interface (``eth0``)
and announces itself there, so traffic leaves the host. The rig therefore applies its own
loopback-only configuration (:data:`LOOPBACK_XML`): interface ``lo``, unicast discovery to
``127.0.0.1`` with automatic participant indices (Linux's ``lo`` has no multicast).

Precedence, highest first:

1. ``CYCLONEDDS_URI`` set (non-empty) in the environment: the user's configuration, always.
2. ``network=True`` passed in, or ``DRILLSTRING_DDS_NETWORK=1`` in the environment: Cyclone's
   own network defaults (for a rig spread over several hosts).
3. Otherwise: :data:`LOOPBACK_XML`.

The configuration is applied by creating the Cyclone ``Domain`` with it explicitly before the
first participant of that domain id in this process (``DomainParticipant`` would otherwise
create the domain from ``CYCLONEDDS_URI``/defaults). Nothing is written to ``os.environ``, so
child processes are not affected.
"""

from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from typing import Literal

from drillstring_common.errors import ParameterError, TransportError

#: Environment variable that opts in to Cyclone's own network defaults.
NETWORK_ENV = "DRILLSTRING_DDS_NETWORK"
#: Participant indices (one well-known unicast port pair each) probed on loopback.
MAX_AUTO_PARTICIPANT_INDEX = 32

#: The rig's default: discovery and data on the loopback interface only.
LOOPBACK_XML = f"""\
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>{MAX_AUTO_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
"""

ConfigSource = Literal["user", "network", "loopback"]
_TRUE = ("1", "true", "yes", "on")
_FALSE = ("", "0", "false", "no", "off")


@dataclass(frozen=True)
class ConfigChoice:
    """The configuration selected for a domain.

    Attributes
    ----------
    source : {"user", "network", "loopback"}
        ``CYCLONEDDS_URI``, Cyclone's defaults, or :data:`LOOPBACK_XML`.
    xml : str or None
        The XML the rig applies itself (only for ``"loopback"``).
    """

    source: ConfigSource
    xml: str | None


def network_opt_in() -> bool:
    """Whether ``DRILLSTRING_DDS_NETWORK`` asks for Cyclone's network defaults.

    Raises
    ------
    ParameterError
        If the variable holds something other than 1/0, true/false, yes/no, on/off.
    """
    raw = os.environ.get(NETWORK_ENV, "").strip().lower()
    if raw in _TRUE:
        return True
    if raw in _FALSE:
        return False
    raise ParameterError(
        f"{NETWORK_ENV}={os.environ[NETWORK_ENV]!r}: must be 1/true/yes/on or 0/false/no/off"
    )


def select_config(network: bool | None = None) -> ConfigChoice:
    """Pick the configuration by the precedence in the module docstring.

    Parameters
    ----------
    network : bool, optional
        ``True`` for Cyclone's network defaults, ``False`` for loopback; ``None`` reads
        ``DRILLSTRING_DDS_NETWORK``. A set ``CYCLONEDDS_URI`` overrides either.
    """
    if os.environ.get("CYCLONEDDS_URI", "").strip():
        return ConfigChoice("user", None)
    if network is None:
        network = network_opt_in()
    if network:
        return ConfigChoice("network", None)
    return ConfigChoice("loopback", LOOPBACK_XML)


_lock = threading.Lock()
# Cyclone deletes every participant of a domain when its Domain entity is deleted, so the
# Domain objects live as long as the process.
_domains: dict[int, tuple[ConfigChoice, object]] = {}


def ensure_domain(domain_id: int, network: bool | None = None) -> ConfigChoice:
    """Make sure domain ``domain_id`` exists in this process with the selected configuration.

    Call before creating a ``DomainParticipant``. A second call for the same id returns the
    choice made the first time.

    Raises
    ------
    TransportError
        If the domain already exists in this process with a configuration the rig did not
        apply (a participant was created elsewhere first), or a later call asks for a
        different configuration, or Cyclone rejects the configuration.
    """
    choice = select_config(network)
    with _lock:
        known = _domains.get(domain_id)
        if known is not None:
            if known[0] != choice:
                raise TransportError(
                    f"DDS domain {domain_id} already uses the {known[0].source!r} configuration "
                    f"in this process; cannot switch it to {choice.source!r}"
                )
            return known[0]
        domain = None
        if choice.xml is not None:
            from cyclonedds.core import DDSException
            from cyclonedds.domain import Domain

            try:
                domain = Domain(domain_id, choice.xml)
            except DDSException as exc:
                if exc.code == DDSException.DDS_RETCODE_PRECONDITION_NOT_MET:
                    raise TransportError(
                        f"DDS domain {domain_id} already exists in this process with a "
                        "configuration the rig did not apply, so loopback-only discovery "
                        "cannot be guaranteed: create the rig's transport before any other "
                        "Cyclone participant, or set CYCLONEDDS_URI"
                    ) from exc
                raise TransportError(
                    f"Cyclone DDS rejected the loopback configuration for domain {domain_id}: {exc}"
                ) from exc
        _domains[domain_id] = (choice, domain)
        return choice


def main(argv: list[str] | None = None) -> int:
    """Print the rig's loopback configuration, e.g. for ``CYCLONEDDS_URI`` of other ROS nodes.

    ``python -m drillstring_common.ros.dds > rig-lo.xml`` then
    ``export CYCLONEDDS_URI=file://$PWD/rig-lo.xml`` gives rmw_cyclonedds nodes on the same host
    the very configuration the rig uses, so they discover each other whatever the start order.
    """
    import sys

    sys.stdout.write(LOOPBACK_XML)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
