"""Bounded per-client outboxes: a slow, stalled or vanished client never holds anything up.

The rig side puts every update into each client's :class:`Outbox` without waiting; a
client's own sender takes from it as fast as that client reads. When a client falls behind,
its outbox is full and the oldest update is dropped (a live view wants the newest data) and
counted, per client and in total, so the loss shows on ``/diagnostics``. No I/O, no clock,
no locks: the owner (one event loop) calls every method.

Examples
--------
>>> boxes = Outboxes(capacity=2)
>>> boxes.add("a"); boxes.add("b")
>>> for update in (1, 2, 3):
...     boxes.broadcast(update)
>>> boxes["a"].take(), boxes["a"].take(), boxes["a"].take()
(2, 3, None)
>>> boxes["a"].dropped, boxes.dropped_total
(1, 2)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Hashable, Iterator
from typing import Any

from drillstring_common.errors import ParameterError


class Outbox:
    """One client's queue of updates, at most ``capacity`` long; overflow drops the oldest.

    Attributes
    ----------
    queued : int
        Updates put in so far.
    sent : int
        Updates taken out (handed to the client's connection).
    dropped : int
        Updates discarded unsent because the client was behind.
    """

    def __init__(self, capacity: int) -> None:
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise ParameterError(f"outbox capacity = {capacity!r}: must be an integer >= 1")
        self.capacity = capacity
        self._items: deque[Any] = deque()
        self.queued = self.sent = self.dropped = 0

    def put(self, item: Any) -> bool:
        """Queue ``item``; returns False if the oldest update had to be dropped for it."""
        self.queued += 1
        full = len(self._items) >= self.capacity
        if full:
            self._items.popleft()
            self.dropped += 1
        self._items.append(item)
        return not full

    def take(self) -> Any | None:
        """The oldest queued update, or None if there is none."""
        if not self._items:
            return None
        self.sent += 1
        return self._items.popleft()

    def __len__(self) -> int:
        return len(self._items)


class Outboxes:
    """The outboxes of every connected client, with totals that survive disconnects.

    Parameters
    ----------
    capacity : int
        Length of each client's outbox (updates).
    """

    def __init__(self, capacity: int) -> None:
        Outbox(capacity)  # check it once, here
        self.capacity = capacity
        self._boxes: dict[Hashable, Outbox] = {}
        self._dropped_gone = 0  # drops of clients that have left
        self.connected_total = 0

    def add(self, client: Hashable) -> Outbox:
        """A new, empty outbox for ``client``.

        Raises
        ------
        ParameterError
            If ``client`` already has one.
        """
        if client in self._boxes:
            raise ParameterError(f"client {client!r} already has an outbox")
        box = self._boxes[client] = Outbox(self.capacity)
        self.connected_total += 1
        return box

    def remove(self, client: Hashable) -> None:
        """Forget ``client`` (idempotent); its drops stay in :attr:`dropped_total`."""
        box = self._boxes.pop(client, None)
        if box is not None:
            self._dropped_gone += box.dropped

    def broadcast(self, item: Any) -> int:
        """Put ``item`` into every outbox; returns how many had to drop an older update."""
        return sum(not box.put(item) for box in self._boxes.values())

    def __getitem__(self, client: Hashable) -> Outbox:
        return self._boxes[client]

    def __contains__(self, client: object) -> bool:
        return client in self._boxes

    def __iter__(self) -> Iterator[Hashable]:
        return iter(list(self._boxes))

    def __len__(self) -> int:
        return len(self._boxes)

    @property
    def dropped_total(self) -> int:
        """Updates dropped for any client, connected or gone."""
        return self._dropped_gone + sum(b.dropped for b in self._boxes.values())

    def diagnostic_values(self) -> list[tuple[str, str]]:
        """Key/value pairs for ``/diagnostics``: client counts, drops in total and per client."""
        out = [("clients", str(len(self._boxes))),
               ("clients_connected_total", str(self.connected_total)),
               ("outbox_capacity", str(self.capacity)),
               ("dropped_updates", str(self.dropped_total))]
        out += [(f"client {c}: dropped", str(b.dropped)) for c, b in self._boxes.items()]
        return out
