"""What every command-line tool shares: a parser that exits 2 with a one-line reason."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from drillstring_sim.errors import DrillStringError

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def run_main(
    prog: str, body: Callable[[argparse.Namespace], int], parser: argparse.ArgumentParser,
    argv: Sequence[str] | None, *, ros_args: str | None = None,
) -> int:
    """Parse ``argv`` and run ``body``; bad input is one line on stderr and exit status 2.

    ``ros_args`` (a node name) makes a node without parameters of its own take the
    ``--ros-args`` subset: ``args.node_name`` and ``args.ros_namespace`` carry the remaps.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    remaps: dict[str, object] = {}
    if ros_args is not None:
        from drillstring_sim.nodes._ros_args import node_identity

        try:
            argv, name, ns = node_identity(argv, ros_args)
        except DrillStringError as e:
            print(f"{prog}: error: {e}", file=sys.stderr)
            return EXIT_USAGE
        remaps = {"node_name": name, "ros_namespace": ns}
    args = parser.parse_args(argv)
    for k, v in remaps.items():
        setattr(args, k, v)
    try:
        return body(args)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (DrillStringError, ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
