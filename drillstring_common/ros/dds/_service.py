"""ROS 2 services over Cyclone DDS the way ``rmw_cyclonedds_cpp`` maps them.

A service ``/ns/node/get_parameters`` of type ``rcl_interfaces/srv/GetParameters`` is a pair
of topics, read from the Jazzy rmw and confirmed on a Jazzy install (a native node's endpoints
seen through DDS discovery):

- requests on ``rq/ns/node/get_parametersRequest``, type
  ``rcl_interfaces::srv::dds_::GetParameters_Request_``; replies on
  ``rr/ns/node/get_parametersReply``, type ``..._Response_``;
- every sample's CDR body starts with a 16-byte request header, ``uint64`` client id and
  ``int64`` sequence number, then the message; the server sends the client's header back
  with the reply (the client takes replies carrying its own id);
- both server endpoints carry ``serviceid=<id>;`` before the type hash in USER_DATA (a
  client waits for a reply writer with the same id as the request reader before it calls),
  a client's carry ``clientid=<id>;`` (a server waits up to 100 ms for the reply reader of
  that client before it answers, so the first reply is not lost); ``<id>`` is 16 octets,
  the participant's GUID prefix and a counter, written by ``csid_to_string``.

:class:`DdsService` serves one; :class:`DdsClient` calls one (a node asking another to set a
parameter), with the same framing: a request carries the client's id and a sequence number
that only grows, and the client takes the replies that carry its id back.
"""

from __future__ import annotations

import logging
import struct
import time
from collections.abc import Callable
from typing import Any

from cyclonedds.core import DDSException, ReadCondition
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader

from drillstring_common.errors import ParameterError, TransportError
from drillstring_common.ros import cdr, msgs, names
from drillstring_common.ros.dds._discovery import gid_of
from drillstring_common.ros.dds._pubsub import delete_entity
from drillstring_common.ros.dds._qos import endpoint_qos
from drillstring_common.ros.dds._raw import take_raw, write_raw
from drillstring_common.ros.endpoints import Client, Service
from drillstring_common.ros.qos import QosProfile

_log = logging.getLogger(__name__)
_HEADER = {0: struct.Struct(">Qq"), 1: struct.Struct("<Qq")}
#: How long a reply waits for the client's reply reader to be matched (rmw_cyclonedds: 100 ms).
CLIENT_WAIT_S = 0.1
_TAKE_BATCH = 64

#: A handler: the request message in, the response message out.
Handler = Callable[[Any], Any]
#: What a client calls with a reply: the response message.
OnResponse = Callable[[Any], None]


def service_id(participant_gid: bytes, counter: int) -> str:
    """``csid_to_string`` of the 16-octet id (GUID prefix + big-endian counter).

    >>> service_id(bytes.fromhex("0110f9c844b5e94ec69d9236000001c1"), 2)
    ' 1.10.f9.c8.44.b5.e9.4e.c6.9d.92.36.0.0.0.2'
    """
    octets = participant_gid[:12] + counter.to_bytes(4, "big")
    return f"{octets[0]:>2x}." + ".".join(f"{b:x}" for b in octets[1:])


def split_request(data: bytes, what: str) -> tuple[bytes, bytes]:
    """(16-byte header, the message as standalone CDR) of a service sample.

    The header is 16 bytes, a multiple of every alignment, so the message that follows it is
    laid out as it would be alone after the 4-byte encapsulation header.

    Raises
    ------
    ParameterError
        Not classic CDR, or shorter than the header.
    """
    cdr.byte_order(data, what)
    if len(data) < 20:
        raise ParameterError(f"{what}: {len(data)} bytes, shorter than the 16-byte request header")
    return bytes(data[4:20]), bytes(data[:4]) + bytes(data[20:])


def _user_data(endpoint: Any) -> str:
    try:
        for policy in endpoint.qos:
            if type(policy).__name__ == "Userdata":
                return policy.data.decode("ascii", "replace")
    except Exception:  # noqa: BLE001, S110 (an endpoint that went away meanwhile: no data)
        pass
    return ""


