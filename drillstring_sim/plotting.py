"""Figures of a run, in the style of the paper's Figs. 2-6.

Every function takes a :class:`~drillstring_sim.result.SimResult` and an optional target
(``ax=None`` / ``fig=None``) and returns the handles it made; none calls ``plt.show()``.
matplotlib is imported lazily and only its object API is used: when no target is given a
fresh :class:`matplotlib.figure.Figure` is made that is *not* registered with pyplot, so
these functions are safe under the Agg backend, in threads and in long-running nodes.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from drillstring_common.errors import ParameterError
from drillstring_sim.result import SimResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

__all__ = [
    "LinePlot",
    "PhasePlanePlot",
    "SpeedsPlot",
    "bit_acceleration",
    "plot_bit_acceleration",
    "plot_overview",
    "plot_phase_plane",
    "plot_speeds",
    "plot_torque",
    "plot_wob",
    "save_overview",
]

TIME_LABEL = "time $t$ (s)"
#: WOB levels closer than this are drawn as one level in the phase plane, N.
WOB_RESOLUTION = 100.0


class SpeedsPlot(NamedTuple):
    """Handles of :func:`plot_speeds` (``vd`` is None when the run has no desired speed)."""

    ax: Axes
    table: Line2D
    bit: Line2D
    vd: Line2D | None


class LinePlot(NamedTuple):
    """Handles of a single-line time plot."""

    ax: Axes
    line: Line2D


class PhasePlanePlot(NamedTuple):
    """Handles of :func:`plot_phase_plane`.

    ``lines[i]`` is the trajectory at WOB level ``levels[i]`` (N); with ``color_by_wob=False``
    there is one line and ``levels`` is empty.
    """

    ax: Axes
    lines: tuple[Line2D, ...]
    levels: tuple[float, ...]


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    from matplotlib.figure import Figure

    return Figure(layout="constrained").add_subplot()


def plot_speeds(r: SimResult, ax: Axes | None = None) -> SpeedsPlot:
    """Table (red dashed) and bit (black solid) angular speed against time (Figs. 2a, 3a, 5).

    Parameters
    ----------
    r : SimResult
        The run.
    ax : matplotlib Axes, optional
        Target; a new figure is made if None.

    Returns
    -------
    SpeedsPlot
        ``(ax, table, bit, vd)``; the lines' data are ``(r.t, r.table_speed)`` and
        ``(r.t, r.bit_speed)`` in s and rad/s; ``vd`` is the dotted desired-speed line.
    """
    ax = _axes(ax)
    (table,) = ax.plot(r.t, r.table_speed, "r--", label="rotary table $\\dot\\varphi_t$")
    (bit,) = ax.plot(r.t, r.bit_speed, "k-", label="bit $\\dot\\varphi_b$")
    vd = None
    if r.vd is not None:
        vd = ax.axhline(r.vd, color="0.6", lw=0.8, ls=":", label=f"$v_d$ = {r.vd:g} rad/s")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("angular speed (rad/s)")
    ax.legend(loc="best")
    return SpeedsPlot(ax, table, bit, vd)


def plot_torque(r: SimResult, ax: Axes | None = None) -> LinePlot:
    """Table (control) torque against time, in kN·m (Fig. 3b).

    Returns
    -------
    LinePlot
        ``(ax, line)``; the line's data are ``(r.t, r.table_torque / 1e3)`` in s and kN·m.
    """
    ax = _axes(ax)
    (line,) = ax.plot(r.t, np.asarray(r.table_torque) / 1e3, "b-", label="table torque $u$")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("table torque $u$ (kN·m)")
    return LinePlot(ax, line)


def plot_wob(r: SimResult, ax: Axes | None = None) -> LinePlot:
    """Weight on bit against time, in kN (the WOB schedule of Fig. 5).

    Returns
    -------
    LinePlot
        ``(ax, line)``; the line's data are ``(r.t, r.wob / 1e3)`` in s and kN.
    """
    ax = _axes(ax)
    (line,) = ax.plot(r.t, np.asarray(r.wob) / 1e3, "g-", drawstyle="steps-post", label="WOB")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("weight on bit (kN)")
    return LinePlot(ax, line)


def _wob_runs(wob: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Quantised WOB level of each sample and the sorted distinct levels, N."""
    q = np.round(np.asarray(wob, dtype=float) / WOB_RESOLUTION) * WOB_RESOLUTION
    return q, np.unique(q)


