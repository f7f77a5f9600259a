"""What every rig node's ``main()`` shares: exit codes, clean signal handling, ack waits.

- start-up errors (bad parameters, files, arguments) are one line on stderr and status 2;
- SIGINT / SIGTERM ask the node to stop; it finishes its current step and exits 0;
- run-time failures are one line on stderr and status 1.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import sys
from collections.abc import Callable, Iterator
from typing import Any

from drillstring_sim.errors import DrillStringError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class StartupError(DrillStringError, ValueError):
    """A node cannot start: bad parameter, file or argument (exit status 2)."""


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


def setup_logging(prog: str) -> logging.Logger:
    """One stderr handler, ``[prog] LEVEL: message`` (as ``ros2 run`` output reads)."""
    logging.basicConfig(
        level=logging.INFO, format=f"[{prog}] %(levelname)s: %(message)s", stream=sys.stderr
    )
    return logging.getLogger(prog)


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
def node_transport(args: Any, log: logging.Logger, stopper: Stopper) -> Iterator[Any]:
    """The transport of a node's run (``args.backend``) inside its real-time set-up
    (:class:`~drillstring_sim.nodes._realtime.RealtimeSetup`; ``args`` carries the options of
    :func:`~drillstring_sim.nodes._realtime.add_realtime_arguments`).

    Priority, middleware CPUs and the PM QoS request come before the transport starts (its
    threads inherit them), the loop's CPU after; a stop request interrupts the transport's
    spin; on the way out the transport closes, then the PM QoS request ends. Invalid options
    and a transport that cannot start are start-up errors (exit status 2).
    """
    from drillstring_sim.nodes._realtime import RealtimeSetup
    from drillstring_sim.ros.transport import create_transport

    rt = startup(lambda: RealtimeSetup(args, log))
    try:
        rt.before_transport()
        transport = startup(lambda: create_transport(args.backend))
        try:
            stopper.on_stop(transport.interrupt)
            rt.after_transport()
            yield transport
        finally:
            transport.close()
    finally:
        rt.close()
