"""What every command-line tool shares: a parser that exits 2 with a one-line reason."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from drillstring_sim.errors import DrillStringError

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


def run_main(
    prog: str, body: Callable[[argparse.Namespace], int], parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
) -> int:
    """Parse ``argv`` and run ``body``; bad input is one line on stderr and exit status 2."""
    args = parser.parse_args(argv)
    try:
        return body(args)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (DrillStringError, ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
