"""Export a bag to CSV: one file per topic, one row per message, flattened fields.

Column rules:

- ``t`` first, s: the header stamp if the message has a ``std_msgs/Header``, else the log
  (receive) time; ``log_time_ns`` (ns) last.
- ``sensor_msgs/JointState``: ``position_<joint>``, ``velocity_<joint>``, ``effort_<joint>``
  (e.g. ``velocity_bit``, rad/s); an array whose length differs from ``name`` gets index
  suffixes instead.
- Other messages: nested fields joined with ``.``, sequence elements suffixed ``_<i>``;
  ``builtin_interfaces/Time`` and ``Duration`` as decimal seconds; a ``header`` only as ``t``.

Times are written as exact decimals (``1.250000000``), floats with ``repr`` (round-trip exact).
Each file is written to a temporary name and renamed, so a failed export leaves no partial CSV.
File names are the topic without its leading ``/`` and with ``/`` -> ``__``
(``drillstring__joint_states.csv``); ROS names cannot contain ``__``, so this is unambiguous.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import secrets
import warnings
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from drillstring_common.errors import BagError, BagRecoveryWarning
from drillstring_sim.bag._decode import decode, stamp_ns
from drillstring_sim.bag.reader import open_bag, read_bag

_TIME_TYPES = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")


def csv_name(topic: str) -> str:
    """File name for ``topic``: ``/drillstring/joint_states`` -> ``drillstring__joint_states.csv``."""
    return topic.strip("/").replace("/", "__") + ".csv"


def export_csv(
    bag: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
) -> list[Path]:
    """Write one CSV per topic of ``bag`` into ``out_dir`` (created if missing).

    Parameters
    ----------
    bag : str or os.PathLike
        The ``.mcap`` file.
    out_dir : str or os.PathLike
        Output directory.
    topics : iterable of str or None
        Topics to export (all if ``None``).

    Returns
    -------
    list of Path
        The files written, in topic order.

    Raises
    ------
    BagError
        If the bag cannot be read, a requested topic is not in it, or a file cannot be written.
    """
    info = open_bag(bag)  # validates up front; warns once if the bag needs recovery
    wanted = [t.name for t in info.topics] if topics is None else list(dict.fromkeys(topics))
    missing = [t for t in wanted if t not in info.types]
    if missing:
        raise BagError(
            f"{bag}: no topic {', '.join(missing)} (topics: {', '.join(info.types) or 'none'})"
        )
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create CSV directory {out}: {exc.strerror or exc}") from None
    rows: dict[str, list[dict[str, object]]] = {t: [] for t in wanted}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagRecoveryWarning)  # open_bag already warned
        for m in read_bag(bag, topics=wanted):
            msg = decode(m.type_name, m.data)
            row: dict[str, object] = {}
            header = getattr(msg, "header", None)
            t_ns = stamp_ns(header.stamp) if _is(header, "std_msgs/msg/Header") else m.log_time_ns
            row["t"] = _seconds(t_ns)
            _flatten_message(msg, "", row)
            row["log_time_ns"] = m.log_time_ns
            rows[m.topic].append(row)
    return [_write_csv(out / csv_name(topic), rows[topic]) for topic in wanted]


def _write_csv(path: Path, rows: list[dict[str, object]]) -> Path:
    columns: dict[str, None] = {"t": None}
    for row in rows:
        columns.update(dict.fromkeys(row))
    columns.pop("log_time_ns", None)
    columns["log_time_ns"] = None  # always last
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.part")
    try:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=list(columns), restval="")
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BagError(f"cannot write CSV {path}: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _is(value: object, msgtype: str) -> bool:
    return getattr(value, "__msgtype__", None) == msgtype


def _seconds(ns: int) -> str:
    """Integer ns -> exact decimal seconds string."""
    sign = "-" if ns < 0 else ""
    whole, frac = divmod(abs(ns), 1_000_000_000)
    return f"{sign}{whole}.{frac:09d}"


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def _flatten_message(msg: object, prefix: str, out: dict[str, object]) -> None:
    if _is(msg, "sensor_msgs/msg/JointState"):
        names = list(msg.name)  # type: ignore[attr-defined]
        for field in ("position", "velocity", "effort"):
            values = np.asarray(getattr(msg, field)).tolist()
            labels = names if len(values) == len(names) else [str(i) for i in range(len(values))]
            for label, v in zip(labels, values):
                out[_join(prefix, f"{field}_{label}")] = v
        return
    for f in dataclasses.fields(msg):  # type: ignore[arg-type]
        if f.name == "__msgtype__":
            continue
        value = getattr(msg, f.name)
        if f.name == "header" and _is(value, "std_msgs/msg/Header"):
            continue  # reported as ``t``
        _flatten_value(value, _join(prefix, f.name), out)


def _flatten_value(value: object, key: str, out: dict[str, object]) -> None:
    if getattr(value, "__msgtype__", None) in _TIME_TYPES:
        out[key] = _seconds(stamp_ns(value))
    elif dataclasses.is_dataclass(value):
        _flatten_message(value, key, out)
    elif isinstance(value, np.ndarray):
        for i, v in enumerate(value.tolist()):
            out[f"{key}_{i}"] = v
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _flatten_value(v, f"{key}_{i}", out)
    elif isinstance(value, np.generic):
        out[key] = value.item()
    else:
        out[key] = value
