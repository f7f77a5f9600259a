"""The soak's checks and report (``benchmarks/soak.py``): figures from what a run left behind.

Every function here reads finished data: the processes' RSS samples, the bag segments, the
plant's log, stats json and /diagnostics as received. Nothing here starts or stops a node.
"""

from __future__ import annotations

import itertools
import json
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "tests") not in sys.path:  # the node processes' environment: tests/node_procs
    sys.path.insert(0, str(ROOT / "tests"))

from node_procs import node_env

#: The soak's rig namespace: not the tests' default /drillstring, so no test rig on the same
#: domain shares its topics (only the absolute /diagnostics).
NAMESPACE = "/soak"
#: A /diagnostics status whose (arrival - sim time) is further than this from the median one
#: is another plant's on the same domain (s): it started at another time.
FOREIGN_OFFSET_S = 30.0
PLANT, CONTROLLER, RECORDER = "plant", "controller", "recorder"
#: The plant's log lines for a watchdog trip and for commands returning (sim time, s).
TRIP_RE = re.compile(r"watchdog: no valid torque command for more than \S+ s at t = ([\d.]+) s")
BACK_RE = re.compile(r"watchdog: commands are back at t = ([\d.]+) s")
STOP_RE = re.compile(r"stopped at t = ([\d.]+) s: (.*)$")
#: A trip follows the last command by the watchdog timeout (0.5 s of node time) plus at most
#: one publish period; the margin covers the kill landing between a sample and its command.
TRIP_AFTER_KILL_S = (0.4, 3.0)



def rss_figures(inst: Any, warmup: float) -> dict:
    """First and last RSS (MiB) and the least-squares slope after the warm-up (MiB/h)."""
    if not inst.rss:
        return {"samples": 0}
    t = np.array([s[0] for s in inst.rss])
    mib = np.array([s[1] for s in inst.rss]) / 1024.0
    steady = t >= inst.started + min(warmup, (t[-1] - inst.started) / 2)
    slope = float(np.polyfit(t[steady], mib[steady], 1)[0] * 3600) if steady.sum() >= 3 else None
    return {"samples": len(t), "first_mib": round(float(mib[0]), 1),
            "last_mib": round(float(mib[-1]), 1), "growth_mib": round(float(mib[-1] - mib[0]), 1),
            "steady_from_mib": round(float(mib[steady][0]), 1) if steady.any() else None,
            "slope_mib_per_h": None if slope is None else round(slope, 2),
            "steady_s": float(t[steady][-1] - t[steady][0]) if steady.any() else 0.0}


def check_bags(segments: list[Path], killed: list[bool]) -> tuple[bool, list[dict]]:
    """Every segment readable; killed (cut) ones repaired with the CLI and readable after."""
    from drillstring_sim.bag.reader import BagRecoveryWarning, open_bag, read_bag

    def read(path: Path) -> tuple[object, bool, int]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", BagRecoveryWarning)
            info = open_bag(path)
            n = sum(1 for _ in read_bag(path))
        cut = info.recovered or any(issubclass(w.category, BagRecoveryWarning) for w in caught)
        return info, cut, n

    ok, rows = True, []
    for seg, was_killed in zip(segments, killed):
        row: dict = {"segment": seg.name, "killed": was_killed}
        try:
            info, cut, n = read(seg)
            js = info.counts.get(f"{NAMESPACE}/joint_states", 0)
            row.update(messages=info.message_count, read=n, joint_states=js, cut=cut,
                       span_s=round(info.duration_ns / 1e9, 1), start_ns=info.start_ns,
                       end_ns=info.end_ns)
            seg_ok = n == info.message_count and js > 0 and cut == was_killed
            if cut:
                fixed = seg.with_name(f"{seg.stem}.repaired.mcap")
                r = subprocess.run([sys.executable, "-m", "drillstring_sim.bag.cli", "repair",
                                    str(seg), "-o", str(fixed)], capture_output=True, text=True,
                                   env=node_env(0), check=False)
                row["repair"] = (r.stdout or r.stderr).strip()
                if r.returncode == 0:
                    info2, cut2, n2 = read(fixed)
                    row.update(repaired_messages=info2.message_count, repaired_cut=cut2)
                    seg_ok &= (not cut2 and n2 == info2.message_count
                               and info2.message_count == info.message_count)
                else:
                    seg_ok = False
        except Exception as exc:  # noqa: BLE001 (any failure to read is the finding)
            row["error"] = f"{type(exc).__name__}: {exc}"
            seg_ok = False
        row["ok"] = seg_ok
        ok &= seg_ok
        rows.append(row)
    return ok, rows


