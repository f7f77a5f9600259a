"""drillstring-bag: inspect, export and repair the rig's rosbag2 MCAP recordings.

  info BAG                          duration, start, end, messages, per-topic type, count,
                                    serialization format and QoS (like `ros2 bag info`)
  export BAG --csv DIR [--topics T ...]
                                    one CSV per topic, flattened fields
  repair SRC [-o DST]               rewrite a truncated recording (e.g. after SIGKILL) whole
  metrics BAG [--namespace NS] [--t-from S] [--json]
                                    the metrics summary of the run (as drillstring-sim prints
                                    it), from joint_states, wob and table_torque; works on
                                    offline bags and live recordings alike
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING

from drillstring_common.cli import run_main, startup
from drillstring_common.errors import BagError, BagRecoveryWarning
from drillstring_sim.bag.export import export_csv
from drillstring_sim.bag.reader import BagInfo, open_bag, repair

if TYPE_CHECKING:
    from drillstring_sim.metrics import Metrics
    from drillstring_sim.result import SimResult

PROG = "drillstring-bag"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``drillstring-bag``: 0 ok, 1 failed writing, 2 bad input (a bag that
    cannot be read, a bad option), 130 interrupted, 143 terminated (SIGTERM)."""

    def body(args: argparse.Namespace) -> int:
        with warnings.catch_warnings():
            warnings.simplefilter("always", BagRecoveryWarning)
            warnings.showwarning = _show_warning
            return args.func(args)

    return run_main(PROG, body, _parser(), argv)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("info", help="summarise a bag")
    p.add_argument("bag", type=Path, metavar="BAG",
                   help="an .mcap file or a ros2 bag record directory")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("export", help="export topics to CSV")
    p.add_argument("bag", type=Path, metavar="BAG",
                   help="an .mcap file or a ros2 bag record directory")
    p.add_argument("--csv", type=Path, required=True, metavar="DIR", help="output directory")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to export (default all)")
    p.set_defaults(func=_cmd_export)

    p = sub.add_parser("repair", help="rewrite a truncated bag whole")
    p.add_argument("src", type=Path, metavar="SRC", help="the damaged .mcap file")
    p.add_argument(
        "-o", "--output", type=Path, metavar="DST", help="output (default SRC.repaired.mcap)"
    )
    p.set_defaults(func=_cmd_repair)

    p = sub.add_parser("metrics", help="metrics summary of a rig run")
    p.add_argument("bag", type=Path, metavar="BAG",
                   help="an .mcap file or a ros2 bag record directory")
    p.add_argument("--namespace", default="/drillstring", help="the rig's namespace in the bag")
    p.add_argument("--t-from", type=float, default=0.0, metavar="S",
                   help="start of the settling search, s of sim time (e.g. controller on)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.set_defaults(func=_cmd_metrics)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{PROG}: warning: {message}", file=sys.stderr)


def _cmd_info(args: argparse.Namespace) -> int:
    print(format_info(startup(lambda: open_bag(args.bag))))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    startup(lambda: open_bag(args.bag))  # a bag that cannot be read is bad input
    for path in export_csv(args.bag, args.csv, args.topics):
        print(path)
    return 0


def _cmd_repair(args: argparse.Namespace) -> int:
    dst = args.output or args.src.with_name(f"{args.src.stem}.repaired.mcap")
    startup(lambda: _readable(args.src))
    report = repair(args.src, dst)
    state = "data section complete" if report.data_complete else (
        f"dropped {report.dropped_bytes} trailing bytes"
    )
    if report.bad_chunks:
        state += f", {report.bad_chunks} damaged chunk(s)"
    print(f"{report.dst}: {report.messages} messages ({state})")
    return 0


