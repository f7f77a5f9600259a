"""The Foxglove layout shipped for the rig (``config/foxglove/rig.json``), built, not hand-written.

Every panel's configuration is made with the SDK's typed layout models
(:mod:`foxglove.layouts`: ``PlotConfig``, ``StateTransitionsConfig``, ...), which follow the
app's own panel schemas, and put into the file format the app imports and exports
(``configById``, a ``layout`` tree of ``first`` / ``second`` / ``direction`` /
``splitPercentage`` splits, ``globalVariables``, ``userNodes``, ``playbackConfig``).

Panels: table and bit speed with vd; table torque (command and applied); WOB; the
stick/slip mode and controller switch; the phase plane (bit speed against the twist
φb − φt, computed by a small user script from ``joint_states``); diagnostics; Publish
buttons for WOB and controller enable.

``python -m drillstring_sim.nodes._foxglove_layout [OUT.json] [--namespace NS]`` writes it
(to stdout without OUT); a test keeps the shipped file identical to what this builds.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drillstring_common.ros import names, topics

#: Where Foxglove keeps user-script outputs; the phase plane is ``<prefix><namespace>/...``.
SCRIPT_PREFIX = "/studio_script"
PLANT_STATUS = "drillstring_plant: plant"

_PHASE_PLANE_SCRIPT = """\
// Phase plane of the paper's Fig. 4: twist (bit angle - table angle, rad) and bit speed
// (rad/s) from the rig's joint_states (table is the first joint, bit the last).
import { Input } from "./types";

type Output = { twist: number; bit_speed: number; table_speed: number };

export const inputs = ["{joint_states}"];
export const output = "{output}";

