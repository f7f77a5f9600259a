"""Raw Cyclone DDS ping-pong between two Python processes: the latency floor for the rig.

A ``std_msgs/Float64`` goes out on ``rt/benchmark/ping``; a second process echoes it on
``rt/benchmark/pong``. Both use plain cyclonedds entities (no drillstring transport layer)
with what the rig uses underneath: the rig's loopback-only Cyclone configuration, RELIABLE,
KEEP_LAST 10, VOLATILE, classic CDR (XCDR1). The round trip is timed per sample with
``time.perf_counter_ns`` and reported in microseconds.

Usage::

    python benchmarks/dds_pingpong.py --samples 5000
    python benchmarks/dds_pingpong.py --json > floor.json

From Python, :func:`run_pingpong` returns the same numbers as a dict.
"""

import argparse
import importlib.metadata
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from cyclonedds.core import (
    InstanceState,
    Policy,
    Qos,
    ReadCondition,
    SampleState,
    ViewState,
    WaitSet,
)
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct, types
from cyclonedds.idl.annotations import final
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a checkout
    sys.path.insert(0, str(ROOT))

PING, PONG = "rt/benchmark/ping", "rt/benchmark/pong"
STOP = -1.0  # ping value that ends the pong process
_MATCH_TIMEOUT_S = 20.0
_SAMPLE_TIMEOUT_S = 2.0


@final
@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    """``std_msgs/msg/Float64`` as a raw IDL struct (XCDR1, no keys)."""

    data: types.float64 = 0.0


def _endpoints(domain_id: int, *, reader_topic: str, writer_topic: str):
    # the rig's own loopback configuration, so the floor is measured on the same network setup
    from drillstring_common.ros.dds.config import LOOPBACK_XML

    domain = Domain(domain_id, LOOPBACK_XML)
    dp = DomainParticipant(domain_id)
    qos = Qos(
        Policy.Reliability.Reliable(max_blocking_time=duration(infinite=True)),
        Policy.History.KeepLast(10),
        Policy.Durability.Volatile,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )
    reader = DataReader(dp, Topic(dp, reader_topic, Float64), qos)
    writer = DataWriter(dp, Topic(dp, writer_topic, Float64), qos)
    waitset = WaitSet(dp)
    waitset.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
    return (domain, dp), reader, writer, waitset


def _valid(samples) -> list[float]:
    return [s.data for s in samples if hasattr(s, "data")]  # InvalidSample has no data


def pong(domain_id: int, timeout_s: float = 600.0) -> None:
    """Echo every ping until the STOP value arrives (or ``timeout_s`` of silence)."""
    _keep, reader, writer, waitset = _endpoints(domain_id, reader_topic=PING, writer_topic=PONG)
    while True:
        if not waitset.wait(int(timeout_s * 1e9)):
            return
        for value in _valid(reader.take(N=100)):
            if value == STOP:
                writer.write(Float64(STOP))
                writer.wait_for_acks(10**9)
                return
            writer.write(Float64(value))


def _percentile(sorted_values: list[float], q: float) -> float:
    """Nearest-rank percentile of sorted data, ``q`` in [0, 100]."""
    k = math.ceil(q / 100 * len(sorted_values)) - 1
    return sorted_values[min(max(k, 0), len(sorted_values) - 1)]