def plant_log_events(log: Path) -> tuple[list[float], list[float], dict | None]:
    """Watchdog trip and recovery sim times, and the stop line's counters, from the plant log."""
    trips, backs, stop = [], [], None
    for line in log.read_text(errors="replace").splitlines():
        if m := TRIP_RE.search(line):
            trips.append(float(m.group(1)))
        elif m := BACK_RE.search(line):
            backs.append(float(m.group(1)))
        elif m := STOP_RE.search(line):
            stop = {"t": float(m.group(1))}
            for part in m.group(2).split(", "):
                key, _, value = part.rpartition(" ")
                stop[key] = int(value)
    return trips, backs, stop


def evaluate(args: Any, rig: Any, monitor: Any, out: Path, origin: float, stopped_at: float,
             kills: dict[str, list[float]], wob_steps: list[tuple[float, float]],
             unexpected: list[str], statuses: dict[str, int]) -> dict:
    """Every check of a finished run, and its figures, as one JSON-able dict.

    ``rig`` and ``monitor`` are soak.py's ``Rig`` (node runs, segments) and ``Monitor``
    (/diagnostics received); times are s since the soak started, ``origin`` the plant's first
    status, ``stopped_at`` the SIGINT to the plant.
    """
    checks: list[tuple[str, bool | None, str]] = []  # ok: True, False, or None (not judged)
    plant = next(i for i in rig.instances if i.role == PLANT)
    diag = monitor.diagnostics
    if diag:  # ours, not another plant's on the same domain (a test's: see FOREIGN_OFFSET_S)
        off = np.array([a - float(d["sim_time"]) for a, d in diag])
        mine = np.abs(off - np.median(off)) <= FOREIGN_OFFSET_S
        foreign = int(np.sum(~mine))
        diag = [x for x, m in zip(diag, mine) if m]
    else:
        foreign = 0
    sim = np.array([float(d["sim_time"]) for _, d in diag])
    arrival = np.array([a for a, _ in diag])

    # 1. the plant never stopped, and its time ran on with the wall clock. The last status is
    # the one the plant sends as it stops (off the period grid), within a period of the one
    # before.
    steps = np.diff(sim)
    period = float(np.median(steps)) if len(steps) else float("nan")
    offset = arrival[:-1] - sim[:-1]
    spread = float(offset.max() - offset.min()) if len(offset) else float("nan")
    gaps = int(np.sum(np.abs(steps[:-1] - period) > 1e-6))
    gaps += int(len(steps) > 0 and not 0 < steps[-1] <= period)
    alive = not any(u.startswith(PLANT) for u in unexpected) and statuses[PLANT] == 0
    checks.append(("plant alive throughout, exit 0 on SIGINT", alive,
                   (f"pid {plant.proc.pid}, ran {stopped_at - plant.started:.1f} s, "
                    f"exit status {statuses[PLANT]}")))
    continuous = (len(sim) > 0 and gaps == 0 and spread < args.max_offset_spread
                  and sim[-1] >= stopped_at - origin - 2.0)
    checks.append(("plant time continuous (/diagnostics)", continuous,
                   f"{len(sim)} statuses, sim time {sim[0]:.2f} .. {sim[-1]:.2f} s, every "
                   f"{period:.3f} s with {gaps} irregular steps; arrival - sim time spread "
                   f"{spread * 1e3:.0f} ms (limit {args.max_offset_spread * 1e3:.0f} ms)"
                   + (f"; {foreign} statuses of another plant on the domain left out"
                      if foreign else "")
                   if len(sim) else "no /diagnostics received"))

    # 2. no other node died by itself; the last ones stop cleanly
    clean = not unexpected and statuses[CONTROLLER] == 0 and statuses[RECORDER] == 0
    checks.append(("no unexpected exits; last controller and recorder exit 0", clean,
                   "; ".join(unexpected) or f"controller {statuses[CONTROLLER]}, "
                   f"recorder {statuses[RECORDER]}"))

    # 3. every WOB step took effect before the next one
    missed = []
    for i, (t, value) in enumerate(wob_steps):
        t_next = wob_steps[i + 1][0] if i + 1 < len(wob_steps) else stopped_at
        if not any(t < a <= t_next and float(d["wob"]) == value for a, d in diag):
            missed.append(f"{value:g} N at {t - origin:.0f} s")
    checks.append(("every WOB step took effect", not missed,
                   f"{len(wob_steps)} steps ({', '.join(f'{w:g}' for w in args.wob)} N)"
                   + (f"; not seen: {', '.join(missed[:5])}" if missed else "")))

    # 4. RSS
    rss = {f"{i.role}#{i.index}": rss_figures(i, args.warmup) for i in rig.instances}
    p = rss[f"{PLANT}#0"]
    slope = p.get("slope_mib_per_h")
    window = p.get("steady_s", 0.0)
    # a slope over a short window is start-up settling, not a trend: not judged (None = skip)
    rss_ok = (None if window < args.min_rss_window
              else slope is not None and slope < args.max_rss_slope)
    checks.append(("plant RSS growth after warm-up", rss_ok,
                   (f"{p.get('first_mib')} -> {p.get('last_mib')} MiB; from {args.warmup:g} s: "
                    f"{p.get('steady_from_mib')} MiB, slope {slope} MiB/h over {window:.0f} s "
                    f"(limit {args.max_rss_slope:g} MiB/h"
                    + (f"; not judged under a {args.min_rss_window:g} s window)" if rss_ok is None
                       else ")"))))

    # 5. bags
    recorders = [i for i in rig.instances if i.role == RECORDER]
    bags_ok, bags = check_bags(rig.segments, [i.killed for i in recorders])
    n_cut = sum(b.get("cut", False) for b in bags)
    # log times are wall clock (no /clock in wall mode): what each restart left unrecorded
    gaps = [(b2["start_ns"] - b1["end_ns"]) / 1e9 for b1, b2 in itertools.pairwise(bags)
            if b1.get("end_ns") and b2.get("start_ns")]
    checks.append(("every bag segment readable (cut ones after repair)", bags_ok,
                   (f"{len(bags)} segments, {n_cut} cut and repaired, {len(kills[RECORDER])} "
                    "recorder kills"
                    + (f"; unrecorded between segments {min(gaps):.2f} .. {max(gaps):.2f} s"
                       if gaps else ""))))

    # 6. watchdog trips = controller kills
    trips, backs, stop = plant_log_events(plant.log)
    stats_file = out / "plant_stats.json"
    stats = json.loads(stats_file.read_text()) if stats_file.exists() else {}
    n_kills = len(kills[CONTROLLER])
    sources = {"stats json": stats.get("watchdog_trips"),
               "last /diagnostics": int(diag[-1][1]["watchdog_trips"]) if diag else None,
               "stop line": (stop or {}).get("watchdog_trips"), "log lines": len(trips)}
    sim_offset = float(np.median(offset)) if len(offset) else 0.0
    kill_sim = [k - sim_offset for k in kills[CONTROLLER]]
    delays = [min((t - k for t in trips if t > k), default=float("inf")) for k in kill_sim]
    lo, hi = TRIP_AFTER_KILL_S
    matched = all(lo <= d <= hi for d in delays)
    after_kill = [t for t in trips if any(lo <= t - k <= hi for k in kill_sim)]
    outages = [min((b - t for b in backs if b > t), default=float("inf")) for t in after_kill]
    # a trip no kill explains: commands stopped coming for 0.5 s of node time by themselves
    stray = [(t, min((b - t for b in backs if b > t), default=float("inf")))
             for t in trips if t not in after_kill]
    checks.append(("watchdog trips == controller kills", matched and not stray
                   and all(v == n_kills for v in sources.values()),
                   f"{n_kills} kills; trips: " + ", ".join(f"{k} {v}" for k, v in sources.items())
                   + (f"; trip {min(delays):.2f} .. {max(delays):.2f} s after a kill, commands "
                      f"back {min(outages):.2f} .. {max(outages):.2f} s after the trip"
                      if delays and outages else "")
                   + ("; without a kill: " + ", ".join(
                       f"t = {t:.2f} s (commands back {b:.3f} s later)" for t, b in stray)
                      if stray else "")))

    return {"minutes": args.minutes, "domain": args.domain, "out": str(out),
            "checks": [{"check": c, "ok": None if ok is None else bool(ok), "detail": d}
                       for c, ok, d in checks],
            "ok": all(ok is not False for _, ok, _ in checks), "rss": rss, "bags": bags,
            "rss_series_kib": {f"{i.role}#{i.index}": [(round(t - origin, 1), kib)
                                                      for t, kib in i.rss]
                               for i in rig.instances},
            "kills": {k: [round(t - origin, 1) for t in v] for k, v in kills.items()},
            "trips_sim_s": trips, "commands_back_sim_s": backs, "wob_steps": len(wob_steps),
            "plant_stats": stats,
            "plant_stop_line": stop}


