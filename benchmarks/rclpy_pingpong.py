"""rclpy ping-pong between two Python processes: the latency floor of the rclpy backend.

The same exchange as ``dds_pingpong.py`` (a ``std_msgs/Float64`` out on ``/benchmark/ping``,
echoed on ``/benchmark/pong``; RELIABLE, KEEP_LAST 10, VOLATILE), written as any rclpy user
writes it: two plain rclpy nodes with a subscription callback, each spun by a
``SingleThreadedExecutor``. So the round trip holds two executor steps (a wait set rebuilt in
Python per step) on top of the RMW's (``RMW_IMPLEMENTATION``, default rmw_cyclonedds_cpp) and
DDS's: what a rig node on the rclpy backend cannot go below.

Needs rclpy: run it in a sourced Jazzy shell, or let ``bench_realtime.py`` /
``bench_lockstep.py`` start it with the environment of ``/opt/jazzy`` (``run_pingpong``)::

    source ../shared/jazzy/env.sh && python benchmarks/rclpy_pingpong.py --samples 3000
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PING, PONG = "/benchmark/ping", "/benchmark/pong"
STOP = -1.0
_MATCH_TIMEOUT_S = 20.0


def _percentile(sorted_values: list[float], q: float) -> float:
    import math

    k = math.ceil(q / 100 * len(sorted_values)) - 1
    return sorted_values[min(max(k, 0), len(sorted_values) - 1)]


def _node(name: str, reader: str, writer: str):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64

    rclpy.init(args=["--ros-args", "--disable-external-lib-logs"])
    node = rclpy.create_node(name)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    got: list[float] = []
    node.create_subscription(Float64, reader, lambda m: got.append(m.data), qos)
    pub = node.create_publisher(Float64, writer, qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    return node, pub, executor, got, Float64


def pong(timeout_s: float = 600.0) -> None:
    import rclpy

    node, pub, executor, got, Float64 = _node("benchmark_pong", PING, PONG)
    last = time.monotonic()
    while time.monotonic() - last < timeout_s:
        executor.spin_once(timeout_sec=1.0)
        while got:
            value = got.pop(0)
            last = time.monotonic()
            pub.publish(Float64(data=value))
            if value == STOP:
                time.sleep(0.5)
                node.destroy_node()
                rclpy.shutdown()
                return


def ping(samples: int, warmup: int, period_s: float = 0.0) -> dict:
    """Time round trips against a pong process started here (rclpy must be importable)."""
    import rclpy

    child = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--role", "pong"],
                             env=dict(os.environ))
    node, pub, executor, got, Float64 = _node("benchmark_ping", PONG, PING)
    try:
        deadline = time.monotonic() + _MATCH_TIMEOUT_S
        while 0.5 not in got:  # matched both ways, and one echo back
            if time.monotonic() > deadline or child.poll() is not None:
                raise RuntimeError(f"pong process did not answer within {_MATCH_TIMEOUT_S} s")
            if pub.get_subscription_count():
                pub.publish(Float64(data=0.5))
            executor.spin_once(timeout_sec=0.1)
        rtt: list[float] = []
        t_next = time.monotonic()
        for i in range(warmup + samples):
            if period_s:
                t_next += period_s
                time.sleep(max(0.0, t_next - time.monotonic()))
            got.clear()
            t0 = time.perf_counter_ns()
            pub.publish(Float64(data=float(i)))
            end = time.monotonic() + 2.0
            while float(i) not in got:
                if time.monotonic() > end:
                    raise RuntimeError(f"round trip {i} timed out after 2 s")
                executor.spin_once(timeout_sec=2.0)
            if i >= warmup:
                rtt.append((time.perf_counter_ns() - t0) / 1000.0)
        pub.publish(Float64(data=STOP))
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
        node.destroy_node()
        rclpy.shutdown()
    rtt.sort()
    return {"benchmark": "rclpy_pingpong", "rmw": os.environ.get("RMW_IMPLEMENTATION", ""),
            "period_s": period_s, "samples": samples, "warmup": warmup,
            "p50_us": _percentile(rtt, 50), "p99_us": _percentile(rtt, 99), "max_us": rtt[-1]}


def run_pingpong(samples: int = 2000, warmup: int = 200, period_s: float = 0.0,
                 domain_id: int = 0) -> dict:
    """Run :func:`ping` in a process with Jazzy's environment (``tests/jazzy_env.py``: the
    install at ``/opt/jazzy``, loopback discovery, rmw_cyclonedds_cpp); its figures as a dict.

    Raises
    ------
    RuntimeError
        If there is no Jazzy install, or the run fails.
    """
    sys.path.insert(0, str(ROOT / "tests"))
    import jazzy_env

    if not jazzy_env.available():
        raise RuntimeError(jazzy_env.SKIP_REASON)
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--samples",
                          str(samples), "--warmup", str(warmup), "--period", repr(period_s),
                          "--json"], env=jazzy_env.env(domain_id, rig=True), capture_output=True,
                         text=True, timeout=600, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"rclpy ping-pong failed: {out.stderr[-2000:]}")
    return json.loads(out.stdout)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--role", choices=("ping", "pong"), default="ping")
    p.add_argument("--samples", type=int, default=2000)
    p.add_argument("--warmup", type=int, default=200)
    p.add_argument("--period", type=float, default=0.0, help="s between pings (0: back to back)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if args.role == "pong":
        pong()
        return 0
    r = ping(args.samples, args.warmup, args.period)
    print(json.dumps(r, indent=2) if args.json else
          f"rclpy round trip p50 {r['p50_us']:.0f} us, p99 {r['p99_us']:.0f} us, "
          f"max {r['max_us']:.0f} us ({r['samples']} samples, {r['rmw']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
