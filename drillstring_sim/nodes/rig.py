"""Run the rig: plant and controller as separate ROS 2 processes, playing a scenario.

Starts the recorder (when ``-o`` is given; ``drillstring-record``), the controller
(``drillstring-controller``) and the plant (``drillstring-plant``), passes them the
scenario's parameters in one generated params file, plays the scenario's WOB schedule on
``wob`` and the controller switch-on on ``controller/enable``, and stops every node when the
plant reaches the scenario's end. Exit status 0 if every node succeeded, 1 otherwise, 2 for
a bad scenario or arguments.

On a terminal (and without ``-q``) a progress bar shows the sim time the launcher last heard
of (a sample; in lockstep the plant's ``/diagnostics``, once a node second), its speed against real time and the time left. Ctrl-C or SIGTERM stops
every node (the recorder closes its bag, which keeps what was recorded), says "interrupted"
and what the bag holds, and exits 0 when every node stopped cleanly (the nodes' row of the
exit-status table in ``drillstring_common.cli``).

In lockstep (the default) the launcher is a lockstep peer of the plant that reads no sample:
when the plant holds at t_k for its ack (``lockstep/hold``: the first sample, and the one
before each event's; the plant holds only once it has the command for t_k, so a controller
switch cannot reach that command) it publishes the events due at t_k+1, waits until their
readers have them, then acks on ``lockstep/ack`` every sample up to the one before the next
event's. Between events the plant waits for the controller alone, and each step is one round
trip between two processes; the plant and the controller poll for their answer for up to
``--poll-us`` before they sleep. The plant records the run (``drillstring-plant
--save-result``) for the launcher's summary, figure and ``--save-result``. The run reproduces
``drillstring-sim`` in sampled mode with the publish period as control period, number for
number.

With no arguments: the paper's Fig. 3 scenario in lockstep, writing ``out/fig3_pd.mcap``
and ``out/fig3_pd.png`` and printing the metrics summary.

SCENARIO is a scenario YAML file or a preset name (fig2_open_loop, fig3_pd, fig5_wob_steps);
a scenario whose params_file is a well preset (config/wells/*.yaml) runs the distributed
string (sampled control; its start-up drive is a law, ``speed_loop``, and ``start_law`` hands
over to the controller at ``t_on``). If the controller takes
``sensor.bit_speed_source: estimate`` (or with ``--observer``), the rig also starts
``drillstring-observer`` on the scenario's string and grid; in lockstep the controller waits
for the estimate computed from each sample, so the run is as deterministic as without it.
"""

from __future__ import annotations

import argparse
import logging
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from drillstring_common.cli import EXIT_FAILED, Stopper, run_node, startup
from drillstring_common.errors import NodeFailed, StartupError
from drillstring_common.progress import progress
from drillstring_common.ros import topics
from drillstring_common.ros.clock import TIME_MODES, check_rate
from drillstring_common.ros.node_main import add_backend_argument, ros_node
from drillstring_common.ros.qos import lossless
from drillstring_common.ros.realtime import LOCKSTEP_POLL_US, poll_seconds
from drillstring_common.ros.ros_args import RosArgs, parse_ros_args
from drillstring_common.timebase import ns_to_s, s_to_ns
from drillstring_control import registry
from drillstring_sim.nodes._live_result import LiveResult
from drillstring_sim.nodes._rig_core import EventSchedule, controller_params, write_params_file
from drillstring_sim.nodes._rig_procs import Procs
from drillstring_sim.plant_models import plant_params
from drillstring_sim.scenario import Scenario, load_scenario
from drillstring_sim.wells.config import DistributedPlantConfig