def report(res: dict) -> None:
    """Print the figures and checks of :func:`evaluate`'s result."""
    print(f"soak of {res['minutes']:g} min on domain {res['domain']}, files in {res['out']}")
    print("\nRSS per node run (MiB; slope after warm-up, MiB/h):")
    print(f"  {'run':14} {'samples':>7} {'first':>7} {'last':>7} {'growth':>7} {'slope':>8}")
    for name, r in res["rss"].items():
        if r["samples"]:
            print(f"  {name:14} {r['samples']:7d} {r['first_mib']:7.1f} {r['last_mib']:7.1f} "
                  f"{r['growth_mib']:7.1f} {r['slope_mib_per_h'] if r['slope_mib_per_h'] is not None else '-':>8}")
    print("\nbag segments:")
    for b in res["bags"]:
        state = b.get("error") or (
            f"{b['messages']} messages ({b['joint_states']} joint_states) over {b['span_s']} s, "
            + (f"cut -> repaired: {b.get('repaired_messages')} messages, "
               f"{'still cut' if b.get('repaired_cut') else 'complete'}" if b["cut"]
               else "complete"))
        print(f"  {b['segment']:12} {'killed' if b['killed'] else 'SIGINT':6}  {state}  "
              f"{'ok' if b['ok'] else 'FAIL'}")
    s = res["plant_stats"]
    if s:
        print(f"\nplant: t_end {s.get('t_end')} s, commands {s.get('commands')}, WOB messages "
              f"{s.get('wob_messages')}, overruns {s.get('overruns')} "
              f"({s.get('overrun_incidents')} incidents), step lateness p99 / max "
              f"{s.get('step_lateness_p99_us')} / {s.get('step_lateness_max_us', 0):.0f} µs, "
              f"joint_states -> command latency p50 / p99 {s.get('latency_p50_us')} / "
              f"{s.get('latency_p99_us')} µs")
    print("\nchecks:")
    for c in res["checks"]:
        mark = {True: "ok", False: "FAIL", None: "not judged"}[c["ok"]]
        print(f"  [{mark}] {c['check']}: {c['detail']}")
    skipped = sum(c["ok"] is None for c in res["checks"])
    print(f"\nsoak {'PASSED' if res['ok'] else 'FAILED'}"
          + (f" ({skipped} check not judged)" if skipped else ""))
