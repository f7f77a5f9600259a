"""What every rig node's ``main()`` shares: exit codes, signals, its ROS node and logging.

- start-up errors (bad parameters, files, arguments) are one line on stderr and status 2;
- SIGINT / SIGTERM ask the node to stop; it finishes its current step and exits 0;
- run-time failures are one line on stderr and status 1.

:func:`ros_node` opens the transport with the process's ``--ros-args`` and creates the node in
it: remaps, parameter overrides and the logging switches apply as rcl applies them, and the
node's logger (ROS console format, ``/rosout``, the log file) is the one to log with.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import sys
from collections.abc import Callable, Iterator
from typing import Any

from drillstring_common.errors import DrillStringError, StartupError
from drillstring_common.ros.ros_args import RosArgs

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class Stopper:
    """A stop flag set by SIGINT/SIGTERM; wakes the transport's spin when set."""

    def __init__(self) -> None:
        self.stopped = False
        self._wake: list[Callable[[], None]] = []

    def on_stop(self, wake: Callable[[], None]) -> None:
        """Call ``wake()`` (e.g. ``transport.interrupt``) when a stop is requested."""
        self._wake.append(wake)

    def stop(self, *_: object) -> None:
        self.stopped = True
        for wake in self._wake:
            with contextlib.suppress(Exception):  # a closed transport must not break the handler
                wake()

    def install(self) -> None:
        """Route SIGINT and SIGTERM to :meth:`stop` (main thread only)."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self.stop)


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


def run_node(prog: str, body: Callable[[Stopper], int]) -> int:
    """Run ``body(stopper)`` with the rig's exit-status conventions."""
    stopper = Stopper()
    stopper.install()
    try:
        return body(stopper)
    except StartupError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return EXIT_OK
    except DrillStringError as e:
        if stopper.stopped:  # e.g. rclpy's context shut down by the same signal
            return EXIT_OK
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_FAILED


def startup(fn: Callable[[], Any]) -> Any:
    """Run a start-up step; any project or value error becomes a :class:`StartupError`."""
    try:
        return fn()
    except StartupError:
        raise
    except (DrillStringError, ValueError, OSError) as e:
        raise StartupError(str(e)) from None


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
