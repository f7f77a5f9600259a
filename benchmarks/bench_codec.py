"""Benchmark: the transports' codec (rosbags' serialisers, msgs classes kept) and the bulk encoder.

Side by side in one run, for every message type the rig sends, µs per message for three
paths, each given the values the rig has at hand (a plant sample of the 500 s Fig. 3 run):

* ``ours``: build the :mod:`drillstring_common.ros.msgs` object as the node does, then
  :func:`drillstring_common.ros.codec.encode` (what the DDS and rclpy backends call: rosbags'
  generated serialiser of the project's type store, after :func:`codec.to_rosbags`); decode
  with :func:`codec.decode` (rosbags' deserialiser, then :func:`codec.from_rosbags` back to the
  msgs classes);
* ``rosbags``: build rosbags' own message objects (``get_typestore(Stores.ROS2_JAZZY)``, float
  sequences as numpy arrays, as its serializer requires), then ``serialize_cdr``; decode with
  ``deserialize_cdr``;
* ``cyclonedds``: build the same :mod:`msgs` object, then its ``IdlStruct.serialize`` (XCDR1,
  little endian); decode with the class's ``deserialize`` (what :func:`msgs.encode` /
  :func:`msgs.decode`, the tests' reference, run).

Columns: build (the message objects alone), encode (serialize a built object), build+encode
(what a publisher pays), decode. ``ours`` differs from ``rosbags`` by the conversions that keep
the msgs classes on the node side; those are also timed alone (``to_rosbags`` of a built
message, ``from_rosbags`` of a decoded one), per message and per cycle. The rig's 10 ms cycle
then costs, per backend, the plant's
JointState and two Float64 out and one Float64 in, the controller's JointState in and Float64
and Float64MultiArray out; the measurement-to-command path is JointState encode + decode and
Float64 encode + decode.

Bulk: the 50001 JointStates of the 500 s offline run, encoded by
:class:`codec.JointStateLayout` in the blocks of ``write_result_bag`` against loops of
``serialize_cdr`` (message objects built from the rows), of ``codec.encode`` and of cyclonedds.

Before timing, every path is checked to give identical bytes (and equal decoded values) on the
rig's messages, on ``--random`` seeded random messages per type (other lengths, alignments,
non-ASCII strings, NaN, infinities, negative stamps; big-endian input to every decoder) and on
the 50001 bulk rows; a difference stops the benchmark with the message that differs.

Run by hand: ``python benchmarks/bench_codec.py [--repeats 7] [--random 300] [--json]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import random
import statistics
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from cyclonedds.idl._support import Endianness
from rosbags.typesys import Stores, get_typestore

from drillstring_common.ros import codec, msgs, typesupport
from drillstring_common.timebase import ns_to_stamp, s_to_ns, s_to_ns_array
from drillstring_sim.bag.result_bag import BLOCK_ROWS
from drillstring_sim.joint_states import efforts, efforts_array, joint_state
from drillstring_sim.nodes._plant_node_core import Diagnostics, PlantNodeCore
from drillstring_sim.plant_config import PlantConfig
from drillstring_sim.scenario import load_scenario
from drillstring_sim.simulate import simulate

STORE = get_typestore(Stores.ROS2_JAZZY)
R = STORE.types
JS, F64, F64MA = "sensor_msgs/msg/JointState", "std_msgs/msg/Float64", "std_msgs/msg/Float64MultiArray"
CLOCK, DIAG = "rosgraph_msgs/msg/Clock", "diagnostic_msgs/msg/DiagnosticArray"
TYPES = (JS, F64, F64MA, CLOCK, DIAG)
PATHS = ("ours", "rosbags", "cyclonedds")
STATE_LABEL = "stamp,reference,feedback,error,command,enabled"  # the controller's layout label


# --- the message builders: values as the rig holds them -> each library's message object -----
# values: JS (t_ns, names, position, velocity, effort); F64 float; F64MA (label, data);
# CLOCK t_ns; DIAG (t_ns, Diagnostics)


def ours_build(type_name: str, v):
    """A :mod:`msgs` object, built as the rig's nodes build it."""
    m = msgs
    if type_name == JS:
        return joint_state(*v)
    if type_name == F64:
        return m.Float64(data=v)
    if type_name == F64MA:
        label, data = v
        layout = m.MultiArrayLayout(dim=[m.MultiArrayDimension(label=label, size=len(data),
                                                               stride=len(data))], data_offset=0)
        return m.Float64MultiArray(layout=layout, data=list(data))
    if type_name == CLOCK:
        return m.Clock(clock=m.stamp_from_ns(v))
    t_ns, d = v
    status = m.DiagnosticStatus(level=d.level, name=d.name, message=d.message,
                                hardware_id=d.hardware_id,
                                values=[m.KeyValue(key=k, value=x) for k, x in d.values])
    return m.DiagnosticArray(header=m.Header(stamp=m.stamp_from_ns(t_ns), frame_id=""),
                             status=[status])