def _client_id(user_data: str) -> str | None:
    for entry in user_data.split(";"):
        if entry.startswith("clientid="):
            return entry[len("clientid="):]
    return None



def _endpoints(transport: Any, name: str, type_name: str, qos: QosProfile, user_data: str, *,
               serve: bool, what: str) -> tuple[DataReader, DataWriter]:
    """The reader and writer of one side of a service on its ``rq``/``rr`` topic pair.

    A server (``serve``) reads requests and writes replies; a client the other way round.
    ``user_data`` (``serviceid=…;`` / ``clientid=…;``) tags the endpoints as rmw_cyclonedds_cpp
    does.
    """
    req_topic, rep_topic = names.dds_service_topics(name)

    def endpoint(kind: type, topic: str, half: str) -> Any:
        t = f"{type_name}_{half}"
        return kind(transport._participant,
                    transport._topic(topic, t, msgs.service_wire_class(t)),
                    endpoint_qos(qos, t, user_data))

    try:
        if serve:
            return (endpoint(DataReader, req_topic, "Request"),
                    endpoint(DataWriter, rep_topic, "Response"))
        writer = endpoint(DataWriter, req_topic, "Request")
        return endpoint(DataReader, rep_topic, "Response"), writer
    except DDSException as exc:
        raise TransportError(f"cannot create {what}: {exc}") from exc

class DdsService(Service):
    """One service: a request reader and a reply writer (see the module docstring).

    Parameters
    ----------
    node : DdsNode
    name : str
        Absolute service name.
    type_name : str
        ``pkg/srv/Name``; its ``_Request`` / ``_Response`` halves are the topic types.
    handler : callable
        Request message -> response message; runs in the spinning thread.
    qos : QosProfile
    sid : str
        This service's id (:func:`service_id`).
    """

    def __init__(self, node: Any, name: str, type_name: str, handler: Handler,
                 qos: QosProfile, sid: str) -> None:
        self.name, self.type_name = name, type_name
        self.request_type, self.response_type = f"{type_name}_Request", f"{type_name}_Response"
        self.request_count = 0
        self.invalid_count = 0
        self._node = node
        self._handler = handler
        self._cls = msgs.message_class(self.response_type)
        transport = node._transport
        self._reader, self._writer = _endpoints(transport, name, type_name, qos,
                                                f"serviceid={sid};", serve=True,
                                                what=f"DDS service {name!r}")
        self.conditions = [ReadCondition(self._reader, transport._any_state)]
        self._reader_ref = self._reader._ref
        self.reader_gid, self.writer_gid = gid_of(self._reader), gid_of(self._writer)
        self._last_seq: dict[int, int] = {}  # client id -> newest sequence number answered
        self._closed = False

    def _reply_reader_matched(self, client: str) -> bool:
        try:
            handles = self._writer.get_matched_subscriptions()
        except DDSException:
            return False
        for h in handles:
            data = self._writer.get_matched_subscription_data(h)
            if data is not None and _client_id(_user_data(data)) == client:
                return True
        return False

    def _wait_for_client(self, publication_handle: int) -> None:
        """rmw_cyclonedds' courtesy: let the client's reply reader match before replying."""
        try:
            writer = self._reader.get_matched_publication_data(publication_handle)
        except DDSException:
            return
        client = _client_id(_user_data(writer)) if writer is not None else None
        if client is None:
            return
        deadline = time.monotonic() + CLIENT_WAIT_S
        while not self._reply_reader_matched(client) and time.monotonic() < deadline:
            time.sleep(0.002)

    def _drain(self) -> int:
        handled = 0
        for data, valid, _source_ns, handle in take_raw(self._reader_ref,
                                                        self._node._transport._any_state,
                                                        _TAKE_BATCH):
            if self._closed:
                break
            if not valid:
                continue
            try:
                header, body = split_request(data, f"request on {self.name!r}")
                request = msgs.decode(self.request_type, body)
            except ParameterError as exc:
                self.invalid_count += 1
                _log.warning("dropping malformed request on %s: %s", self.name, exc)
                continue
            guid, seq = _HEADER[data[1]].unpack(header)
            if seq <= self._last_seq.get(guid, -(2**63)):
                continue  # a client's sequence numbers only grow: this one was answered
            self._last_seq[guid] = seq
            response = self._handler(request)
            if type(response) is not self._cls:
                raise TransportError(f"service {self.name!r} handler returned "
                                     f"{type(response).__name__}, not {self.response_type}")
            encoded = msgs.encode(response)
            self._wait_for_client(handle)
            # the client's header goes back in the reply's byte order (little endian)
            write_raw(self._writer._ref, encoded[:4] + _HEADER[1].pack(guid, seq) + encoded[4:])
            self.request_count += 1
            handled += 1
        return handled

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._node._forget(self)
        delete_entity(self._reader)
        delete_entity(self._writer)

    def __repr__(self) -> str:
        return f"<DdsService {self.name} [{self.type_name}]>"


