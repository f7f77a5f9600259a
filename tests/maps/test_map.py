"""Stick-slip maps: batched runs equal single runs; the CLI writes its CSV and figure."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from drillstring_common.errors import ConfigError
from drillstring_sim import metrics
from drillstring_sim.maps import map_scenario, point_scenario, run_batch
from drillstring_sim.maps.cli import compute_map, main
from drillstring_sim.maps.grid import parse_grid
from drillstring_sim.simulate import simulate

# stick-slip (50 kN at 2 rad/s), smooth, low and high speed
POINTS = [(50e3, 2.0), (30e3, 6.0), (10e3, 3.0), (20e3, 10.0)]


@pytest.mark.parametrize("name", ["pd", "pid", "ztorque"])
def test_batch_equals_single_runs(name):
    duration = 100.0
    b = run_batch(map_scenario(name, duration), [p[0] for p in POINTS], [p[1] for p in POINTS])
    for i, (w, v) in enumerate(POINTS):
        r = simulate(point_scenario(name, w, v, duration))
        ssi = metrics.severity_index(r, 20.0)[1][-1]
        assert abs(b.severity[i] - ssi) <= 1e-9, (w, v, b.severity[i], ssi)
        assert abs(b.ss_error[i] - metrics.steady_state_error(r, 10.0)) <= 1e-9
        assert abs(b.peak_torque[i] - metrics.peak_torque(r)) <= 1e-9 * metrics.peak_torque(r)
    if name == "pd":
        assert b.severity[0] > 0.5 and b.n_events[0] > 2  # the stick-slip point has events


def test_parse_grid():
    assert parse_grid("5kN:60kN:12", "--wob")[[0, -1]].tolist() == [5e3, 60e3]
    assert parse_grid("1:12:12", "--vd").tolist() == [float(v) for v in range(1, 13)]
    for bad in ("5:1:3", "1:2", "a:2:3", "1:2:x", "1:2:0"):
        with pytest.raises(ConfigError):
            parse_grid(bad, "--wob")


def test_cli_writes_csv_and_figure(tmp_path, capsys):
    out, table = tmp_path / "m.png", tmp_path / "m.csv"
    rc = main(["--controller", "pd", "--wob", "10kN:40kN:2", "--vd", "2:8:2", "--duration", "40",
               "-o", str(out), "--csv", str(table)])
    assert rc == 0 and out.stat().st_size > 1000
    rows = list(csv.DictReader(table.open()))
    assert len(rows) == 4 and rows[0]["wob_N"] == "10000" and rows[1]["vd_rad_s"] == "8"
    assert "4 points" in capsys.readouterr().out


def test_cli_bad_input_is_one_line_exit_2(capsys):
    assert main(["--wob", "60kN:5kN:3"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drillstring-map: error:") and err.count("\n") == 1


def test_dask_engine_matches_local():
    pytest.importorskip("dask.distributed", reason="dask[distributed] is not installed")
    wob, vd = np.array([20e3, 50e3]), np.array([2.0, 6.0])
    a = compute_map("pd", wob, vd, 40.0, batch_size=2)
    b = compute_map("pd", wob, vd, 40.0, batch_size=2, engine="dask")
    assert np.array_equal(a.severity, b.severity)