PROG = "drillstring-rig"
NODE = "drillstring_rig"
DEFAULT_SCENARIO = "fig3_pd"
#: Longest wait for the readers of a scenario event (s).
EVENT_ACK_TIMEOUT_S = 5.0
#: Longest the launcher blocks in the middleware (s): a Ctrl-C's handler runs only once the
#: wait returns, and the nodes still starting up must be stopped before they are up.
SPIN_S = 0.01


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO,
                   help="scenario file or preset name (default fig3_pd)")
    p.add_argument("-o", "--output", metavar="RUN.mcap", help="record the run (drillstring-record)")
    p.add_argument("--plot", metavar="FIG.png", help="overview figure of the run")
    p.add_argument("--time-mode", choices=TIME_MODES, default="lockstep",
                   help="default: lockstep")
    p.add_argument("--rate", type=float, default=1.0, help="sim mode: node s per wall s")
    p.add_argument("--duration", type=float, metavar="S", help="override the scenario's")
    p.add_argument("--physics-step", type=float, metavar="S", help="override the scenario's")
    p.add_argument("--namespace", default=topics.DEFAULT_NAMESPACE)
    add_backend_argument(p)
    p.add_argument("--save-result", metavar="FILE.npz",
                   help="save what the launcher received (samples, commands) as arrays")
    p.add_argument("--startup-timeout", type=float, default=30.0, metavar="S")
    p.add_argument("--poll-us", type=int, default=LOCKSTEP_POLL_US, metavar="US",
                   help="lockstep: the plant and the controller take their next message "
                   "without sleeping for up to US µs before they block (default "
                   f"{LOCKSTEP_POLL_US}; 0 = block at once)")
    p.add_argument("--plant-args", default="", metavar="'ARGS'",
                   help="more options for drillstring-plant, one string (e.g. '--busy-wait "
                   "--cpu 1' in wall mode)")
    p.add_argument("--controller-args", default="", metavar="'ARGS'",
                   help="more options for drillstring-controller, one string")
    p.add_argument("--observer", action="store_true",
                   help="also start drillstring-observer (bit_velocity_estimate) for a well "
                   "scenario; started anyway when the controller takes "
                   "sensor.bit_speed_source: estimate")
    p.add_argument("--foxglove", action="store_true",
                   help="also start drillstring-foxglove (ws://127.0.0.1:PORT, for the "
                   "Foxglove app; layout config/foxglove/rig.json)")
    p.add_argument("--foxglove-port", type=int, default=8765, metavar="PORT",
                   help="its port (default 8765; 0 picks a free one, printed)")
    p.add_argument("--console", action="store_true",
                   help="also start drillstring-console (http://127.0.0.1:PORT/)")
    p.add_argument("--console-port", type=int, default=8080, metavar="PORT",
                   help="its port (default 8080; 0 picks a free one, printed)")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no metrics summary (and no progress bar)")
    return p


def _node_args(option: str, text: str) -> list[str]:
    """``--plant-args`` / ``--controller-args`` split as a shell would."""
    try:
        return shlex.split(text)
    except ValueError as e:
        raise StartupError(f"{option} {text!r}: {e}") from None


def _scenario(args: argparse.Namespace) -> Scenario:
    sc = load_scenario(args.scenario)
    if args.duration is not None:
        sc = replace(sc, duration=args.duration)
    if args.physics_step is not None:
        sc = replace(sc, plant=replace(sc.plant, physics_step=args.physics_step))
    check_rate(args.rate)
    poll_seconds(args)
    period_ns = s_to_ns(sc.plant.publish_period)
    if s_to_ns(sc.duration) % period_ns:
        raise StartupError(f"duration = {sc.duration!r} s: must be a whole number of publish "
                           f"periods ({sc.plant.publish_period!r} s)")
    if wants_observer(sc, args.observer) and not isinstance(sc.plant, DistributedPlantConfig):
        raise StartupError(f"{sc.name}: drillstring-observer (--observer, or the controller's "
                           "sensor.bit_speed_source: estimate) needs a well preset's string "
                           "(string_model: distributed)")
    _node_args("--plant-args", args.plant_args)
    _node_args("--controller-args", args.controller_args)
    for out in (args.output, args.plot, args.save_result):
        if out:
            d = Path(out).resolve().parent
            if not d.is_dir():
                raise StartupError(f"cannot write {out!r}: directory {str(d)!r} does not exist")
    return sc


