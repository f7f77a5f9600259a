"""A rig run's samples and commands as they happened, and their ``.npz`` file.

The launcher collects them from the topics in the paced modes. In lockstep the plant
collects them (``drillstring-plant --save-result``), so the launcher need not take two
messages a step on the plant's round trip, and hands the launcher the file at the end.
"""

from __future__ import annotations

import os
from array import array
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from drillstring_common.errors import NodeFailed
from drillstring_common.timebase import ns_to_s_array
from drillstring_sim.result import SLIP_NEG, SLIP_POS, STICK, SimResult

#: The arrays of the file (``stepping_s`` is a scalar: wall seconds, first sample to last).
NPZ_KEYS = ("t_ns", "position", "velocity", "effort", "commands", "wob", "stepping_s")


class LiveResult:
    """Samples and commands in the order they happened, as a :class:`SimResult`.

    ``table_torque[k]`` is the k-th command (the command computed from sample k in
    lockstep), ``wob[k]`` the WOB in force at sample k. Samples are kept as flat ``array('d')``
    rows (12 doubles a 4-disk sample), not as Python lists.
    """

    def __init__(self, initial_wob: float) -> None:
        self.t_ns: list[int] = []
        self._pos, self._vel, self._eff = array("d"), array("d"), array("d")
        self.commands: list[float] = []
        self.wob: list[float] = []
        self.names: tuple[str, ...] = ()
        self._wob = float(initial_wob)
        #: monotonic wall seconds of the first and the last sample
        self.wall_first = self.wall_last = 0.0

    def on_sample(self, t_ns: int, names: Sequence[str], position: Sequence[float],
                  velocity: Sequence[float], effort: Sequence[float], *, wall_s: float,
                  wob: float | None = None) -> None:
        """Sample ``t_ns`` at monotonic ``wall_s``; ``wob`` the WOB in force (default: the
        one put in force by :meth:`wob_from_next_sample`)."""
        if not self.t_ns:
            self.names = tuple(names)
            self.wall_first = wall_s
        elif len(names) != len(self.names):
            raise NodeFailed(f"sample at t = {t_ns} ns has {len(names)} joints, the run "
                             f"{len(self.names)}")
        self.wall_last = wall_s
        self.t_ns.append(int(t_ns))
        self._pos.extend(position)
        self._vel.extend(velocity)
        self._eff.extend(effort)
        self.wob.append(self._wob if wob is None else float(wob))

    def wob_from_next_sample(self, wob: float) -> None:
        self._wob = float(wob)

    def on_command(self, u: float) -> None:
        self.commands.append(float(u))

    def __len__(self) -> int:
        return len(self.t_ns)

    @property
    def stepping_s(self) -> float:
        """Wall seconds from the first sample to the last."""
        return self.wall_last - self.wall_first

    def _rows(self, a: array) -> np.ndarray:
        return np.frombuffer(a, dtype=float).reshape(len(self.t_ns), len(self.names)).copy()

    @property
    def position(self) -> np.ndarray:
        return self._rows(self._pos)

    @property
    def velocity(self) -> np.ndarray:
        return self._rows(self._vel)

    @property
    def effort(self) -> np.ndarray:
        return self._rows(self._eff)

    def result(self, *, vd: float | None = None, meta: dict | None = None) -> SimResult:
        """The collected run; samples without a command show the drive torque."""
        n = len(self.t_ns)
        if n == 0:
            raise NodeFailed("no joint_states received")
        eff = self.effort
        cmd = eff[:, 0].copy()
        m = min(n, len(self.commands))
        cmd[:m] = self.commands[:m]
        vel = self.velocity
        mode = np.full(n, SLIP_POS, dtype=np.int8)
        mode[vel[:, -1] < 0] = SLIP_NEG
        mode[vel[:, -1] == 0] = STICK
        return SimResult(
            t=ns_to_s_array(np.asarray(self.t_ns, dtype=np.int64)),
            position=self.position,
            velocity=vel,
            table_torque=cmd,
            bit_torque=eff[:, -1].copy(),
            wob=np.asarray(self.wob, dtype=float),
            mode=mode,
            disk_names=self.names,
            vd=vd,
            meta=dict(meta or {}),
            drive_torque=eff[:, 0].copy(),
        )

    def save_npz(self, path: str | Path) -> None:
        """The arrays of :data:`NPZ_KEYS` (and ``names``) to ``path``, whole or not at all
        (written beside it, then renamed)."""
        path = Path(path)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        try:
            with tmp.open("wb") as f:
                np.savez(f, t_ns=np.asarray(self.t_ns, dtype=np.int64),
                         position=self.position, velocity=self.velocity, effort=self.effort,
                         commands=np.asarray(self.commands, dtype=float),
                         wob=np.asarray(self.wob, dtype=float),
                         stepping_s=np.float64(self.stepping_s),
                         names=np.asarray(self.names, dtype=str))
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)

    @classmethod
    def load_npz(cls, path: str | Path) -> LiveResult:
        """A result written by :meth:`save_npz`.

        Raises
        ------
        NodeFailed
            If the file lacks one of the arrays or they disagree in length.
        """
        with np.load(path) as z:
            missing = [k for k in (*NPZ_KEYS, "names") if k not in z.files]
            if missing:
                raise NodeFailed(f"{path}: not a rig result (no {', '.join(missing)})")
            t_ns, pos, vel, eff = z["t_ns"], z["position"], z["velocity"], z["effort"]
            if not (len(t_ns) == len(pos) == len(vel) == len(eff) == len(z["wob"])):
                raise NodeFailed(f"{path}: its sample arrays differ in length")
            live = cls(0.0)
            live.names = tuple(str(n) for n in z["names"])
            live.t_ns = [int(t) for t in t_ns]
            live._pos = array("d", pos.ravel())
            live._vel = array("d", vel.ravel())
            live._eff = array("d", eff.ravel())
            live.commands = [float(u) for u in z["commands"]]
            live.wob = [float(w) for w in z["wob"]]
            live.wall_last = float(z["stepping_s"])
        return live
