"""Stick-slip map of one controller over a grid of weight on bit and desired speed.

Every grid point is simulated from rest (the law on from t = 0), batched: all points advance
together as one array. Per point: the severity index over the last 20 s
(drillstring_sim.metrics convention; > 0.5 is marked as stick-slip in the figure), the
steady-state error vd − mean bit speed over the last 10 s, and the peak table (top-drive)
torque.

Without --scenario the string is the paper's 4-disk chain (sampled at 10 ms, rk4 at 10 ms)
under --controller with its default gains. With --scenario FILE the map runs that scenario's
string and controller: a well (a distributed string, config/wells/scenarios/*.yaml) at the
scenario's resolution, physics step and control period, for --duration (default: the
scenario's); its start_law (the well's speed loop before t_on) and WOB schedule are not
used, the grid gives each point its WOB and vd. A drive-only scenario (controller:
speed_loop, the start-up drive itself) is refused.

Examples:
  drillstring-map --controller pid --wob 5kN:60kN:12 --vd 1:12:12 -o map.png --csv map.csv
  drillstring-map --scenario config/wells/scenarios/well_b_softspeed_from_rest.yaml \
      --wob 20kN:100kN:4 --vd 4:12:4 --duration 40 -o well_map.png
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from drillstring_common.cli import EXIT_OK, run_main
from drillstring_common.errors import ConfigError
from drillstring_common.progress import progress
from drillstring_control.registry import LAWS
from drillstring_sim.maps.batch import BatchResult, map_scenario, run_batch, scenario_map
from drillstring_sim.maps.grid import parse_grid
from drillstring_sim.plant_models import model_of
from drillstring_sim.scenario import Scenario

PROG = "drillstring-map"
CSV_FIELDS = ("wob_N", "vd_rad_s", "severity", "ss_error_rad_s", "peak_torque_Nm")
#: Severity index above which a point counts as stick-slip.
STICK_SLIP_SSI = 0.5
#: Default grid points per batch, by string model. A distributed string's lanes are hundreds
#: of nodes each: batches of 32 to 72 run at one speed on Well B (890 elements), 144 are 10 %
#: slower (benchmarks/bench_map.py --scenario).
BATCH_SIZE = {"lumped": 4096, "distributed": 64}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", choices=tuple(LAWS), metavar="NAME",
                   help="control law: " + ", ".join(LAWS) + " (default pd; with --scenario, "
                   "the scenario's, and a different name is an error)")
    p.add_argument("--scenario", metavar="FILE",
                   help="map this scenario's string and controller (e.g. a well: "
                   "config/wells/scenarios/well_b_pd.yaml) instead of the 4-disk chain")
    p.add_argument("--wob", default="5kN:60kN:12", help="WOB grid START:STOP:COUNT (N, kN)")
    p.add_argument("--vd", default="1:12:12", help="desired speed grid START:STOP:COUNT, rad/s")
    p.add_argument("--duration", type=float, metavar="S",
                   help="run length, s (default 200; with --scenario, the scenario's)")
    p.add_argument("-o", "--output", metavar="MAP.png", help="heat-map figure")
    p.add_argument("--csv", metavar="MAP.csv", help="per-point table")
    p.add_argument("--batch-size", type=int, metavar="N",
                   help=f"grid points per batch (default {BATCH_SIZE['lumped']}; "
                   f"{BATCH_SIZE['distributed']} on a distributed string: its lanes are "
                   "hundreds of nodes each)")
    p.add_argument("--engine", choices=("local", "dask"), default="local",
                   help="local (default) or dask: batches go to a dask cluster")
    p.add_argument("--scheduler", metavar="ADDR",
                   help="dask scheduler address (default: a local dask cluster)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing on success (and no progress bar)")
    return p


def compute_map(controller: str, wob: np.ndarray, vd: np.ndarray, duration: float = 200.0,
                batch_size: int = 4096, engine: str = "local", scheduler: str | None = None,
                progress: Callable[[float], None] | None = None) -> BatchResult:
    """The map of ``controller`` on the 4-disk chain (:func:`map_scenario`) over the grid
    ``wob`` x ``vd``: :func:`map_grid`."""
    return map_grid(map_scenario(controller, duration), wob, vd, batch_size, engine,
                    scheduler, progress)


def map_grid(sc: Scenario, wob: np.ndarray, vd: np.ndarray, batch_size: int = 4096,
             engine: str = "local", scheduler: str | None = None,
             progress: Callable[[float], None] | None = None) -> BatchResult:
    """The map of the map scenario ``sc`` (:func:`map_scenario`, :func:`scenario_map`)
    over the grid ``wob`` x ``vd`` (lanes in row-major order: WOB outer).

    ``progress(points)``, if given, with the grid points done so far: fractional within a
    local batch (its lanes advance together), whole batches with dask.
    """
    if batch_size < 1:
        raise ConfigError(f"batch_size = {batch_size!r}: must be >= 1")
    ww, vv = np.meshgrid(wob, vd, indexing="ij")
    ww, vv = ww.ravel(), vv.ravel()
    chunks = [(ww[i:i + batch_size], vv[i:i + batch_size]) for i in range(0, ww.size, batch_size)]
    report = progress or (lambda points: None)
    if engine == "dask":
        from drillstring_sim.maps._dask import run_chunks

        parts = run_chunks(sc, chunks, scheduler, report)
    else:
        parts, done = [], 0
        for w, v in chunks:
            parts.append(run_batch(sc, w, v, lambda t, d=done, n=w.size: report(
                d + n * t / sc.duration)))
            done += w.size
    return BatchResult(*(np.concatenate([getattr(p, f) for p in parts])
                         for f in BatchResult.__dataclass_fields__))


def write_csv(res: BatchResult, path: str) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_FIELDS)
        for row in zip(res.wob, res.vd, res.severity, res.ss_error, res.peak_torque):
            w.writerow([f"{v:.17g}" for v in row])


def plot_map(res: BatchResult, wob: np.ndarray, vd: np.ndarray, title: str = "", fig=None):
    """Severity, steady-state error and peak torque as three heat-maps; returns the figure."""
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(13, 4))
    shape = (wob.size, vd.size)
    axes = fig.subplots(1, 3)
    ext = [vd[0], vd[-1], wob[0] / 1e3, wob[-1] / 1e3]
    data = [(np.minimum(res.severity, 2.0), "severity index (clipped at 2)"),
            (res.ss_error, "steady-state error vd − ω_bit (rad/s)"),
            (res.peak_torque / 1e3, "peak table torque (kN·m)")]
    for ax, (z, label) in zip(axes, data):
        im = ax.imshow(z.reshape(shape), origin="lower", aspect="auto", extent=ext)
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel("desired speed vd (rad/s)")
        ax.set_ylabel("WOB (kN)")
        if vd.size > 1 and wob.size > 1:
            ax.contour(vd, wob / 1e3, res.severity.reshape(shape), levels=[STICK_SLIP_SSI],
                       colors="w", linewidths=1.0)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _map_scenario(args: argparse.Namespace) -> tuple[Scenario, str]:
    """The map's scenario of the command line, and the label of its figure and summary."""
    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration = {args.duration!r}: must be > 0 s")
    if args.scenario is None:
        law = args.controller or "pd"
        return map_scenario(law, 200.0 if args.duration is None else args.duration), law
    sc = scenario_map(args.scenario, args.duration)
    law = sc.controller.law
    if args.controller is not None and args.controller != law:
        raise ConfigError(f"--controller {args.controller}: {args.scenario} runs {law!r} "
                          "(its gains are the scenario's); drop --controller or map a "
                          f"scenario with a {args.controller} controller")
    model = model_of(sc.plant).name
    cells = f", {sc.plant.mesh.cells} cells" if model == "distributed" else ""
    return sc, f"{law} on {sc.name.removeprefix('map_')} ({model}{cells})"