class Launcher:
    """The launcher's node: plays events, acks lockstep holds, follows the run.

    Lockstep: it reads no sample. The plant announces on ``lockstep/hold`` the samples at
    which it waits for our ack (the first, and the one before each event's); on each the
    launcher plays the events due, waits until their readers have them and acks ahead to
    the sample before the next event's. The plant's own record (``--save-result``) is the
    run's result, and ``/diagnostics`` (once a node second) moves the progress bar.

    Paced modes: it takes ``joint_states`` and ``table_torque``, plays the events due on
    each sample and collects the run itself (:attr:`live`).
    """

    def __init__(self, sc: Scenario, node: Any, lockstep: bool, log: logging.Logger) -> None:
        from drillstring_common.ros import msgs

        self.msgs, self.node, self.lockstep, self.log = msgs, node, lockstep, log
        self.schedule = EventSchedule(sc, s_to_ns(sc.plant.publish_period))
        self.end_ns = s_to_ns(sc.duration)
        self.horizon_ns = -1  # the latest sample our last ack covers
        self.t_ns = -1  # the latest node time heard of (the progress bar's)
        self.live = LiveResult(self.schedule.initial_wob)
        pub, sub = node.create_publisher, node.create_subscription
        self.pub_wob = pub(topics.WOB.name, topics.WOB.type_name, topics.WOB.qos)
        self.pub_enable = pub(topics.CONTROLLER_ENABLE.name, topics.CONTROLLER_ENABLE.type_name,
                              topics.CONTROLLER_ENABLE.qos)
        self.pub_ack = None
        if lockstep:
            self.pub_ack = pub(topics.LOCKSTEP_ACK.name, topics.LOCKSTEP_ACK.type_name,
                               topics.LOCKSTEP_ACK.qos)
            sub(topics.LOCKSTEP_HOLD.name, topics.LOCKSTEP_HOLD.type_name,
                topics.LOCKSTEP_HOLD.qos, self._on_hold)
            sub(topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.type_name, topics.DIAGNOSTICS.qos,
                lambda m: self._heard(self.msgs.to_nanoseconds(m.header.stamp)))
        else:
            # KEEP_ALL: a paced plant does not wait for us, so we queue, not lose
            sub(topics.TABLE_TORQUE.name, topics.TABLE_TORQUE.type_name,
                lossless(topics.TABLE_TORQUE.qos), lambda m: self.live.on_command(m.data))
            sub(topics.JOINT_STATES.name, topics.JOINT_STATES.type_name,
                lossless(topics.JOINT_STATES.qos), self._on_joint_states)
        self.first_ack = True
        self.unacked_events = 0
        self.pending: list[tuple[int, list]] = []
        # the WOB in force from the start is the schedule's first value: latched, so the plant
        # (which starts with it as a parameter) and a recording both hold it
        self.pub_wob.publish(msgs.Float64(data=float(self.schedule.initial_wob)))

    def _heard(self, t_ns: int) -> None:
        self.t_ns = max(self.t_ns, int(t_ns))

    def _on_joint_states(self, js: Any) -> None:
        t_ns = self.msgs.to_nanoseconds(js.header.stamp)
        self._heard(t_ns)
        self.live.on_sample(t_ns, js.name, js.position, js.velocity, js.effort,
                            wall_s=time.monotonic())
        self.pending.append((t_ns, self.schedule.due(t_ns)))

    def _on_hold(self, h: Any) -> None:
        t_ns = self.msgs.to_nanoseconds(h.stamp)
        if t_ns > self.horizon_ns:  # (a latched hold we answered already is old news)
            self._heard(t_ns)
            self.pending.append((t_ns, self.schedule.due(t_ns)))

    def service(self) -> None:
        """Play the events of the samples heard of, and ack them (lockstep), in order."""
        while self.pending:
            self._play(*self.pending.pop(0))

    def _play(self, t_ns: int, events: list) -> None:
        for ev in events:
            if ev.kind == "wob":
                self.pub_wob.publish(self.msgs.Float64(data=float(ev.value)))
                self.live.wob_from_next_sample(ev.value)
                self.log.info("t = %.3f s: WOB -> %g N", ev.t_ns / 1e9, ev.value)
            else:
                self.pub_enable.publish(self.msgs.Bool(data=bool(ev.value)))
                self.log.info("t = %.3f s: controller enabled", ev.t_ns / 1e9)
        if self.pub_ack is None:
            return
        # the plant and controller must hold the events before the next sample exists (the
        # plant holds only once it has the command for t_k: an enable cannot reach that one)
        for kind in sorted({ev.kind for ev in events}):
            pub = self.pub_wob if kind == "wob" else self.pub_enable
            if not pub.wait_for_acks(EVENT_ACK_TIMEOUT_S):
                self.unacked_events += 1
                self.log.warning("%s: not acknowledged within %g s", pub.topic,
                                 EVENT_ACK_TIMEOUT_S)
        if self.first_ack:
            self.first_ack = False
            self.pub_ack.wait_for_subscribers(1, EVENT_ACK_TIMEOUT_S)
        # acked ahead to the sample before the next event's: off the plant's round trip
        self.horizon_ns = self.schedule.ack_horizon(t_ns, self.end_ns)
        self.pub_ack.publish(self.msgs.Header(stamp=self.msgs.stamp_from_ns(self.horizon_ns),
                                              frame_id=self.node.name))


