"""The driller's console without a transport or a server: history, severity, commands.

:class:`ConsoleCore` keeps the last minutes of the rig (table and bit speed, table torque,
WOB, twist) from ``joint_states``, the WOB set-point from ``wob``, the controller's
reference and switch from ``controller/state``, and the plant's stick/slip mode from
``/diagnostics``; it turns them into the JSON-ready updates the page plots, computes the
stick-slip severity index with :func:`drillstring_sim.metrics.severity_index` (the
project's one definition: ``SSI = (ω_max − ω_min) / (2 ω_mean)`` of the bit speed over a
trailing 20 s window), and checks every command a page sends
(:func:`~drillstring_sim.nodes._operator.operator_command`). Time is the samples' own
stamps (node time); no I/O, no clock, no locks (the node serialises calls).

vd: the controller node takes vd as a start-up parameter and has no run-time way to change
it yet. A vd request is checked, then handed to :attr:`ConsoleCore.vd_hook`; the default
hook, :func:`vd_hook_unavailable`, refuses with a message saying so. Connecting the
controller's ROS parameter service means passing a hook that sets the parameter.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from drillstring_sim import metrics
from drillstring_sim.errors import ParameterError
from drillstring_sim.nodes._operator import OperatorCommand, operator_command
from drillstring_sim.result import SimResult
from drillstring_sim.timebase import ns_to_s, ns_to_s_array, s_to_ns

#: Series the page plots, in column order of every update.
COLUMNS = ("t", "table_speed", "bit_speed", "vd", "table_torque", "wob", "twist")
#: Page messages and the command each becomes.
OPS = {"set_wob": "wob", "enable": "enable", "set_vd": "vd"}
#: Longest message a page may send, bytes (a command is a few dozen).
MAX_MESSAGE_BYTES = 1024
PLANT_STATUS = "drillstring_plant: plant"

#: A vd hook: sets the controller's desired speed (rad/s) and returns what to tell the
#: operator, or raises ParameterError when it cannot.
VdHook = Callable[[float], str]


def vd_hook_unavailable(vd: float) -> str:
    """The default vd hook: there is no run-time vd in the controller node yet."""
    raise ParameterError(
        f"vd = {vd:g} rad/s not applied: the controller takes vd only at start-up "
        f"(drillstring-controller --ros-args -p vd:={vd:g}); run-time vd needs its parameter "
        "service (the console's vd hook)")


class ConsoleCore:
    """History, status and command checks of the console.

    Parameters
    ----------
    history_s : float, s
        How much history the page gets (the plots' time span).
    ssi_window_s : float, s
        Severity window (the project's convention: 20 s).
    vd_hook : callable, optional
        Where checked vd requests go (default :func:`vd_hook_unavailable`).
    max_samples : int
        Hard bound on the samples kept, whatever the publish rate.
    """

    def __init__(self, history_s: float = 180.0, ssi_window_s: float = 20.0,
                 vd_hook: VdHook | None = None, max_samples: int = 200_000) -> None:
        for name, v in (("history_s", history_s), ("ssi_window_s", ssi_window_s)):
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} = {v!r}: must be a finite number > 0 s")
        self.history_ns = s_to_ns(history_s)
        self.ssi_window_s = float(ssi_window_s)
        self.vd_hook: VdHook = vd_hook or vd_hook_unavailable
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
        """``controller/state`` (stamp, reference, feedback, error, command, enabled)."""
        if len(data) >= 6:
            self.vd = float(data[1]) if math.isfinite(data[1]) else None
            self.enabled = bool(data[5])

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
