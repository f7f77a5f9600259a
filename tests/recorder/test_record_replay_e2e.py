"""End to end: an offline ``drillstring-sim`` bag, replayed on DDS, recorded live, inspected.

1. ``drillstring-sim -o sim.mcap`` (sampled control, 100 Hz samples);
   ``drillstring-replay --clock`` republishes it; ``drillstring-record`` records it. The
   live recording must give back the same run: the same (log time, payload) sequence per
   plant topic, the same :func:`result_from_bag`, the same ``drillstring-bag metrics``, and
   ``drillstring-plot`` draws it.
2. ``drillstring-rig -o`` (lockstep; it starts the recorder as
   ``python -m drillstring_sim.nodes.recorder -o FILE --namespace NS``): in the live
   recording every command is logged at the sim time of the sample it was computed from,
   and up to the controller switch-on it is the offline sampled run, number for number.
3. Replaying the bag's joint_states into a fresh controller node
   (``python -m drillstring_control.nodes.controller``, the scenario's parameters)
   reproduces the bag's table_torque commands, sample for sample (raw DDS subscriber).
"""

from __future__ import annotations

import importlib.util
import signal
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pytest
from raw_dds import RawFloat64, Receiver, raw_qos, wait_count
from rec_helpers import child_env, recorder_args

from drillstring_sim.bag import read_bag, result_from_bag

pytestmark = [pytest.mark.dds, pytest.mark.timeout(90)]

NS = "/drillstring"
PLANT_TOPICS = [f"{NS}/{t}" for t in
                ("joint_states", "table_velocity", "bit_velocity", "table_torque", "wob")]
DURATION_S = 36.0  # covers the PD switch-on at 33 s


def run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    done = subprocess.run([*args], check=False, capture_output=True, text=True,
                          env=child_env(), timeout=timeout)
    assert done.returncode == 0, f"{args[:3]}: {done.stderr}"
    return done


def cli(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, *args]


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("e2e") / "sim.mcap"
    run(*cli("drillstring_sim.cli.sim", "fig3_pd", "--duration", str(DURATION_S),
             "--control-mode", "sampled", "--control-period", "0.01", "-q", "-o", str(path)))
    return path


def padded_equal(received: bytes, own: bytes) -> bool:
    return received[: len(own)] == own and set(received[len(own):]) <= {0}


def test_live_recording_of_a_replayed_run_is_the_same_run(procs, sim_bag, tmp_path):
    live = tmp_path / "live.mcap"
    rec = procs(recorder_args(live))
    rec.expect("ready", timeout=30)
    run(*cli("drillstring_sim.nodes.replay", str(sim_bag), "--clock", "--rate", "12",
             "--delay", "1.0"))
    assert rec.stop(signal.SIGINT) == 0, rec.stderr

    def by_topic(path):
        out = defaultdict(list)
        for m in read_bag(path, topics=PLANT_TOPICS):
            out[m.topic].append((m.log_time_ns, m.publish_time_ns, m.data))
        return out

    want, got = by_topic(sim_bag), by_topic(live)
    for topic in PLANT_TOPICS:
        assert len(got[topic]) == len(want[topic]), topic
        for (lw, pw, dw), (lg, pg, dg) in zip(want[topic], got[topic]):
            assert (lg, pg) == (lw, pw) and padded_equal(dg, dw), topic

    a, b = result_from_bag(sim_bag), result_from_bag(live)
    for field in ("t", "position", "velocity", "table_torque", "bit_torque", "wob", "mode"):
        np.testing.assert_array_equal(getattr(b, field), getattr(a, field), err_msg=field)

    m_sim = run(*cli("drillstring_sim.bag.cli", "metrics", str(sim_bag), "--t-from", "33"))
    m_live = run(*cli("drillstring_sim.bag.cli", "metrics", str(live), "--t-from", "33"))
    assert m_sim.stdout.splitlines()[1:] == m_live.stdout.splitlines()[1:]
    assert "stick phases" in m_live.stdout
    fig = tmp_path / "live.png"
    done = run(*cli("drillstring_sim.cli.plot", str(live), "-o", str(fig)))
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"figure: {fig}" in done.stdout


@pytest.mark.skipif(importlib.util.find_spec("drillstring_sim.nodes.rig") is None,
                    reason="the launcher (drillstring_sim.nodes.rig) is missing")
