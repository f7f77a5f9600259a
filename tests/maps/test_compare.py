"""drillstring-compare: one figure and one table."""

from __future__ import annotations

import csv

from drillstring_sim.cli.compare import main


def test_compare_writes_figure_and_table(tmp_path):
    fig, table = tmp_path / "c.png", tmp_path / "c.csv"
    rc = main(["--controllers", "pid", "--wob", "10kN:20kN:2", "--vd", "4:6:2", "--duration", "30",
               "-o", str(fig), "--table", str(table)])
    assert rc == 0 and fig.stat().st_size > 1000
    (row,) = list(csv.DictReader(table.open()))
    assert row["controller"] == "pid" and abs(float(row["fig5_ss_error_10kN_rad_s"])) < 1e-3


def test_compare_rejects_unknown_controller(capsys):
    assert main(["--controllers", "pd,lqr"]) == 2
    assert "lqr" in capsys.readouterr().err