def plot_phase_plane(
    r: SimResult, ax: Axes | None = None, color_by_wob: bool = True
) -> PhasePlanePlot:
    """Bit speed against twist ``φb − φt`` (Figs. 4 and 6).

    Parameters
    ----------
    r : SimResult
        The run.
    ax : matplotlib Axes, optional
        Target; a new figure is made if None.
    color_by_wob : bool
        Draw one line, in its own colour, per WOB level (levels closer than
        :data:`WOB_RESOLUTION` N are merged). Samples at other levels are masked with NaN in each
        line, so a level visited twice is still one line and one legend entry.

    Returns
    -------
    PhasePlanePlot
        ``(ax, lines, levels)``. With one level (or ``color_by_wob=False``) the single line's
        data are exactly ``(r.twist, r.bit_speed)`` in rad and rad/s.
    """
    ax = _axes(ax)
    x = np.asarray(r.twist, dtype=float)
    y = np.asarray(r.bit_speed, dtype=float)
    if not color_by_wob:
        (line,) = ax.plot(x, y, "k-", lw=0.8)
        lines: tuple[Line2D, ...] = (line,)
        levels: tuple[float, ...] = ()
    else:
        q, uniq = _wob_runs(r.wob)
        cmap_name = "tab10" if len(uniq) <= 10 else "viridis"
        from matplotlib import colormaps

        cmap = colormaps[cmap_name]
        made = []
        for i, level in enumerate(uniq):
            if len(uniq) == 1:
                xs, ys = x, y
            else:
                sel = q == level
                xs, ys = np.where(sel, x, np.nan), np.where(sel, y, np.nan)
            color = cmap(i % 10) if cmap_name == "tab10" else cmap(i / max(len(uniq) - 1, 1))
            (line,) = ax.plot(xs, ys, "-", lw=0.8, color=color, label=f"WOB {level / 1e3:g} kN")
            made.append(line)
        lines, levels = tuple(made), tuple(float(v) for v in uniq)
        if len(uniq) <= 10:
            ax.legend(loc="best")
    ax.set_xlabel("twist $\\varphi_b - \\varphi_t$ (rad)")
    ax.set_ylabel("bit speed $\\dot\\varphi_b$ (rad/s)")
    return PhasePlanePlot(ax, lines, levels)


def bit_acceleration(r: SimResult) -> np.ndarray:
    """Numerical bit angular acceleration, rad/s² (second-order ``numpy.gradient`` in ``r.t``)."""
    if len(r.t) < 2:
        raise ParameterError("r.t needs at least two samples to differentiate the bit speed")
    return np.gradient(np.asarray(r.bit_speed, dtype=float), np.asarray(r.t, dtype=float))


def plot_bit_acceleration(r: SimResult, ax: Axes | None = None) -> LinePlot:
    """Bit angular acceleration against time (Fig. 2b).

    The acceleration is differentiated numerically from the sampled bit speed
    (:func:`bit_acceleration`); at stick/slip transitions it is smeared over one sample.

    Returns
    -------
    LinePlot
        ``(ax, line)``; the line's data are ``(r.t, bit_acceleration(r))`` in s and rad/s².
    """
    acc = bit_acceleration(r)
    ax = _axes(ax)
    (line,) = ax.plot(r.t, acc, "k-", lw=0.8, label="bit $\\ddot\\varphi_b$")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel("bit acceleration $\\ddot\\varphi_b$ (rad/s²)")
    return LinePlot(ax, line)


def plot_overview(r: SimResult, fig: Figure | None = None) -> Figure:
    """Speeds, torque and WOB against time (left, shared time axis) and the phase plane (right).

    Parameters
    ----------
    r : SimResult
        The run.
    fig : matplotlib Figure, optional
        Target; it is cleared first (so one figure can be redrawn per update). A new
        ``Figure`` of 12 × 8 in is made if None.

    Returns
    -------
    Figure
        ``fig.axes`` is ``[speeds, torque, wob, phase plane]``.
    """
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12.0, 8.0), layout="constrained")
    else:
        fig.clear()
    gs = fig.add_gridspec(3, 2, width_ratios=(3, 2))
    ax_speed = fig.add_subplot(gs[0, 0])
    ax_torque = fig.add_subplot(gs[1, 0], sharex=ax_speed)
    ax_wob = fig.add_subplot(gs[2, 0], sharex=ax_speed)
    ax_phase = fig.add_subplot(gs[:, 1])
    plot_speeds(r, ax_speed)
    plot_torque(r, ax_torque)
    plot_wob(r, ax_wob)
    plot_phase_plane(r, ax_phase)
    for a in (ax_speed, ax_torque):
        a.tick_params(labelbottom=False)
        a.set_xlabel("")
    title = r.meta.get("scenario") if isinstance(r.meta, dict) else None
    if title:
        fig.suptitle(str(title))
    return fig


def save_overview(r: SimResult, path: str | os.PathLike[str], dpi: float = 100.0) -> Path:
    """Write :func:`plot_overview` of ``r`` as a PNG, atomically.

    The image is written to a temporary file in the destination's directory and moved into
    place with :func:`os.replace`, so readers never see a partial file; on failure the
    temporary file is removed and ``path`` is left untouched.

    Parameters
    ----------
    r : SimResult
        The run.
    path : str or path-like
        Destination; its directory must exist.
    dpi : float
        Resolution, dots per inch.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fig = plot_overview(r)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o644)  # mkstemp makes 0600; a saved figure is meant to be shared
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format="png", dpi=dpi)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