def wants_observer(sc: Scenario, asked: bool = False) -> bool:
    """Whether the rig starts drillstring-observer: asked for, or the controller reads the
    bit speed from its estimate."""
    return asked or registry.bit_speed_source(sc.controller.values()) == "estimate"


def _observer_cmd(args: argparse.Namespace, sc: Scenario, params: Path) -> list[str]:
    """The observer on the scenario's string and grid (its plant parameters in ``params``)."""
    cfg = sc.plant
    grid = (["--cell-time", repr(cfg.cell_time)] if cfg.cell_time > 0
            else ["--cells", str(cfg.cells)])
    # the controller that takes the estimate must have the first one
    wait = ["--wait-subscribers", "1"] if wants_observer(sc) else []
    return [sys.executable, "-m", "drillstring_sim.nodes.observer", str(params), *grid, *wait,
            "--namespace", args.namespace, "--backend", args.backend]


def _node_cmds(args: argparse.Namespace, sc: Scenario, params: Path, recorder: bool,
               observer: bool = False, plant_result: Path | None = None,
               ) -> tuple[list[str], list[str]]:
    """The controller's and the plant's command lines; in lockstep the plant writes the run's
    result to ``plant_result``."""
    common = ["--backend", args.backend]
    if args.time_mode == "lockstep":  # each answer comes within a round trip: poll for it
        common += ["--poll-us", str(args.poll_us)]
    ros = ["--ros-args", "--params-file", str(params), "-r", f"__ns:={args.namespace}"]
    # sim mode: the controller's clock follows the paced /clock. Lockstep: wall time, as the
    # plant's own (the law reads only the measurement stamps, and a /clock reader would take
    # one more datagram a step on the plant's critical path)
    sim_time = ["-p", "use_sim_time:=true"] if args.time_mode == "sim" else []
    # lockstep on the estimate: each measurement waits for its estimate as long as the plant
    # waits for the command (a stale estimate would make the run depend on the machine)
    wait = (["--estimate-wait", repr(args.startup_timeout)]
            if args.time_mode == "lockstep" and wants_observer(sc) else [])
    controller = [sys.executable, "-m", "drillstring_control.nodes.controller", *common, *wait,
                  *_node_args("--controller-args", args.controller_args), *ros, *sim_time]
    lockstep = args.time_mode == "lockstep"
    plant = [sys.executable, "-m", "drillstring_sim.nodes.plant", *common,
             "--time-mode", args.time_mode, "--rate", repr(args.rate),
             "--duration", repr(sc.duration),
             "--lockstep-peers", "1" if lockstep else "0",
             *(["--save-result", str(plant_result)] if lockstep and plant_result else []),
             # controller (+ the launcher in the paced modes, + recorder, + observer)
             "--wait-subscribers", str(1 + int(not lockstep) + int(recorder) + int(observer)),
             "--wait-timeout", repr(args.startup_timeout),
             *_node_args("--plant-args", args.plant_args), *ros]
    return controller, plant