class DdsClient(Client):
    """Calls one service: a request writer and a reply reader (see the module docstring).

    Parameters
    ----------
    node : DdsNode
    name : str
        Absolute service name.
    type_name : str
        ``pkg/srv/Name``.
    qos : QosProfile
    cid : str
        This client's id (:func:`service_id`), announced as ``clientid=<id>;``.
    """

    def __init__(self, node: Any, name: str, type_name: str, qos: QosProfile, cid: str) -> None:
        self.name, self.type_name = name, type_name
        self.request_type, self.response_type = f"{type_name}_Request", f"{type_name}_Response"
        self.response_count = 0
        self.invalid_count = 0
        self._node = node
        self._req_cls = msgs.message_class(self.request_type)
        transport = node._transport
        self._reader, self._writer = _endpoints(transport, name, type_name, qos,
                                                f"clientid={cid};", serve=False,
                                                what=f"DDS client of {name!r}")
        self.conditions = [ReadCondition(self._reader, transport._any_state)]
        self._reader_ref = self._reader._ref
        self.reader_gid, self.writer_gid = gid_of(self._reader), gid_of(self._writer)
        # the request header's client id: the writer's GUID folded to 64 bits (rmw uses the
        # writer's instance handle; any id unique among the service's clients will do)
        self._guid = (int.from_bytes(self.writer_gid[:8], "little")
                      ^ int.from_bytes(self.writer_gid[8:16], "little"))
        self._seq = 0
        self._pending: dict[int, OnResponse] = {}
        self._closed = False

    def service_is_ready(self) -> bool:
        try:
            return bool(self._writer.get_matched_subscriptions()) and bool(
                self._reader.get_matched_publications())
        except DDSException:
            return False

    def _call(self, request: Any, on_response: OnResponse) -> int:
        self._seq += 1
        encoded = msgs.encode(request)
        write_raw(self._writer._ref, encoded[:4] + _HEADER[1].pack(self._guid, self._seq)
                  + encoded[4:])
        self._pending[self._seq] = on_response
        return self._seq

    def forget(self, seq: int) -> None:
        self._pending.pop(seq, None)

    @property
    def pending(self) -> int:
        return len(self._pending)

    def _drain(self) -> int:
        handled = 0
        for data, valid, _source_ns, _handle in take_raw(self._reader_ref,
                                                         self._node._transport._any_state,
                                                         _TAKE_BATCH):
            if self._closed:
                break
            if not valid:
                continue
            try:
                header, body = split_request(data, f"reply on {self.name!r}")
            except ParameterError as exc:
                self.invalid_count += 1
                _log.warning("dropping malformed reply on %s: %s", self.name, exc)
                continue
            guid, seq = _HEADER[data[1]].unpack(header)
            if guid != self._guid or seq not in self._pending:
                continue  # another client's reply, or one given up on
            try:
                response = msgs.decode(self.response_type, body)
            except ParameterError as exc:
                self.invalid_count += 1
                _log.warning("dropping malformed reply on %s: %s", self.name, exc)
                continue
            self._pending.pop(seq)(response)
            self.response_count += 1
            handled += 1
        return handled

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._pending.clear()
        self._node._forget(self)
        delete_entity(self._reader)
        delete_entity(self._writer)

    def __repr__(self) -> str:
        return f"<DdsClient {self.name} [{self.type_name}]>"
