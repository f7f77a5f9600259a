"""Lockstep rig benchmark: ``drillstring-rig`` steps per second against the ping-pong floors.

In one run, on the same machine:

1. the floors: the raw Cyclone DDS ping-pong (``dds_pingpong.py``) and, where Jazzy is
   installed (``/opt/jazzy``), the rclpy ping-pong (``rclpy_pingpong.py``), round trip p50;
2. ``drillstring-rig SCENARIO --duration S`` in lockstep on the DDS backend, the same
   recording (``-o``, as the README's main command) and, with Jazzy, on the rclpy backend:
   wall time of its stepping (the rig's own figure: from the first sample the plant sent to
   the last, so process start-up is not in it), per step in microseconds, and the ratio to the
   floor's p50 per step (target: <= 2);
3. each run's samples and commands against ``drillstring-sim`` sampled mode (bit for bit).

Per lockstep step the plant publishes /clock, joint_states, table_velocity, bit_velocity; the
controller answers with table_torque and controller/state, and the plant waits for it: a
step is at least one round trip. The launcher is off that trip except where it has an event
to play (the plant holds for it there); the plant and the controller poll for their answer
for up to ``--poll-us`` (the rig's default) before they sleep, and ``--poll-us 0`` is the
same rig blocking at once. A recording rig also sends every message to the recorder.

Usage::

    python benchmarks/bench_lockstep.py                 # fig3_pd, 500 s = 50001 steps
    python benchmarks/bench_lockstep.py --duration 100 --json
"""

from __future__ import annotations

import argparse
import json
import random
import re
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "benchmarks", ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import dds_pingpong
import jazzy_env
import numpy as np
import rclpy_pingpong
from node_procs import node_env

_RATE = re.compile(r"(\d+) of (\d+) samples; stepping ([\d.]+) s \((\d+) steps/s")


def run_rig(scenario: str, duration: float, backend: str, domain: int, *extra: str,
            label: str | None = None) -> dict:
    env = jazzy_env.env(domain, rig=True) if backend == "rclpy" else node_env(domain)
    with tempfile.TemporaryDirectory(prefix="bench-lockstep-") as tmp:
        out = Path(tmp) / "live.npz"
        p = subprocess.run([sys.executable, "-m", "drillstring_sim.nodes.rig", scenario,
                            "--duration", repr(duration), "--backend", backend, "-q",
                            "--save-result", str(out), *extra], env=env, cwd=tmp,
                           capture_output=True, text=True, timeout=3600, check=False)
        if p.returncode != 0:
            raise RuntimeError(f"rig on {backend} exited {p.returncode}: {p.stderr[-2000:]}")
        m = _RATE.search(p.stderr)
        if m is None:
            raise RuntimeError(f"rig on {backend}: no rate line in {p.stderr[-1000:]}")
        live = dict(np.load(out))
    n, loop_s = int(m.group(1)) - 1, float(m.group(3))  # steps: first sample to last
    return {"rig": label or backend, "backend": backend, "steps": n, "loop_s": loop_s, "steps_per_s": n / loop_s,
            "us_per_step": 1e6 * loop_s / n, "live": live}


def offline(scenario: str, duration: float):
    from drillstring_sim.scenario import load_scenario
    from drillstring_sim.simulate import simulate

    sc = replace(load_scenario(scenario), duration=duration)
    return simulate(sc.with_overrides(control_mode="sampled",
                                      control_period=sc.plant.publish_period))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", nargs="?", default="fig3_pd")
    p.add_argument("--duration", type=float, default=500.0)
    p.add_argument("--pingpong-samples", type=int, default=3000)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    # odd ids 101..163 (+12): clear of the node tests' 201..232; every id must stay <= 232
    base = random.SystemRandom().randint(50, 75) * 2 + 1
    jazzy = jazzy_env.available()
    floors = {"dds": dds_pingpong.run_pingpong(args.pingpong_samples, 200, domain_id=base)}
    if jazzy:
        floors["rclpy"] = rclpy_pingpong.run_pingpong(args.pingpong_samples, 200,
                                                      domain_id=base + 2)
    ref = offline(args.scenario, args.duration)
    rows = []
    # the DDS floor again after the rigs (the machine drifts over minutes): the floor is the
    # mean of the two p50s
    runs = [("dds", (), None), ("dds", ("--poll-us", "0"), "dds, --poll-us 0"),
            ("dds", ("-o", "run.mcap"), "dds, recording"),
            *([("rclpy", (), None)] if jazzy else [])]
    for i, (backend, extra, label) in enumerate(runs):
        r = run_rig(args.scenario, args.duration, backend, base + 4 + 2 * i, *extra,
                    label=label)
        live = r.pop("live")
        r["equal_to_offline_sampled"] = bool(
            np.array_equal(live["position"], ref.position)
            and np.array_equal(live["commands"], ref.table_torque))
        rows.append(r)
    before = floors["dds"]
    after = dds_pingpong.run_pingpong(args.pingpong_samples, 200, domain_id=base + 12)
    floors["dds"] = {**before, "p50_us": (before["p50_us"] + after["p50_us"]) / 2,
                     "p50_before_us": before["p50_us"], "p50_after_us": after["p50_us"]}
    for r in rows:
        r["floor_p50_us"] = floors[r["backend"]]["p50_us"]
        r["ratio_to_floor_p50"] = r["us_per_step"] / r["floor_p50_us"]
        r["ratio_to_dds_floor_p50"] = r["us_per_step"] / floors["dds"]["p50_us"]
    if args.json:
        print(json.dumps({"floors": floors, "rigs": rows}, indent=2))
        return 0
    for name, f in floors.items():
        drift = (f" (mean of {f['p50_before_us']:.0f} before the rigs and "
                 f"{f['p50_after_us']:.0f} after)" if "p50_after_us" in f else "")
        print(f"{name} ping-pong round trip: p50 {f['p50_us']:.0f} us{drift}, "
              f"p99 {f['p99_us']:.0f} us")
    for r in rows:
        print(f"rig lockstep on {r['rig']}: {r['steps']} steps in {r['loop_s']:.1f} s = "
              f"{r['steps_per_s']:.0f} steps/s, {r['us_per_step']:.0f} us a step = "
              f"{r['ratio_to_floor_p50']:.2f}x its ping-pong p50 "
              f"({r['ratio_to_dds_floor_p50']:.2f}x the DDS one; target <= 2); equal to "
              f"offline sampled: {r['equal_to_offline_sampled']}")
    if rows[-1]["backend"] == "rclpy":
        print(f"rclpy / DDS lockstep rate: {rows[-1]['steps_per_s'] / rows[0]['steps_per_s']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
