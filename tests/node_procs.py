"""Rig nodes as child processes of the tests, on the DDS backend and loopback discovery."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def node_env(domain: int) -> dict[str, str]:
    """Environment of a node process: the domain, and no user Cyclone config (loopback)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("CYCLONEDDS_URI", "DRILLSTRING_DDS_NETWORK")}
    env["ROS_DOMAIN_ID"] = str(domain)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


class NodeProc:
    """A node started as ``python -m MODULE ARGS`` with its output in files."""

    def __init__(self, tmp: Path, domain: int, name: str, module: str, *args: str) -> None:
        self.name = name
        self.out = tmp / f"{name}-{time.monotonic_ns()}.out"
        self.err = self.out.with_suffix(".err")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", module, *args], env=node_env(domain), cwd=tmp,
            stdout=self.out.open("w"), stderr=self.err.open("w"),
        )

    def output(self) -> str:
        return self.out.read_text() + self.err.read_text()

    def stop(self, sig: int = signal.SIGTERM, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f"{self.name} did not stop within {timeout} s") from None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
