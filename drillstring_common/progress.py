"""Progress of long work on a terminal: one bar for every command, off everywhere else.

``drillstring-sim``, ``-rig``, ``-map``, ``-compare`` and ``-replay`` report how far their work
has come through :func:`progress`. The bar (tqdm) goes to stderr, and only when stderr is a
terminal and the command was not given ``-q``; otherwise :func:`progress` returns a bar that
does nothing, tqdm is not even imported, and the output is what it always was. On a terminal
the bar shows up only for work that lasts longer than :data:`DELAY_S` and is erased when the
work is done, so what stays on screen is the command's usual output.

Two kinds of total:

- sim time (``unit="s"``): ``t = 123.4/500 s``, and the speed as a multiple of real time
  (sim s per wall s: the rig in lockstep, an offline run, a replay);
- a count of things done (``unit="points"``, ``"runs"``): ``812/1600 points`` and their rate.

The work calls :meth:`Progress.update_to` with how far it has come, as often as it likes (a
check of one float when nothing is to be drawn). Lines the command prints while a bar is up
go through :meth:`Progress.write` (and, while the bar is open, so do the records of the root
logger's console handler and of the loggers given), so they land above the bar instead of
across it.
"""

from __future__ import annotations

import logging
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:  # typing.Self is 3.11+; annotations are strings at runtime
    from typing_extensions import Self

#: Work shorter than this (wall s) never shows a bar.
DELAY_S = 0.5
#: Redraws at most this often (wall s).
REFRESH_S = 0.1
#: The bar's unit for sim time; any other unit is a count.
SIM_S = "s"
#: Progress reported in steps finer than this share of the total is not passed on.
_RESOLUTION = 1e-3


def shown(quiet: bool = False, stream: IO[str] | None = None) -> bool:
    """Whether a bar would be drawn: not ``quiet`` and ``stream`` (stderr) a terminal."""
    stream = sys.stderr if stream is None else stream
    if quiet or stream is None:
        return False
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # a closed or fake stream
        return False


class Progress:
    """A bar that draws nothing (off a terminal, ``-q``): the interface of every bar.

    Use as a context manager; :meth:`update_to` with how far the work has come (sim s, or a
    count), :meth:`write` for a line of output.
    """

    active = False

    def __init__(self, stream: IO[str] | None = None) -> None:
        self._stream = stream

    def update_to(self, done: float) -> None:
        """The work has come to ``done`` (sim s, or things done), out of the total; a value
        below the last one starts a new pass (a replay's ``--loop``)."""

    def write(self, text: str) -> None:
        """Print ``text`` (one or more lines, without the final newline) on the bar's stream."""
        stream = sys.stderr if self._stream is None else self._stream
        stream.write(text + "\n")
        stream.flush()

    def close(self) -> None:
        """Erase the bar (it leaves nothing on screen)."""

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Bar(Progress):
    """A tqdm bar on a terminal."""

    active = True

    def __init__(self, total: float, desc: str, unit: str, stream: IO[str],
                 loggers: Sequence[logging.Logger]) -> None:
        super().__init__(stream)
        self.total = float(total)
        self._bar = _tqdm_class()(
            total=self.total, desc=desc, unit=unit, file=stream, leave=False, delay=DELAY_S,
            mininterval=REFRESH_S, ncols=shutil.get_terminal_size().columns,
            bar_format=_format(unit),
        )
        self._t0 = time.monotonic()
        self._drawn = False  # tqdm draws from the first update after its delay on
        self._step = self.total * _RESOLUTION
        self._last = 0.0
        self._closed = False
        self._handlers = _route_console_logs([logging.getLogger(), *loggers], self.write)

    def update_to(self, done: float) -> None:
        if done < self._last:  # a new pass: rate and time left start over
            self._last = 0.0
            self._bar.reset(total=self.total)
        if done - self._last < self._step and done < self.total:
            return
        self._last = done
        self._drawn = self._drawn or time.monotonic() - self._t0 >= DELAY_S
        self._bar.update(min(done, self.total) - self._bar.n)

    def write(self, text: str) -> None:
        if self._closed or not self._drawn:  # (tqdm's write would draw the bar early)
            super().write(text)
        else:
            self._bar.write(text, file=self._stream)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            self._bar.close()
        finally:
            for logger, old, new in self._handlers:  # the console handlers come back
                _swap(logger, new, old)


