"""The console's web server: the page, its vendored plotting library, and one WebSocket.

One port serves both: plain ``GET /`` and ``GET /static/...`` return the page's files from
the package (nothing is fetched from the network at run time), ``GET /ws`` upgrades to the
WebSocket carrying JSON updates out and commands in. The server runs its own asyncio loop
in a thread and talks to the rig only through a :class:`Source` (the node), so it never
blocks the rig and the rig never blocks it:

- every update goes into each client's bounded :class:`~drillstring_sim.nodes._outbox.Outbox`;
  a client's own sender task drains it at that client's pace; a client that stalls loses its
  oldest updates (counted per client), never anyone else's;
- what a client sends is size-limited (``max_size``), rate-limited per client
  (:class:`~drillstring_sim.nodes._operator.RateLimit`) and checked by the source; every
  refusal is answered with a message the page shows.
"""

from __future__ import annotations

import asyncio
import email.utils
import http
import json
import logging
import mimetypes
import socket
import threading
import time
from importlib import resources
from itertools import count
from typing import Any, Protocol

from websockets.exceptions import ConnectionClosed

from drillstring_sim.nodes._console_core import MAX_MESSAGE_BYTES
from drillstring_sim.nodes._operator import RateLimit
from drillstring_sim.nodes._outbox import Outboxes

_log = logging.getLogger(__name__)
STATIC = resources.files("drillstring_sim.nodes") / "console_static"
#: Kernel send buffer of each browser's socket, bytes. Loopback TCP grows it to megabytes
#: (minutes of updates) for a browser that stopped reading; kept small, the stalled browser's
#: own outbox drops its oldest updates within seconds, and what it gets when it reads again
#: is recent. About 2 s of a 100 Hz rig's updates: no limit for a browser that keeps up.
SEND_BUFFER_BYTES = 32 * 1024
#: Files the server hands out: path below /static/ -> file below the static folder.
STATIC_FILES = ("console.js", "console.css", "vendor/uplot/uPlot.iife.min.js",
                "vendor/uplot/uPlot.min.css", "vendor/uplot/LICENSE")


class Source(Protocol):
    """What the server needs from the rig side; every method is thread-safe and quick."""

    def history(self) -> dict[str, Any]: ...

    def poll(self) -> list[dict[str, Any]]: ...

    def status(self) -> dict[str, Any]: ...

    def submit(self, client: int, text: str | bytes) -> tuple[bool, str]: ...


