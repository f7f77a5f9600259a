"""What every command-line tool shares: a parser that exits 2 with a one-line reason."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from drillstring_common.errors import DrillStringError

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def run_main(
    prog: str, body: Callable[[argparse.Namespace], int], parser: argparse.ArgumentParser,
    argv: Sequence[str] | None, *, ros_args: str | None = None,
) -> int:
    """Parse ``argv`` and run ``body``; bad input is one line on stderr and exit status 2.

    ``ros_args`` (the node's name) makes a node without parameters of its own take
    ``--ros-args`` (rcl's rules): ``args.ros_args`` carries the parsed
    :class:`~drillstring_common.ros.ros_args.RosArgs`, whose parameter overrides may name
    ``use_sim_time`` only (checked first, so a typo is the error reported).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    ra = None
    if ros_args is not None:
        from drillstring_common.ros.names import fully_qualified_node_name
        from drillstring_common.ros.parameter_services import split_overrides
        from drillstring_common.ros.parameters import USE_SIM_TIME
        from drillstring_common.ros.ros_args import parse_ros_args

        try:
            ra = parse_ros_args(argv)
            fqn = fully_qualified_node_name(ra.namespace("/", ros_args), ra.node_name(ros_args))
            split_overrides(ra, fqn, [USE_SIM_TIME])
        except DrillStringError as e:
            print(f"{prog}: error: {e}", file=sys.stderr)
            return EXIT_USAGE
        argv = ra.rest
    args = parser.parse_args(argv)
    if ra is not None:
        args.ros_args = ra
    try:
        return body(args)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (DrillStringError, ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
