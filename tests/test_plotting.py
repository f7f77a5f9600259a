"""Figures carry the result's data, label their units and save atomically."""

from __future__ import annotations

import dataclasses
import os

import matplotlib
import numpy as np
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure

from drillstring_sim import plotting as P
from drillstring_sim.result import SLIP_POS, STICK, SimResult

# The module draws on bare Figures (no pyplot); Agg keeps anything else headless too.
matplotlib.use("Agg")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def make_result(wob=None, n=401, dt=0.25) -> SimResult:
    """A 4-disk run: table at 5 rad/s, bit oscillating about it, twist from the integral."""
    t = np.arange(n) * dt
    table = np.full(n, 5.0)
    bit = 5.0 + 2.0 * np.sin(2 * np.pi * t / 10.0)
    vel = np.column_stack([table, table, bit, bit])
    pos = np.zeros_like(vel)
    pos[1:] = np.cumsum(0.5 * (vel[1:] + vel[:-1]) * dt, axis=0)
    return SimResult(
        t=t,
        position=pos,
        velocity=vel,
        table_torque=3450.0 + 500.0 * np.cos(t),
        bit_torque=np.zeros(n),
        wob=np.full(n, 30e3) if wob is None else np.asarray(wob, float),
        mode=np.where(bit < 3.5, STICK, SLIP_POS).astype(np.int8),
        disk_names=("rotary_table", "drill_pipe", "drill_collar", "bit"),
        vd=6.0,
        meta={"scenario": "synthetic"},
    )


def stepped_wob(n=401, dt=0.25):
    """30 kN until 30 s, 20 kN until 60 s, 10 kN after (Fig. 5's schedule, compressed)."""
    t = np.arange(n) * dt
    return np.select([t < 30.0, t < 60.0], [30e3, 20e3], 10e3)


@pytest.fixture
def r():
    return make_result()


@pytest.fixture
def ax():
    return Figure().add_subplot()


def test_speeds_lines_carry_data_and_styles(r, ax):
    h = P.plot_speeds(r, ax=ax)
    assert h.ax is ax
    np.testing.assert_array_equal(h.table.get_xdata(), r.t)
    np.testing.assert_array_equal(h.table.get_ydata(), r.table_speed)
    np.testing.assert_array_equal(h.bit.get_ydata(), r.bit_speed)
    assert h.table.get_linestyle() == "--" and to_rgba(h.table.get_color()) == to_rgba("r")
    assert h.bit.get_linestyle() == "-" and to_rgba(h.bit.get_color()) == to_rgba("k")
    assert "(s)" in ax.get_xlabel() and "(rad/s)" in ax.get_ylabel()
    assert h.vd is not None and set(h.vd.get_ydata()) == {r.vd}
    assert P.plot_speeds(dataclasses.replace(r, vd=None)).vd is None


@pytest.mark.parametrize(
    ("fn", "field", "scale", "unit"),
    [
        (P.plot_torque, "table_torque", 1e-3, "(kN·m)"),
        (P.plot_wob, "wob", 1e-3, "(kN)"),
    ],
)
def test_time_plots_in_display_units(r, fn, field, scale, unit):
    h = fn(r)  # no ax: a fresh figure
    assert isinstance(h.ax.figure, Figure)
    np.testing.assert_array_equal(h.line.get_xdata(), r.t)
    np.testing.assert_allclose(h.line.get_ydata(), getattr(r, field) * scale)
    assert unit in h.ax.get_ylabel() and "(s)" in h.ax.get_xlabel()


def test_bit_acceleration_is_derivative_of_speed(r, ax):
    h = P.plot_bit_acceleration(r, ax=ax)
    np.testing.assert_array_equal(h.line.get_xdata(), r.t)
    # ω = 5 + 2 sin(2πt/10) → ω' = (4π/10) cos(2πt/10); central differences with dt = 0.25 s
    # are within (2π/10)² dt²/6 ≈ 0.4 % of the amplitude inside, one-sided ones at the ends.
    exact = 0.4 * np.pi * np.cos(2 * np.pi * r.t / 10.0)
    np.testing.assert_allclose(h.line.get_ydata()[1:-1], exact[1:-1], atol=0.01)
    assert "rad/s²" in ax.get_ylabel()


def test_phase_plane_single_level(r, ax):
    h = P.plot_phase_plane(r, ax=ax)
    assert h.levels == (30e3,) and len(h.lines) == 1
    np.testing.assert_array_equal(h.lines[0].get_xdata(), r.twist)
    np.testing.assert_array_equal(h.lines[0].get_ydata(), r.bit_speed)
    assert "(rad)" in ax.get_xlabel() and "(rad/s)" in ax.get_ylabel()


def test_phase_plane_one_colour_per_wob_level(ax):
    r = make_result(wob=stepped_wob())
    h = P.plot_phase_plane(r, ax=ax)
    assert h.levels == (10e3, 20e3, 30e3)
    assert len({to_rgba(line.get_color()) for line in h.lines}) == 3
    for level, line in zip(h.levels, h.lines):
        sel = r.wob == level
        y = np.asarray(line.get_ydata())
        np.testing.assert_array_equal(y[sel], r.bit_speed[sel])
        assert np.all(np.isnan(y[~sel]))
        assert f"{level / 1e3:g} kN" in line.get_label()
    assert len(ax.get_legend().get_texts()) == 3


def test_phase_plane_single_colour(ax):
    h = P.plot_phase_plane(make_result(wob=stepped_wob()), ax=ax, color_by_wob=False)
    assert len(h.lines) == 1 and h.levels == ()


def test_overview_has_four_panels_and_reuses_fig(r):
    fig = P.plot_overview(r)
    assert len(fig.axes) == 4
    speeds = fig.axes[0].get_lines()[0]
    np.testing.assert_array_equal(speeds.get_ydata(), r.table_speed)
    assert fig.get_suptitle() == "synthetic"
    assert P.plot_overview(r, fig=fig) is fig
    assert len(fig.axes) == 4  # cleared, not stacked


def test_a_bad_result_cannot_be_made_so_no_plot_sees_one(r):
    with pytest.raises(ValueError, match="r.wob"):
        dataclasses.replace(r, wob=r.wob[:-3])


def test_save_overview_writes_png_atomically(r, tmp_path):
    dest = tmp_path / "overview.png"
    dest.write_bytes(b"old")
    out = P.save_overview(r, dest, dpi=40)
    assert out == dest
    assert dest.read_bytes()[:8] == PNG_MAGIC
    assert os.listdir(tmp_path) == ["overview.png"]  # no temp file left behind


def test_save_overview_failure_leaves_target_untouched(r, tmp_path, monkeypatch):
    dest = tmp_path / "overview.png"
    dest.write_bytes(b"old")

    def boom(self, *args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        P.save_overview(r, dest)
    assert dest.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["overview.png"]


def test_save_overview_missing_directory(r, tmp_path):
    with pytest.raises(FileNotFoundError):
        P.save_overview(r, tmp_path / "nope" / "overview.png")