class ConsoleServer:
    """HTTP + WebSocket server of the console, in a thread of its own.

    Parameters
    ----------
    source : Source
    host, port : str, int
        Address to listen on (``port`` 0 picks a free one; see :attr:`port`).
    outbox_capacity : int
        Updates queued per client before the oldest is dropped.
    update_period, status_period : float, s
        How often new samples and the status go out.
    rate, burst : float, int
        Messages per second (sustained, burst) one client may send.
    """

    def __init__(self, source: Source, host: str = "127.0.0.1", port: int = 8080, *,
                 outbox_capacity: int = 64, update_period: float = 0.1,
                 status_period: float = 0.5, rate: float = 10.0, burst: int = 10) -> None:
        self.source, self.host, self._port = source, host, port
        self.outboxes = Outboxes(outbox_capacity)
        self.update_period, self.status_period = update_period, status_period
        self.rate, self.burst = rate, burst
        self.rate_limited = 0
        #: /diagnostics key/values, refreshed by the loop; read from any thread.
        self.diagnostic_values: list[tuple[str, str]] = self.outboxes.diagnostic_values()
        self._ids = count(1)
        self._wakeups: dict[int, asyncio.Event] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port listened on (known once :meth:`start` returned)."""
        return self._port

    # --- lifecycle --------------------------------------------------------------------------

    def start(self, timeout_s: float = 10.0) -> None:
        """Start serving in a daemon thread; returns once the socket is listening.

        Raises
        ------
        OSError
            If the address cannot be bound (in use, not local).
        """
        self._thread = threading.Thread(target=self._run, name="console-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise OSError(f"console server did not start within {timeout_s:g} s")
        if self._error is not None:
            raise self._error

    def stop(self) -> None:
        """Close every connection and the socket; idempotent."""
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(10.0)

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except (OSError, RuntimeError) as e:  # to start(), or logged once serving had begun
            if not self._ready.is_set():
                self._error = e
                self._ready.set()
            else:
                _log.error("console server stopped: %s", e)

    async def _main(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        async with serve(self._connection, self.host, self._port, process_request=self._http,
                         max_size=MAX_MESSAGE_BYTES, max_queue=4, compression=None,
                         ping_interval=10, ping_timeout=20, close_timeout=2) as server:
            self._port = server.sockets[0].getsockname()[1]
            self._ready.set()
            pump = asyncio.create_task(self._pump())
            await self._stop.wait()
            pump.cancel()

    # --- HTTP -------------------------------------------------------------------------------

    def _http(self, connection: Any, request: Any) -> Any:
        """Static files for plain GETs; None lets ``/ws`` upgrade to a WebSocket."""
        path = request.path.split("?", 1)[0]
        if path == "/ws":
            return None
        if path in ("/", "/index.html"):
            return self._file("index.html")
        if path.startswith("/static/") and path[len("/static/"):] in STATIC_FILES:
            return self._file(path[len("/static/"):])
        return self._response(http.HTTPStatus.NOT_FOUND, b"not found\n", "text/plain")

    def _file(self, name: str) -> Any:
        body = STATIC.joinpath(*name.split("/")).read_bytes()
        ctype = mimetypes.guess_type(name)[0] or "text/plain"
        if ctype.startswith("text/") or ctype.endswith("javascript"):
            ctype += "; charset=utf-8"
        return self._response(http.HTTPStatus.OK, body, ctype)

    @staticmethod
    def _response(status: http.HTTPStatus, body: bytes, ctype: str) -> Any:
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        headers = Headers([("Date", email.utils.formatdate(usegmt=True)),
                           ("Content-Length", str(len(body))), ("Content-Type", ctype),
                           ("Cache-Control", "no-store"), ("Connection", "close")])
        return Response(status.value, status.phrase, headers, body)

    # --- WebSocket --------------------------------------------------------------------------

    async def _pump(self) -> None:
        """Fan the source's updates out to every outbox, on the update period."""
        next_status = 0.0
        while True:
            await asyncio.sleep(self.update_period)
            items = [json.dumps(u, separators=(",", ":")) for u in self.source.poll()]
            now = time.monotonic()
            if now >= next_status:
                next_status = now + self.status_period
                items.append(json.dumps(self.source.status(), separators=(",", ":")))
            for item in items:
                self.outboxes.broadcast(item)
            if items:
                for ev in self._wakeups.values():
                    ev.set()
            self.diagnostic_values = [*self.outboxes.diagnostic_values(),
                                      ("rate_limited_messages", str(self.rate_limited))]

    async def _connection(self, ws: Any) -> None:
        sock = ws.transport.get_extra_info("socket")
        if sock is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SEND_BUFFER_BYTES)
        cid = next(self._ids)
        box = self.outboxes.add(cid)
        wake = self._wakeups[cid] = asyncio.Event()
        box.put(json.dumps({"type": "hello", "client": cid}))
        box.put(json.dumps(self.source.history(), separators=(",", ":")))
        box.put(json.dumps(self.source.status(), separators=(",", ":")))
        wake.set()
        sender = asyncio.create_task(self._send(ws, cid, wake))
        limit = RateLimit(self.rate, self.burst)
        try:
            async for message in ws:
                if not limit.allow(time.monotonic()):
                    self.rate_limited += 1
                    self._reply(cid, False, f"more than {self.rate:g} messages/s: dropped")
                    continue
                ok, text = self.source.submit(cid, message)
                self._reply(cid, ok, text)
        except (ConnectionClosed, OSError) as e:  # a broken connection ends this client only
            _log.debug("client %d: %s", cid, e)
        finally:
            sender.cancel()
            self.outboxes.remove(cid)
            self._wakeups.pop(cid, None)

    def notify(self, cid: int, ok: bool, text: str) -> None:
        """A later answer to browser ``cid`` (e.g. the controller's to a vd request), from any
        thread; dropped if that browser has left."""
        loop = self._loop
        if loop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._reply, cid, ok, text)
            except RuntimeError:  # the loop closed meanwhile: the server is stopping
                pass

    def _reply(self, cid: int, ok: bool, text: str) -> None:
        if cid in self.outboxes:
            self.outboxes[cid].put(json.dumps({"type": "reply", "ok": ok, "message": text}))
            self._wakeups[cid].set()

    async def _send(self, ws: Any, cid: int, wake: asyncio.Event) -> None:
        """Drain one client's outbox at that client's pace."""
        box = self.outboxes[cid]
        try:
            while True:
                await wake.wait()
                wake.clear()
                while (item := box.take()) is not None:
                    await ws.send(item)  # waits only for this client's socket
        except (ConnectionClosed, OSError) as e:
            _log.debug("client %d sender: %s", cid, e)
