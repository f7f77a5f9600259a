"""Set the weight on bit: publish one latched value on ``/<namespace>/wob`` and exit.

VALUE is a force with an optional unit: ``20kN``, ``20 kN``, ``20000``, ``20000N``,
``0.02MN`` (N when no unit is given). The value is published on ``wob`` (std_msgs/Float64, N;
RELIABLE, TRANSIENT_LOCAL, depth 1) once a subscriber (the plant) is matched, and the tool
exits when every matched subscriber has acknowledged it. Exit status: 0 delivered, 1 nobody
took it within ``--timeout`` (or Ctrl-C came first), 2 bad value or arguments.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable, Sequence

from drillstring_common.cli import EXIT_FAILED, Stopper, node_main, startup
from drillstring_common.errors import ParameterError, StartupError
from drillstring_common.ros import topics
from drillstring_common.ros.node_main import add_backend_argument, ros_node
from drillstring_common.ros.ros_args import parse_ros_args

PROG = "drillstring-wob"
NODE = "drillstring_wob"
#: Unit -> newtons. Case matters only where it must: ``mN`` (millinewton) is refused, not MN.
UNITS = {"": 1.0, "N": 1.0, "n": 1.0, "kN": 1e3, "KN": 1e3, "kn": 1e3, "MN": 1e6}
_VALUE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?nan|[-+]?inf)\s*"
                    r"([A-Za-z]*)\s*$", re.IGNORECASE)


def parse_wob(text: str) -> float:
    """A WOB argument in newtons.

    Raises
    ------
    ValueError
        Naming the text and the rule: not a number with a unit N/kN/MN, NaN, infinite, < 0.

    Examples
    --------
    >>> parse_wob("20kN"), parse_wob("20 kN"), parse_wob("20000"), parse_wob("0.02MN")
    (20000.0, 20000.0, 20000.0, 20000.0)
    """
    m = _VALUE.match(text)
    if not m:
        raise ParameterError(f"WOB {text!r}: expected a number with an optional unit N, kN or MN "
                         "(e.g. 20kN, 20000)")
    number, unit = m.groups()
    if unit not in UNITS:
        raise ParameterError(f"WOB {text!r}: unknown unit {unit!r}; use N, kN or MN")
    value = float(number) * UNITS[unit]
    if math.isnan(value):
        raise ParameterError(f"WOB {text!r}: NaN is not a weight")
    if math.isinf(value):
        raise ParameterError(f"WOB {text!r}: must be finite")
    if value < 0:
        raise ParameterError(f"WOB {text!r}: must be >= 0 N")
    return value + 0.0  # -0.0 -> 0.0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("value", help="weight on bit, e.g. 20kN, 20000, '20 kN', 0.02MN")
    p.add_argument("--namespace", help=f"rig namespace (default {topics.DEFAULT_NAMESPACE}; "
                   "or --ros-args -r __ns:=/NS)")
    p.add_argument("--timeout", type=float, default=10.0, metavar="S",
                   help="longest wait for a subscriber and its acknowledgement (default 10 s)")
    add_backend_argument(p)
    return p


#: Slice of a wait between two looks at the stop flag (s): Ctrl-C is answered this fast.
_WAIT_SLICE_S = 0.05


def _until(stopper: Stopper, timeout: float, wait: Callable[[float], bool]) -> bool:
    """``wait(seconds) -> done`` in slices until done, ``timeout`` or a stop request."""
    deadline = time.monotonic() + timeout
    while not stopper.stopped:
        remaining = deadline - time.monotonic()
        if wait(max(0.0, min(_WAIT_SLICE_S, remaining))):
            return True
        if remaining <= 0:
            return False
    return False


def _interrupted(topic: str, value: float) -> int:
    print(f"{PROG}: interrupted: {topic} = {value:g} N not delivered", file=sys.stderr)
    return EXIT_FAILED


def _body(argv: Sequence[str], stopper: Stopper) -> int:
    ra = startup(lambda: parse_ros_args(argv))
    # "-5kN" is a (negative, hence refused) value, not an option: say so to argparse
    rest = list(ra.rest)
    for i, a in enumerate(rest):
        if re.match(r"^-[\d.]", a) and "--" not in rest:
            rest = [*rest[:i], "--", *rest[i:]]
            break
    args = build_parser().parse_args(rest)
    value = startup(lambda: parse_wob(args.value))
    if not (math.isfinite(args.timeout) and args.timeout > 0):
        raise StartupError(f"--timeout {args.timeout!r}: must be a finite number > 0")
    namespace = args.namespace or topics.DEFAULT_NAMESPACE
    from drillstring_common.ros import msgs

    with ros_node(args, ra, stopper, NODE, namespace) as node:
        startup(lambda: node.declare_parameters([]))
        pub = node.create_publisher(topics.WOB.name, topics.WOB.type_name, topics.WOB.qos)
        # latched: a subscriber that matches later still gets the value from our history
        pub.publish(msgs.Float64(data=value))
        if not pub.wait_for_subscribers(1, 0.0):
            print(f"{PROG}: waiting up to {args.timeout:g} s for a subscriber on {pub.topic}",
                  file=sys.stderr, flush=True)
        matched = _until(stopper, args.timeout, lambda s: pub.wait_for_subscribers(1, s))
        if stopper.stopped:
            return _interrupted(pub.topic, value)
        if not matched:
            print(f"{PROG}: error: no subscriber on {pub.topic} within {args.timeout:g} s "
                  "(is the plant running, in this namespace and ROS_DOMAIN_ID?)",
                  file=sys.stderr)
            return EXIT_FAILED
        acked = _until(stopper, args.timeout, pub.wait_for_acks)
        if stopper.stopped:
            return _interrupted(pub.topic, value)
        if not acked:
            print(f"{PROG}: error: {pub.topic} = {value:g} N was not acknowledged within "
                  f"{args.timeout:g} s", file=sys.stderr)
            return EXIT_FAILED
        print(f"{pub.topic} = {value:g} N delivered to {pub.matched_count()} subscriber(s)")
    return 0


main = node_main(PROG, _body)


if __name__ == "__main__":
    sys.exit(main())
