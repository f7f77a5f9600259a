"""drillstring-observer as a process, fed joint_states and WOB by a raw Cyclone DDS peer.

The peer plays 6 s of the offline plant of ``test_observer_core`` (Well B with a torque sub,
coarse grid) one sample at a time, and reads ``bit_velocity_estimate`` back after each: the
node's estimates are the offline core's, float for float, with the WOB it was sent. A bad
sample gets no estimate and the node keeps going; SIGTERM stops it with status 0.
"""

import signal
import subprocess
import sys

import pytest
from cyclonedds.util import duration
from dds_peer import RAW_LOOPBACK, RawFloat64, RawHeader, RawJointState, RawTime, raw_qos
from test_observer_core import CELL_TIME, WELL, WOB, observer, plant_samples

from drillstring_common.timebase import ns_to_s, ns_to_stamp, s_to_ns
from drillstring_sim.nodes._observer_core import ObserverCore

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]
N_SAMPLES = 600  # 6 s: the bit breaks free at about 4.5 s and slips at up to 24 rad/s


def _msg(t_ns, names, velocity, effort) -> RawJointState:
    sec, nanosec = ns_to_stamp(t_ns)
    return RawJointState(header=RawHeader(stamp=RawTime(sec, nanosec)), name=list(names),
                         position=[0.0] * len(names), velocity=list(velocity),
                         effort=list(effort))


def test_bad_preset_is_exit_2_before_any_dds(tmp_path):
    bad = tmp_path / "well.yaml"
    bad.write_text("/**/drillstring_plant:\n  ros__parameters:\n    string_model: lumped\n")
    r = subprocess.run([sys.executable, "-m", "drillstring_sim.nodes.observer", str(bad)],
                       check=False, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.startswith("drillstring-observer: error: ") and "not 'distributed'" in r.stderr


def test_node_estimates_equal_the_offline_core(nodes, domain, h):
    from cyclonedds.domain import Domain, DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    node = nodes(domain, "observer", "drillstring_sim.nodes.observer", str(WELL),
                 "--cell-time", str(CELL_TIME), "--backend", "dds")
    _dom = Domain(domain, RAW_LOOPBACK)
    dp = DomainParticipant(domain)
    js_w = DataWriter(dp, Topic(dp, "rt/drillstring/joint_states", RawJointState),
                      raw_qos(keep_all=True))
    wob_w = DataWriter(dp, Topic(dp, "rt/drillstring/wob", RawFloat64),
                       raw_qos(depth=1, transient_local=True))
    est_r = DataReader(dp, Topic(dp, "rt/drillstring/bit_velocity_estimate", RawFloat64),
                       raw_qos(keep_all=True))
    samples = plant_samples(N_SAMPLES)
    h.wait_for(lambda: "ready" in node.output() or node.proc.poll() is not None, 60, "ready")
    assert node.proc.poll() is None, node.output()
    h.wait_for(lambda: js_w.get_matched_subscriptions() and wob_w.get_matched_subscriptions()
               and est_r.get_matched_publications(), 30, "the node's endpoints")
    wob_w.write(RawFloat64(WOB))
    wob_w.wait_for_acks(duration(seconds=10))  # in the node's reader before any sample

    got: list[float] = []

    def take() -> bool:
        got.extend(m.data for m in est_r.take(N=100) if hasattr(m, "data"))
        return True

    offline = ObserverCore(observer(wob=0.0))  # the preset's WOB (0) until the message
    offline.on_wob(WOB)
    want = []
    for k, s in enumerate(samples):
        t_ns = s_to_ns(s.t)
        js_w.write(_msg(t_ns, s.joint_names, s.velocity, s.effort))
        want.append(offline.on_joint_state(ns_to_s(t_ns), s.joint_names, s.velocity,
                                           s.effort).bit_speed)
        h.wait_for(lambda k=k: take() and len(got) > k, 10, f"estimate {k}", poll=0.001)
    assert got == want
    assert max(abs(v) for v in want) > 10.0  # the bit slips: the floats say something

    # a sample without the torque sub: rejected, no estimate, the node lives on
    s = samples[-1]
    js_w.write(_msg(s_to_ns(s.t + 0.01), s.joint_names[:1], s.velocity[:1], s.effort[:1]))
    js_w.write(_msg(s_to_ns(s.t + 0.02), s.joint_names, s.velocity, s.effort))
    h.wait_for(lambda: take() and len(got) > len(want), 10, "the estimate after a bad sample")
    assert len(got) == len(want) + 1
    assert node.stop(signal.SIGTERM) == 0
    out = node.output()
    assert "joint_states rejected" in out and "rejected_joint_states 1" in out, out
    assert f"estimates {N_SAMPLES + 1}" in out and "wob_messages 1" in out, out
