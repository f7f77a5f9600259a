"""drillstring-foxglove against a real plant process on DDS, seen from a Foxglove protocol
client written here with the ``websockets`` package (no Foxglove library on the client side).

The client speaks the protocol by hand (serverInfo, advertise, subscribe, binary message
data and time, client advertise and client message data), decodes the CDR with
``mcap_ros2``'s decoder built from the schema text the server advertised (independent of
the project's codec) and with ``drillstring_common.ros.msgs``, publishes a WOB step and
sees the plant apply it on its /diagnostics; a NaN WOB is refused with a status message and
never reaches the plant; 20 clients at once are served while one more stalls.
"""

import asyncio
import json
import random
import re
import socket
import struct
import time

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.timeout(150)]
websockets = pytest.importorskip("websockets")
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic

from drillstring_common.ros import msgs, typesupport

SUBPROTOCOL = "foxglove.sdk.v1"  # what foxglove-sdk 0.30 serves
# this module's own ROS domain ids (the range given for this work: 170-189)
DOMAIN = random.SystemRandom().randint(170, 174)


def ready_url(proc, h, what="ready ws://") -> str:
    line = h.wait_for(lambda: next((ln for ln in proc.out.read_text().splitlines()
                                    if ln.startswith(what)), None), 60,
                      f"{proc.name} to print its ready line\n{proc.output()}")
    return line.split()[1]


@pytest.fixture
def rig(nodes, h):
    plant = nodes(DOMAIN, "plant", "drillstring_sim.nodes.plant", "--time-mode", "sim",
                  "--params-file", h.paper, "--diagnostics-period", "0.2")
    bridge = nodes(DOMAIN, "bridge", "drillstring_sim.nodes.foxglove", "--port", "0",
                   "--backlog", "64", "--diagnostics-period", "0.5")
    url = ready_url(bridge, h)
    yield plant, bridge, url
    assert bridge.stop() == 0, bridge.output()
    plant.stop()


