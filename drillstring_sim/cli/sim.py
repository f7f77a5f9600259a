"""Run a drill-string scenario offline, faster than real time.

Writes a rosbag2-compatible MCAP bag holding what a recording of the live rig
would hold, an optional figure like the paper's, and prints the metrics.

SCENARIO is a scenario YAML file (config/scenarios/*.yaml) or the name of an
embedded preset: fig2_open_loop, fig3_pd (default), fig5_wob_steps.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import replace

from drillstring_common.cli import EXIT_OK, run_main, startup
from drillstring_common.errors import ParameterError
from drillstring_common.progress import progress
from drillstring_sim.scenario import CONTROL_MODES, load_scenario

PROG = "drillstring-sim"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("scenario", nargs="?", default="fig3_pd", help="scenario file or preset name")
    p.add_argument("-o", "--output", metavar="BAG.mcap", help="write the run as an MCAP bag")
    p.add_argument("--plot", metavar="FIG.png", help="write an overview figure (PNG)")
    p.add_argument("--control-mode", choices=CONTROL_MODES, help="override the scenario's")
    p.add_argument("--control-period", type=float, metavar="S", help="sampled-mode period, s")
    p.add_argument("--physics-step", type=float, metavar="S", help="largest physics step, s")
    p.add_argument("--duration", type=float, metavar="S", help="run length, s")
    p.add_argument("--namespace", default="/drillstring", help="topic namespace in the bag")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing on success (and no progress bar)")
    return p


def _run(args: argparse.Namespace) -> int:
    from drillstring_sim import metrics
    from drillstring_sim.simulate import simulate

    sc = load_scenario(args.scenario)
    overrides = {}
    if args.control_mode:
        overrides["control_mode"] = args.control_mode
    if args.control_period is not None:
        overrides["control_period"] = args.control_period
    if args.duration is not None:
        overrides["duration"] = args.duration
    if overrides:
        sc = replace(sc, **overrides)
    if args.control_period is not None and sc.control_mode == "continuous":
        raise ParameterError(f"--control-period {args.control_period:g}: {sc.name} runs in "
                             "continuous control mode, where the law has no period; add "
                             "--control-mode sampled")
    if args.physics_step is not None:
        sc = replace(sc, plant=replace(sc.plant, physics_step=args.physics_step))
    for out in (args.output, args.plot):
        if out:
            startup(lambda out=out: _check_writable(out))
    t0 = time.perf_counter()
    # on a terminal, a run longer than half a second shows its sim time (erased when done)
    with progress(sc.duration, sc.name, quiet=args.quiet) as bar:
        result = simulate(sc, progress=bar.update_to)
    t_sim = time.perf_counter() - t0
    n_msgs = 0
    if args.output:
        from drillstring_sim.bag.result_bag import write_result_bag

        with progress(sc.duration, f"{sc.name}: writing {args.output}", quiet=args.quiet) as bar:
            n_msgs = write_result_bag(result, args.output, namespace=args.namespace,
                                      progress=bar.update_to)
    if args.plot:
        from drillstring_sim.plotting import save_overview

        save_overview(result, args.plot)
    # Short runs get windows that fit (10 s final average, 20 s severity window by default).
    summary = metrics.summary(
        result,
        t_from=min(_t_from(sc), sc.duration),
        final_window_s=min(10.0, sc.duration / 2),
        severity_window_s=min(20.0, sc.duration / 2),
    )
    if args.json:
        print(json.dumps({"scenario": sc.name, "sim_seconds": t_sim, **summary.as_dict()}))
    elif not args.quiet:
        print(f"{sc.name}: {sc.duration:g} s simulated in {t_sim:.2f} s "
              f"({sc.duration / t_sim:.0f}x real time), {sc.control_mode} control")
        print(summary.format_table())
        if args.output:
            print(f"bag: {args.output} ({n_msgs} messages)")
        if args.plot:
            print(f"figure: {args.plot}")
    return EXIT_OK


def _t_from(sc) -> float:
    """Settling is measured from the controller's switch-on, when there is one."""
    bps = sc.controller.breakpoints()
    return bps[0] if bps else 0.0


def _check_writable(path: str) -> None:
    """Fail before a long run, not after it, if the output cannot be written."""
    import os
    from pathlib import Path

    d = Path(path).resolve().parent
    if not d.is_dir():
        raise OSError(f"cannot write {path!r}: directory {str(d)!r} does not exist")
    if not os.access(d, os.W_OK):
        raise OSError(f"cannot write {path!r}: directory {str(d)!r} is not writable")


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(PROG, _run, build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
