"""Helpers for the recording tests: child processes, a domain id, a rig-like publisher.

Every test run claims a random ROS domain id nobody else uses (children get ``ROS_DOMAIN_ID``),
so parallel runs on one host do not cross-talk; all DDS traffic stays on loopback (the
project's transport applies its loopback configuration, the raw endpoints here use their
own). The project's transport only ever runs in child processes: this process may hold a
raw Cyclone participant with its own configuration on the same domain.
"""

from __future__ import annotations

import os
import queue
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RAW_LOOPBACK = """<CycloneDDS xmlns="https://cdds.io/config"><Domain Id="any">
<General><Interfaces><NetworkInterface name="lo"/></Interfaces></General>
<Discovery><ParticipantIndex>auto</ParticipantIndex>
<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"""
#: How long a probe listens for other participants on a candidate domain, s.
PROBE_S = 0.5


def _claim_domain() -> tuple[int, object, object]:
    """A random ROS domain id with nobody else on it (on loopback), and this process's raw
    participant there, which the tests keep (one Domain per id and process)."""
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsParticipant
    from cyclonedds.domain import Domain, DomainParticipant

    candidates = list(range(1, 233))
    random.SystemRandom().shuffle(candidates)
    for d in candidates[:20]:
        domain = Domain(d, RAW_LOOPBACK)
        dp = DomainParticipant(d)
        reader = BuiltinDataReader(dp, BuiltinTopicDcpsParticipant)
        time.sleep(PROBE_S)
        if all(p.key == dp.guid for p in reader.read(N=1000)):
            return d, domain, dp
        dp.__del__()  # busy (another test run or rig): leave it at once
    raise RuntimeError("no free ROS domain id found among 20 random candidates")


DOMAIN, RAW_DOMAIN, RAW_PARTICIPANT = _claim_domain()


def child_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("CYCLONEDDS_URI", "DRILLSTRING_DDS_NETWORK")}
    env["ROS_DOMAIN_ID"] = str(DOMAIN)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


class Proc:
    """A child process whose stdout lines are queued and stderr collected."""

    def __init__(self, args: list[str], stdin: bool = False, **popen) -> None:
        self.args = args
        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=popen.pop("env", child_env()),
            cwd=popen.pop("cwd", ROOT),
            **popen,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.stdout: list[str] = []
        self._err: list[str] = []
        self._threads = [
            threading.Thread(target=self._pump_out, daemon=True),
            threading.Thread(target=self._pump_err, daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _pump_out(self) -> None:
        for line in self.proc.stdout:
            self.stdout.append(line.rstrip("\n"))
            self.lines.put(line.rstrip("\n"))

    def _pump_err(self) -> None:
        for line in self.proc.stderr:
            self._err.append(line)

    @property
    def stderr(self) -> str:
        return "".join(self._err)

    def expect(self, prefix: str, timeout: float = 20.0) -> str:
        """Wait for a stdout line starting with ``prefix``; returns it."""
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            try:
                line = self.lines.get(timeout=remaining)
            except queue.Empty:
                break
            if line.startswith(prefix):
                return line
        raise AssertionError(
            f"{self.args[:3]} never printed {prefix!r}; rc={self.proc.poll()} "
            f"stdout={self.stdout[-5:]} stderr={self.stderr[-2000:]}"
        )

    def expect_stderr(self, text: str, timeout: float = 20.0) -> None:
        """Wait until ``text`` appears on stderr (e.g. a node's start-up log line)."""
        deadline = time.monotonic() + timeout
        while text not in self.stderr:
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise AssertionError(f"{self.args[:3]} never logged {text!r}: {self.stderr}")
            time.sleep(0.02)

    def send(self, line: str) -> None:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def wait(self, timeout: float = 20.0) -> int:
        rc = self.proc.wait(timeout=timeout)
        for t in self._threads:
            t.join(timeout=5)
        return rc

    def stop(self, sig: int, timeout: float = 20.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        return self.wait(timeout)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass


class ProcGroup:
    """Starts children with ``group(args, ...)``; :meth:`close` kills those still running."""

    def __init__(self) -> None:
        self.started: list[Proc] = []

    def __call__(self, args: list[str], **kw) -> Proc:
        p = Proc(args, **kw)
        self.started.append(p)
        return p

    def close(self) -> None:
        for p in self.started:
            p.kill()


def recorder_args(out: Path, *extra: str) -> list[str]:
    """The command line the launcher uses, plus ``extra``."""
    return [sys.executable, "-m", "drillstring_sim.nodes.recorder", "-o", str(out),
            "--namespace", "/drillstring", *extra]


#: A rig-like publisher using the project's transport (child process). Latched WOB and
#: controller enable go out at once; after "go" on stdin it waits for the recorder to match
#: and then publishes N lockstep-like steps k: /clock = t_k, joint_states stamped t_k,
#: table/bit velocity, table_torque (the "command for sample k"), diagnostics every 100th
#: step, with ``PERIOD`` wall seconds between steps (0 = as fast as possible). It prints
#: "sent <wall start> <wall end>" at the end and exits after "quit".
PUBLISHER = """
import sys, time
from drillstring_common.ros import msgs
from drillstring_common.ros.transport import create_transport
from drillstring_common.ros import topics as T
N, PERIOD, DT_NS = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
tr = create_transport("dds")
node = tr.create_node("fake_plant", "/drillstring")
specs = [s for s in T.ALL_TOPICS if s.type_name in msgs.MESSAGE_TYPES]
pub = {s.name: node.create_publisher(s.name, s.type_name, s.qos) for s in specs}
pub["wob"].publish(msgs.Float64(data=5.0e4))
pub["controller/enable"].publish(msgs.Bool(data=True))
print("latched", flush=True)
assert sys.stdin.readline().strip() == "go"
for name, p in pub.items():
    assert p.wait_for_subscribers(1, 20.0), name
time.sleep(0.2)
NAMES = ["rotary_table", "drill_pipe", "drill_collar", "bit"]
t_start = time.time()
t0 = time.monotonic()
for k in range(N):
    t = k * DT_NS
    pub["/clock"].publish(msgs.Clock(clock=msgs.stamp_from_ns(t)))
    pub["joint_states"].publish(msgs.JointState(
        header=msgs.Header(stamp=msgs.stamp_from_ns(t), frame_id=""), name=NAMES,
        position=[0.001 * k, 0.5, -0.25, 1.0 + k], velocity=[5.0, 4.0, 3.0, 0.01 * k],
        effort=[1000.0 + k, 0.0, 0.0, -2.5 * k]))
    pub["table_velocity"].publish(msgs.Float64(data=0.5 * k))
    pub["bit_velocity"].publish(msgs.Float64(data=0.25 * k))
    pub["table_torque"].publish(msgs.Float64(data=-1.0 * k))
    if k % 100 == 0:
        pub["/diagnostics"].publish(msgs.DiagnosticArray(
            header=msgs.Header(stamp=msgs.stamp_from_ns(t)),
            status=[msgs.DiagnosticStatus(level=0, name="plant", message=f"step {k}")]))
    if k % 1000 == 0:
        print(f"progress {k} {time.time()}", flush=True)
    if PERIOD:
        d = t0 + (k + 1) * PERIOD - time.monotonic()
        if d > 0:
            time.sleep(d)
print(f"sent {t_start} {time.time()}", flush=True)
sys.stdin.readline()
tr.close()
"""


def start_publisher(procs, n: int, period_s: float, dt_ns: int = 1_000_000) -> Proc:
    p = procs([sys.executable, "-c", PUBLISHER, str(n), str(period_s), str(dt_ns)], stdin=True)
    p.expect("latched")
    return p
