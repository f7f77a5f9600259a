"""The observer node's logic without a transport: joint_states and WOB in, estimates out.

:class:`ObserverCore` reads one ``joint_states`` sample at a time (its header stamp, joint
names, velocities and efforts) and feeds the surface part of it to a
:class:`~drillstring_sim.wells.observer.BitSpeedObserver`: the speed of the top-drive joint and the
torque-sub reading, which a distributed-string plant publishes as the effort of a probe at
depth 0 (:mod:`drillstring_sim.wells.plant`). The bit joint, if present, is never read.

Bad input is contained as in the plant and controller cores: a sample without the two
joints, with non-finite values or with a stamp before the last one is rejected (counted,
logged once per run of bad samples, the last estimate kept); a negative or non-finite WOB is
rejected and the last valid one kept. A stamp that goes back by more than
:data:`RESTART_S` is a new run (a replayed bag that loops, a restarted simulation): the
observer starts over from that sample.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

from drillstring_common.checks import finite
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import TORQUE_SUB_JOINT
from drillstring_sim.wells.observer import BitEstimate, BitSpeedObserver

#: Joint whose velocity is the surface speed (the distributed plant's top joint).
SPEED_JOINT = "top_drive"
#: Joint whose effort is the surface torque (a probe at depth 0 of a distributed plant).
TORQUE_JOINT = TORQUE_SUB_JOINT
#: A stamp this far (s) before the last one restarts the observer instead of being rejected.
RESTART_S = 1.0


class ObserverCore:
    """A bit-speed observer fed ``joint_states`` samples, with bad input contained.

    Parameters
    ----------
    observer : BitSpeedObserver
    speed_joint, torque_joint : str
        Names of the joints that carry the surface speed (velocity, rad/s) and the surface
        torque (effort, N·m).

    Attributes
    ----------
    counts : dict of str to int
        ``joint_states``, ``estimates``, ``rejected_joint_states``, ``wob_messages``,
        ``rejected_wob``, ``restarts``.
    logs : list of (int, str)
        Log records for the adapter (once per incident), drained by :meth:`drain_logs`.
    """

    def __init__(self, observer: BitSpeedObserver, *, speed_joint: str = SPEED_JOINT,
                 torque_joint: str = TORQUE_JOINT) -> None:
        if not isinstance(observer, BitSpeedObserver):
            raise ParameterError(f"observer = {observer!r}: must be a BitSpeedObserver")
        for key, name in (("speed_joint", speed_joint), ("torque_joint", torque_joint)):
            if not isinstance(name, str) or not name:
                raise ParameterError(f"{key} = {name!r}: must be a joint name")
        self.observer = observer
        self.speed_joint, self.torque_joint = speed_joint, torque_joint
        self.last: BitEstimate | None = None
        self.counts = {"joint_states": 0, "estimates": 0, "rejected_joint_states": 0,
                       "wob_messages": 0, "rejected_wob": 0, "restarts": 0}
        self.logs: list[tuple[int, str]] = []
        self._names: tuple[str, ...] | None = None
        self._index: tuple[int, int] | None = None
        self._bad_run = False

    def on_wob(self, wob: float) -> bool:
        """A weight-on-bit set-point (N) received now; returns whether it was accepted."""
        self.counts["wob_messages"] += 1
        try:
            self.observer.set_wob(wob)
        except ParameterError as e:
            self.counts["rejected_wob"] += 1
            self._log(logging.WARNING, f"wob rejected ({e}); keeping {self.observer.wob:g} N")
            return False
        return True

    def on_joint_state(self, t: float, names: Sequence[str], velocity: Sequence[float],
                       effort: Sequence[float]) -> BitEstimate | None:
        """One ``joint_states`` sample at stamp ``t`` (s); the new estimate, or None if the
        sample was rejected (the last estimate stays in :attr:`last`)."""
        self.counts["joint_states"] += 1
        try:
            speed, torque = self._surface(names, velocity, effort)
            t = finite("joint_states stamp", t)
            if self.last is not None and t < self.last.t - RESTART_S:
                self.observer.reset()
                self.counts["restarts"] += 1
                self._log(logging.INFO, f"time went back from {self.last.t:.6g} s to "
                          f"{t:.6g} s: observer restarted")
            est = self.observer.update(t, speed, torque)
        except ParameterError as e:
            self.counts["rejected_joint_states"] += 1
            if not self._bad_run:
                self._bad_run = True
                self._log(logging.WARNING, f"joint_states rejected: {e}")
            return None
        if self._bad_run:
            self._bad_run = False
            self._log(logging.INFO, "joint_states valid again")
        self.counts["estimates"] += 1
        self.last = est
        return est

    def _surface(self, names: Sequence[str], velocity: Sequence[float],
                 effort: Sequence[float]) -> tuple[float, float]:
        names = tuple(names)
        if names != self._names:  # the joint layout is fixed per plant: look it up once
            try:
                index = (names.index(self.speed_joint), names.index(self.torque_joint))
            except ValueError:
                raise ParameterError(
                    f"joint_states names {list(names)!r}: need joints {self.speed_joint!r} "
                    f"(velocity) and {self.torque_joint!r} (effort)") from None
            self._names, self._index = names, index
        i, j = self._index
        if len(velocity) <= i or len(effort) <= j:
            raise ParameterError(f"joint_states has {len(velocity)} velocities and "
                                 f"{len(effort)} efforts for {len(names)} joints")
        return velocity[i], effort[j]  # checked (finite) by the observer's update

    def _log(self, level: int, text: str) -> None:
        self.logs.append((level, text))

    def drain_logs(self) -> list[tuple[int, str]]:
        """The log records since the last call (oldest first)."""
        out, self.logs = self.logs, []
        return out