def _run(args: argparse.Namespace, ra: RosArgs, stopper: Stopper) -> int:
    sc = startup(lambda: _scenario(args))
    with ros_node(args, ra, stopper, NODE, args.namespace) as node:
        log = node.get_logger()
        startup(lambda: node.declare_parameters([]))
        return _launch(args, sc, node, stopper, log)


def _launch(args: argparse.Namespace, sc: Scenario, node: Any, stopper: Stopper,
            log: logging.Logger) -> int:
    transport = node.transport
    bar = progress(sc.duration, f"{sc.name} ({args.time_mode})", quiet=args.quiet,
                   loggers=(log,))
    procs = Procs(log, stopper, echo=bar.write if bar.active else None)
    tmp = tempfile.TemporaryDirectory(prefix="drillstring-rig-")
    t_start = time.monotonic()
    try:
        launcher = Launcher(sc, node, args.time_mode == "lockstep", log)
        sched = launcher.schedule
        plant_p = {**plant_params(sc.plant), "wob": sched.initial_wob}
        ctrl_p = controller_params(sc.controller, t_on=sched.controller_t_on)
        params = write_params_file(Path(tmp.name) / "rig_params.yaml", plant_p, ctrl_p,
                                   args.namespace)
        recording = False
        if args.output:
            recording = procs.start_recorder(args.output, args.namespace, args.startup_timeout)
        observer = wants_observer(sc, args.observer)
        lockstep = args.time_mode == "lockstep"
        plant_result = Path(tmp.name) / "plant_result.npz"
        controller_cmd, plant_cmd = _node_cmds(args, sc, params, recording, observer,
                                               plant_result)
        if not stopper.stopped:  # (stopped while the recorder started: start no more)
            for view in ("foxglove", "console"):
                if getattr(args, view):  # live views: beside the nodes, not lockstep peers
                    procs.start_view(view, args.namespace, args.backend,
                                     getattr(args, f"{view}_port"))
            procs.start("controller", controller_cmd)
            if observer:  # a lockstep peer in effect: the controller waits for its estimate
                procs.start("observer", _observer_cmd(args, sc, params),
                            stdout=subprocess.DEVNULL)
            procs.start("plant", plant_cmd)
            log.info("%s: %g s, %s mode%s, physics step %g s, publish period %g s", sc.name,
                     sc.duration, args.time_mode,
                     f" x{args.rate:g}" if args.time_mode == "sim" else "",
                     sc.plant.physics_step, sc.plant.publish_period)
        while not stopper.stopped and procs.running("plant"):
            transport.spin_once(SPIN_S)
            launcher.service()
            if launcher.t_ns >= 0:  # where the run is: the latest node time heard of
                bar.update_to(ns_to_s(launcher.t_ns))
            if procs.failed_early(exclude="plant"):
                break
        if not procs.running("plant"):  # (a plant still running sends on: stop it first)
            while transport.spin_once(0.1):  # what is still queued, the last command included
                launcher.service()
        bar.close()
        ok = procs.stop_all()
        live = launcher.live
        if lockstep:  # the plant's record of the run (written as it stopped)
            live = _plant_record(plant_result, log, ran=launcher.t_ns >= 0)
    finally:
        bar.close()
        procs.kill_all()
        tmp.cleanup()
    n = len(live)
    expected = s_to_ns(sc.duration) // s_to_ns(sc.plant.publish_period) + 1
    # the stepping rate: from the first sample to the last (lockstep: as the plant sent them;
    # otherwise as the launcher received them); process start-up and discovery are in the
    # "in all" figure
    steps, t_run = n - 1, live.stepping_s
    log.info("%d of %d samples; stepping %.2f s (%.0f steps/s, first sample to last), %.1f s "
             "in all", n, expected, t_run, steps / t_run if n > 1 and t_run > 0 else 0.0,
             time.monotonic() - t_start)
    if stopper.stopped:
        log.info("interrupted%s at t = %.2f s: %s%s", f" by {stopper.signal}" if stopper.signal
                 else "", ns_to_s(live.t_ns[-1]) if n else 0.0,
                 "every node stopped" if ok else "not every node stopped cleanly",
                 f"; {_bag_holds(args.output, args.namespace)}" if recording else "")
        return 0 if ok else EXIT_FAILED
    if n != expected:
        if lockstep:  # the plant's own record: every sample it published
            log.error("the plant published %d samples, expected %d", n, expected)
            ok = False
        else:  # a paced plant does not wait for a slow launcher
            log.warning("received %d of %d samples (the launcher fell behind the plant)", n,
                        expected)
    if args.save_result and n:
        live.save_npz(args.save_result)
    _report(args, sc, live, recording and ok, log)
    return 0 if ok else EXIT_FAILED


