"""A rig node's ROS side of ``main()``: its transport, its ROS node, its logging.

Exit statuses, the stop flag and start-up errors are those of every executable
(:mod:`drillstring_common.cli`). :func:`ros_node` opens the transport with the process's ``--ros-args`` and creates the node in
it: remaps, parameter overrides and the logging switches apply as rcl applies them, and the
node's logger (ROS console format, ``/rosout``, the log file) is the one to log with.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
from collections.abc import Iterator, Sequence
from typing import Any

from drillstring_common.cli import Stopper, startup
from drillstring_common.ros.ros_args import RosArgs


def add_backend_argument(parser: argparse.ArgumentParser) -> None:
    """Every node's ``--backend`` (``args.backend``, what :func:`ros_node` opens)."""
    from drillstring_common.ros.transport import BACKENDS

    parser.add_argument("--backend", choices=BACKENDS, default="auto",
                        help="transport backend (default auto: rclpy if importable, else dds)")


def setup_logging(name: str, ros_args: RosArgs | None = None) -> logging.Logger:
    """Console logging in the ROS format before the node exists: the logger ``name`` (rcl's
    name of the node's logger) and the root logger (library warnings), both on stderr at the
    ``--log-level`` asked for. The node's own logger takes over later with the same name."""
    from drillstring_common.ros.rosout import RosFormatter

    levels = ros_args.log_levels if ros_args is not None else {}
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(RosFormatter())
    root = logging.getLogger()
    if not any(getattr(h, "_drillstring", False) for h in root.handlers):
        handler._drillstring = True  # type: ignore[attr-defined]
        root.addHandler(handler)
    root.setLevel(levels.get("", logging.INFO) or logging.INFO)
    log = logging.getLogger(name)
    log.setLevel(levels.get(name, levels.get("", logging.INFO)) or logging.INFO)
    return log


def node_ros_args(argv: Sequence[str], name: str) -> RosArgs:
    """The ``--ros-args`` of a node with no parameters of its own (recorder, replay): rcl's
    rules, and overrides may name ``use_sim_time`` only (a typo is bad input)."""
    from drillstring_common.ros.names import fully_qualified_node_name
    from drillstring_common.ros.parameter_services import split_overrides
    from drillstring_common.ros.parameters import USE_SIM_TIME
    from drillstring_common.ros.ros_args import parse_ros_args

    def parse() -> RosArgs:
        ra = parse_ros_args(argv)
        fqn = fully_qualified_node_name(ra.namespace("/", name), ra.node_name(name))
        split_overrides(ra, fqn, [USE_SIM_TIME])
        return ra

    return startup(parse)


@contextlib.contextmanager
def ros_node(args: Any, ros_args: RosArgs, stopper: Stopper, name: str, namespace: str,
             ) -> Iterator[Any]:
    """The node of a run: its transport (``args.backend``) inside its real-time set-up, then
    ``name`` in ``namespace`` with the ROS arguments applied; yields the transport node.

    ``args`` carries the options of :func:`~drillstring_common.ros.realtime.add_realtime_arguments`
    (absent ones are off). Priority, middleware CPUs and the PM QoS request come before the
    transport starts (its threads inherit them), the loop's CPU after; a stop request
    interrupts the transport's spin; on the way out the transport closes, then the PM QoS
    request ends. Invalid options and a transport that cannot start are start-up errors
    (exit status 2).
    """
    from drillstring_common.ros.realtime import RealtimeSetup
    from drillstring_common.ros.rosout import logger_name
    from drillstring_common.ros.transport import create_transport

    final_name = ros_args.node_name(name)
    log = setup_logging(logger_name(ros_args.namespace(namespace, name), final_name), ros_args)
    rt = startup(lambda: RealtimeSetup(args, log))
    try:
        rt.before_transport()
        transport = startup(lambda: create_transport(getattr(args, "backend", "auto"),
                                                     args=ros_args))
        try:
            stopper.on_stop(transport.interrupt)
            rt.after_transport()
            node = startup(lambda: transport.create_node(name, namespace))
            node.get_logger()
            yield node
        finally:
            transport.close()
    finally:
        rt.close()
