"""What every executable's ``main()`` shares: one exit-status table, the stop flag, bad input.

Exit statuses, for the tools (``drillstring-sim``, ``-bag``, ``-plot``, ``-map``,
``-compare``) and the nodes alike:

======  ==============================================================================
0       done; for a node (and ``drillstring-rig``, which stops its nodes and closes its
        bag) also stopped by SIGINT / SIGTERM: stopping is how a node's run ends
1       failed while running: an I/O error (disk full), a node or the transport failing
2       bad input, before any work: an argument, a parameter, a file that cannot be used
130     a tool interrupted by Ctrl-C (SIGINT; 128 + 2): it stops where it is, cleans up
        (no half-written file) and says ``PROG: interrupted``
143     a tool stopped by SIGTERM (128 + 15, what a shell reports for a process the signal
        killed): handled as Ctrl-C, with ``PROG: terminated``
======  ==============================================================================

Bad input is one line on stderr, ``PROG: error: ...``. Which errors are bad input: the value
errors of the exception tree (:class:`~drillstring_common.errors.ParameterError`,
``ConfigError``, ``UnknownNameError``), a path that cannot be opened, and whatever a start-up
step wrapped in :func:`startup` raised (:class:`~drillstring_common.errors.StartupError`).
Any other error once the work runs (an ``OSError`` such as a full disk, a
:class:`~drillstring_common.errors.DrillStringError`) is status 1.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

from drillstring_common.errors import (
    ConfigError,
    DrillStringError,
    ParameterError,
    StartupError,
    UnknownNameError,
)

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 130, 143

#: Errors that say the input was bad, wherever they are raised.
BAD_INPUT: tuple[type[BaseException], ...] = (
    StartupError, ParameterError, ConfigError, UnknownNameError, FileNotFoundError,
    IsADirectoryError, NotADirectoryError, PermissionError,
)


class Terminated(KeyboardInterrupt):
    """SIGTERM in a tool: raised where it runs, handled as Ctrl-C is (exit status 143)."""


class Stopper:
    """A stop flag set by SIGINT/SIGTERM; wakes the transport's spin when set.

    Attributes
    ----------
    stopped : bool
    signal : str or None
        Name of the signal that set it (``"SIGTERM"``), None if none did.
    """

    def __init__(self) -> None:
        self.stopped = False
        self.signal: str | None = None
        self._wake: list[Callable[[], None]] = []

    def on_stop(self, wake: Callable[[], None]) -> None:
        """Call ``wake()`` (e.g. ``transport.interrupt``) when a stop is requested."""
        self._wake.append(wake)

    def stop(self, signum: int | None = None, frame: object = None) -> None:
        if signum is not None and self.signal is None:
            self.signal = signal.Signals(signum).name
        self.stopped = True
        for wake in self._wake:
            with contextlib.suppress(Exception):  # a closed transport must not break the handler
                wake()

    def install(self) -> None:
        """Route SIGINT and SIGTERM to :meth:`stop` (main thread only)."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self.stop)


def startup(fn: Callable[[], Any]) -> Any:
    """Run a start-up step: any project, value or I/O error it raises is bad input
    (:class:`StartupError`, exit status 2)."""
    try:
        return fn()
    except StartupError:
        raise
    except (DrillStringError, ValueError, OSError) as e:
        raise StartupError(str(e)) from None


def _report(prog: str, e: BaseException) -> int:
    print(f"{prog}: error: {e}", file=sys.stderr)
    return EXIT_USAGE if isinstance(e, BAD_INPUT) else EXIT_FAILED


def run_node(prog: str, body: Callable[[Stopper], int]) -> int:
    """Run a node's ``body(stopper)``: SIGINT and SIGTERM set the stop flag (status 0)."""
    stopper = Stopper()
    stopper.install()
    try:
        return body(stopper)
    except KeyboardInterrupt:
        return EXIT_OK
    except (DrillStringError, ValueError, OSError) as e:
        if stopper.stopped and not isinstance(e, BAD_INPUT):
            return EXIT_OK  # e.g. rclpy's context shut down by the same signal
        return _report(prog, e)


def node_main(prog: str, body: Callable[[list[str], Stopper], int]
              ) -> Callable[[Sequence[str] | None], int]:
    """A node's ``main(argv=None)``: :func:`run_node` on ``body(argv, stopper)``, ``argv``
    defaulting to ``sys.argv[1:]`` (the console scripts' and ``python -m``'s entry point)."""

    def main(argv: Sequence[str] | None = None) -> int:
        args = sys.argv[1:] if argv is None else list(argv)
        return run_node(prog, lambda stopper: body(args, stopper))

    main.__doc__ = f"Run {prog}; returns its exit status."
    return main


def _terminate(signum: int, frame: object) -> None:
    raise Terminated


def run_main(prog: str, body: Callable[[argparse.Namespace], int],
             parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    """Parse ``argv`` with ``parser`` and run a tool's ``body(args)``; SIGTERM raises
    :class:`Terminated` in it (main thread only), so it unwinds as on Ctrl-C."""
    args = parser.parse_args(sys.argv[1:] if argv is None else list(argv))
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGTERM, _terminate) if main else None
    try:
        return body(args)
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (DrillStringError, ValueError, OSError) as e:
        return _report(prog, e)
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