def _cmd_metrics(args: argparse.Namespace) -> int:
    import json

    from drillstring_sim.bag.to_result import result_from_bag

    result = startup(lambda: result_from_bag(args.bag, namespace=args.namespace))
    summary = metrics_summary(result, t_from=args.t_from)
    if args.json:
        print(json.dumps({"bag": str(args.bag), "samples": len(result.t),
                          "wob_source": result.meta["wob_source"], **summary.as_dict()}))
    else:
        print(f"{args.bag}: {len(result.t)} samples, t = {result.t[0]:g} .. {result.t[-1]:g} s")
        print(f"WOB from {result.meta['wob_source']}")
        print(summary.format_table())
    return 0


def _readable(path: Path) -> None:
    """A repair source: an MCAP file (its content past the header may be damaged: that is
    what repair is for)."""
    from drillstring_sim.bag._scan import bag_file, check_profile, read_header

    f = bag_file(path)
    try:
        with open(f, "rb") as fh:
            check_profile(read_header(fh, f)[0].profile, f)
    except OSError as exc:
        if isinstance(exc, BagError):
            raise
        raise BagError(f"cannot open bag {str(path)!r}: {exc.strerror or exc}") from None


def metrics_summary(result: SimResult, t_from: float = 0.0) -> Metrics:
    """:func:`drillstring_sim.metrics.summary` with windows that fit the run, as drillstring-sim
    uses them: 10 s final average and 20 s severity window, at most half the run each.

    Parameters
    ----------
    result : SimResult
        E.g. from :func:`~drillstring_sim.bag.to_result.result_from_bag`.
    t_from : float, s
        Start of the settling search (clipped to the run).
    """
    from drillstring_sim import metrics

    duration = float(result.t[-1] - result.t[0])
    return metrics.summary(
        result,
        t_from=min(max(t_from, float(result.t[0])), float(result.t[-1])),
        final_window_s=min(10.0, duration / 2),
        severity_window_s=min(20.0, duration / 2),
    )


def format_info(info: BagInfo) -> str:
    """``ros2 bag info``-style text for ``info``."""
    lines = [
        f"Files:             {info.path.name}",
        f"Bag size:          {_size(info.size_bytes)}",
        "Storage id:        mcap",
        f"Library:           {info.library}",
        f"Duration:          {_secs(info.duration_ns)}s",
        f"Start:             {_stamp(info.start_ns)}",
        f"End:               {_stamp(info.end_ns)}",
        f"Messages:          {info.message_count}",
        f"Chunks:            {info.chunk_count}"
        + (f" ({', '.join(c or 'uncompressed' for c in info.compression)})"
           if info.compression else ""),
    ]
    if info.recovered:
        lines.append(
            f"Recovered:         yes (dropped {info.dropped_bytes} trailing bytes, "
            f"{info.bad_chunks} damaged chunks, {info.orphan_messages} orphan messages)"
        )
    label = "Topic information: "
    if not info.topics:
        lines.append(label)
    for i, t in enumerate(info.topics):
        if t.qos_error:
            qos = f"unreadable ({t.qos_error})"
        else:
            qos = "; ".join(q.summary() for q in t.qos) or "none recorded"
        lines.append(
            (label if i == 0 else " " * len(label))
            + f"Topic: {t.name} | Type: {t.type_name} | Count: {t.message_count} | "
            f"Serialization Format: {t.serialization_format} | QoS: {qos}"
        )
    return "\n".join(lines)


def _size(n: int) -> str:
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.1f} {unit}" if unit != "B" else f"{n} B"
        value /= 1024
    raise AssertionError("unreachable")


def _secs(ns: int) -> str:
    whole, frac = divmod(ns, 1_000_000_000)
    return f"{whole}.{frac:09d}"


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "-"
    # Sim time starts near 0, so the calendar date is mostly 1970; the seconds in parentheses
    # are what matters, as in `ros2 bag info` (UTC here, so the output is reproducible).
    when = datetime.fromtimestamp(ns // 1_000_000_000, tz=timezone.utc)
    return f"{when:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({_secs(ns)})"


if __name__ == "__main__":
    sys.exit(main())