def _rtime(t_ns: int):
    sec, nanosec = ns_to_stamp(t_ns)
    return R["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def rosbags_build(type_name: str, v):
    """The same message as a rosbags object (float64 sequences must be numpy arrays)."""
    if type_name == JS:
        t_ns, names, pos, vel, eff = v
        f = np.float64
        return R[JS](header=R["std_msgs/msg/Header"](stamp=_rtime(t_ns), frame_id=""),
                     name=list(names), position=np.asarray(pos, dtype=f),
                     velocity=np.asarray(vel, dtype=f), effort=np.asarray(eff, dtype=f))
    if type_name == F64:
        return R[F64](data=v)
    if type_name == F64MA:
        label, data = v
        dim = R["std_msgs/msg/MultiArrayDimension"](label=label, size=len(data), stride=len(data))
        layout = R["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        return R[F64MA](layout=layout, data=np.asarray(data, dtype=np.float64))
    if type_name == CLOCK:
        return R[CLOCK](clock=_rtime(v))
    t_ns, d = v
    kv = R["diagnostic_msgs/msg/KeyValue"]
    status = R["diagnostic_msgs/msg/DiagnosticStatus"](
        level=d.level, name=d.name, message=d.message, hardware_id=d.hardware_id,
        values=[kv(key=k, value=x) for k, x in d.values])
    return R[DIAG](header=R["std_msgs/msg/Header"](stamp=_rtime(t_ns), frame_id=""),
                   status=[status])


def cdds_encode(msg) -> bytes:
    return msg.serialize(use_version_2=False, endianness=Endianness.Little)


ENCODERS: dict[str, Callable] = {
    "ours": codec.encode,
    "rosbags": lambda m, t: bytes(STORE.serialize_cdr(m, t)),
    "cyclonedds": cdds_encode,
}
BUILDERS = {"ours": ours_build, "rosbags": rosbags_build, "cyclonedds": ours_build}


def encode(path: str, type_name: str, msg) -> bytes:
    return ENCODERS[path](msg, type_name) if path == "rosbags" else ENCODERS[path](msg)


def decode(path: str, type_name: str, data: bytes):
    if path == "ours":
        return codec.decode(type_name, data)
    if path == "rosbags":
        return STORE.deserialize_cdr(data, type_name)
    return msgs.message_class(type_name).deserialize(data)


def norm(x):
    """A message as nested tuples, floats as their 8 bytes (NaN and -0.0 compare exactly)."""
    if dataclasses.is_dataclass(x):
        return tuple((f.name, norm(getattr(x, f.name))) for f in dataclasses.fields(x)
                     # rosbags keeps __msgtype__ and the .msg constants (upper case) as fields
                     if not f.name.startswith("__") and not f.name.isupper())
    if isinstance(x, np.ndarray):
        return tuple(norm(e) for e in x.tolist())
    if isinstance(x, (list, tuple)):
        return tuple(norm(e) for e in x)
    if isinstance(x, float):
        return struct.pack("<d", x)
    if isinstance(x, np.integer):
        return int(x)
    return x


# --- identity checks ----------------------------------------------------------------------


def check_one(type_name: str, values) -> int:
    """Assert all paths encode ``values`` to the same bytes and decode them (both byte orders)
    to the same message; returns the byte count."""
    built = {p: BUILDERS[p](type_name, values) for p in PATHS}
    data = {p: encode(p, type_name, built[p]) for p in PATHS}
    assert data["ours"] == data["rosbags"] == data["cyclonedds"], (
        f"{type_name} {values!r}: bytes differ:\n"
        + "\n".join(f"  {p}: {d.hex()}" for p, d in data.items()))
    want = norm(built["ours"])
    big = bytes(STORE.serialize_cdr(built["rosbags"], type_name, little_endian=False))
    for raw, order in ((data["ours"], "little"), (big, "big")):
        for p in PATHS:
            got = norm(decode(p, type_name, raw))
            assert got == want, f"{type_name} {values!r}: {p} decodes {order}-endian data to {got}"
    return len(data["ours"])


def _text(rng: random.Random) -> str:
    return "".join(rng.choice("abcxyz_/:é→µ0") for _ in range(rng.randrange(10)))


def _double(rng: random.Random) -> float:
    special = (math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308)
    return rng.choice(special) if rng.random() < 0.2 else rng.uniform(-1e4, 1e4)


def random_values(type_name: str, rng: random.Random):
    """Values of a random message: lengths 0..6, strings 0..9 characters, any int32 stamp."""
    t_ns = rng.randrange(-(2**31), 2**31) * 10**9 + rng.randrange(10**9)
    if type_name == JS:
        return (t_ns, [_text(rng) for _ in range(rng.randrange(7))],
                *([_double(rng) for _ in range(rng.randrange(7))] for _ in range(3)))
    if type_name == F64:
        return _double(rng)
    if type_name == F64MA:
        return _text(rng), [_double(rng) for _ in range(rng.randrange(7))]
    if type_name == CLOCK:
        return t_ns
    return t_ns, Diagnostics(rng.randrange(4), _text(rng), _text(rng), _text(rng),
                             tuple((_text(rng), _text(rng)) for _ in range(rng.randrange(7))))


# --- timing ----------------------------------------------------------------------------------


def per_call_us(fn: Callable[[], object], target_s: float = 0.02) -> tuple[int, Callable]:
    """Calls per timed loop so that one loop takes about ``target_s``, and the loop itself."""
    n, t = 1, 0.0
    while t < target_s / 4:
        n *= 4
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        t = time.perf_counter() - t0
    n = max(1, int(n * target_s / t))

    def loop() -> float:
        t0 = time.perf_counter_ns()
        for _ in range(n):
            fn()
        return (time.perf_counter_ns() - t0) / n / 1e3

    return n, loop


def time_all(cases: dict[tuple, Callable], repeats: int) -> dict[tuple, float]:
    """Median µs per call of every case, the cases interleaved in each repeat."""
    loops = {k: per_call_us(fn)[1] for k, fn in cases.items()}
    samples: dict[tuple, list[float]] = {k: [] for k in cases}
    for _ in range(repeats):
        for k, loop in loops.items():
            samples[k].append(loop())
    return {k: statistics.median(v) for k, v in samples.items()}


def rig_values(result, k: int) -> dict[str, object]:
    """The values each message of the rig is built from, at sample ``k`` of an offline run."""
    t_ns = s_to_ns(float(result.t[k]))
    n = len(result.disk_names)
    core = PlantNodeCore(PlantConfig())
    d = core.diagnostics({"dropped_samples": "0", "step_lateness_max_us": "412",
                          "time_mode": "wall"})
    vel = result.velocity[k]
    state = [result.t[k], 6.0, vel[-1], 6.0 - vel[-1], result.table_torque[k], 1.0]
    return {
        JS: (t_ns, result.disk_names, result.position[k], vel,
             efforts(result.drive_torque[k], result.bit_torque[k], n)),
        F64: float(vel[0]),
        F64MA: (STATE_LABEL, [float(x) for x in state]),
        CLOCK: t_ns,
        DIAG: (t_ns, d),
    }


def bench_messages(values: dict[str, object], repeats: int) -> dict:
    cases: dict[tuple, Callable] = {}
    for tn, v in values.items():
        for p in PATHS:
            build, built = BUILDERS[p], BUILDERS[p](tn, v)
            data = encode(p, tn, built)
            cases[(tn, p, "build")] = lambda b=build, tn=tn, v=v: b(tn, v)
            if p == "rosbags":
                cases[(tn, p, "encode")] = lambda m=built, tn=tn: STORE.serialize_cdr(m, tn)
                cases[(tn, p, "build+encode")] = (
                    lambda b=build, tn=tn, v=v: STORE.serialize_cdr(b(tn, v), tn))
            else:
                enc = ENCODERS[p]
                cases[(tn, p, "encode")] = lambda e=enc, m=built: e(m)
                cases[(tn, p, "build+encode")] = lambda e=enc, b=build, tn=tn, v=v: e(b(tn, v))
            cases[(tn, p, "decode")] = lambda p=p, tn=tn, d=data: decode(p, tn, d)
            if p == "ours":  # the conversions alone (rosbags objects of the project's store)
                wire = typesupport.typestore().deserialize_cdr(data, tn)
                cases[(tn, p, "to_rosbags")] = lambda m=built: codec.to_rosbags(m)
                cases[(tn, p, "from_rosbags")] = lambda tn=tn, w=wire: codec.from_rosbags(tn, w)
    return time_all(cases, repeats)


def bench_bulk(result, repeats: int) -> dict:
    """The 500 s run's JointStates: block encoder against per-message loops."""
    names, n = result.disk_names, len(result.disk_names)
    t = np.asarray(result.t, dtype=float)
    layout = codec.JointStateLayout(names)

    def bulk() -> list[bytes]:
        out = []
        for a in range(0, len(t), BLOCK_ROWS):
            b = min(a + BLOCK_ROWS, len(t))
            out.append(layout.encode(s_to_ns_array(t[a:b]), result.position[a:b],
                                     result.velocity[a:b],
                                     efforts_array(result.drive_torque[a:b],
                                                   result.bit_torque[a:b], n)).tobytes())
        return out

    def loop(path: str) -> Callable[[], list[bytes]]:
        def run() -> list[bytes]:
            t_ns = s_to_ns_array(t).tolist()
            eff = efforts_array(result.drive_torque, result.bit_torque, n)
            pos, vel = result.position, result.velocity
            build = BUILDERS[path]
            if path == "rosbags":
                ser = STORE.serialize_cdr
                return [bytes(ser(build(JS, (t_ns[k], names, pos[k], vel[k], eff[k])), JS))
                        for k in range(len(t_ns))]
            enc = ENCODERS[path]
            return [enc(build(JS, (t_ns[k], names, pos[k], vel[k], eff[k])))
                    for k in range(len(t_ns))]
        return run

    runs = {"ours (JointStateLayout, blocks of 4096)": bulk, "ours, per message": loop("ours"),
            "rosbags serialize_cdr loop": loop("rosbags"), "cyclonedds loop": loop("cyclonedds")}
    first = {k: b"".join(fn()) for k, fn in runs.items()}
    ref = first["rosbags serialize_cdr loop"]
    for k, data in first.items():
        assert data == ref, f"bulk: {k} gives other bytes than the rosbags loop"
    seconds: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):
        for k, fn in runs.items():
            t0 = time.perf_counter()
            fn()
            seconds[k].append(time.perf_counter() - t0)
    return {"messages": len(t), "bytes": len(ref), "identical": True,
            "seconds": {k: statistics.median(v) for k, v in seconds.items()}}


# --- report --------------------------------------------------------------------------------

SHORT = {JS: "JointState (4 joints)", F64: "Float64", F64MA: "Float64MultiArray (6)",
         CLOCK: "Clock", DIAG: "DiagnosticArray (17 values)"}
#: (type, operation, count) per 10 ms cycle: plant out JS + 2 Float64, in torque; controller
#: in JS, out torque + state.
CYCLE = ((JS, "build+encode", 1), (F64, "build+encode", 3), (F64MA, "build+encode", 1),
         (JS, "decode", 1), (F64, "decode", 1))
PATH_LATENCY = ((JS, "build+encode"), (JS, "decode"), (F64, "build+encode"), (F64, "decode"))


#: The conversion inside each operation of ``ours``.
BRIDGE = {"build+encode": "to_rosbags", "decode": "from_rosbags"}


def summarise(us: dict, sizes: dict, bulk: dict) -> dict:
    cycle = {p: sum(us[(tn, p, op)] * c for tn, op, c in CYCLE) for p in PATHS}
    path = {p: sum(us[(tn, p, op)] for tn, op in PATH_LATENCY) for p in PATHS}
    bridge = sum(us[(tn, "ours", BRIDGE[op])] * c for tn, op, c in CYCLE)
    return {"us": {f"{tn}|{p}|{op}": round(v, 3) for (tn, p, op), v in us.items()},
            "bytes": sizes, "cycle_us": cycle, "path_us": path, "bridge_cycle_us": bridge,
            "bulk": bulk}


def report(s: dict, checked: int) -> None:
    us = {tuple(k.split("|")): v for k, v in s["us"].items()}
    print(f"identity: {checked} messages checked, every path the same bytes and the same "
          "decoded values (little- and big-endian input); bulk rows identical")
    print("\nµs per message (median), values of a rig sample:")
    head = f"{'type':36} {'path':11} {'build':>7} {'encode':>7} {'build+enc':>9} {'decode':>7}"
    print(head + f" {'enc ratio':>9} {'dec ratio':>9}")
    for tn in TYPES:
        for i, p in enumerate(PATHS):
            be, de = us[(tn, p, "build+encode")], us[(tn, p, "decode")]
            r_be, r_de = be / us[(tn, "ours", "build+encode")], de / us[(tn, "ours", "decode")]
            label = f"{SHORT[tn]} ({s['bytes'][tn]} B)" if i == 0 else ""
            print(f"{label:36} {p:11} {us[(tn, p, 'build')]:7.2f} {us[(tn, p, 'encode')]:7.2f} "
                  f"{be:9.2f} {de:7.2f} {r_be:8.2f}x {r_de:8.2f}x")
    print("(ratios: this path's build+encode and decode time over ours; ours is rosbags' "
          "serialisers with the conversions below)")
    print("\nthe conversions inside ours, µs per message (median):")
    print(f"{'type':36} {'to_rosbags':>10} {'from_rosbags':>12}")
    for tn in TYPES:
        print(f"{SHORT[tn]:36} {us[(tn, 'ours', 'to_rosbags')]:10.2f} "
              f"{us[(tn, 'ours', 'from_rosbags')]:12.2f}")
    c, pl = s["cycle_us"], s["path_us"]
    print("\nper 10 ms rig cycle (plant: JointState + 2 Float64 out, torque in; controller: "
          "JointState in, torque + state out):")
    for p in PATHS:
        print(f"  {p:11} {c[p]:7.1f} µs = {c[p] / 100:.2f} % of a core at 100 Hz; "
              f"measurement-to-command path {pl[p]:6.1f} µs")
    print(f"  (of ours: {s['bridge_cycle_us']:.1f} µs converting to and from the msgs classes)")
    b = s["bulk"]
    print(f"\nbulk: {b['messages']} JointStates of the 500 s run ({b['bytes'] / 1e6:.2f} MB), "
          "median s:")
    base = b["seconds"]["ours (JointStateLayout, blocks of 4096)"]
    for k, v in b["seconds"].items():
        print(f"  {k:40} {v:8.4f} s  {v / base:7.1f}x  ({v / b['messages'] * 1e6:.2f} µs/msg)")


def codec_lines() -> dict[str, int]:
    """Lines of the codec: all (codec.py and its _rosbags_plans.py), and codec.py's bulk-encoding
    section (its section comment to the next one, or to the end)."""
    from drillstring_common.ros import _rosbags_plans

    text = Path(codec.__file__).read_text().splitlines()
    marks = [i for i, line in enumerate(text) if line.startswith("# --- ")] + [len(text)]
    bulk = next((b - a for a, b in itertools.pairwise(marks) if "bulk" in text[a]), 0)
    total = len(text) + len(Path(_rosbags_plans.__file__).read_text().splitlines())
    return {"all": total, "bulk": bulk, "per_message": total - bulk}


def _than(ratio: float, other: str) -> str:
    """Ours against ``other``, whose time is ``ratio`` times ours: "2.3x faster than X",
    "1.4x slower than X" or "as fast as X" (within 5 %)."""
    if ratio >= 1.05:
        return f"{ratio:.1f}x faster than {other}"
    if ratio <= 1 / 1.05:
        return f"{1 / ratio:.1f}x slower than {other}"
    return f"as fast as {other}"


def verdict(s: dict, lines: dict[str, int]) -> str:
    """The paragraph: what the figures of this run say about the codec and the bulk encoder."""
    us = {tuple(k.split("|")): v for k, v in s["us"].items()}

    def r(tn, p, op):
        return us[(tn, p, op)] / us[(tn, "ours", op)]

    c, pl, b = s["cycle_us"], s["path_us"], s["bulk"]["seconds"]
    bridge = s["bridge_cycle_us"]
    bulk_s = b["ours (JointStateLayout, blocks of 4096)"]
    own, rb, cy = b["ours, per message"], b["rosbags serialize_cdr loop"], b["cyclonedds loop"]
    rbo = "rosbags on its own objects"
    return (
        f"Verdict: ours (rosbags' generated serialisers, msgs classes kept; {lines['per_message']}"
        f" of the codec's {lines['all']} lines) costs {c['ours']:.0f} µs per rig cycle, "
        f"{_than(c['cyclonedds'] / c['ours'], 'cyclonedds')} ({c['cyclonedds']:.0f} µs) and "
        f"{_than(c['rosbags'] / c['ours'], rbo)} ({c['rosbags']:.0f} µs); the "
        f"measurement-to-command path {pl['ours']:.0f} µs against {pl['cyclonedds']:.0f} and "
        f"{pl['rosbags']:.0f} µs. Converting to and from the msgs classes takes {bridge:.1f} µs "
        f"of the cycle ({bridge / c['ours']:.0%}). Per message ours is "
        f"{_than(r(JS, 'rosbags', 'build+encode'), rbo)} to build and encode a JointState "
        f"(whose numpy arrays the caller builds there) and "
        f"{_than(r(JS, 'rosbags', 'decode'), 'it')} to decode one, "
        f"{_than(r(F64, 'rosbags', 'build+encode'), 'it')} and "
        f"{_than(r(F64, 'rosbags', 'decode'), 'it')} on Float64; against cyclonedds it is "
        f"{_than(r(JS, 'cyclonedds', 'build+encode'), 'it')} on a JointState build+encode, "
        f"{_than(r(JS, 'cyclonedds', 'decode'), 'it')} on its decode, "
        f"{_than(r(F64MA, 'cyclonedds', 'build+encode'), 'it')} on the controller state "
        f"(Float64MultiArray) and {_than(r(DIAG, 'cyclonedds', 'build+encode'), 'it')} on "
        f"DiagnosticArray. No path takes more than {max(c.values()) / 100:.2f} % of a core at "
        f"100 Hz. The bulk encoder ({lines['bulk']} lines) "
        f"{'earns' if min(own, rb) > 5 * bulk_s else 'does not earn'} its lines (5x or more "
        f"against every per-message loop): the 50001 JointStates of a 500 s run in "
        f"{bulk_s * 1e3:.1f} ms against {own:.2f} s for a loop of codec.encode "
        f"({own / bulk_s:.0f}x), {rb:.2f} s for rosbags serialize_cdr ({rb / bulk_s:.0f}x) and "
        f"{cy:.2f} s for cyclonedds ({cy / bulk_s:.0f}x). Every path gave identical bytes."
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=7, help="timed loops per case (median)")
    p.add_argument("--bulk-repeats", type=int, default=3)
    p.add_argument("--random", type=int, default=300, help="random messages checked per type")
    p.add_argument("--json", action="store_true", help="also print the figures as one JSON line")
    args = p.parse_args(argv)

    result = simulate(load_scenario("fig3_pd"))
    values = rig_values(result, len(result.t) // 2)
    sizes = {tn: check_one(tn, v) for tn, v in values.items()}
    rng = random.Random(12)
    for tn in TYPES:
        for _ in range(args.random):
            check_one(tn, random_values(tn, rng))
    checked = len(TYPES) * (args.random + 1)
    us = bench_messages(values, args.repeats)
    bulk = bench_bulk(result, args.bulk_repeats)
    s = summarise(us, sizes, bulk)
    report(s, checked)
    lines = codec_lines()
    print("\n" + verdict(s, lines))
    if args.json:
        print(json.dumps({"codec_lines": lines, "checked_messages": checked, **s}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