def test_live_lockstep_rig_recording_is_the_offline_sampled_run(sim_bag, tmp_path):
    live = tmp_path / "rig.mcap"
    done = run(*cli("drillstring_sim.nodes.rig", "fig3_pd", "--duration", str(DURATION_S),
                    "-o", str(live), "-q"), timeout=80)
    assert "clock sim" in done.stderr and "NOT ALL WRITTEN" not in done.stderr
    a, b = result_from_bag(sim_bag), result_from_bag(live)
    assert len(b.t) == len(a.t)
    # The command computed from sample k drives the plant over the next step, so the plant
    # reports it as effort[0] of sample k+1; table_torque[k] is the command *logged* at t_k.
    # Equal for every k only if each command is logged at the sim time of its sample.
    np.testing.assert_array_equal(b.drive_torque[1:], b.table_torque[:-1])
    assert len(set(b.table_torque[-200:])) > 100  # the PD law is on: commands vary
    # Up to the controller switch-on the live run is the offline run, number for number.
    # (From the switch-on on it depends on when the controller applies the enable message,
    # which is the node set's business, not the recorder's.)
    k_on = round(33.0 / 0.01)
    for field in ("t", "position", "velocity", "table_torque", "bit_torque", "wob"):
        np.testing.assert_array_equal(getattr(b, field)[:k_on], getattr(a, field)[:k_on],
                                      err_msg=field)


@pytest.mark.skipif(importlib.util.find_spec("drillstring_control.nodes.controller") is None,
                    reason="the controller node (drillstring_control.nodes.controller) is missing")
def test_replayed_joint_states_into_a_fresh_controller_reproduce_the_commands(
    raw, procs, sim_bag, tmp_path
):
    from drillstring_sim.nodes._rig_core import controller_params, write_params_file
    from drillstring_sim.plant_config import plant_params
    from drillstring_sim.scenario import load_scenario

    sc = load_scenario("fig3_pd")
    ns = "/ctrltest"  # its own namespace: nothing else on the domain talks to it
    params = write_params_file(tmp_path / "params.yaml", plant_params(sc.plant),
                               controller_params(sc.controller), ns)
    torque = Receiver(raw, f"rt{ns}/table_torque", RawFloat64, raw_qos(keep_all=True))
    ctrl = procs(cli("drillstring_control.nodes.controller", "--ros-args", "--params-file",
                     str(params), "-r", f"__ns:={ns}"))
    # its start-up log: node, parameters (t_on 33 s from the file) and subscriptions exist
    ctrl.expect_stderr(f"{ns}/drillstring_controller: PDController")
    # 30..35 s of the run (the PD law is stateless, so a fresh controller may join mid-run),
    # at 100 samples/s, so the controller's KEEP_LAST 10 reader keeps up on a loaded machine
    run(*cli("drillstring_sim.nodes.replay", str(sim_bag), "--topics", f"{NS}/joint_states",
             "--remap", f"{NS}:={ns}", "--start", "30", "--duration", "5", "--rate", "1",
             "--delay", "1.0"))
    recorded = [m for m in read_bag(sim_bag, topics=f"{NS}/table_torque")
                if 30 * 10**9 <= m.log_time_ns <= 35 * 10**9]
    wait_count(torque, len(recorded), timeout=10)
    assert ctrl.proc.poll() is None, ctrl.stderr
    from drillstring_common.ros import msgs  # decoding the bag side only

    want = np.array([msgs.decode(m.type_name, m.data).data for m in recorded])
    got = np.array([s.data for s in torque.samples()])
    assert got.shape == want.shape, (
        f"{len(got)} commands for {len(want)} samples; first {got[:3]} vs {want[:3]}, "
        f"last {got[-3:]} vs {want[-3:]}; controller: {ctrl.stderr[-1500:]}")
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    t_on = round((sc.controller.t_on - 30) / sc.plant.publish_period)  # index of 33 s
    u0 = sc.controller.values()["u0"]
    assert np.all(want[:t_on] == u0) and np.all(want[t_on:] != u0)


def test_plot_and_metrics_commands_on_an_offline_bag(sim_bag, tmp_path):
    import json

    fig = tmp_path / "sim.png"
    done = run(*cli("drillstring_sim.cli.plot", str(sim_bag), "-o", str(fig), "--metrics"))
    assert fig.stat().st_size > 10_000 and "peak table torque" in done.stdout
    doc = json.loads(run(*cli("drillstring_sim.bag.cli", "metrics", str(sim_bag), "--json")).stdout)
    assert doc["samples"] == round(DURATION_S / 0.01) + 1 and doc["duration"] == DURATION_S
    for args in (("drillstring_sim.cli.plot", str(tmp_path / "none.mcap"), "-o", str(fig)),
                 ("drillstring_sim.cli.plot", str(sim_bag), "-o", str(tmp_path / "no/x.png")),
                 ("drillstring_sim.bag.cli", "metrics", str(sim_bag), "--namespace", "/nope")):
        bad = subprocess.run(cli(*args), check=False, capture_output=True, text=True,
                             env=child_env(), timeout=60)
        assert bad.returncode == 2, args
        assert len(bad.stderr.strip().splitlines()) == 1 and ": error: " in bad.stderr
