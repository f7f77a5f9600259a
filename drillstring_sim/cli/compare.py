"""Compare the controllers: the paper's scenarios and a stick-slip map for each.

Runs fig3_pd and fig5_wob_steps with every controller (sampled at 10 ms, law on at 33 s as
in the paper) and a map over the WOB x vd grid, then writes one figure (per controller: the
fig5 bit speed and the map's severity) and one table (CSV, printed too): where each
controller suppresses stick-slip (share of map points with SSI <= 0.5), its steady-state error
at the end of fig3, peak torque, settling time (|ωt − ωb| <= 0.01 rad/s from 33 s).
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Callable, Sequence

import numpy as np

from drillstring_common.cli import EXIT_OK, run_main
from drillstring_common.progress import progress
from drillstring_control import registry
from drillstring_sim.maps.cli import STICK_SLIP_SSI, compute_map
from drillstring_sim.maps.grid import parse_grid

PROG = "drillstring-compare"
#: Every registered closed-loop law (one with a reference speed to compare against), but the
#: start-up drive of a well (speed_loop: MAIN.m's stiff loop, tuned for Well B, not a law
#: against stick-slip).
LAWS = tuple(name for name, law in registry.LAWS.items()
             if "vd" in law.shared and name != "speed_loop")
FIELDS = ("controller", "map_share_no_stick_slip", "fig3_ss_error_rad_s", "fig3_peak_torque_Nm",
          "fig3_settling_s", "fig5_ss_error_10kN_rad_s", "fig5_peak_torque_Nm")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controllers", default=",".join(LAWS), help="comma-separated laws")
    p.add_argument("--wob", default="5kN:60kN:8", help="map WOB grid START:STOP:COUNT")
    p.add_argument("--vd", default="1:12:8", help="map vd grid START:STOP:COUNT, rad/s")
    p.add_argument("--duration", type=float, default=200.0, help="map run length, s")
    p.add_argument("-o", "--output", default="compare.png", metavar="FIG.png")
    p.add_argument("--table", default="compare.csv", metavar="TABLE.csv")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing on success (and no progress bar); both files are written")
    return p


def _scenario(name: str, law: str):
    from drillstring_sim.scenario import PRESETS, scenario_from_mapping

    doc = dict(PRESETS[name], control_mode="sampled", control_period=0.01)
    doc["controller"] = {**doc["controller"], "controller": law}
    return scenario_from_mapping(doc, where=f"<{name} {law}>")


def _run(args: argparse.Namespace) -> int:
    from matplotlib.figure import Figure

    from drillstring_common.errors import ConfigError
    from drillstring_sim import metrics
    from drillstring_sim.simulate import simulate

    laws = [s.strip() for s in args.controllers.split(",") if s.strip()]
    bad = [s for s in laws if s not in LAWS]
    if bad or not laws:
        raise ConfigError(f"--controllers {args.controllers!r}: valid: {', '.join(LAWS)}")
    wob, vd = parse_grid(args.wob, "--wob"), parse_grid(args.vd, "--vd")
    fig = Figure(figsize=(10, 3.2 * len(laws)))
    axes = fig.subplots(len(laws), 2, squeeze=False)
    rows = []
    bar = progress(3 * len(laws), "compare", unit="runs", quiet=args.quiet)

    def part(k: int, size: float) -> Callable[[float], None]:
        """Progress within run ``k`` (three per law: fig3, fig5, the map) of size ``size``."""
        return lambda x: bar.update_to(k + x / size)

    with bar:
        for i, (row, law) in enumerate(zip(axes, laws)):
            s3, s5 = _scenario("fig3_pd", law), _scenario("fig5_wob_steps", law)
            r3 = simulate(s3, progress=part(3 * i, s3.duration))
            r5 = simulate(s5, progress=part(3 * i + 1, s5.duration))
            mp = compute_map(law, wob, vd, args.duration,
                             progress=part(3 * i + 2, wob.size * vd.size))
            rows.append({
                "controller": law,
                "map_share_no_stick_slip": float(np.mean(mp.severity <= STICK_SLIP_SSI)),
                "fig3_ss_error_rad_s": metrics.steady_state_error(r3),
                "fig3_peak_torque_Nm": metrics.peak_torque(r3),
                "fig3_settling_s": metrics.settling_time(r3, 0.01, 33.0),
                "fig5_ss_error_10kN_rad_s": metrics.steady_state_error(r5),
                "fig5_peak_torque_Nm": metrics.peak_torque(r5),
            })
            row[0].plot(r5.t, r5.bit_speed, lw=0.8, label="bit")
            row[0].plot(r5.t, r5.table_speed, lw=0.8, label="table")
            row[0].set(title=f"{law}: fig5 (WOB 30→20→10 kN)", xlabel="t (s)",
                       ylabel="speed (rad/s)")
            row[0].legend(loc="lower right")
            im = row[1].imshow(np.minimum(mp.severity, 2.0).reshape(wob.size, vd.size),
                               origin="lower", aspect="auto", vmin=0.0, vmax=2.0,
                               extent=[vd[0], vd[-1], wob[0] / 1e3, wob[-1] / 1e3])
            fig.colorbar(im, ax=row[1], label="severity index")
            row[1].set(title=f"{law}: stick-slip map", xlabel="vd (rad/s)", ylabel="WOB (kN)")
    fig.tight_layout()
    fig.savefig(args.output, dpi=90)
    with open(args.table, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, FIELDS)
        w.writeheader()
        w.writerows(rows)
    if args.quiet:
        return EXIT_OK
    print(" | ".join(FIELDS))
    for r in rows:
        print(" | ".join(r["controller"] if k == "controller" else f"{r[k]:.4g}" for k in FIELDS))
    print(f"wrote {args.output}, {args.table}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(PROG, _run, build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
