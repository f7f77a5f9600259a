"""Figures of a distributed-string run (:class:`~drillstring_sim.wells.runs.WellRun`).

As :mod:`drillstring_sim.plotting`: every function takes a run and an optional target,
returns the handles it made, never calls ``plt.show()``, and makes figures that are not
registered with pyplot (safe under Agg, in threads and in nodes).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from drillstring_common.errors import ParameterError
from drillstring_sim.wells.runs import WellRun

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

TIME_LABEL = "time $t$ (s)"


class WellFigure(NamedTuple):
    """Handles of :func:`plot_well`."""

    fig: Figure
    speeds: Axes
    torques: Axes
    depth_time: Axes | None


def _figure(rows: int) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(9.0, 2.6 * rows), layout="constrained")


def plot_speeds(run: WellRun, ax: Axes | None = None) -> Axes:
    """Top-drive, probe and bit speeds (rad/s) against time."""
    ax = ax or _figure(1).subplots()
    for j, name in enumerate(run.joint_names):
        lw = 1.2 if j in (0, len(run.joint_names) - 1) else 0.7
        ax.plot(run.t, run.velocity[:, j], lw=lw, label=name)
    ax.set_ylabel("speed (rad/s)")
    ax.set_xlabel(TIME_LABEL)
    ax.legend(loc="upper right", fontsize="small")
    return ax


def plot_torques(run: WellRun, ax: Axes | None = None) -> Axes:
    """Drive, surface and bit torques (kN·m) against time."""
    ax = ax or _figure(1).subplots()
    ax.plot(run.t, run.drive_torque / 1e3, lw=0.8, label="drive")
    ax.plot(run.t, run.surface_torque / 1e3, lw=0.8, label="surface (below top drive)")
    if np.any(run.wob > 0):
        ax.plot(run.t, run.bit_torque / 1e3, lw=0.8, label="bit (rock)")
    ax.set_ylabel("torque (kN·m)")
    ax.set_xlabel(TIME_LABEL)
    ax.legend(loc="upper right", fontsize="small")
    return ax


def plot_depth_time(run: WellRun, ax: Axes | None = None, *, quantity: str = "speed"):
    """Depth-time picture of the string's speed (rad/s) or torque (kN·m): the torsional
    waves run as diagonal stripes, one travel time from top to bit. Needs a run with
    profiles (``run_well(..., profile_period=...)``)."""
    if run.profile_t.size == 0:
        raise ParameterError("run has no profiles: run it with profile_period > 0")
    if quantity not in ("speed", "torque"):
        raise ParameterError(f"quantity = {quantity!r}: must be 'speed' or 'torque'")
    ax = ax or _figure(1).subplots()
    z = run.profile_speed if quantity == "speed" else run.profile_torque / 1e3
    depth = run.depth if quantity == "speed" else run.mid
    mesh = ax.pcolormesh(run.profile_t, depth, z.T, shading="nearest", cmap="viridis",
                         rasterized=True)
    ax.invert_yaxis()
    ax.set_ylabel("depth (m)")
    ax.set_xlabel(TIME_LABEL)
    ax.figure.colorbar(mesh, ax=ax, label="speed (rad/s)" if quantity == "speed"
                       else "torque (kN·m)")
    return mesh


def plot_well(run: WellRun, fig: Figure | None = None) -> WellFigure:
    """Speeds, torques and (if the run has profiles) the depth-time picture."""
    rows = 3 if run.profile_t.size else 2
    fig = fig or _figure(rows)
    axes = fig.subplots(rows, 1, sharex=True)
    plot_speeds(run, axes[0])
    plot_torques(run, axes[1])
    if rows == 3:
        plot_depth_time(run, axes[2])
    for a in axes[:-1]:
        a.set_xlabel("")
    return WellFigure(fig, axes[0], axes[1], axes[2] if rows == 3 else None)
