"""Benchmark: does drillstring-record keep up with the rig's topics at 1 kHz, with zero drops?

A publisher process (the project's transport) sends, per step, /clock, joint_states
(4 joints) and the Float64 topics table_velocity, bit_velocity and table_torque, paced at
--rate steps/s (absolute deadlines on the monotonic clock; 0 = as fast as it can) for
--seconds. The recorder runs as the launcher starts it (`python -m
drillstring_sim.nodes.recorder -o FILE --namespace NS`) and is stopped with SIGINT at the
end. Reported: messages published vs received vs written (the bag's own counts), drops,
achieved rates, and CPU use of the recorder and of the publisher (utime + stime from
/proc/<pid>/stat over the publishing window, in % of one core), recorder peak RSS.

Run by hand: ``python benchmarks/bench_recorder.py --seconds 20 [--rate 1000] [--json]``.
Loopback only; unless ROS_DOMAIN_ID is set it picks a random domain id on which no other
participant shows up (so no foreign traffic is counted).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NS = "/drillstring"
STEP_TOPICS = ("/clock", "joint_states", "table_velocity", "bit_velocity", "table_torque")

PUBLISHER = r"""
import json, sys, time
from drillstring_common.ros import msgs
from drillstring_common.ros.transport import create_transport
from drillstring_common.ros import topics as T
seconds, rate, with_clock = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3] == "1"
tr = create_transport("dds")
node = tr.create_node("bench_plant", "/drillstring")
specs = [T.JOINT_STATES, T.TABLE_VELOCITY, T.BIT_VELOCITY, T.TABLE_TORQUE]
if with_clock:
    specs.insert(0, T.CLOCK_TOPIC)
pub = {s.name: node.create_publisher(s.name, s.type_name, s.qos) for s in specs}
for p in pub.values():
    assert p.wait_for_subscribers(1, 30.0), p.topic
time.sleep(0.3)
print("start", flush=True)
sys.stdin.readline()
names = ["rotary_table", "drill_pipe", "drill_collar", "bit"]
dt_ns = int(1e9 / rate) if rate else 1_000_000
t0 = time.monotonic()
end = t0 + seconds
k = 0
while True:
    now = time.monotonic()
    if now >= end:
        break
    t = k * dt_ns
    st = msgs.stamp_from_ns(t)
    if with_clock:
        pub["/clock"].publish(msgs.Clock(clock=st))
    pub["joint_states"].publish(msgs.JointState(
        header=msgs.Header(stamp=st), name=names, position=[0.001 * k, 0.5, -0.25, 1.0],
        velocity=[5.0, 4.0, 3.0, 0.01 * k], effort=[1000.0, 0.0, 0.0, -2.5]))
    pub["table_velocity"].publish(msgs.Float64(data=0.5 * k))
    pub["bit_velocity"].publish(msgs.Float64(data=0.25 * k))
    pub["table_torque"].publish(msgs.Float64(data=-1.0 * k))
    k += 1
    if rate:
        d = t0 + k / rate - time.monotonic()
        if d > 0:
            time.sleep(d)
print(json.dumps({"steps": k, "wall": time.monotonic() - t0,
                  "per_topic": {s.resolve("/drillstring"): k for s in specs}}), flush=True)
