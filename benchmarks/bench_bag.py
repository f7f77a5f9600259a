"""Offline bags: ``drillstring-sim SCENARIO -o run.mcap`` against the same command without ``-o``.

For the Lin & Liu Fig. 3 run (``fig3_pd``) at 500 s and 3600 s, each timed as a whole process
(what a user waits for: start-up, imports, simulation, metrics, bag), best of ``--repeats``:

* ``no -o``: ``drillstring-sim fig3_pd --duration D -q``;
* ``-o (ours)``: the same with ``-o run.mcap`` (block writer: bulk CDR encoding, whole chunks),
  run alternately with ``no -o`` so that both see the same load (other jobs on the machine);
* ``mcap_ros2``: the same simulation, then the bag written message by message with Foxglove's
  ``mcap_ros2.writer.Writer`` (its own CDR encoder from dicts, one ``write_message`` per
  message: the per-message mcap + mcap_ros2 path, a reference; it writes no QoS metadata);
* ``per-message``: the same simulation, then ``write_result_bag_per_message`` (cyclonedds
  encoder + ``BagWriter.write`` per message: how ``-o`` wrote bags before).

The references run ``--ref-repeats`` times (they take up to a minute at 3600 s). Before timing,
the 500 s bags of ours and of ``mcap_ros2`` are read back and compared message for message
(topic, log and publish time, data): the reference writes the same bytes.

Peak memory: the peak RSS (``ru_maxrss`` from ``os.wait4`` on the child) of the 500 s run
with ``-o``, and of a ``--rss-duration`` run (10 h by default) without and with ``-o``.
The simulation's own result arrays grow with the run; the bag's share is the difference, and
the peak of the bag write's own allocations (tracemalloc, in a child) for 500 s and 10 h.
Measured first, while this process is small (a child's ``ru_maxrss`` starts at its parent's
RSS).

Run by hand: ``python benchmarks/bench_bag.py [--repeats 5] [--ref-repeats 1] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIO = "fig3_pd"

#: The reference writers: simulate as drillstring-sim does, then write the bag their way.
REFERENCE = r"""
import sys
from drillstring_sim.scenario import load_scenario
from drillstring_sim.simulate import simulate
from drillstring_sim import metrics
how, scenario, duration, out = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
sc = load_scenario(scenario).with_overrides(duration=duration)
result = simulate(sc)
bps = sc.controller.breakpoints()  # the metrics drillstring-sim prints, as it computes them
metrics.summary(result, t_from=min(bps[0] if bps else 0.0, duration),
                final_window_s=min(10.0, duration / 2), severity_window_s=min(20.0, duration / 2))
if how == "per-message":
    from drillstring_sim.bag.result_bag import write_result_bag_per_message
    write_result_bag_per_message(result, out)
    sys.exit(0)