def _plant_record(path: Path, log: logging.Logger, ran: bool) -> LiveResult:
    """The lockstep plant's record of the run; empty (and said so, if the plant ``ran``: we
    heard of a sample) when it wrote none."""
    try:
        return LiveResult.load_npz(path)
    except (OSError, ValueError, NodeFailed) as e:
        if ran:
            log.warning("no record of the run from the plant (%s)", e)
        return LiveResult(0.0)


def _bag_holds(path: str, namespace: str) -> str:
    """What an interrupted run's bag holds, in a few words (it is closed by now)."""
    from drillstring_sim.bag.reader import open_bag

    try:
        info = open_bag(path)
    except (OSError, ValueError) as e:  # not written (stopped before it began), or unreadable
        return f"{path}: {e}"
    js = info.counts.get(topics.JOINT_STATES.resolve(namespace), 0)
    return (f"{path} holds {info.message_count} messages, {js} samples over "
            f"{ns_to_s(info.duration_ns):.2f} s")


def _report(args: argparse.Namespace, sc: Scenario, live: LiveResult, from_bag: bool,
            log: logging.Logger) -> None:
    """Figure and metrics: from the bag (the recording) when there is one, else from ``live``."""
    if not (args.plot or not args.quiet) or not len(live):
        return
    from drillstring_sim import metrics

    if from_bag:
        from drillstring_sim.bag.to_result import result_from_bag

        # the bag does not know the controller's reference: the scenario does
        result = replace(result_from_bag(args.output, namespace=args.namespace),
                         vd=sc.controller.reference)
        source = args.output
    else:
        result = live.result(vd=sc.controller.reference, meta={"scenario": sc.name})
        source = "what the launcher received"
    if args.plot:
        from drillstring_sim.plotting import save_overview

        save_overview(result, args.plot)
        print(f"figure: {args.plot} (from {source})")
    if not args.quiet:
        bps = sc.controller.breakpoints()
        t_from = min(bps[0] if bps else 0.0, sc.duration)
        s = metrics.summary(result, t_from=t_from, final_window_s=min(10.0, sc.duration / 2),
                            severity_window_s=min(20.0, sc.duration / 2))
        print(f"{sc.name}: {sc.duration:g} s, {args.time_mode} mode (metrics from {source})")
        print(s.format_table())
        if args.output and from_bag:
            print(f"bag: {args.output}")


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:  # the README's main command
        argv = [DEFAULT_SCENARIO, "-o", "out/fig3_pd.mcap", "--plot", "out/fig3_pd.png"]
        Path("out").mkdir(exist_ok=True)
    def body(stopper: Stopper) -> int:
        ra = startup(lambda: parse_ros_args(argv))
        return _run(build_parser().parse_args(ra.rest), ra, stopper)

    return run_node(PROG, body)


if __name__ == "__main__":
    sys.exit(main())
