"""Real-time rig benchmark: plant (1 kHz physics) and PD controller (100 Hz) over DDS.

Runs, in one go and on the same machine:

1. the latency floor: a raw Cyclone DDS ping-pong between two Python processes
   (``benchmarks/dds_pingpong.py``), round trip in microseconds, back to back and paced at
   one ping per 10 ms (the rig's rhythm: every round trip then starts from idle processes);
2. the deadline floor: a bare Python loop on 1 ms deadlines (``benchmarks/deadline_loop.py``)
   for ``--seconds``, sleeping (as the default plant) and, for the tuned set-up, polling on
   its CPU (as ``--busy-wait``): wakes more than a period late are the platform's misses;
3. the rig in ``wall`` mode for ``--seconds`` (default 60) per set-up: ``drillstring-plant``
   with a 1 ms physics step and a 10 ms publish period, ``drillstring-controller`` (PD law
   on), separate processes on loopback.

   - ``default``: the nodes as they start with no options (the plant sleeps between steps);
   - ``tuned``: plant ``--busy-wait --cpu LAST`` (its loop polls on the last CPU, its
     middleware threads on the others), the controller process pinned to the other CPUs
     (what ``taskset`` does).

Reported: physics deadline misses (steps finishing after their real-time deadline), the
stalls they came in (a run of consecutive misses is one stall: the loop catches up), how late
steps started, measurement-to-command latency p50/p99/max (the plant's clock:
joint_states k written -> the command computed from it received), CPU per node (user +
system time of each process over the run, from ``os.wait4``), and the ratio of the latency
p99 to each floor's p99. Target: zero misses, latency p99 within 2x the floor's p99.

Usage::

    python benchmarks/bench_realtime.py --seconds 60
    python benchmarks/bench_realtime.py --seconds 20 --setups tuned --json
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
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "benchmarks"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import dds_pingpong
import rclpy_pingpong
from dds_pingpong import run_pingpong

sys.path.insert(0, str(ROOT / "tests"))
import jazzy_env

PAPER = ROOT / "config" / "paper.yaml"


def _env(domain_id: int) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _wait_rusage(p: subprocess.Popen, timeout: float) -> tuple[int, float]:
    """Exit status and CPU seconds (user + system) of a child, reaped with ``os.wait4``."""
    deadline = time.monotonic() + timeout
    while True:
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid == p.pid:
            p.returncode = os.waitstatus_to_exitcode(status)
            return p.returncode, ru.ru_utime + ru.ru_stime
        if time.monotonic() > deadline:
            p.kill()
        time.sleep(0.05)


def run_paced_pingpong(period_s: float, samples: int, domain_id: int) -> dict:
    """The same raw ping-pong as :func:`dds_pingpong.run_pingpong`, one ping every
    ``period_s`` (the rig's 100 Hz rhythm): between pings both processes sleep, so every round
    trip pays the wake-up of idle processes (and, on a VM, of idle vCPUs), as the rig does."""
    child = subprocess.Popen(
        [sys.executable, str(ROOT / "benchmarks" / "dds_pingpong.py"), "--role", "pong",
         "--domain-id", str(domain_id)], env=_env(domain_id))
    try:
        _keep, reader, writer, waitset = dds_pingpong._endpoints(
            domain_id, reader_topic=dds_pingpong.PONG, writer_topic=dds_pingpong.PING)
        deadline = time.monotonic() + 20
        while True:  # matched both ways, and one echo back
            if time.monotonic() > deadline:
                raise RuntimeError("paced ping-pong: no echo within 20 s")
            if (writer.get_publication_matched_status().current_count
                    and reader.get_subscription_matched_status().current_count):
                writer.write(dds_pingpong.Float64(0.5))
                if waitset.wait(100_000_000) and 0.5 in dds_pingpong._valid(reader.take(N=100)):
                    break
            else:
                time.sleep(0.005)
        rtt: list[float] = []
        t_next = time.monotonic()
        for i in range(samples):
            t_next += period_s
            time.sleep(max(0.0, t_next - time.monotonic()))
            t0 = time.perf_counter_ns()
            writer.write(dds_pingpong.Float64(float(i)))
            while float(i) not in dds_pingpong._valid(reader.take(N=100)):
                if not waitset.wait(2_000_000_000):
                    raise RuntimeError(f"paced round trip {i} timed out")
            rtt.append((time.perf_counter_ns() - t0) / 1000.0)
        writer.write(dds_pingpong.Float64(dds_pingpong.STOP))
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    rtt.sort()
    pct = dds_pingpong._percentile
    return {"period_s": period_s, "samples": samples, "p50_us": pct(rtt, 50),
            "p99_us": pct(rtt, 99),
            "max_us": rtt[-1]}


def run_rig(seconds: float, domain_id: int, rt_priority: int = 0,
            plant_flags: tuple[str, ...] = (), controller_flags: tuple[str, ...] = (),
            controller_cpus: set[int] | None = None, backend: str = "dds") -> dict:
    """Run plant + controller in wall mode for ``seconds``; their figures as a dict.

    ``plant_flags`` / ``controller_flags``: extra real-time options of each node (e.g.
    ``--busy-wait``, ``--cpu 1``, ``--cpu-dma-latency 0``). ``backend="rclpy"``: both nodes
    on rclpy, in Jazzy's environment (``/opt/jazzy``, rmw_cyclonedds_cpp, loopback)."""
    env = jazzy_env.env(domain_id, rig=True) if backend == "rclpy" else _env(domain_id)
    plant_flags = ("--backend", backend, *plant_flags)
    controller_flags = ("--backend", backend, *controller_flags)
    with tempfile.TemporaryDirectory(prefix="bench-rt-") as tmp:
        stats = Path(tmp) / "plant.json"
        ros = ["--ros-args", "--params-file", str(PAPER)]
        prio = ["--rt-priority", str(rt_priority)]
        ctl = subprocess.Popen(
            [sys.executable, "-m", "drillstring_control.nodes.controller", *prio,
             *controller_flags, *ros, "-p", "t_on:=0.0"], env=env, stderr=subprocess.DEVNULL)
        if controller_cpus:  # what `taskset -p` does; threads started later inherit it
            os.sched_setaffinity(ctl.pid, controller_cpus)
        t0 = time.monotonic()
        plant = subprocess.Popen(
            [sys.executable, "-m", "drillstring_sim.nodes.plant", "--time-mode", "wall",
             "--duration", repr(float(seconds)), "--wait-subscribers", "1", "--stats",
             str(stats), *prio, *plant_flags, *ros, "-p", "physics_step:=0.001",
             "-p", "publish_period:=0.01"],
            env=env, stderr=subprocess.DEVNULL)
        code_p, cpu_p = _wait_rusage(plant, seconds + 60)
        wall = time.monotonic() - t0
        ctl.send_signal(signal.SIGTERM)
        code_c, cpu_c = _wait_rusage(ctl, 15)
        if code_p != 0 or code_c != 0:
            raise RuntimeError(f"plant exited {code_p}, controller {code_c}")
        s = json.loads(stats.read_text())
    steps = round(seconds / 0.001)
    return {
        "backend": backend,
        "seconds": seconds,
        "rt_priority": rt_priority,
        "plant_flags": list(plant_flags),
        "controller_flags": list(controller_flags),
        "controller_cpus": sorted(controller_cpus) if controller_cpus else None,
        "physics_steps": steps,
        "samples": s["latency_samples"],
        "deadline_misses": s["overruns"],
        "miss_incidents": s["overrun_incidents"],
        "watchdog_trips": s["watchdog_trips"],
        "commands": s["commands"],
        "latency_p50_us": s["latency_p50_us"],
        "latency_p99_us": s["latency_p99_us"],
        "latency_max_us": s["latency_max_us"],
        "step_lateness_p50_us": s["step_lateness_p50_us"],
        "step_lateness_p99_us": s["step_lateness_p99_us"],
        "step_lateness_max_us": s["step_lateness_max_us"],
        # the plant process lives a little longer than the run (start-up, subscriber wait)
        "cpu_plant_percent": 100.0 * cpu_p / wall,
        "cpu_controller_percent": 100.0 * cpu_c / wall,
        "wall_s": wall,
    }


def run_deadline_loop(seconds: float, wait: str, cpu: int | None) -> dict:
    """The bare 1 ms deadline loop (``deadline_loop.py``) in its own process."""
    cmd = [sys.executable, str(ROOT / "benchmarks" / "deadline_loop.py"),
           "--seconds", repr(float(seconds)), "--wait", wait]
    if cpu is not None:
        cmd += ["--cpu", str(cpu)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 60, check=True)
    return json.loads(out.stdout)


def tuned_cpus() -> tuple[int, set[int]] | None:
    """Tuned set-up: the plant's loop on the last CPU, everything else on the others."""
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return None
    return cpus[-1], set(cpus[:-1])


def format_table(floor: dict, paced: dict, platform: list[dict], rigs: list[dict],
                 rclpy_floors: tuple[dict, dict] | None = None) -> str:
    rows = [
        ("raw DDS ping-pong, back to back (floor)", floor["p50_us"], floor["p99_us"],
         floor["max_us"]),
        ("raw DDS ping-pong, one per 10 ms", paced["p50_us"], paced["p99_us"], paced["max_us"]),
    ]
    if rclpy_floors is not None:
        rows += [("rclpy ping-pong, back to back (rclpy floor)", rclpy_floors[0]["p50_us"],
                  rclpy_floors[0]["p99_us"], rclpy_floors[0]["max_us"]),
                 ("rclpy ping-pong, one per 10 ms", rclpy_floors[1]["p50_us"],
                  rclpy_floors[1]["p99_us"], rclpy_floors[1]["max_us"])]
    rows += [(f"rig {r['label']}: joint_states -> table_torque", r["latency_p50_us"],
              r["latency_p99_us"], r["latency_max_us"]) for r in rigs]
    w = max(len(r[0]) for r in rows)
    out = [f"{'latency (us)':<{w}}  {'p50':>7}  {'p99':>7}  {'max':>7}"]
    out += [f"{a:<{w}}  {b:>7.0f}  {c:>7.0f}  {d:>7.0f}" for a, b, c, d in rows]
    lines = [(f"bare loop, {f['wait']}", f["misses"], f["miss_incidents"],
              f["lateness_p50_us"], f["lateness_p99_us"], f["lateness_max_us"])
             for f in platform]
    lines += [(f"rig {r['label']}", r["deadline_misses"], r["miss_incidents"],
               r["step_lateness_p50_us"], r["step_lateness_p99_us"], r["step_lateness_max_us"])
              for r in rigs]
    steps = platform[0]["steps"]
    out += ["", (f"1 ms deadlines, {platform[0]['seconds']:g} s = {steps} steps each; "
                 "lateness = how late a step started (us)")]
    out.append(f"{'':<{w}}  {'misses':>7}  {'stalls':>7}  {'p50':>7}  {'p99':>7}  {'max':>7}")
    out += [f"{a:<{w}}  {b:>7}  {i:>7}  {c:>7.0f}  {d:>7.0f}  {e:>7.0f}"
            for a, b, i, c, d, e in lines]
    out.append("")
    for r in rigs:
        f, fp = (floor, paced) if r["backend"] == "dds" else rclpy_floors
        ratio = r["latency_p99_us"] / f["p99_us"]
        ratio_paced = r["latency_p99_us"] / fp["p99_us"]
        flags = " ".join(r["plant_flags"]) or "no options"
        out += [
            (f"rig {r['label']}: {flags} (plant), "
             f"controller on CPUs {r['controller_cpus'] or 'any'}"),
            (f"  commands {r['commands']} (watchdog trips {r['watchdog_trips']}), CPU plant / "
             f"controller {r['cpu_plant_percent']:.1f} % / {r['cpu_controller_percent']:.1f} %"),
            (f"  latency p99 / {r['backend']} floor p99: {ratio:.2f} back to back, "
             f"{ratio_paced:.2f} paced "
             f"(target <= 2); misses {r['deadline_misses']} in {r['miss_incidents']} stalls "
             "(target 0)"),
        ]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=60.0,
                   help="length of each rig run and bare loop (default 60)")
    p.add_argument("--pingpong-samples", type=int, default=3000)
    p.add_argument("--paced-samples", type=int, default=1000, help="paced floor: 10 ms apart")
    p.add_argument("--setups", choices=("default", "tuned", "both"), default="both",
                   help="rig set-ups to run (default both)")
    p.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="default set-up: run plant and controller with SCHED_FIFO priority N")
    p.add_argument("--cpu-dma-latency", type=int, metavar="US",
                   help="tuned set-up: the plant also holds /dev/cpu_dma_latency at US µs")
    p.add_argument("--backends", default="dds,rclpy" if jazzy_env.available() else "dds",
                   help="comma-separated: dds, rclpy (default both where /opt/jazzy exists)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = p.parse_args(argv)
    backends = [b for b in args.backends.split(",") if b]
    if not set(backends) <= {"dds", "rclpy"}:
        p.error(f"--backends {args.backends!r}: dds and/or rclpy")
    if "rclpy" in backends and not jazzy_env.available():
        p.error(jazzy_env.SKIP_REASON)
    if not args.seconds > 0:
        p.error("--seconds must be > 0")
    tuned = tuned_cpus()
    if args.setups != "default" and tuned is None:
        p.error("the tuned set-up needs at least 2 CPUs")
    base = random.SystemRandom().randint(201, 220)
    try:
        floor = run_pingpong(args.pingpong_samples, 200, domain_id=base)
        paced = run_paced_pingpong(0.01, args.paced_samples, base + 1)
        rclpy_floors = None
        if "rclpy" in backends:
            rclpy_floors = (
                rclpy_pingpong.run_pingpong(args.pingpong_samples, 200, domain_id=base + 4),
                rclpy_pingpong.run_pingpong(args.paced_samples, 20, 0.01, domain_id=base + 5))
        platform = [run_deadline_loop(args.seconds, "sleep", None)]
        rigs = []
        for k, backend in enumerate(backends):
            tag = "" if backend == "dds" else " rclpy"
            if args.setups in ("default", "both"):
                r = run_rig(args.seconds, base + 6 + 2 * k, args.rt_priority, backend=backend)
                r["label"] = ("default" if not args.rt_priority
                              else f"fifo{args.rt_priority}") + tag
                rigs.append(r)
            if args.setups in ("tuned", "both"):
                loop_cpu, others = tuned
                if k == 0:
                    platform.append(run_deadline_loop(args.seconds, "busy", loop_cpu))
                flags = ("--busy-wait", "--cpu", str(loop_cpu))
                if args.cpu_dma_latency is not None:
                    flags += ("--cpu-dma-latency", str(args.cpu_dma_latency))
                r = run_rig(args.seconds, base + 7 + 2 * k, 0, flags, (), others,
                            backend=backend)
                r["label"] = "tuned" + tag
                rigs.append(r)
    except (RuntimeError, ValueError, subprocess.SubprocessError) as e:
        print(f"bench_realtime: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    if args.json:
        print(json.dumps({"floor": floor, "floor_paced": paced, "rclpy_floors": rclpy_floors,
                          "platform": platform, "rigs": rigs}, indent=2))
    else:
        print(format_table(floor, paced, platform, rigs, rclpy_floors))
    return 0


if __name__ == "__main__":
    sys.exit(main())