import numpy as np
from mcap_ros2.writer import Writer
from drillstring_common.ros.typesupport import msgdef
from drillstring_common.timebase import s_to_ns
from drillstring_common.ros.topics import PLANT_OUTPUTS
names = list(result.disk_names)
drive = result.table_torque if result.drive_torque is None else result.drive_torque
topic = {s.name: s.resolve() for s in PLANT_OUTPUTS}
with open(out, "wb") as f:
    w = Writer(f)
    js = w.register_msgdef("sensor_msgs/msg/JointState", msgdef("sensor_msgs/msg/JointState"))
    f64 = w.register_msgdef("std_msgs/msg/Float64", msgdef("std_msgs/msg/Float64"))
    last = None
    n = len(names)
    for k, t in enumerate(np.asarray(result.t, dtype=float)):
        tk = s_to_ns(t)
        pos, vel = result.position[k].tolist(), result.velocity[k].tolist()
        eff = [0.0] * n
        eff[0], eff[-1] = float(drive[k]), float(result.bit_torque[k])
        w.write_message(topic["joint_states"], js, {
            "header": {"stamp": {"sec": tk // 10**9, "nanosec": tk % 10**9}, "frame_id": ""},
            "name": names, "position": pos, "velocity": vel, "effort": eff}, tk, tk)
        w.write_message(topic["table_velocity"], f64, {"data": vel[0]}, tk, tk)
        w.write_message(topic["bit_velocity"], f64, {"data": vel[-1]}, tk, tk)
        w.write_message(topic["table_torque"], f64, {"data": float(result.table_torque[k])},
                        tk, tk)
        wob = float(result.wob[k])
        if wob != last:
            w.write_message(topic["wob"], f64, {"data": wob}, tk, tk)
            last = wob
    w.finish()
"""


#: The bag write alone, in process: peak of the allocations it makes (tracemalloc follows
#: numpy's buffers and Python's bytes; zstd's own working memory, a few MB, is not in it).
WRITER_PEAK = r"""
import sys, tracemalloc
from drillstring_sim.bag.result_bag import write_result_bag
from drillstring_sim.scenario import load_scenario
from drillstring_sim.simulate import simulate
result = simulate(load_scenario(sys.argv[1]).with_overrides(duration=float(sys.argv[2])))
tracemalloc.start()
write_result_bag(result, sys.argv[3])
print(tracemalloc.get_traced_memory()[1])
"""


def writer_peak(duration: float, out: str) -> int:
    """Peak bytes allocated while ``write_result_bag`` runs, in a child process."""
    r = subprocess.run([sys.executable, "-c", WRITER_PEAK, SCENARIO, f"{duration:g}", out],
                       capture_output=True, text=True, check=True)
    return int(r.stdout.split()[-1])


def sim_argv(duration: float, out: str | None) -> list[str]:
    argv = [sys.executable, "-m", "drillstring_sim.cli.sim", SCENARIO, "--duration",
            f"{duration:g}", "-q"]
    return argv + ["-o", out] if out else argv


def ref_argv(how: str, duration: float, out: str) -> list[str]:
    return [sys.executable, "-c", REFERENCE, how, SCENARIO, f"{duration:g}", out]


def run(argv: list[str]) -> tuple[float, int, float]:
    """Wall time (s), peak RSS (bytes) and CPU time (user + system, s) of one child process;
    fails loudly on an error."""
    os.sync()  # no run waits on the write-back of an earlier run's bag (its own fsync counts)
    t0 = time.perf_counter()
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read().decode() if p.stderr else ""
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[:6])} ... exited {p.returncode}: {err.strip()}")
    return wall, usage.ru_maxrss * 1024, usage.ru_utime + usage.ru_stime  # Linux: kB


def best(argv: list[str], repeats: int) -> tuple[float, float]:
    """Smallest wall time and smallest CPU time over ``repeats`` runs."""
    runs = [run(argv) for _ in range(repeats)]
    return min(r[0] for r in runs), min(r[2] for r in runs)


def paired(plain: list[str], with_o: list[str], repeats: int) -> dict:
    """Both commands run alternately, so both see the same load on a shared machine: best
    wall and CPU time of each, and the median of the pairwise wall-time ratios."""
    pairs = [(run(plain), run(with_o)) for _ in range(repeats)]
    ratios = sorted(b[0] / a[0] for a, b in pairs)
    return {"no_o": min(a[0] for a, _ in pairs), "no_o_cpu": min(a[2] for a, _ in pairs),
            "ours": min(b[0] for _, b in pairs), "ours_cpu": min(b[2] for _, b in pairs),
            "median_pair_ratio": ratios[len(ratios) // 2]}


def same_messages(a: Path, b: Path) -> int:
    """Compare two bags message for message (topic, log time, data); returns the count."""
    from mcap.reader import make_reader

    def messages(path: Path):
        with open(path, "rb") as f:
            for _, channel, m in make_reader(f).iter_messages(log_time_order=False):
                yield channel.topic, m.log_time, m.publish_time, m.data

    n = 0
    for x, y in zip(messages(a), messages(b), strict=True):
        if x != y:
            raise AssertionError(f"message {n} differs: {x[:2]} vs {y[:2]}")
        n += 1
    return n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--durations", default="500,3600", help="run lengths, s (default 500,3600)")
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats (best of)")
    ap.add_argument("--ref-repeats", type=int, default=1, help="repeats of the references")
    ap.add_argument("--no-per-message", action="store_true",
                    help="skip the old per-message path (slowest)")
    ap.add_argument("--rss-duration", type=float, default=36000.0,
                    help="long run for peak memory, s (default 10 h)")
    ap.add_argument("--json", action="store_true", help="also print the figures as JSON")
    args = ap.parse_args(argv)
    durations = [float(d) for d in args.durations.split(",") if d]

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    rows, out = [], {"scenario": SCENARIO, "repeats": args.repeats,
                     "load_before": os.getloadavg()}
    with tempfile.TemporaryDirectory(prefix="bench_bag_") as tmp:
        ours_bag, ref_bag = os.path.join(tmp, "ours.mcap"), os.path.join(tmp, "ref.mcap")
        # Peak RSS first, while this process is small: Linux starts a child's ru_maxrss at
        # the RSS of the process it was forked from.
        log(f"[peak RSS] 500 s with -o, {args.rss_duration:g} s without and with -o ...")
        _, rss_500, _ = run(sim_argv(500.0, ours_bag))
        _, rss_long_plain, _ = run(sim_argv(args.rss_duration, None))
        _, rss_long, _ = run(sim_argv(args.rss_duration, ours_bag))
        long_bytes = os.path.getsize(ours_bag)
        peaks = {d: writer_peak(d, ours_bag) for d in (500.0, args.rss_duration)}
        os.unlink(ours_bag)
        run(sim_argv(500.0, ours_bag))
        run(ref_argv("mcap_ros2", 500.0, ref_bag))
        n_same = same_messages(Path(ours_bag), Path(ref_bag))
        log(f"500 s: ours and mcap_ros2 hold the same {n_same} messages (topic, times, bytes)")
        out["same_messages_500s"] = n_same
        for d in durations:
            log(f"[{d:g} s] timing ...")
            r = {"duration_s": d}
            r.update(paired(sim_argv(d, None), sim_argv(d, ours_bag), args.repeats))
            r["bag_bytes"] = os.path.getsize(ours_bag)
            r["mcap_ros2"], _ = best(ref_argv("mcap_ros2", d, ref_bag), args.ref_repeats)
            if not args.no_per_message:
                r["per_message"], _ = best(ref_argv("per-message", d, ref_bag),
                                           args.ref_repeats)
            rows.append(r)
    out["runs"] = rows
    out["rss"] = {"run_500s_o": rss_500, "long_s": args.rss_duration,
                  "long_no_o": rss_long_plain, "long_o": rss_long, "long_bag_bytes": long_bytes,
                  "writer_peak_alloc": {f"{d:g}": v for d, v in peaks.items()}}

    out["load_after"] = os.getloadavg()
    print(f"{SCENARIO}, whole commands, best of {args.repeats} "
          f"(references: best of {args.ref_repeats}); load average before/after "
          f"{out['load_before'][0]:.2f}/{out['load_after'][0]:.2f} on {os.cpu_count()} CPUs")
    head = (f"{'run':>7} {'no -o':>8} {'-o (ours)':>10} {'ratio':>6} {'mcap_ros2':>10} "
            f"{'ratio':>6} {'per-message':>12} {'ratio':>6} {'bag':>8}")
    print(head)
    print("-" * len(head))
    for r in rows:
        pm = r.get("per_message")
        pm_s = f"{pm:>11.2f}s {pm / r['no_o']:>5.1f}x" if pm else f"{'-':>12} {'-':>6}"
        print(f"{r['duration_s']:>6g}s {r['no_o']:>7.2f}s {r['ours']:>9.2f}s "
              f"{r['ours'] / r['no_o']:>5.2f}x {r['mcap_ros2']:>9.2f}s "
              f"{r['mcap_ros2'] / r['no_o']:>5.1f}x {pm_s} {r['bag_bytes'] / 1e6:>6.1f}MB")
    print("ratio = best command time / best of the same command without -o (run alternately); "
          "median of the pairwise ratios: " + ", ".join(
              f"{r['duration_s']:g} s {r['median_pair_ratio']:.2f}x" for r in rows))
    print("CPU time (user + system, best of the repeats): " + "; ".join(
        f"{r['duration_s']:g} s: no -o {r['no_o_cpu']:.2f} s, -o {r['ours_cpu']:.2f} s "
        f"({r['ours_cpu'] / r['no_o_cpu']:.2f}x)" for r in rows))
    mb = 1024 * 1024
    added = round((rss_long - rss_long_plain) / mb)
    print(f"peak RSS: 500 s with -o {rss_500 / mb:.0f} MiB; {args.rss_duration:g} s without -o "
          f"{rss_long_plain / mb:.0f} MiB, with -o {rss_long / mb:.0f} MiB "
          f"(bag {long_bytes / 1e6:.0f} MB): -o adds {added:+d} MiB; "
          f"{rss_long / rss_500:.1f}x the 500 s run's (the result arrays grow with the run)")
    print("bag write alone, peak allocations: " + ", ".join(
        f"{d:g} s run {v / mb:.1f} MiB" for d, v in peaks.items()))
    if args.json:
        print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
