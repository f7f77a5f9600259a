"""The launcher's child processes: start, watch, stop in order, report exit statuses.

Their output goes to the launcher's stderr as it comes: straight (the children inherit it),
or, while a progress bar is on the terminal, through the bar's ``write`` (``echo``) so that
their lines land above the bar instead of across it.
"""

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
from collections.abc import Callable
from typing import IO, Any

from drillstring_common.errors import NodeFailed

RECORDER_MODULE = "drillstring_sim.nodes.recorder"
#: Live views ``drillstring-rig --foxglove / --console`` starts beside the nodes.
VIEW_MODULES = {"foxglove": "drillstring_sim.nodes.foxglove",
                "console": "drillstring_sim.nodes.console"}
#: Grace period for a node to exit after SIGTERM/SIGINT (s).
STOP_TIMEOUT_S = 15.0
#: Time given to the recorder to take the last messages before it is stopped (s).
RECORDER_DRAIN_S = 0.5
#: Longest wait for the last lines of the children's output once they have exited (s).
OUTPUT_DRAIN_S = 2.0


def _forward(stream: Any, lines: queue.Queue) -> None:
    for line in stream:
        lines.put(line)
    lines.put(None)


def _echo_lines(stream: IO[str], echo: Callable[[str], None]) -> None:
    for line in stream:
        echo(line.removesuffix("\n"))


def _stderr(text: str) -> None:
    sys.stderr.write(text + "\n")


class Procs:
    """Child processes by name, in start order.

    Parameters
    ----------
    log : Logger
    stopper : Stopper
        The launcher's stop flag.
    echo : callable, optional
        Where the children's output lines go (one line, no newline); by default the children
        write to the launcher's stderr themselves.
    """

    def __init__(self, log: logging.Logger, stopper: Any,
                 echo: Callable[[str], None] | None = None) -> None:
        self.log = log
        self.stopper = stopper
        self.echo = echo
        self.procs: dict[str, subprocess.Popen] = {}
        self._pumps: list[threading.Thread] = []

    def _pump(self, target: Callable[..., None], *args: Any) -> None:
        t = threading.Thread(target=target, args=args, daemon=True)
        t.start()
        self._pumps.append(t)

    def start(self, name: str, cmd: list[str], **kw: Any) -> subprocess.Popen:
        """Start a node with SIGINT ignored until its own handler is installed.

        A terminal's Ctrl-C reaches the whole process group. A node still importing would
        die of it with a KeyboardInterrupt traceback; ignored at exec, Python keeps SIGINT
        ignored until the node's runner routes it to its stop flag, and the launcher stops
        such a node itself (:meth:`stop_all`). An ignored disposition is inherited through
        exec, a handler is not: so the launcher ignores SIGINT for the instant of the spawn.
        """
        self.log.debug("starting %s: %s", name, " ".join(cmd))
        if self.echo is not None:
            kw = {"stderr": subprocess.PIPE, "text": True, "bufsize": 1, **kw}
        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:
            p = subprocess.Popen(cmd, env=dict(os.environ), **kw)
        finally:
            if main:
                signal.signal(signal.SIGINT, old)
        self.procs[name] = p
        if p.stderr is not None:
            self._pump(_echo_lines, p.stderr, self.echo)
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
        threading.Thread(target=_forward, args=(p.stdout, lines), daemon=True).start()
        echo = self.echo or _stderr
        deadline = time.monotonic() + timeout_s
        ready = False
        while not self.stopper.stopped:  # stopped: stop_all stops it like the others
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise NodeFailed(f"recorder not ready within {timeout_s:g} s")
            try:
                line = lines.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                continue
            if line is None:
                raise NodeFailed(f"recorder exited with status {p.wait()} before it was ready")
            if line.strip() == "ready":
                ready = True
                break
            echo("[recorder] " + line.removesuffix("\n"))

        def rest() -> None:
            seen = ready
            while (line := lines.get()) is not None:
                if not seen and line.strip() == "ready":
                    seen = True
                    continue
                echo("[recorder] " + line.removesuffix("\n"))

        self._pump(rest)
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
        """Stop plant, controller, observer, recorder, then the live views; True if every node exited
        with status 0.

        Each gets SIGTERM: a node running stops as on Ctrl-C (the recorder closes its bag),
        and a node still importing, which ignores SIGINT until its handler is in place
        (:meth:`start`), ends by it at once. At the end of a run (not when interrupted) the
        recorder first gets :data:`RECORDER_DRAIN_S` to take the last messages.
        """
        ok = True
        for name in ("plant", "controller", "observer", "recorder", *VIEW_MODULES):
            if name not in self.procs:
                continue
            # at the end of a run the recorder takes the last messages first; interrupted, the
            # stop is what counts (and Ctrl-C to the group has reached the recorder already)
            if (name == "recorder" and self.procs[name].poll() is None
                    and not self.stopper.stopped):
                time.sleep(RECORDER_DRAIN_S)
            code = self._stop(name, signal.SIGTERM)
            if self.stopper.stopped and code in (-signal.SIGINT, -signal.SIGTERM):
                # interrupted: a node still starting up ends by the signal, not an error
                self.log.info("%s stopped while starting up", name)
            elif code != 0:
                self.log.error("%s exited with status %s", name, code)
                ok = False
        self._drain()
        return ok

    def kill_all(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        self._drain()

    def _drain(self) -> None:
        """Wait for the children's last output lines (their pipes close as they exit)."""
        deadline = time.monotonic() + OUTPUT_DRAIN_S
        for t in self._pumps:
            t.join(max(0.0, deadline - time.monotonic()))