def _run(args: argparse.Namespace) -> int:
    wob = parse_grid(args.wob, "--wob")
    vd = parse_grid(args.vd, "--vd")
    sc, label = _map_scenario(args)
    batch = BATCH_SIZE[model_of(sc.plant).name] if args.batch_size is None else args.batch_size
    t0 = time.perf_counter()
    with progress(wob.size * vd.size, f"{label} map", unit="points",
                  quiet=args.quiet) as bar:
        res = map_grid(sc, wob, vd, batch, args.engine, args.scheduler,
                       progress=bar.update_to)
    elapsed = time.perf_counter() - t0
    if args.csv:
        write_csv(res, args.csv)
    if args.output:
        fig = plot_map(res, wob, vd, f"{label}: stick-slip map ({sc.duration:g} s runs)")
        fig.savefig(args.output, dpi=100)
    if not args.quiet:
        ss = int(np.sum(res.severity > STICK_SLIP_SSI))
        print(f"{label}: {res.wob.size} points ({wob.size} WOB x {vd.size} vd) of "
              f"{sc.duration:g} s in {elapsed:.2f} s; stick-slip (SSI > {STICK_SLIP_SSI}) at "
              f"{ss}; max |steady-state error| {np.max(np.abs(res.ss_error)):.3g} rad/s; "
              f"peak torque {np.max(res.peak_torque):.0f} N·m")
        for path in (args.csv, args.output):
            if path:
                print(f"wrote {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    return run_main(PROG, _run, build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
