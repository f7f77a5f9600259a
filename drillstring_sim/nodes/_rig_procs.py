"""The launcher's child processes: start, watch, stop in order, report exit statuses."""

from __future__ import annotations

import importlib.util
import logging
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from drillstring_common.errors import NodeFailed

RECORDER_MODULE = "drillstring_sim.nodes.recorder"
#: Live views ``drillstring-rig --foxglove / --console`` starts beside the nodes.
VIEW_MODULES = {"foxglove": "drillstring_sim.nodes.foxglove",
                "console": "drillstring_sim.nodes.console"}
#: Grace period for a node to exit after SIGTERM/SIGINT (s).
STOP_TIMEOUT_S = 15.0
#: Time given to the recorder to take the last messages before it is stopped (s).
RECORDER_DRAIN_S = 0.5


def _forward(stream: Any, prefix: str, lines: queue.Queue | None) -> None:
    for line in stream:
        if lines is not None:
            lines.put(line)
        else:
            sys.stderr.write(f"[{prefix}] {line}")
    if lines is not None:
        lines.put(None)


class Procs:
    """Child processes by name, in start order."""

    def __init__(self, log: logging.Logger, stopper: Any) -> None:
        self.log = log
        self.stopper = stopper
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, cmd: list[str], **kw: Any) -> subprocess.Popen:
        """Start a node with SIGINT ignored until its own handler is installed.

        A terminal's Ctrl-C reaches the whole process group. A node still importing would
        die of it with a KeyboardInterrupt traceback; ignored at exec, Python keeps SIGINT
        ignored until the node's runner routes it to its stop flag, and the launcher stops
        such a node itself (:meth:`stop_all`). An ignored disposition is inherited through
        exec, a handler is not: so the launcher ignores SIGINT for the instant of the spawn.
        """
        self.log.debug("starting %s: %s", name, " ".join(cmd))
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            p = subprocess.Popen(cmd, env=dict(os.environ), **kw)
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
        self.procs[name] = p
        return p

    def start_recorder(self, output: str, namespace: str, timeout_s: float) -> bool:
        """Start ``drillstring-record`` and wait for its ``ready`` line; False if not installed.

        Raises
        ------
        NodeFailed
            If the recorder exits or says nothing within ``timeout_s``.
        """
        if importlib.util.find_spec(RECORDER_MODULE) is None:
            self.log.warning("the recorder (%s) is not installed: running without recording; "
                             "%s will not be written", RECORDER_MODULE, output)
            return False
        p = self.start("recorder", [sys.executable, "-m", RECORDER_MODULE, "-o", output,
                                    "--namespace", namespace],
                       stdout=subprocess.PIPE, text=True, bufsize=1)
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=_forward, args=(p.stdout, "recorder", lines), daemon=True).start()
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self.stopper.stopped:
                raise NodeFailed(f"recorder not ready within {timeout_s:g} s")
            try:
                line = lines.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                continue
            if line is None:
                raise NodeFailed(f"recorder exited with status {p.wait()} before it was ready")
            if line.strip() == "ready":
                break
            sys.stderr.write(f"[recorder] {line}")

        def rest() -> None:
            while (line := lines.get()) is not None:
                sys.stderr.write(f"[recorder] {line}")

        threading.Thread(target=rest, daemon=True).start()
        return True

    def start_view(self, name: str, namespace: str, backend: str, port: int) -> subprocess.Popen:
        """Start a live view (``name`` in :data:`VIEW_MODULES`) on loopback ``port``."""
        return self.start(name, [sys.executable, "-m", VIEW_MODULES[name], "--namespace",
                                 namespace, "--backend", backend, "--port", str(port)])

    def running(self, name: str) -> bool:
        return name in self.procs and self.procs[name].poll() is None

    def failed_early(self, exclude: str) -> bool:
        """Whether a node other than ``exclude`` has exited (it should run to the end)."""
        if self.stopper.stopped:  # the nodes are stopping with us (Ctrl-C to the group)
            return False
        for name, p in self.procs.items():
            if name != exclude and p.poll() is not None:
                self.log.error("%s exited early with status %s", name, p.returncode)
                return True
        return False

    def _stop(self, name: str, sig: int) -> int | None:
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(sig)
        try:
            return p.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.log.error("%s did not stop within %g s: killed", name, STOP_TIMEOUT_S)
            p.kill()
            p.wait()
            return None

    def stop_all(self) -> bool:
        """Stop plant, controller, recorder, then the live views; True if every node exited
        with status 0."""
        ok = True
        for name in ("plant", "controller", "recorder", *VIEW_MODULES):
            if name not in self.procs:
                continue
            if name == "recorder" and self.procs[name].poll() is None:
                time.sleep(RECORDER_DRAIN_S)
            code = self._stop(name, signal.SIGINT if name == "recorder" else signal.SIGTERM)
            if self.stopper.stopped and code in (-signal.SIGINT, -signal.SIGTERM):
                # interrupted: a node still starting up ends by the signal, not an error
                self.log.info("%s stopped while starting up", name)
            elif code != 0:
                self.log.error("%s exited with status %s", name, code)
                ok = False
        return ok

    def kill_all(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
