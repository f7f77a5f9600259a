"""Draw the overview figure (speeds, torque, WOB, phase plane) of a rig bag.

Works on any bag the rig writes: an offline `drillstring-sim -o` bag or a live recording
by `drillstring-record` (read through drillstring_sim.bag.result_from_bag; a truncated
recording is recovered, with a warning). The metrics summary of the same bag is
`drillstring-bag metrics BAG`; --metrics prints it here too.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from drillstring_common.cli import EXIT_OK, run_main, startup
from drillstring_common.errors import ParameterError, StartupError

PROG = "drillstring-plot"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("bag", type=Path, metavar="BAG",
                   help="the recording: an .mcap file or a ros2 bag record directory")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="FIG.png",
                   help="figure to write (PNG)")
    p.add_argument("--namespace", default="/drillstring", help="the rig's namespace in the bag")
    p.add_argument("--dpi", type=float, default=100.0, help="resolution (default 100)")
    p.add_argument("--metrics", action="store_true", help="also print the metrics summary")
    return p


def _run(args: argparse.Namespace) -> int:
    from drillstring_common.errors import BagRecoveryWarning
    from drillstring_sim.bag.to_result import result_from_bag
    from drillstring_sim.plotting import save_overview

    out_dir = args.output.resolve().parent
    if not out_dir.is_dir():
        raise StartupError(f"cannot write {str(args.output)!r}: directory {str(out_dir)!r} "
                           "does not exist")
    if not args.dpi > 0:
        raise ParameterError(f"--dpi {args.dpi!r}: must be > 0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BagRecoveryWarning)
        result = startup(lambda: result_from_bag(args.bag, namespace=args.namespace))
    for w in caught:
        print(f"{PROG}: warning: {w.message}", file=sys.stderr)
    import matplotlib

    matplotlib.use("Agg")
    save_overview(result, args.output, dpi=args.dpi)
    if args.metrics:
        from drillstring_sim.bag.cli import metrics_summary

        print(metrics_summary(result).format_table())
    print(f"figure: {args.output}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``drillstring-plot``: 0 ok, 2 bad input or unreadable bag."""
    return run_main(PROG, _run, build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
