"""Bags both ways with Jazzy's rosbag2: ours through ros2 bag, ros2 bag's through our tools."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import jazzy_env
import numpy as np
import pytest
from node_procs import node_env

from drillstring_common.ros import msgs
from drillstring_sim.bag.reader import open_bag, read_bag

pytestmark = [*jazzy_env.needs_jazzy, pytest.mark.timeout(240)]
ROOT = jazzy_env.ROOT


def run(domain, *args, timeout=120):
    p = subprocess.run([sys.executable, "-m", *args], env=node_env(domain), cwd=ROOT,
                       capture_output=True, text=True, timeout=timeout, check=False)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


def bag_info(domain, path) -> dict:
    out = jazzy_env.ros2("bag", "info", str(path), domain=domain).stdout
    counts = dict(re.findall(r"Topic: (\S+) \| Type: \S+ \| Count: (\d+)", out))
    distro = re.search(r"ROS Distro:\s+(\S+)", out)
    return {"distro": distro.group(1) if distro else None,
            "counts": {k: int(v) for k, v in counts.items()},
            "messages": int(re.search(r"Messages:\s+(\d+)", out).group(1))}


def test_ros2_bag_info_reads_every_kind_of_bag_we_write(domain, tmp_path, procs):
    offline = tmp_path / "offline.mcap"
    run(domain, "drillstring_sim.cli.sim", "fig3_pd", "--duration", "20", "-o", str(offline))
    lockstep = tmp_path / "lockstep.mcap"
    run(domain, "drillstring_sim.nodes.rig", "fig3_pd", "--duration", "5", "--backend", "dds",
        "-o", str(lockstep), "-q", timeout=180)
    live = tmp_path / "live.mcap"
    plant = procs.rig(domain, "plant", "drillstring_sim.nodes.plant", "--backend", "dds",
                      "--time-mode", "wall", "--ros-args", "--params-file",
                      str(ROOT / "config" / "paper.yaml"))
    rec = procs.rig(domain, "recorder", "drillstring_sim.nodes.recorder", "-o", str(live),
                    "--backend", "dds")
    time.sleep(4)
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    killed = tmp_path / "killed.mcap"
    rec2 = procs.rig(domain, "recorder2", "drillstring_sim.nodes.recorder", "-o", str(killed),
                     "--backend", "dds")
    time.sleep(4)
    rec2.kill()  # SIGKILL: no summary, no rosbag2 record
    plant.stop()
    repaired = tmp_path / "repaired.mcap"
    run(domain, "drillstring_sim.bag.cli", "repair", str(killed), "-o", str(repaired))
    interrupted = tmp_path / "interrupted.mcap"  # a lockstep rig stopped by SIGTERM
    log = tmp_path / "rig.err"
    rig = subprocess.Popen([sys.executable, "-m", "drillstring_sim.nodes.rig", "fig3_pd",
                            "--duration", "600", "--backend", "dds", "-q", "-o",
                            str(interrupted)], env=node_env(domain), cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=log.open("w"))
    try:
        deadline = time.monotonic() + 90
        while "drillstring_plant]: " not in log.read_text() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(2)  # a couple of seconds of lockstep
        rig.send_signal(signal.SIGTERM)
        assert rig.wait(timeout=30) == 0, log.read_text()
    finally:
        if rig.poll() is None:
            rig.kill()
            rig.wait()
    assert "interrupted by SIGTERM" in log.read_text()

    def check(path):
        info = bag_info(domain, path)
        ours = open_bag(path)
        assert info["distro"] == "jazzy", path
        assert info["counts"] == ours.counts and info["messages"] == sum(ours.counts.values())
        assert info["messages"] > 100, path
        # and ros2 bag play opens and plays it (a second of it, fast)
        played = jazzy_env.ros2("bag", "play", str(path), "--playback-duration", "1",
                                "--rate", "10", domain=domain, timeout=60)
        assert "Exception" not in played.stderr + played.stdout, played.stderr

    # two bags at a time (each check is two ros2 CLI start-ups); map re-raises a failure
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(check, (offline, lockstep, live, repaired, interrupted)))


def test_ros2_bag_play_into_a_fresh_controller_reproduces_the_commands(domain, tmp_path, procs,
                                                                      watch):
    from drillstring_common.ros import qos
    from drillstring_sim.nodes._rig_core import controller_params, write_params_file
    from drillstring_sim.plant_config import plant_params
    from drillstring_sim.scenario import load_scenario

    bag = tmp_path / "sim.mcap"
    run(domain, "drillstring_sim.cli.sim", "fig3_pd", "--duration", "40", "--control-mode",
        "sampled", "-o", str(bag))
    sc = load_scenario("fig3_pd")
    params = write_params_file(tmp_path / "p.yaml", plant_params(sc.plant),
                               controller_params(sc.controller), "/ctl")
    ctl = procs.rig(domain, "controller", "drillstring_control.nodes.controller", "--backend",
                    "dds", "--ros-args", "--params-file", str(params), "-r", "__ns:=/ctl")
    # controller/state carries the stamp of the measurement each command was computed from; a
    # table_torque subscriber stands in for the plant (the controller waits for one)
    watch.subscribe("/ctl/table_torque", "std_msgs/msg/Float64", qos.DEFAULT)
    got = watch.subscribe("/ctl/controller/state", "std_msgs/msg/Float64MultiArray",
                          qos.QosProfile("keep_all", 1, "reliable", "volatile"))
    time.sleep(2)
    # 30..35 s of the bag (the PD law switches on at 33 s), played at twice its speed
    jazzy_env.ros2("bag", "play", str(bag), "--topics", "/drillstring/joint_states",
                   "--remap", "/drillstring/joint_states:=/ctl/joint_states",
                   "--start-offset", "30", "--playback-duration", "5", "--rate", "2",
                   "--delay", "2",  # its publisher matches the controller before it plays
                   domain=domain, timeout=60)
    want = {m.log_time_ns: msgs.decode(m.type_name, m.data).data
            for m in read_bag(bag, "/drillstring/table_torque") if 30e9 <= m.log_time_ns <= 35e9}
    try:
        watch.until(lambda: len(got) >= 0.95 * len(want), 15, f"{len(want)} commands")
    except AssertionError as e:
        raise AssertionError(f"{e}; got {len(got)}; controller: {ctl.output()}") from None
    time.sleep(0.5)
    commands = {round(m.data[0] * 1e9): m.data[4] for m in got}
    assert len(commands) >= 0.95 * len(want) and set(commands) <= set(want)
    for t, u in commands.items():  # the recorded command for that very sample
        assert u == pytest.approx(want[t], rel=1e-12, abs=1e-9), t
    assert len({u for u in commands.values()}) > 10 and max(commands) >= 34.9e9


@pytest.mark.parametrize("sim_time", [["--clock", "sim"], ["--ros-args", "-p",
                                                           "use_sim_time:=true"]],
                         ids=["clock-sim", "use_sim_time"])
def test_ros2_bag_play_clock_drives_the_recorder_in_sim_time(domain, tmp_path, procs,
                                                             sim_time):
    bag = tmp_path / "sim.mcap"
    run(domain, "drillstring_sim.cli.sim", "fig3_pd", "--duration", "30", "-o", str(bag))
    out = tmp_path / "again.mcap"
    rec = procs.rig(domain, "recorder", "drillstring_sim.nodes.recorder", "-o", str(out),
                    "--backend", "dds", "joint_states", "/clock", *sim_time)
    time.sleep(2)
    jazzy_env.ros2("bag", "play", str(bag), "--clock", "100", "--start-offset", "10",
                   "--playback-duration", "4", "--delay", "1", domain=domain, timeout=60)
    time.sleep(1)
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    js = [m for m in read_bag(out, "/drillstring/joint_states")]
    assert len(js) > 300
    # log times are the played /clock (the bag's sim time, 10..14 s), not the wall clock:
    # each message gets the /clock sent last before it (100 Hz: within 10 ms of its stamp,
    # but for the player's first burst before its clock catches up)
    stamps = [msgs.to_nanoseconds(msgs.decode(m.type_name, m.data).header.stamp) for m in js]
    lag = np.array([m.log_time_ns for m in js]) - np.array(stamps)
    assert 9.9e9 <= js[0].log_time_ns and js[-1].log_time_ns <= 14.1e9
    assert np.all(np.diff([m.log_time_ns for m in js]) >= 0)
    # ... but for the player's first sample: under load it can reach the recorder only after
    # the samples played after it (its lag then equals --delay: 1.0 s here, 3.0 s with
    # --delay 3, seen 1 run in 15 and 3 in 10 with a CPU hog beside), and a sample arriving
    # after later ones were written is logged at the /clock of its arrival, never before it
    first = int(np.argmin(stamps))
    assert lag[first] >= -20_000_000
    rest = np.delete(lag, first)
    assert np.mean(np.abs(rest) <= 20_000_000) >= 0.9 and np.max(np.abs(rest)) <= 300_000_000


def test_our_tools_take_a_ros2_bag_record_directory(domain, tmp_path, procs):
    plant = procs.rig(domain, "plant", "drillstring_sim.nodes.plant", "--backend", "dds",
                      "--time-mode", "wall", "--ros-args", "--params-file",
                      str(ROOT / "config" / "paper.yaml"))
    time.sleep(1.5)
    rec = procs.ros2(domain, "rosbag", "bag", "record", "-a", "-o", str(tmp_path / "rb"))
    time.sleep(6)
    assert rec.stop(signal.SIGINT) == 0, rec.output()
    plant.stop()
    d = tmp_path / "rb"
    assert (d / "metadata.yaml").is_file()
    info = run(domain, "drillstring_sim.bag.cli", "info", str(d)).stdout
    assert "/drillstring/joint_states" in info
    m = json.loads(run(domain, "drillstring_sim.bag.cli", "metrics", str(d), "--json").stdout)
    # nobody published a WOB: it comes from the plant's /diagnostics, and the output says so
    assert m["samples"] > 200 and "/diagnostics" in m["wob_source"]
    run(domain, "drillstring_sim.bag.cli", "export", str(d), "--csv", str(tmp_path / "csv"))
    assert (tmp_path / "csv").is_dir() and any((tmp_path / "csv").iterdir())
    run(domain, "drillstring_sim.cli.plot", str(d), "-o", str(tmp_path / "fig.png"))
    assert (tmp_path / "fig.png").stat().st_size > 10_000
    p = run(domain, "drillstring_sim.nodes.replay", str(d), "--rate", "5", "--topics",
            "/drillstring/bit_velocity", timeout=60)
    assert re.search(r"published \d+ messages", p.stderr), p.stderr
