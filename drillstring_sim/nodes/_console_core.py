"""The driller's console without a transport or a server: history, severity, commands.

:class:`ConsoleCore` keeps the last minutes of the rig (table and bit speed, table torque,
WOB, twist) from ``joint_states``, the WOB set-point from ``wob``, the controller's
reference and switch from ``controller/state``, and the plant's stick/slip mode from
``/diagnostics``; it turns them into the JSON-ready updates the page plots, computes the
stick-slip severity index with :func:`drillstring_sim.metrics.severity_index` (the
project's one definition: ``SSI = (ω_max − ω_min) / (2 ω_mean)`` of the bit speed over a
trailing window, 20 s by default), and checks every command a page sends
(:func:`~drillstring_sim.nodes._operator.operator_command`). Time is the samples' own
stamps (node time); no I/O, no clock, no locks (the node serialises calls).

vd is the controller node's ``vd`` parameter: a checked vd request goes to the controller's
``set_parameters`` service (as ``ros2 param set`` would), and :class:`VdRequests` keeps the
requests in flight, turns the controller's answer (applied, or refused with its reason) or
the lack of one within a time-out into what the operator is told. The controller's
reference on ``controller/state`` then shows the vd in force.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from drillstring_common.checks import positive
from drillstring_common.errors import ParameterError
from drillstring_common.ros.topics import PLANT_NODE
from drillstring_common.timebase import ns_to_s, ns_to_s_array, s_to_ns
from drillstring_control.nodes.controller import STATE_FIELDS
from drillstring_sim import metrics
from drillstring_sim.nodes._operator import OperatorCommand, operator_command
from drillstring_sim.result import SimResult

#: Series the page plots, in column order of every update.
COLUMNS = ("t", "table_speed", "bit_speed", "vd", "table_torque", "wob", "twist")
#: Page messages and the command each becomes.
OPS = {"set_wob": "wob", "enable": "enable", "set_vd": "vd"}
#: Longest message a page may send, bytes (a command is a few dozen).
MAX_MESSAGE_BYTES = 1024
_REFERENCE, _ENABLED = STATE_FIELDS.index("reference"), STATE_FIELDS.index("enabled")
#: The plant's status on /diagnostics (PlantNodeCore names it "<node>: plant").
PLANT_STATUS = f"{PLANT_NODE}: plant"


class VdRequests:
    """vd requests in flight to the controller's parameter service (no I/O, time as argument).

    Parameters
    ----------
    target : str
        The controller node's fully qualified name (for the messages).
    timeout_s : float, s
        How long an answer is waited for.
    max_pending : int
        Requests in flight at once; more are refused (a flood never piles up).

    Attributes
    ----------
    counts : dict of str to int
        requested, applied, refused (by the controller), unanswered (timed out).
    """

    def __init__(self, target: str, timeout_s: float = 5.0, max_pending: int = 8) -> None:
        self.target = target
        self.timeout_s = positive("vd timeout_s", timeout_s)
        self.max_pending = int(max_pending)
        self._pending: dict[int, tuple[int, float, float]] = {}  # key -> (client, vd, deadline)
        self._next = 0
        self.counts = dict.fromkeys(("requested", "applied", "refused", "unanswered"), 0)

    def add(self, client: int, vd: float, now: float) -> int:
        """A request of ``client`` for ``vd`` (rad/s) sent at ``now`` (s); returns its key.

        Raises
        ------
        ParameterError
            If :attr:`max_pending` requests are in flight already.
        """
        if len(self._pending) >= self.max_pending:
            raise ParameterError(f"vd = {vd:g} rad/s: {len(self._pending)} vd requests are "
                                 f"waiting for {self.target} already; try again")
        self._next += 1
        self._pending[self._next] = (client, float(vd), now + self.timeout_s)
        self.counts["requested"] += 1
        return self._next

    def answered(self, key: int, successful: bool, reason: str) -> tuple[int, bool, str] | None:
        """The controller's answer to request ``key``: (client, ok, message), or None for a
        request given up on already."""
        entry = self._pending.pop(key, None)
        if entry is None:
            return None
        client, vd, _ = entry
        if successful:
            self.counts["applied"] += 1
            return client, True, f"vd = {vd:g} rad/s set on {self.target}"
        self.counts["refused"] += 1
        return client, False, f"vd = {vd:g} rad/s refused by {self.target}: {reason}"

    def expired(self, now: float) -> list[tuple[int, int, str]]:
        """Requests unanswered at ``now``, forgotten: (key, client, message) each."""
        out = []
        for key, (client, vd, deadline) in list(self._pending.items()):
            if now >= deadline:
                del self._pending[key]
                self.counts["unanswered"] += 1
                text = f"vd = {vd:g} rad/s: no answer from {self.target} within " \
                       f"{self.timeout_s:g} s"
                out.append((key, client, text))
        return out

    def __len__(self) -> int:
        return len(self._pending)


class ConsoleCore:
    """History, status and command checks of the console.

    Parameters
    ----------
    history_s : float, s
        How much history the page gets (the plots' time span).
    ssi_window_s : float, s
        Severity window (the project's convention: 20 s).
    max_samples : int
        Hard bound on the samples kept, whatever the publish rate.
    """

    def __init__(self, history_s: float = 180.0, ssi_window_s: float = 20.0,
                 max_samples: int = 200_000) -> None:
        for name, v in (("history_s", history_s), ("ssi_window_s", ssi_window_s)):
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} = {v!r}: must be a finite number > 0 s")
        self.history_ns = s_to_ns(history_s)
        self.ssi_window_s = float(ssi_window_s)
        self._rows: deque[tuple[float, ...]] = deque(maxlen=max_samples)
        self._t_ns: deque[int] = deque(maxlen=max_samples)
        self._new: list[tuple[float, ...]] = []
        self.wob_setpoint: float | None = None
        self.enabled: bool | None = None
        self.vd: float | None = None
        self.plant: dict[str, str] = {}
        self.plant_level: int | None = None
        self.plant_message = ""
        self.counts = dict.fromkeys(("samples", "out_of_order", "commands", "rejected"), 0)
        self.last_rejection = ""

    # --- rig side ---------------------------------------------------------------------------

    def on_joint_state(self, t_ns: int, position: Sequence[float], velocity: Sequence[float],
                       effort: Sequence[float]) -> None:
        """One ``joint_states`` sample (stamp ns; table first, bit last)."""
        if len(position) < 2 or len(velocity) < 2 or len(effort) < 1:
            self.counts["out_of_order"] += 1  # malformed for a chain: not plottable
            return
        if self._t_ns and t_ns <= self._t_ns[-1] and not self._restart(t_ns):
            self.counts["out_of_order"] += 1
            return
        # the set-point in force; before anyone published one, the WOB the plant reports
        wob = self.wob_setpoint
        if wob is None:
            wob = _float(self.plant.get("wob"))
        wob = math.nan if wob is None else wob
        vd = math.nan if self.vd is None else self.vd
        row = (ns_to_s(t_ns), float(velocity[0]), float(velocity[-1]), vd, float(effort[0]),
               wob, float(position[-1]) - float(position[0]))
        self._t_ns.append(int(t_ns))
        self._rows.append(row)
        self._new.append(row)
        self.counts["samples"] += 1
        while self._t_ns[0] < t_ns - self.history_ns:
            self._t_ns.popleft()
            self._rows.popleft()

    def _restart(self, t_ns: int) -> bool:
        """A sample from before the newest: a restarted plant (time back to within 1 s of 0,
        more than 1 s before the newest) starts anew; anything else is out of order."""
        one_s = s_to_ns(1.0)
        if t_ns > one_s or t_ns > self._t_ns[-1] - one_s:
            return False
        self._t_ns.clear()
        self._rows.clear()
        self._new.append(("reset",))
        return True

    def on_wob(self, value: float) -> None:
        """The WOB set-point in force (N), from ``wob``."""
        self.wob_setpoint = float(value)

    def on_controller_state(self, data: Sequence[float]) -> None:
        """``controller/state``, entries in the controller's order (:data:`STATE_FIELDS`)."""
        if len(data) >= len(STATE_FIELDS):
            vd = float(data[_REFERENCE])
            self.vd = vd if math.isfinite(vd) else None
            self.enabled = bool(data[_ENABLED])

    def on_enable(self, flag: bool) -> None:
        """``controller/enable`` as published (the controller's own state wins once seen)."""
        if self.enabled is None:
            self.enabled = bool(flag)

    def on_diagnostics(self, statuses: Sequence[Any]) -> None:
        """``/diagnostics`` statuses (``.name``, ``.level``, ``.message``, ``.values``)."""
        for st in statuses:
            if st.name == PLANT_STATUS:
                self.plant = {kv.key: kv.value for kv in st.values}
                self.plant_level = int(st.level)
                self.plant_message = st.message

    @property
    def t_ns(self) -> int | None:
        """Stamp of the newest sample, ns (None before the first)."""
        return self._t_ns[-1] if self._t_ns else None

    # --- page side --------------------------------------------------------------------------

    def take_new(self) -> list[dict[str, Any]]:
        """Updates since the last call: ``{"type": "reset"}`` and ``{"type": "samples", ...}``."""
        out: list[dict[str, Any]] = []
        rows: list[tuple[float, ...]] = []
        for row in self._new:
            if row == ("reset",):
                rows.clear()
                out = [{"type": "reset"}]
            else:
                rows.append(row)
        self._new = []
        if rows:
            out.append(_columns(rows))
        return out

    def history(self, max_points: int = 4000) -> dict[str, Any]:
        """The kept history as one ``samples`` update, every k-th sample (at most
        ``max_points``, the newest always included)."""
        rows = list(self._rows)
        k = max(1, math.ceil(len(rows) / max_points))
        picked = rows[::-1][::k][::-1]
        return {**_columns(picked, history=True), "span_s": ns_to_s(self.history_ns)}

    def severity(self) -> tuple[float | None, str]:
        """SSI over the trailing window and a note; None until the window is full.

        Computed by :func:`drillstring_sim.metrics.severity_index` on the last
        ``ssi_window_s`` of bit speed (``+inf`` where the mean speed is <= 0, as there).
        """
        if not self._t_ns:
            return None, "no samples yet"
        end = self._t_ns[-1]
        start = end - s_to_ns(self.ssi_window_s)
        if self._t_ns[0] > start:
            return None, (f"needs {self.ssi_window_s:g} s of samples "
                          f"({ns_to_s(end - self._t_ns[0]):.1f} s so far)")
        t_ns, bit = [], []
        for tn, row in zip(reversed(self._t_ns), reversed(self._rows)):
            if tn < start:
                break
            t_ns.append(tn)
            bit.append(row[2])
        t = ns_to_s_array(np.asarray(t_ns[::-1], dtype=np.int64))
        w = np.asarray(bit[::-1], dtype=float)
        n = len(t)
        zeros = np.zeros(n)
        speeds = np.column_stack([zeros, w])
        r = SimResult(t=t, position=np.zeros((n, 2)), velocity=speeds, table_torque=zeros,
                      bit_torque=zeros, wob=zeros, mode=np.zeros(n, dtype=np.int8),
                      disk_names=("table", "bit"))
        try:
            _, ssi = metrics.severity_index(r, window_s=self.ssi_window_s)
        except ParameterError as e:  # a lost sample makes the window non-uniform
            return None, f"not computed: {e}"
        return float(ssi[-1]), f"bit speed, trailing {self.ssi_window_s:g} s"

    def status(self) -> dict[str, Any]:
        """The numbers beside the plots (JSON-ready: no NaN or inf, None instead)."""
        ssi, note = self.severity()
        p = self.plant
        return {
            "type": "status",
            "t": ns_to_s(self._t_ns[-1]) if self._t_ns else None,
            "ssi": _json_number(ssi), "ssi_inf": ssi == math.inf, "ssi_note": note,
            "mode": p.get("mode"), "plant_wob": _json_number(_float(p.get("wob"))),
            "plant_message": self.plant_message, "plant_level": self.plant_level,
            "wob_setpoint": _json_number(self.wob_setpoint), "enabled": self.enabled,
            "vd": _json_number(self.vd),
            "samples": self.counts["samples"], "rejected": self.counts["rejected"],
        }

    def command(self, text: str | bytes) -> OperatorCommand:
        """Check one page message: ``{"op": "set_wob" | "enable" | "set_vd", "value": ...}``.

        Raises
        ------
        ParameterError
            Naming what was wrong (not JSON, unknown op or key, invalid value).
        """
        try:
            if len(text) > MAX_MESSAGE_BYTES:
                raise ParameterError(f"message of {len(text)} bytes: at most "
                                     f"{MAX_MESSAGE_BYTES}")
            try:
                msg = json.loads(text)
            except ValueError as e:
                raise ParameterError(f"message is not JSON ({e})") from None
            if not isinstance(msg, dict) or set(msg) != {"op", "value"}:
                raise ParameterError(f"message must be {{\"op\": ..., \"value\": ...}}, got "
                                     f"{str(msg)[:80]}")
            if msg["op"] not in OPS:
                raise ParameterError(f"op {msg['op']!r}: must be one of {', '.join(OPS)}")
            cmd = operator_command(OPS[msg["op"]], msg["value"])
        except ParameterError as e:
            self.counts["rejected"] += 1
            self.last_rejection = str(e)
            raise
        self.counts["commands"] += 1
        return cmd


def _float(text: str | None) -> float | None:
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def _json_number(x: float | None) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def _columns(rows: list[tuple[float, ...]], history: bool = False) -> dict[str, Any]:
    cols = list(zip(*rows)) if rows else [() for _ in COLUMNS]
    out: dict[str, Any] = {"type": "history" if history else "samples"}
    for name, col in zip(COLUMNS, cols):
        out[name] = [v if math.isfinite(v) else None for v in col]
    return out