export default function script(event: Input<"{joint_states}">): Output | undefined {
  const p = event.message.position;
  const v = event.message.velocity;
  if (p.length < 2 || v.length < 2) {
    return undefined;
  }
  return { twist: p[p.length - 1] - p[0], bit_speed: v[v.length - 1], table_speed: v[0] };
}
"""


def _panel(key: str, panel: Any) -> tuple[str, dict[str, Any]]:
    """``(panel id, config)`` of an SDK panel model: the id is ``<panelType>!<key>`` (the
    app's convention), the config the model's JSON with unset fields left out."""
    d = json.loads(panel.to_json())
    return f"{d['panelType']}!{key}", d.get("config", {})


def _split(direction: str, items: Sequence[tuple[Any, float]]) -> Any:
    """A mosaic tree splitting ``items`` (node, weight) along ``direction``, by weight."""
    if len(items) == 1:
        return items[0][0]
    (first, w), rest = items[0], items[1:]
    total = w + sum(x for _, x in rest)
    return {"first": first, "second": _split(direction, rest), "direction": direction,
            "splitPercentage": round(100.0 * w / total, 3)}


def phase_plane_topic(namespace: str = topics.DEFAULT_NAMESPACE) -> str:
    """The phase-plane script's output topic for a rig in ``namespace``."""
    return f"{SCRIPT_PREFIX}{names.normalize_namespace(namespace).rstrip('/')}/phase_plane"


def build_layout(namespace: str = topics.DEFAULT_NAMESPACE) -> dict[str, Any]:
    """The rig layout for a rig in ``namespace`` (a JSON-ready dict)."""
    import foxglove.layouts as fl

    ns = names.normalize_namespace(namespace)
    phase_topic = phase_plane_topic(ns)

    def t(spec: topics.TopicSpec) -> str:
        return spec.resolve(ns)

    window = 60.0  # s of history in the time plots

    def plot(series: list[Any], y_label: str, **kw: Any) -> Any:
        return fl.PlotPanel(config=fl.PlotConfig(
            paths=series, y_axis_label=y_label, show_legend=True, legend_display="floating",
            show_plot_values_in_legend=True, is_synced=True, x_axis_val="timestamp",
            time_window_mode="sliding", following_view_width=window, **kw))

    def series(path: str, label: str, color: str, **kw: Any) -> Any:
        return fl.PlotSeries(value=path, label=label, color=color, enabled=True,
                             timestamp_method="receiveTime", **kw)

    state = t(topics.CONTROLLER_STATE)
    plant_status = f'{t(topics.DIAGNOSTICS)}.status[:]{{name=="{PLANT_STATUS}"}}'
    built = dict(_panel(key, panel) for key, panel in (
        ("speeds", plot([
            series(f"{t(topics.TABLE_VELOCITY)}.data", "table speed", "#1f77b4"),
            series(f"{t(topics.BIT_VELOCITY)}.data", "bit speed", "#d62728"),
            series(f"{state}.data[1]", "vd (controller reference)", "#2ca02c",
                   line_style="dashed"),
        ], "speed [rad/s]")),
        ("torque", plot([
            series(f"{t(topics.TABLE_TORQUE)}.data", "table torque command", "#9467bd"),
            series(f"{t(topics.JOINT_STATES)}.effort[0]", "table torque applied", "#8c564b",
                   line_interpolation="step"),
        ], "torque [N·m]")),
        ("wob", plot([
            series(f"{t(topics.WOB)}.data", "WOB set-point", "#ff7f0e",
                   line_interpolation="step"),
        ], "WOB [N]", min_y_value=0)),
        ("mode", fl.StateTransitionsPanel(config=fl.StateTransitionsConfig(
            paths=[
                fl.StateTransitionsSeries(
                    value=f'{plant_status}.values[:]{{key=="mode"}}.value',
                    label="bit stick/slip (plant, 1 Hz)", timestamp_method="receiveTime"),
                fl.StateTransitionsSeries(value=f"{state}.data[5]",
                                          label="controller enabled (1 = on)",
                                          timestamp_method="receiveTime"),
            ],
            is_synced=True, time_window_mode="sliding", x_axis_range=window,
            show_points=False))),
        ("phase_plane", fl.PlotPanel(config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=f"{phase_topic}.bit_speed", label="bit speed",
                                 color="#d62728", enabled=True, show_line=True)],
            x_axis_val="custom",
            x_axis_path=fl.PlotXAxisPath(value=f"{phase_topic}.twist", enabled=True),
            x_axis_label="twist φb − φt [rad]", y_axis_label="bit speed [rad/s]",
            show_legend=False))),
        ("rig", fl.DiagnosticsSummaryPanel(config=fl.DiagnosticsSummaryConfig(
            topic_to_render=t(topics.DIAGNOSTICS), sort_by_level=False,
            pinned_ids=[f"|drillstring_sim|{PLANT_STATUS}|"]))),
        ("plant", fl.DiagnosticsDetailPanel(config=fl.DiagnosticsDetailConfig(
            topic_to_render=t(topics.DIAGNOSTICS), selected_hardware_id="drillstring_sim",
            selected_name=PLANT_STATUS))),
        ("wob", fl.PublishPanel(config=fl.PublishConfig(
            topic_name=t(topics.WOB), datatype=topics.WOB.type_name,
            button_text="Set WOB", button_tooltip="publish the WOB below (N) on wob",
            advanced_view=True, value=json.dumps({"data": 20000.0})))),
        ("enable", fl.PublishPanel(config=fl.PublishConfig(
            topic_name=t(topics.CONTROLLER_ENABLE), datatype=topics.CONTROLLER_ENABLE.type_name,
            button_text="Controller on/off",
            button_tooltip="publish true (law on) or false (open loop)", advanced_view=True,
            value=json.dumps({"data": True})))),
    ))
    ids = list(built)
    speeds, torque, wob, mode, phase, summary, detail, pub_wob, pub_enable = ids
    left = _split("column", [(speeds, 3), (torque, 2), (wob, 2), (mode, 1.5)])
    publish = _split("row", [(pub_wob, 1), (pub_enable, 1)])
    right = _split("column", [(phase, 3), (summary, 1.5), (detail, 2.5), (publish, 2)])
    script = _PHASE_PLANE_SCRIPT.replace("{joint_states}", t(topics.JOINT_STATES)).replace(
        "{output}", phase_topic)
    return {
        "configById": built,
        "globalVariables": {},
        "userNodes": {"drillstring-phase-plane": {"name": "phase plane (twist, bit speed)",
                                                   "sourceCode": script}},
        "playbackConfig": {"speed": 1.0},
        "layout": _split("row", [(left, 62), (right, 38)]),
    }


def layout_json(namespace: str = topics.DEFAULT_NAMESPACE) -> str:
    """:func:`build_layout` as the text of ``config/foxglove/rig.json``."""
    return json.dumps(build_layout(namespace), indent=2, ensure_ascii=False) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m drillstring_sim.nodes._foxglove_layout",
                                description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("output", nargs="?", help="file to write (default: stdout)")
    p.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE)
    args = p.parse_args(argv)
    text = layout_json(args.namespace)
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