class FoxgloveClient:
    """A minimal Foxglove WebSocket protocol client (binary opcodes by the spec)."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.info: dict = {}
        self.channels: dict[str, dict] = {}
        self.subs: dict[int, dict] = {}
        self.messages: list[tuple[str, int, bytes]] = []  # (topic, log time ns, payload)
        self.times: list[int] = []
        self.status: list[dict] = []

    @classmethod
    async def connect(cls, url: str, **kw):
        ws = await websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None, **kw)
        self = cls(ws)
        self.info = json.loads(await ws.recv())
        while not self.channels:
            m = await ws.recv()
            if isinstance(m, bytes):  # a time message may come before the advertisement
                continue
            m = json.loads(m)
            if m["op"] == "advertise":
                self.channels.update({c["topic"]: c for c in m["channels"]})
        return self

    async def subscribe(self, *topics: str) -> None:
        subs = []
        for i, t in enumerate(topics, start=len(self.subs) + 1):
            self.subs[i] = self.channels[t]
            subs.append({"id": i, "channelId": self.channels[t]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def advertise(self, chan_id: int, topic: str, schema_name: str, encoding="cdr"):
        await self.ws.send(json.dumps({"op": "advertise", "channels": [
            {"id": chan_id, "topic": topic, "encoding": encoding, "schemaName": schema_name}]}))

    async def publish(self, chan_id: int, payload: bytes) -> None:
        await self.ws.send(b"\x01" + struct.pack("<I", chan_id) + payload)

    def _take(self, m) -> None:
        if isinstance(m, str):
            j = json.loads(m)
            if j["op"] == "status":
                self.status.append(j)
        elif m[0] == 0x01:  # message data: sub id u32, log time u64, payload
            sid, log_ns = struct.unpack_from("<IQ", m, 1)
            self.messages.append((self.subs[sid]["topic"], log_ns, m[13:]))
        elif m[0] == 0x02:  # time
            self.times.append(struct.unpack_from("<Q", m, 1)[0])

    async def until(self, predicate, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate(self)
            if value:
                return value
            try:
                self._take(await asyncio.wait_for(self.ws.recv(), 0.5))
            except asyncio.TimeoutError:
                pass
        raise AssertionError(f"timed out after {timeout} s waiting for {what}; "
                             f"{len(self.messages)} messages, status {self.status[-3:]}")

    def payloads(self, topic: str) -> list[tuple[int, bytes]]:
        return [(t, p) for tp, t, p in self.messages if tp == topic]


def decoder(channel: dict):
    assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
    return generate_dynamic(channel["schemaName"], channel["schema"])[channel["schemaName"]]


def plant_diag(decoded) -> dict[str, str] | None:
    for st in decoded.status:
        if st.name == "drillstring_plant: plant":
            return {kv.key: kv.value for kv in st.values}
    return None


def test_foxglove_protocol_cdr_time_and_a_wob_step_reach_the_plant(rig):
    _plant, _bridge, url = rig

    async def run():
        c = await FoxgloveClient.connect(url)
        assert {"clientPublish", "time"} <= set(c.info["capabilities"])
        assert c.info["supportedEncodings"][0] == "cdr"
        js_ch = c.channels["/drillstring/joint_states"]
        assert js_ch["schemaName"] == "sensor_msgs/msg/JointState"
        assert js_ch["schema"] == typesupport.msgdef("sensor_msgs/msg/JointState")
        assert {"/clock", "/diagnostics", "/drillstring/wob", "/drillstring/controller/enable",
                "/drillstring/bit_velocity"} <= set(c.channels)
        await c.subscribe("/drillstring/joint_states", "/drillstring/wob", "/diagnostics",
                          "/clock")
        await c.until(lambda c: len(c.payloads("/drillstring/joint_states")) >= 50, 30,
                      "50 joint_states")
        decode_js = decoder(js_ch)
        for log_ns, data in c.payloads("/drillstring/joint_states")[:50]:
            ours, theirs = msgs.decode("sensor_msgs/msg/JointState", data), decode_js(data)
            stamp = msgs.to_nanoseconds(ours.header.stamp)
            assert (theirs.header.stamp.sec, theirs.header.stamp.nanosec) == (
                ours.header.stamp.sec, ours.header.stamp.nanosec)
            assert list(theirs.name) == ["rotary_table", "drill_pipe", "drill_collar", "bit"]
            assert list(theirs.velocity) == list(ours.velocity)
            # sim time: the log time is the /clock in force when the sample came
            assert abs(log_ns - stamp) <= 50_000_000, (log_ns, stamp)
        # sim ns, not wall, once /clock flows (auto: wall times before the plant's first /clock)
        assert c.times and 0 < c.times[-1] < 10**12, c.times[-5:]

        decode_diag = decoder(c.channels["/diagnostics"])

        def plant_wob(c, value):
            for _, data in c.payloads("/diagnostics")[::-1]:
                d = plant_diag(decode_diag(data))
                if d is not None:
                    return d if float(d["wob"]) == value else None
            return None

        before = await c.until(lambda c: plant_wob(c, 30000.0), 20, "plant at WOB 30 kN")
        encode = serialize_dynamic("std_msgs/msg/Float64",
                                   c.channels["/drillstring/wob"]["schema"])["std_msgs/msg/Float64"]
        await c.advertise(1, "/drillstring/wob", "std_msgs/msg/Float64")
        # refused: NaN, negative, and a Bool's bytes on the Float64 channel
        for bad in (encode({"data": float("nan")}), encode({"data": -5.0}),
                    b"\x00\x01\x00\x00\x01\x00\x00\x00"):
            await c.publish(1, bad)
        await c.until(lambda c: len([s for s in c.status if s["level"] == 1]) >= 3, 10,
                      "three refusal status messages")
        texts = [s["message"] for s in c.status if s["level"] == 1]
        assert any("must be finite" in t for t in texts)
        assert any(">= 0" in t for t in texts)
        assert all("nothing was published" in t for t in texts)
        # the step
        await c.publish(1, encode({"data": 20000.0}))
        after = await c.until(lambda c: plant_wob(c, 20000.0), 20, "the plant at WOB 20 kN")
        # what went out on wob is what the client sent, and the plant never saw a bad one
        wob_values = [msgs.decode("std_msgs/msg/Float64", p).data
                      for _, p in c.payloads("/drillstring/wob")]
        assert wob_values == [20000.0]
        assert after["rejected_wob"] == before["rejected_wob"] == "0"
        assert int(after["wob_messages"]) == int(before["wob_messages"]) + 1
        await c.ws.close()

    asyncio.run(run())


def test_twenty_clients_are_served_while_one_stalls(rig, h):
    plant, bridge, url = rig

    async def stalled():
        # a client that subscribes to everything and then never reads (tiny receive buffer)
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # before connect: a small window
        s.connect(urlsplit(url))
        c = await FoxgloveClient.connect(url, sock=s)
        await c.subscribe(*c.channels)
        return c

    async def reader(i):
        c = await FoxgloveClient.connect(url)
        await c.subscribe("/drillstring/joint_states")
        await c.until(lambda c: len(c.payloads("/drillstring/joint_states")) >= 100, 60,
                      f"client {i}: 100 joint_states")
        stamps = [msgs.to_nanoseconds(msgs.decode("sensor_msgs/msg/JointState", p).header.stamp)
                  for _, p in c.payloads("/drillstring/joint_states")]
        await c.ws.close()
        return stamps

    async def run():
        stall = await stalled()
        t0 = time.monotonic()
        results = await asyncio.gather(*(reader(i) for i in range(20)))
        wall = time.monotonic() - t0
        for stamps in results:
            assert stamps == sorted(stamps) and len(stamps) >= 100
        # the rig kept its pace: sim time (x1) advanced with the wall clock meanwhile
        newest = max(s[-1] for s in results)
        oldest = min(s[0] for s in results)
        assert (newest - oldest) / 1e9 >= 0.5 * min(wall, 1.0)
        stall.ws.transport.abort()  # it never reads: no closing handshake to wait for

    asyncio.run(run())
    # the bridge served and reported its clients on /diagnostics (it forwards its own status)
    assert "Registered client" in bridge.output()
    assert plant.proc.poll() is None, plant.output()


def urlsplit(url: str) -> tuple[str, int]:
    host, port = re.match(r"ws://([^:]+):(\d+)", url).groups()
    return host, int(port)
