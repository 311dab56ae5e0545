"""The client side of Foxglove's WebSocket protocol (subprotocol ``foxglove.sdk.v1``), as the
Foxglove app speaks it, for the tests of ``fwds view``: JSON messages by ``op``, binary ones by
their first byte (little-endian fields)."""

from __future__ import annotations

import itertools
import json
import struct
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME, PLAYBACK_STATE = 1, 2, 5
"""The server's binary opcodes the tests read."""
PLAYBACK_CONTROL = 3
"""The client's binary opcode of a playback control request."""
PLAY, PAUSE = 0, 1
PLAYING, PAUSED, ENDED = 0, 1, 3


@dataclass(frozen=True)
class Data:
    """A message the server sent on a subscription: its log time (ns) and bytes."""

    subscription: int
    log_ns: int
    payload: bytes


@dataclass(frozen=True)
class State:
    """A playback state the server sent."""

    status: int
    time_ns: int
    speed: float
    did_seek: bool
    request_id: str


@contextmanager
def connected(url: str) -> Iterator[Client]:
    """A client connected to the server at ``url`` while the block runs."""
    with connect(url, subprotocols=[Subprotocol(SUBPROTOCOL)], open_timeout=10) as ws:
        yield Client(ws)


class Client:
    """One connection: the server's info and channels, subscriptions and playback requests."""

    def __init__(self, ws: ClientConnection) -> None:
        self._ws = ws
        self.info = self._json("serverInfo")
        self.channels: dict[str, dict[str, Any]] = {
            c["topic"]: c for c in self._json("advertise")["channels"]}
        self._ids = itertools.count(1)
        self.subscribed: dict[int, str] = {}
        self.time_ns: int | None = None
        """The server's time, as it last said."""
        self.closed = False
        """Whether the server has closed the connection."""

    def subscribe(self, *topics: str) -> None:
        wanted = []
        for topic in topics:
            subscription = next(self._ids)
            self.subscribed[subscription] = topic
            wanted.append({"id": subscription, "channelId": self.channels[topic]["id"]})
        self._ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))

    def control(self, command: int, speed: float = 1.0, seek_ns: int | None = None,
                request_id: str = "") -> None:
        rid = request_id.encode()
        self._ws.send(bytes([PLAYBACK_CONTROL]) + struct.pack(
            "<BfBQI", command, speed, seek_ns is not None, seek_ns or 0, len(rid)) + rid)

    def request(self, message: dict[str, Any], answer: str, timeout: float) -> dict[str, Any]:
        """Send JSON ``message`` and return the first JSON reply whose ``op`` is ``answer``
        (binary frames between are skipped)."""
        self._ws.send(json.dumps(message))
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            frame = self._ws.recv(timeout=left)
            if isinstance(frame, str) and (reply := json.loads(frame))["op"] == answer:
                return dict(reply)
        msg = f"no {answer} within {timeout:g} s"
        raise TimeoutError(msg)

    def next(self, timeout: float) -> Data | State | None:
        """The next message data or playback state (time updates noted, JSON skipped); None
        when nothing came within ``timeout`` (s) or the server closed the connection."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                frame = self._ws.recv(timeout=left)
            except TimeoutError:
                return None
            except ConnectionClosed:
                self.closed = True
                return None
            if isinstance(frame, str):
                continue
            if frame[0] == TIME:
                self.time_ns = struct.unpack_from("<Q", frame, 1)[0]
                continue
            if frame[0] == MESSAGE_DATA:
                subscription, log_ns = struct.unpack_from("<IQ", frame, 1)
                return Data(subscription, log_ns, bytes(frame[13:]))
            if frame[0] == PLAYBACK_STATE:
                status, time_ns, speed, did_seek, size = struct.unpack_from("<BQfBI", frame, 1)
                return State(status, time_ns, speed, bool(did_seek),
                             bytes(frame[19:19 + size]).decode())
        return None

    def _json(self, op: str) -> dict[str, Any]:
        message = json.loads(self._ws.recv(timeout=10))
        assert message["op"] == op, message
        return dict(message)
