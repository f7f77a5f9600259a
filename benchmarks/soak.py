"""Soak: the wall-mode rig for --minutes under operator steps and node kills; does it hold up?

The plant (``--time-mode wall``), the PD controller and the recorder run as separate processes
on the DDS backend (loopback, ``ROS_DOMAIN_ID`` = ``--domain``), each with ``--ros-args
--params-file config/paper.yaml -r __ns:=/soak``: a namespace of its own, so that a test rig
that lands on the same domain (they use the default ``/drillstring``) shares no topic with it
but ``/diagnostics``, whose statuses it then tells apart by their sim time (a foreign plant's
status is reported as such, not counted). While it runs, this script

- steps the WOB every ``--wob-every`` s (10), alternating ``--wob`` values (20 kN / 40 kN),
  from a latched publisher of its own node (the QoS ``drillstring-wob`` uses);
- SIGKILLs the controller every ``--controller-every`` s (120) and starts a new one
  ``--controller-down`` s (2) later (a new process is up within about 0.6 s here, so an
  immediate restart is back inside the 0.5 s watchdog timeout and trips nothing);
- SIGKILLs the recorder every ``--recorder-every`` s (300) and starts a new one on a new segment
  file (``segNNN.mcap``);
- samples every process's VmRSS (``/proc/PID/status``) every ``--sample-every`` s;
- subscribes to ``/diagnostics`` (the plant's status, once per node second).

At the end it stops the plant, then the controller and the recorder, with SIGINT, and checks:

1. the plant never stopped: its process alive until the SIGINT, exit status 0, and its
   ``/diagnostics`` sim time continuous (every diagnostics period, no gap) and locked to the
   wall clock (sim time minus arrival time spread below ``--max-offset-spread``);
2. no controller or recorder died unless killed, and the last ones exit 0 on SIGINT;
3. every WOB step took effect (the plant's ``wob`` on /diagnostics before the next step);
4. plant RSS growth, after the first ``--warmup`` s, below ``--max-rss-slope`` MiB/h, judged
   only when that leaves ``--min-rss-window`` s (600) of samples, else stated as "not judged"
   (the controller's and recorder's RSS are stated per run, not checked: they live minutes);
5. every bag segment readable with ``open_bag`` and ``read_bag``; the killed ones (no summary)
   repaired with ``python -m drillstring_sim.bag.cli repair`` and then readable without
   recovery, the last one complete as written;
6. the plant's watchdog trips equal the controller kills exactly, in its ``--stats`` json, on
   its last /diagnostics and in its stop line, and every trip (from its log) follows a kill by
   0.4 to 3 s of node time.

Exit status 0 if no check fails, 1 if any does. Run by hand (not CI):
``python benchmarks/soak.py [--minutes 30] [--domain 113] [--out DIR] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from _soak_checks import CONTROLLER, NAMESPACE, PLANT, RECORDER, ROOT, evaluate, node_env, report

PARAMS = ROOT / "config" / "paper.yaml"
MODULES = {
    PLANT: "drillstring_sim.nodes.plant",
    CONTROLLER: "drillstring_control.nodes.controller",
    RECORDER: "drillstring_sim.nodes.recorder",
}
#: RSS is sampled from this long after a process starts (before, it is still importing).
START_S = 3.0


def rss_kib(pid: int) -> int | None:
    """VmRSS of a live process, KiB (None once it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


@dataclass
class Instance:
    """One run of one node: its process, log and RSS samples ``(s since soak start, KiB)``."""

    role: str
    index: int
    proc: subprocess.Popen
    log: Path
    started: float
    rss: list[tuple[float, int]] = field(default_factory=list)
    killed: bool = False
    exit_status: int | None = None


class Rig:
    """Starts, kills and samples the node processes; keeps every instance for the report."""

    def __init__(self, out: Path, domain: int, t0: float) -> None:
        self.out, self.env, self.t0 = out, node_env(domain), t0
        self.instances: list[Instance] = []
        self.current: dict[str, Instance] = {}
        self.segments: list[Path] = []

    def rel(self) -> float:
        return time.monotonic() - self.t0

    def start(self, role: str) -> Instance:
        index = sum(1 for i in self.instances if i.role == role)
        args = ["--backend", "dds"]
        if role == PLANT:
            args += ["--time-mode", "wall", "--wait-subscribers", "2",
                     "--stats", str(self.out / "plant_stats.json")]
        elif role == RECORDER:
            seg = self.out / f"seg{index:03d}.mcap"
            self.segments.append(seg)
            args += ["-o", str(seg)]
        log = self.out / f"{role}{index:03d}.log"
        with log.open("w") as f:
            proc = subprocess.Popen(
                [sys.executable, "-m", MODULES[role], *args, "--ros-args", "--params-file",
                 str(PARAMS), "-r", f"__ns:={NAMESPACE}"], env=self.env, cwd=self.out, stdout=f,
                stderr=subprocess.STDOUT)
        inst = Instance(role, index, proc, log, self.rel())
        self.instances.append(inst)
        self.current[role] = inst
        return inst

    def kill(self, role: str) -> None:
        """SIGKILL the current ``role`` process; :meth:`start` brings up the next one."""
        inst = self.current[role]
        if inst.proc.poll() is None:
            inst.killed = True
            inst.proc.send_signal(signal.SIGKILL)
        inst.exit_status = inst.proc.wait()

    def sample_rss(self) -> None:
        now = self.rel()
        for inst in self.current.values():
            if now - inst.started < START_S:
                continue
            kib = rss_kib(inst.proc.pid)
            if kib is not None and inst.proc.poll() is None:
                inst.rss.append((now, kib))

    def unexpected_exits(self) -> list[Instance]:
        """Current instances that have exited by themselves (then restarted, except the plant)."""
        dead = []
        for role, inst in list(self.current.items()):
            if inst.proc.poll() is not None and not inst.killed:
                inst.exit_status = inst.proc.returncode
                dead.append(inst)
                if role != PLANT:
                    self.start(role)
        return dead

    def stop(self, role: str, timeout: float = 20.0) -> int:
        inst = self.current[role]
        if inst.proc.poll() is None:
            inst.proc.send_signal(signal.SIGINT)
        try:
            inst.exit_status = inst.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            inst.proc.kill()
            inst.exit_status = inst.proc.wait()
            inst.exit_status = -999
        return inst.exit_status


class Monitor:
    """The script's own ROS node: a latched WOB publisher and a /diagnostics subscriber."""

    def __init__(self, domain: int, t0: float) -> None:
        os.environ.pop("CYCLONEDDS_URI", None)
        os.environ.pop("DRILLSTRING_DDS_NETWORK", None)
        from drillstring_common.ros import msgs, topics
        from drillstring_common.ros.transport import create_transport

        self.msgs, self.t0 = msgs, t0
        self.transport = create_transport("dds", domain_id=domain)
        self.node = self.transport.create_node("soak_monitor", NAMESPACE)
        self.pub_wob = self.node.create_publisher(topics.WOB.name, topics.WOB.type_name,
                                                  topics.WOB.qos)
        self.node.create_subscription(topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.type_name,
                                      topics.DIAGNOSTICS.qos, self._on_diagnostics)
        #: (arrival, s since soak start; the plant's status values)
        self.diagnostics: list[tuple[float, dict[str, str]]] = []

    def _on_diagnostics(self, msg) -> None:
        now = time.monotonic() - self.t0
        for status in msg.status:
            if status.name.endswith(": plant"):
                self.diagnostics.append((now, {kv.key: kv.value for kv in status.values}))

    def publish_wob(self, newtons: float) -> None:
        self.pub_wob.publish(self.msgs.Float64(data=float(newtons)))

    def spin_until(self, t_rel: float) -> None:
        self.transport.spin_until(self.t0 + t_rel)

    def close(self) -> None:
        self.transport.close()


# --- the run ---------------------------------------------------------------------------------


def run(args: argparse.Namespace) -> dict:
    out = Path(args.out or tempfile.mkdtemp(prefix="soak-"))
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    monitor = Monitor(args.domain, t0)
    rig = Rig(out, args.domain, t0)
    end = args.minutes * 60.0
    kills: dict[str, list[float]] = {CONTROLLER: [], RECORDER: []}
    wob_steps: list[tuple[float, float]] = []
    unexpected: list[str] = []
    say = (lambda *a: None) if args.quiet else (lambda msg: print(
        f"[{rig.rel():7.1f} s] {msg}", file=sys.stderr, flush=True))
    try:
        rig.start(RECORDER)
        rig.start(CONTROLLER)
        rig.start(PLANT)
        say(f"started recorder, controller, plant on domain {args.domain}; output in {out}")
        # the schedule runs from the plant's first status (it waits for its subscribers first)
        while not monitor.diagnostics and rig.rel() < 60 and rig.current[PLANT].proc.poll() is None:
            monitor.spin_until(rig.rel() + 0.2)
        if not monitor.diagnostics:
            raise SystemExit(f"soak: no /diagnostics from the plant within 60 s; see {out}")
        origin = rig.rel()
        end += origin
        every = {"wob": args.wob_every, CONTROLLER: args.controller_every,
                 RECORDER: args.recorder_every, "rss": args.sample_every, "status": 60.0}
        due = {k: origin + (0.0 if k == "rss" else v) for k, v in every.items()}
        #: restarts pending after a kill: role -> when
        restart: dict[str, float] = {}
        while True:
            now = rig.rel()
            if now >= end and not restart:  # a controller killed near the end comes back first
                break
            for kind in [k for k, t in due.items() if t <= now < end]:
                due[kind] += every[kind]
                if kind == "wob":
                    value = args.wob[len(wob_steps) % len(args.wob)]
                    monitor.publish_wob(value)
                    wob_steps.append((now, value))
                elif kind in kills:
                    kills[kind].append(now)
                    rig.kill(kind)
                    restart[kind] = now + (args.controller_down if kind == CONTROLLER else 0.0)
                elif kind == "rss":
                    rig.sample_rss()
                else:
                    d = monitor.diagnostics[-1][1]
                    say(f"plant t = {float(d['sim_time']):.0f} s, watchdog trips "
                        f"{d['watchdog_trips']}, overruns {d['overruns']}, RSS "
                        + ", ".join(f"{r} {i.rss[-1][1] / 1024:.0f} MiB"
                                    for r, i in rig.current.items() if i.rss))
            for role in [r for r, t in restart.items() if t <= rig.rel()]:
                del restart[role]
                rig.start(role)
                say(f"SIGKILLed the {role}, started {role} #{rig.current[role].index} "
                    f"{rig.rel() - kills[role][-1]:.1f} s later")
            for inst in rig.unexpected_exits():
                unexpected.append(f"{inst.role} #{inst.index} exited by itself with status "
                                  f"{inst.exit_status} at {rig.rel():.1f} s ({inst.log})")
                say(unexpected[-1])
            if rig.current[PLANT].proc.poll() is not None:
                break
            wake = [*restart.values(), rig.rel() + 0.25] + ([*due.values(), end] if now < end
                                                             else [])
            monitor.spin_until(min(wake))
        rig.sample_rss()
        stopped_at = rig.rel()
        statuses = {PLANT: rig.stop(PLANT)}
        monitor.spin_until(rig.rel() + 1.0)  # the plant's last /diagnostics
        statuses[CONTROLLER] = rig.stop(CONTROLLER)
        statuses[RECORDER] = rig.stop(RECORDER)
        say("stopped plant, controller, recorder: exit status " + ", ".join(
            f"{r} {s}" for r, s in statuses.items()))
    finally:
        for inst in rig.current.values():
            if inst.proc.poll() is None:
                inst.proc.kill()
                inst.proc.wait()
        monitor.close()
    # what the checks read, kept for a second look: (s since the start, the plant's status)
    (out / "diagnostics.json").write_text(json.dumps(monitor.diagnostics))
    return evaluate(args, rig, monitor, out, origin, stopped_at, kills, wob_steps, unexpected,
                    statuses)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--minutes", type=float, default=30.0, help="soak length (default 30)")
    p.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "113")),
                   help="ROS_DOMAIN_ID of the run (default $ROS_DOMAIN_ID or 113)")
    p.add_argument("--out", help="directory for logs, segments, stats (default a new temp dir)")
    p.add_argument("--wob", type=float, nargs="+", default=[20e3, 40e3], metavar="N",
                   help="WOB values stepped through in turn, N (default 20000 40000)")
    p.add_argument("--wob-every", type=float, default=10.0, metavar="S")
    p.add_argument("--controller-every", type=float, default=120.0, metavar="S")
    p.add_argument("--controller-down", type=float, default=2.0, metavar="S",
                   help="a killed controller is restarted this long after the kill (default 2 s, "
                        "longer than the plant's 0.5 s watchdog timeout: a controller back "
                        "within the timeout trips nothing)")
    p.add_argument("--recorder-every", type=float, default=300.0, metavar="S")
    p.add_argument("--sample-every", type=float, default=10.0, metavar="S",
                   help="RSS sampling period (default 10 s)")
    p.add_argument("--warmup", type=float, default=120.0, metavar="S",
                   help="RSS slope from this long after a node's start (default 120 s)")
    p.add_argument("--max-rss-slope", type=float, default=10.0, metavar="MIB_PER_H",
                   help="plant RSS slope limit after warm-up (default 10 MiB/h)")
    p.add_argument("--min-rss-window", type=float, default=600.0, metavar="S",
                   help="judge the plant RSS slope only over at least this long (default 600 s)")
    p.add_argument("--max-offset-spread", type=float, default=1.0, metavar="S",
                   help="limit on the spread of (arrival - sim time) of /diagnostics (1 s)")
    p.add_argument("--json", action="store_true", help="also print the figures as one JSON line")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = p.parse_args(argv)
    res = run(args)
    report(res)
    if args.json:
        print(json.dumps(res))
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