class _WriteHandler(logging.Handler):
    """A console handler's stand-in while a bar is up: its records through ``write``."""

    def __init__(self, like: logging.Handler, write: Callable[[str], None]) -> None:
        super().__init__(like.level)
        self.setFormatter(like.formatter)
        self._write = write

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self._write(self.format(record))
        except Exception:  # noqa: BLE001 (logging's own rule: a handler never raises)
            self.handleError(record)


def _route_console_logs(loggers: Sequence[logging.Logger], write: Callable[[str], None],
                        ) -> list[tuple[logging.Logger, logging.Handler, logging.Handler]]:
    """Swap the loggers' handlers on stdout/stderr for ones that ``write``; the swaps made."""
    swapped = []
    for logger in dict.fromkeys(loggers):
        for h in list(logger.handlers):
            if (type(h) is logging.StreamHandler
                    and getattr(h, "stream", None) in (sys.stderr, sys.stdout)):
                new = _WriteHandler(h, write)
                _swap(logger, h, new)
                swapped.append((logger, h, new))
    return swapped


def _swap(logger: logging.Logger, old: logging.Handler, new: logging.Handler) -> None:
    """``new`` in the place of ``old`` among the logger's handlers (their order kept)."""
    handlers = logger.handlers
    if old in handlers:
        handlers[handlers.index(old)] = new


def progress(total: float, desc: str, *, unit: str = SIM_S, quiet: bool = False,
             stream: IO[str] | None = None, loggers: Sequence[logging.Logger] = ()) -> Progress:
    """A progress bar for work of size ``total``, drawn only where :func:`shown` says so.

    Parameters
    ----------
    total : float
        Size of the work: sim s (``unit="s"``) or a count.
    desc : str
        Label before the bar (e.g. the scenario's name).
    unit : str
        ``"s"`` for sim time, else the name of what is counted (``"points"``).
    quiet : bool
        The command's ``-q``: no bar.
    stream : text stream, optional
        Where the bar goes (default ``sys.stderr``).
    loggers : sequence of Logger
        Loggers besides the root logger (a node's, which does not propagate) whose console
        handlers print through the bar while it is open.
    """
    stream = sys.stderr if stream is None else stream
    if not shown(quiet, stream) or not total > 0:
        return Progress(stream)
    return _Bar(total, desc, unit, stream, loggers)


def _format(unit: str) -> str:
    done = "t = {n:.1f}/{total:g} s" if unit == SIM_S else "{n:.0f}/{total:.0f} {unit}"
    return "{desc}: {percentage:3.0f}%|{bar}| " + done + " [{elapsed}<{remaining}, {speed}]"


_TQDM: Any = None


def _tqdm_class() -> Any:
    """tqdm with a ``{speed}`` field: ``12.7x real time`` for sim time, ``85 points/s``."""
    global _TQDM
    if _TQDM is None:
        from tqdm import tqdm

        class _Tqdm(tqdm):
            @property
            def format_dict(self) -> dict:
                d = super().format_dict
                rate = d.get("rate")
                if rate is None and d["elapsed"]:
                    rate = (d["n"] - d.get("initial", 0)) / d["elapsed"]
                if not rate:
                    d["speed"] = "?"
                elif d["unit"] == SIM_S:
                    d["speed"] = f"{rate:.0f}x real time" if rate >= 100 else \
                        f"{rate:.3g}x real time"
                else:
                    d["speed"] = f"{rate:.3g} {d['unit']}/s"
                return d

        _TQDM = _Tqdm
    return _TQDM
