"""CSV export: one file per topic, flattened columns, exact values, atomic files."""

from __future__ import annotations

import csv
import os

import pytest

from drillstring_common.errors import BagError
from drillstring_sim.bag.export import csv_name, export_csv

JOINTS = ("rotary_table", "drill_pipe", "drill_collar", "bit")


def _read(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_one_file_per_topic(sample_bag, tmp_path):
    bag, _ = sample_bag
    out = tmp_path / "csv"
    files = export_csv(bag, out)
    assert [p.name for p in files] == [
        "clock.csv", "drillstring__joint_states.csv", "drillstring__wob.csv",
    ]
    assert sorted(os.listdir(out)) == sorted(p.name for p in files)  # no temp files left


def test_joint_state_columns_and_values(sample_bag, tmp_path):
    bag, sample = sample_bag
    [path] = export_csv(bag, tmp_path, topics=["/drillstring/joint_states"])
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    assert header == (
        ["t"]
        + [f"position_{j}" for j in JOINTS]
        + [f"velocity_{j}" for j in JOINTS]
        + [f"effort_{j}" for j in JOINTS]
        + ["log_time_ns"]
    )
    rows = _read(path)
    assert len(rows) == sample.n_js
    i = 13
    assert rows[i]["t"] == "0.130000000"  # exact decimal seconds of the header stamp
    assert float(rows[i]["velocity_bit"]) == 1.0 + 0.1 * 3 - 0.05 * i  # repr round-trips
    assert float(rows[i]["effort_rotary_table"]) == 1000.0 + i
    assert rows[i]["log_time_ns"] == str(i * 10_000_000)


@pytest.mark.parametrize(
    ("topic", "columns", "first"),
    [
        ("/drillstring/wob", ["t", "data", "log_time_ns"], {"data": "40000.0", "t": "0.000000000"}),
        ("/clock", ["t", "clock", "log_time_ns"], {"clock": "0.000000000"}),
    ],
)
def test_other_message_types(sample_bag, tmp_path, topic, columns, first):
    bag, _ = sample_bag
    [path] = export_csv(bag, tmp_path, topics=[topic])
    rows = _read(path)
    assert list(rows[0]) == columns
    for k, v in first.items():
        assert rows[0][k] == v


def test_unknown_topic_is_an_error(sample_bag, tmp_path):
    bag, _ = sample_bag
    with pytest.raises(BagError, match="no topic /nope"):
        export_csv(bag, tmp_path / "out", topics=["/nope"])
    assert not (tmp_path / "out").exists()


def test_output_is_a_file(sample_bag, tmp_path):
    bag, _ = sample_bag
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(BagError, match="cannot create CSV directory"):
        export_csv(bag, blocker)


@pytest.mark.parametrize(
    ("topic", "name"),
    [("/clock", "clock.csv"), ("/a/b/c", "a__b__c.csv"), ("/x_y", "x_y.csv")],
)
def test_csv_names(topic, name):
    assert csv_name(topic) == name