def run_pingpong(samples: int = 2000, warmup: int = 200, domain_id: int | None = None) -> dict:
    """Run the benchmark: start the pong process, time ``samples`` round trips.

    Parameters
    ----------
    samples : int
        Timed round trips.
    warmup : int
        Untimed round trips first (discovery settling, caches).
    domain_id : int, optional
        DDS domain; default derived from the pid (1..200) to stay off a running rig's domain.

    Returns
    -------
    dict
        ``samples``, ``warmup``, ``domain_id``, round-trip ``min_us``, ``p50_us``, ``p90_us``,
        ``p99_us``, ``max_us``, ``mean_us`` (microseconds), and the software versions.

    Raises
    ------
    RuntimeError
        If the pong process does not match or a round trip times out.
    """
    if samples < 1 or warmup < 0:
        raise ValueError(f"samples {samples} must be >= 1 and warmup {warmup} >= 0")
    domain_id = 1 + os.getpid() % 200 if domain_id is None else domain_id
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    )
    child = subprocess.Popen(
        [
            sys.executable,
            str(Path(__file__).resolve()),
            "--role",
            "pong",
            "--domain-id",
            str(domain_id),
        ],
        env=env,
    )
    try:
        _keep, reader, writer, waitset = _endpoints(domain_id, reader_topic=PONG, writer_topic=PING)
        deadline = time.monotonic() + _MATCH_TIMEOUT_S
        # matched both ways, and one echo back: a sample sent at the instant of matching
        # can be lost, so repeat the probe until it returns
        while True:
            if time.monotonic() > deadline or child.poll() is not None:
                raise RuntimeError(
                    f"pong process did not answer within {_MATCH_TIMEOUT_S} s (domain {domain_id})"
                )
            if (
                writer.get_publication_matched_status().current_count
                and reader.get_subscription_matched_status().current_count
            ):
                writer.write(Float64(0.5))
                if waitset.wait(100_000_000) and 0.5 in _valid(reader.take(N=100)):
                    break
            else:
                time.sleep(0.005)
        rtt_us: list[float] = []
        for i in range(warmup + samples):
            t0 = time.perf_counter_ns()
            writer.write(Float64(float(i)))
            while True:
                if not waitset.wait(int(_SAMPLE_TIMEOUT_S * 1e9)):
                    raise RuntimeError(f"round trip {i} timed out after {_SAMPLE_TIMEOUT_S} s")
                if float(i) in _valid(reader.take(N=100)):
                    break
            t1 = time.perf_counter_ns()
            if i >= warmup:
                rtt_us.append((t1 - t0) / 1000.0)
        writer.write(Float64(STOP))
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    rtt_us.sort()
    return {
        "benchmark": "dds_pingpong",
        "transport": "raw cyclonedds, loopback, RELIABLE KEEP_LAST 10 VOLATILE, XCDR1",
        "message": "std_msgs/msg/Float64",
        "samples": samples,
        "warmup": warmup,
        "domain_id": domain_id,
        "min_us": rtt_us[0],
        "p50_us": _percentile(rtt_us, 50),
        "p90_us": _percentile(rtt_us, 90),
        "p99_us": _percentile(rtt_us, 99),
        "max_us": rtt_us[-1],
        "mean_us": statistics.fmean(rtt_us),
        "python": platform.python_version(),
        "cyclonedds": importlib.metadata.version("cyclonedds"),
    }


def format_table(stats: dict) -> str:
    """A short human-readable table of :func:`run_pingpong`'s result."""
    cols = ("min_us", "p50_us", "p90_us", "p99_us", "max_us", "mean_us")
    head = "round trip (us)  " + "  ".join(f"{c[:-3]:>8}" for c in cols)
    row = " " * 17 + "  ".join(f"{stats[c]:8.1f}" for c in cols)
    return (
        f"DDS ping-pong: {stats['transport']}, {stats['message']}\n"
        f"{stats['samples']} samples after {stats['warmup']} warm-up, domain {stats['domain_id']}"
        f", Python {stats['python']}, cyclonedds {stats['cyclonedds']}\n{head}\n{row}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=2000, help="timed round trips")
    parser.add_argument("--warmup", type=int, default=200, help="untimed round trips first")
    parser.add_argument("--domain-id", type=int, default=None, help="DDS domain (default: pid)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.add_argument("--role", choices=("ping", "pong"), default="ping", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    try:
        if args.role == "pong":
            pong(args.domain_id)
            return 0
        stats = run_pingpong(args.samples, args.warmup, args.domain_id)
    except KeyboardInterrupt:
        return 130
    except (RuntimeError, ValueError) as exc:
        print(f"dds_pingpong: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(stats, indent=2) if args.json else format_table(stats))
    return 0


if __name__ == "__main__":
    sys.exit(main())
