"""Operator commands from live-view clients (the Foxglove bridge, the console), checked once.

A browser or a Foxglove client may send anything: a WOB that is NaN, negative or a string,
an enable that is not a boolean, a flood of messages. Everything an operator sends goes
through :func:`operator_command` here before it is published, so nothing invalid reaches
the plant; refusals carry a message naming the field, the value and the rule (shown to the
operator), and :class:`RateLimit` bounds how much one client can send.

The value rules are the rig's own: a WOB is a finite number >= 0 N (the rule the plant
applies to ``wob``, :func:`drillstring_common.checks.non_negative`); the desired speed vd is a
finite number (:func:`~drillstring_common.checks.finite`), sent to the controller as its
``vd`` parameter, which the controller checks again with its law's rules (the live views
show its answer).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from typing import Literal

from drillstring_common.checks import finite, non_negative
from drillstring_common.errors import ParameterError
from drillstring_common.ros import topics
from drillstring_control.base import VD

CommandKind = Literal["wob", "enable", "vd"]
#: Topic (relative name) each publishable command goes to; vd is the controller's parameter
#: (:data:`VD_PARAMETER`), set through its ``set_parameters`` service.
COMMAND_TOPICS: dict[str, topics.TopicSpec] = {
    "wob": topics.WOB,
    "enable": topics.CONTROLLER_ENABLE,
}
#: The controller node's parameter a vd command sets (rad/s).
VD_PARAMETER = VD.name


@dataclass(frozen=True)
class OperatorCommand:
    """A checked command.

    Attributes
    ----------
    kind : {"wob", "enable", "vd"}
    value : float or bool
        WOB in N, enable as bool, vd in rad/s.
    """

    kind: CommandKind
    value: float | bool


def operator_command(kind: str, value: object) -> OperatorCommand:
    """Check one command from a client.

    Parameters
    ----------
    kind : str
        ``"wob"`` (N), ``"enable"`` (bool) or ``"vd"`` (rad/s).
    value : object
        As decoded from the client (JSON or CDR); bool is not accepted as a number, nor a
        number as a bool.

    Raises
    ------
    ParameterError
        Naming the command, the value and the rule.
    """
    if kind == "wob":
        return OperatorCommand("wob", non_negative("WOB [N]", value) + 0.0)  # -0.0 -> 0.0
    if kind == "enable":
        if not isinstance(value, bool):
            raise ParameterError(f"controller/enable = {value!r}: must be true or false")
        return OperatorCommand("enable", value)
    if kind == "vd":
        return OperatorCommand("vd", finite("vd [rad/s]", value))
    raise ParameterError(f"command {kind!r}: must be one of wob, enable, vd")


class RateLimit:
    """Token bucket: at most ``burst`` commands at once, ``rate`` per second sustained.

    Time is an argument (monotonic seconds), so the limit is tested without a clock.

    Parameters
    ----------
    rate : float, 1/s
    burst : int
    """

    def __init__(self, rate: float = 20.0, burst: int = 20) -> None:
        if not (math.isfinite(rate) and rate > 0) or burst < 1:
            raise ParameterError(f"rate limit {rate!r}/s, burst {burst!r}: need rate > 0, "
                                 "burst >= 1")
        self.rate, self.burst = float(rate), int(burst)
        self._tokens = float(burst)
        self._t: float | None = None
        #: Messages refused by the limit so far.
        self.refused = 0

    def allow(self, now: float) -> bool:
        """Whether a message arriving at ``now`` (s) may be handled; counts refusals."""
        if self._t is not None:
            self._tokens = min(self.burst, self._tokens + (now - self._t) * self.rate)
        self._t = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        self.refused += 1
        return False


def add_view_server_arguments(parser: argparse.ArgumentParser, default_port: int) -> None:
    """The options every live-view server takes: the rig it shows (``--namespace``), where it
    listens (``--host``, ``--port``) and how often it reports on ``/diagnostics``."""
    parser.add_argument("--namespace", help=f"rig namespace (default {topics.DEFAULT_NAMESPACE}; "
                        "or --ros-args -r __ns:=/NS)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1, loopback only; "
                        "0.0.0.0 opens it to the network)")
    parser.add_argument("--port", type=int, default=default_port,
                        help=f"TCP port (default {default_port}; 0 picks a free one)")
    parser.add_argument("--diagnostics-period", type=float, default=1.0, metavar="S",
                        help="wall seconds between /diagnostics messages (default 1)")