sys.stdin.readline()
tr.close()
"""


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process, s (from /proc/<pid>/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    ticks = os.sysconf("SC_CLK_TCK")
    return (int(fields[11]) + int(fields[12])) / ticks  # fields 14, 15 of stat(5)


def peak_rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return float("nan")


RAW_LOOPBACK = """<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">
<General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Discovery><ParticipantIndex>auto</ParticipantIndex>
<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"""


def free_domain(probe_s: float = 0.5) -> int:
    """A random ROS domain id on which no other participant shows up within ``probe_s``."""
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsParticipant
    from cyclonedds.domain import Domain, DomainParticipant

    candidates = list(range(1, 233))
    random.SystemRandom().shuffle(candidates)
    for d in candidates[:20]:
        Domain(d, RAW_LOOPBACK)
        dp = DomainParticipant(d)
        reader = BuiltinDataReader(dp, BuiltinTopicDcpsParticipant)
        time.sleep(probe_s)
        alone = all(p.key == dp.guid for p in reader.read(N=1000))
        dp.__del__()
        if alone:
            return d
    raise RuntimeError("no free ROS domain id among 20 random candidates")


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    if "ROS_DOMAIN_ID" not in env:
        env["ROS_DOMAIN_ID"] = str(free_domain())
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _readline(proc: subprocess.Popen, prefix: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith(prefix):
            return line.strip()
    raise RuntimeError(f"{proc.args[:3]} did not print {prefix!r}")


def run(seconds: float, rate: float, clock: bool, keep: Path | None) -> dict:
    """One benchmark run; returns the figures."""
    from drillstring_sim.bag import open_bag

    env = _env()
    tmp = tempfile.TemporaryDirectory()
    out = keep or Path(tmp.name) / "bench.mcap"
    rec = subprocess.Popen(
        [sys.executable, "-m", "drillstring_sim.nodes.recorder", "-o", str(out),
         "--namespace", NS], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    pub = None
    try:
        _readline(rec, "ready", 30)
        pub = subprocess.Popen(
            [sys.executable, "-c", PUBLISHER, str(seconds), str(rate), "1" if clock else "0"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
        _readline(pub, "start", 60)
        c_rec, c_pub, w0 = cpu_seconds(rec.pid), cpu_seconds(pub.pid), time.monotonic()
        pub.stdin.write("go\n")
        pub.stdin.flush()
        sent = json.loads(_readline(pub, "{", seconds + 60))
        # the recorder may still be working through a backlog: wait until it is idle
        c_idle = cpu_seconds(rec.pid)
        while True:
            time.sleep(0.5)
            c_now = cpu_seconds(rec.pid)
            if c_now - c_idle < 0.05:
                break
            c_idle = c_now
        w1 = time.monotonic()
        d_rec, d_pub = cpu_seconds(rec.pid) - c_rec, cpu_seconds(pub.pid) - c_pub
        rss = peak_rss_mib(rec.pid)
        rec.send_signal(signal.SIGINT)
        _, err = rec.communicate(timeout=60)
        pub.stdin.write("quit\n")
        pub.stdin.flush()
        pub.wait(timeout=30)
    finally:
        for p in (rec, pub):
            if p is not None and p.poll() is None:
                p.kill()
    counts = open_bag(out).counts
    published = sum(sent["per_topic"].values())
    written = sum(counts.get(t, 0) for t in sent["per_topic"])
    report = [line for line in err.splitlines() if "received" in line]
    figures = {
        "seconds": seconds,
        "rate_target_hz": rate,
        "steps": sent["steps"],
        "step_rate_hz": sent["steps"] / sent["wall"],
        "topics": len(sent["per_topic"]),
        "published": published,
        "written": written,
        "dropped": max(published - written, 0),
        "foreign": max(written - published, 0),  # another publisher on the domain: invalid run
        "domain": int(env["ROS_DOMAIN_ID"]),
        "msg_rate_per_s": published / sent["wall"],
        "recorder_exit": rec.returncode,
        "recorder_cpu_pct": 100 * d_rec / (w1 - w0),
        "recorder_cpu_us_per_msg": 1e6 * d_rec / max(written, 1),
        "publisher_cpu_pct": 100 * d_pub / (w1 - w0),
        "recorder_peak_rss_mib": rss,
        "bag_mib": out.stat().st_size / 2**20,
        "per_topic_dropped": {t: n - counts.get(t, 0) for t, n in sent["per_topic"].items()},
        "recorder_report": report[0].split(": ", 1)[-1] if report else "",
    }
    tmp.cleanup()
    return figures


def format_table(f: dict) -> str:
    rows = [
        ("duration", f"{f['seconds']:g}", "s"),
        ("target step rate", f"{f['rate_target_hz']:g}" if f["rate_target_hz"] else "max", "Hz"),
        ("achieved step rate", f"{f['step_rate_hz']:.1f}", "Hz"),
        ("topics per step", str(f["topics"]), "-"),
        ("messages published", str(f["published"]), "-"),
        ("messages written", str(f["written"]), "-"),
        ("dropped", str(f["dropped"]), "-"),
        ("foreign messages (cross-talk)", str(f["foreign"]), "-"),
        ("message rate", f"{f['msg_rate_per_s']:.0f}", "msg/s"),
        ("recorder CPU", f"{f['recorder_cpu_pct']:.1f}", "% of a core"),
        ("recorder CPU per message", f"{f['recorder_cpu_us_per_msg']:.1f}", "us"),
        ("publisher CPU", f"{f['publisher_cpu_pct']:.1f}", "% of a core"),
        ("recorder peak RSS", f"{f['recorder_peak_rss_mib']:.1f}", "MiB"),
        ("bag size", f"{f['bag_mib']:.2f}", "MiB"),
        ("recorder exit status", str(f["recorder_exit"]), "-"),
    ]
    wq = max(len(r[0]) for r in rows)
    wv = max(len(r[1]) for r in rows)
    lines = [f"{'quantity':<{wq}}  {'value':>{wv}}  unit", "-" * (wq + wv + 14)]
    lines += [f"{q:<{wq}}  {v:>{wv}}  {u}" for q, v, u in rows]
    lines.append(f"recorder: {f['recorder_report']}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=60.0, help="publishing time (default 60)")
    p.add_argument("--rate", type=float, default=1000.0,
                   help="steps per second (default 1000; 0 = as fast as possible)")
    p.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    p.add_argument("--keep", type=Path, metavar="BAG.mcap", help="keep the recording here")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    try:
        figures = run(args.seconds, args.rate, not args.no_clock, args.keep)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(json.dumps(figures) if args.json else format_table(figures))
    return 0 if figures["dropped"] == 0 and figures["foreign"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
