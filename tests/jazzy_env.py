"""The real ROS 2 Jazzy for the tests: its ``ros2`` CLI and rclpy, in subprocesses.

Jazzy (``/opt/jazzy``, installed by ``../shared/jazzy/install.sh``; ``.ci/run`` does it) stays
out of the pytest process: sourcing ``setup.bash`` into it would load launch_testing's pytest
plugins and change which backend the project's own nodes pick. Every Jazzy process gets an
environment built from ``setup.bash`` with loopback discovery
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), the test's own ``ROS_DOMAIN_ID`` and the RMW
asked for. Tests that need it are marked ``jazzy`` and skip, with the reason, where
``/opt/jazzy`` is absent.
"""

from __future__ import annotations

import functools
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PREFIX = Path(os.environ.get("DRILLSTRING_JAZZY_PREFIX", "/opt/jazzy"))
SKIP_REASON = (f"no ROS 2 Jazzy at {PREFIX} (run ../shared/jazzy/install.sh; .ci/run does)")
#: Domains of the Jazzy tests: even ids 170..198, clear of the node tests' 201..232 and of the
#: odd ids the transport tests give a raw Cyclone domain of their own in this process;
#: DRILLSTRING_TEST_DOMAINS=LO-HI narrows them to the even ids in that range (suites side by
#: side, as for the node tests).
_LO, _HI = (int(v) for v in os.environ.get("DRILLSTRING_TEST_DOMAINS", "170-199").split("-"))
_IDS = [d for d in range(170, 200, 2) if _LO <= d <= _HI] or list(range(170, 200, 2))
random.SystemRandom().shuffle(_IDS)
_next = [0]


def available() -> bool:
    return (PREFIX / "setup.bash").is_file()


#: Mark a test (or module: ``pytestmark = jazzy_env.needs_jazzy``) as needing Jazzy.
needs_jazzy = [pytest.mark.jazzy,
               pytest.mark.skipif(not available(), reason=SKIP_REASON)]


def new_domain() -> int:
    """The next domain id, one this process can run the project's transport on (a test module
    may hold a raw Cyclone domain of another configuration on some id: skip those)."""
    from drillstring_common.errors import TransportError
    from drillstring_common.ros.dds import config

    for _ in range(len(_IDS)):
        d = _IDS[_next[0] % len(_IDS)]
        _next[0] += 1
        try:
            config.ensure_domain(d)
        except TransportError:
            continue
        return d
    raise RuntimeError("no domain id left for the Jazzy tests")


@functools.cache
def _sourced() -> dict[str, str]:
    """The environment ``setup.bash`` makes from a clean one (no user PYTHONPATH/Cyclone)."""
    clean = {k: v for k, v in os.environ.items()
             if k not in ("PYTHONPATH", "CYCLONEDDS_URI", "AMENT_PREFIX_PATH", "VIRTUAL_ENV")}
    clean["PATH"] = "/usr/local/bin:/usr/bin:/bin"
    out = subprocess.run(["bash", "-c", f"source {PREFIX}/setup.bash && env -0"], env=clean,
                         capture_output=True, check=True, timeout=60).stdout
    return dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)


def env(domain: int, rmw: str = "rmw_cyclonedds_cpp", *, rig: bool = False) -> dict[str, str]:
    """A Jazzy process's environment. ``rig=True``: also the project on ``PYTHONPATH``, for a
    rig node run by this interpreter (sys.executable) with rclpy importable."""
    e = dict(_sourced())
    e.update(ROS_DOMAIN_ID=str(domain), RMW_IMPLEMENTATION=rmw,
             ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
             ROS_LOG_DIR=os.environ.get("ROS_LOG_DIR", "/tmp/drillstring-test-logs"),
             PYTHONUNBUFFERED="1")
    if rig:
        e["PYTHONPATH"] = os.pathsep.join([str(ROOT), e.get("PYTHONPATH", "")])
    return e


def ros2(*args: str, domain: int, timeout: float = 30.0, rmw: str = "rmw_cyclonedds_cpp",
         check: bool = True) -> subprocess.CompletedProcess:
    """Run ``ros2 ARGS`` to the end; ``check``: a non-zero status fails the test, with output."""
    try:
        p = subprocess.run(["ros2", *args], env=env(domain, rmw), capture_output=True,
                           text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired as e:
        raise AssertionError(f"ros2 {' '.join(args)} did not finish within {timeout} s; "
                             f"output so far: {e.stdout!r} {e.stderr!r}") from None
    if check and p.returncode != 0:
        raise AssertionError(f"ros2 {' '.join(args)} exited {p.returncode}:\n{p.stdout}\n"
                             f"{p.stderr}")
    return p


def ros2_for(seconds: float, *args: str, domain: int, rmw: str = "rmw_cyclonedds_cpp"
             ) -> tuple[str, str]:
    """Run a ``ros2`` command that runs until stopped (``echo``, ``hz``) for ``seconds``, then
    stop it with SIGINT as a user would; returns its (stdout, stderr)."""
    p = subprocess.Popen(["ros2", *args], env=env(domain, rmw), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = p.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGINT)
        try:
            out, err = p.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            out, err = p.communicate()
    return out, err


class Proc:
    """A background process (a ``ros2`` command or an rclpy script) with its output in files."""

    def __init__(self, tmp: Path, name: str, cmd: list[str], environ: dict[str, str]) -> None:
        self.name = name
        stamp = time.monotonic_ns()
        self.out, self.err = tmp / f"{name}-{stamp}.out", tmp / f"{name}-{stamp}.err"
        self.proc = subprocess.Popen(cmd, env=environ, cwd=tmp, stdout=self.out.open("w"),
                                     stderr=self.err.open("w"), start_new_session=True)

    def output(self) -> str:
        return self.out.read_text() + self.err.read_text()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f"{self.name} did not stop within {timeout} s:\n"
                                 f"{self.output()}") from None

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()


def ros2_bg(tmp: Path, name: str, *args: str, domain: int, rmw: str = "rmw_cyclonedds_cpp"
            ) -> Proc:
    return Proc(tmp, name, ["ros2", *args], env(domain, rmw))


def rclpy_script(tmp: Path, name: str, code: str, *args: str, domain: int,
                 rmw: str = "rmw_cyclonedds_cpp") -> Proc:
    """Run ``code`` with Jazzy's Python (rclpy, the message packages) in the background."""
    script = tmp / f"{name}.py"
    script.write_text(code)
    return Proc(tmp, name, ["/usr/bin/python3", str(script), *args], env(domain, rmw))


def rig_on_rclpy(tmp: Path, name: str, module: str, *args: str, domain: int,
                 rmw: str = "rmw_cyclonedds_cpp") -> Proc:
    """A rig node on the rclpy backend: this interpreter with Jazzy's rclpy on its path."""
    return Proc(tmp, name, [sys.executable, "-m", module, *args], env(domain, rmw, rig=True))
