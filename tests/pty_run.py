"""Run a command on a pseudo-terminal, as from a terminal, and read what it drew."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import signal
import struct
import subprocess
import termios
import time

#: A terminal's size: a pty starts at 0 x 0, which no real terminal has.
ROWS, COLS = 24, 120
_CSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def run_on_pty(argv: list[str], *, env: dict[str, str] | None = None, cwd=None,
               timeout: float = 60.0, on_output=None) -> tuple[int, str]:
    """Run ``argv`` with stdin, stdout and stderr on one pty; its exit status and output.

    ``on_output(text_so_far, proc)`` is called as output arrives (e.g. to send a signal once
    a line shows up). The process is killed if it outlives ``timeout`` (s).
    """
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, COLS, 0, 0))
    proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave, env=env, cwd=cwd,
                            close_fds=True, start_new_session=True)
    os.close(slave)
    out = b""
    end = time.monotonic() + timeout
    try:
        while time.monotonic() < end:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # EIO: every writer has closed the pty
                    break
                if not data:
                    break
                out += data
                if on_output is not None:
                    on_output(out.decode(errors="replace"), proc)
            elif proc.poll() is not None:
                break
        else:
            raise AssertionError(f"{argv} still running after {timeout} s: "
                                 f"{out.decode(errors='replace')[-2000:]}")
        return proc.wait(timeout=10), out.decode(errors="replace")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        os.close(master)


def screen(text: str) -> list[str]:
    """The lines a terminal shows at the end: each ``\\r`` returns to the line's start and
    what follows overwrites it (a progress bar redrawn, then erased with blanks)."""
    lines = []
    for raw in _CSI.sub("", text).replace("\r\n", "\n").split("\n"):
        line = ""
        for part in raw.split("\r"):
            line = part + line[len(part):]
        lines.append(line.rstrip())
    while lines and not lines[-1]:
        lines.pop()
    return lines
