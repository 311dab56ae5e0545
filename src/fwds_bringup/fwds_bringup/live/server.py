"""A bag served to Foxglove over its WebSocket protocol (the Foxglove SDK's server, imported
here alone): every topic advertised with its ``ros2msg`` schema, each message's recorded CDR
bytes sent as they are at its log time, and the Foxglove timeline's play, pause, seek and speed
obeyed (:mod:`fwds_bringup.live.playback`), the server's time following the bag's.

The server owns its channels (a context of its own), binds loopback unless told otherwise, and
drops the oldest messages for a client that does not keep up (the SDK's per-client backlog):
a slow client never holds the playback back.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from fwds_bringup.bag.format import TYPESTORE
from fwds_bringup.bag.reader import Bag, BagTopic
from fwds_bringup.live.playback import Playback, Status
from fwds_kinematics.errors import ConfigError

ROS2_ENCODING = "ros2msg"
BACKLOG = 1024
"""Messages kept per client before the oldest is dropped."""
TICK = 0.05
"""Longest sleep (s) of the playback loop: how soon a pause or a stop is obeyed."""


@dataclass(frozen=True)
class Served:
    """A bag being served: its address and what it holds."""

    url: str
    port: int
    topics: int
    messages: int
    seconds: float


class BagServer:
    """One bag on one Foxglove WebSocket server (see the module)."""

    def __init__(self, bag: Bag, topics: Sequence[BagTopic], host: str, port: int,
                 speed: float = 1.0, playing: bool = False) -> None:
        import foxglove
        from foxglove.websocket import Capability

        names = {topic.name for topic in topics}
        self._playback = Playback([m for m in bag.messages if m.topic in names], speed)
        self._lock = threading.Lock()
        self._context = foxglove.Context()
        self._channels = {topic.name: _channel(foxglove, self._context, topic)
                          for topic in topics}
        try:
            self._server = foxglove.start_server(
                name=f"fwds view {bag.path}", host=host, port=port, context=self._context,
                capabilities=[Capability.PlaybackControl, Capability.Time],
                playback_time_range=(self._playback.start_ns, self._playback.end_ns),
                server_listener=_listener(self), message_backlog_size=BACKLOG)
        except RuntimeError as error:
            raise ConfigError("fwds view", "--port", "a TCP port free on the host",
                              f"{host}:{port} ({error})") from error
        playback = self._playback
        port = self._server.port
        self.served = Served(f"ws://{host}:{port}", port, len(self._channels),
                             len(playback.messages),
                             (playback.end_ns - playback.start_ns) / 1e9)
        if playing:
            playback.play(time.monotonic())

    def serve(self, stop: threading.Event) -> None:
        """Play as the clients ask until ``stop`` is set, then close the server."""
        ended = False
        try:
            while not stop.is_set():
                with self._lock:
                    now = time.monotonic()
                    due = self._playback.due(now)
                    wait = self._playback.wait(now)
                    reached = self._playback.time_ns
                    just_ended = self._playback.status is Status.ENDED and not ended
                    ended = self._playback.status is Status.ENDED
                for message in due:
                    self._channels[message.topic].log(message.raw, log_time=message.log_ns)
                if due:
                    self._server.broadcast_time(reached)
                if just_ended:
                    self._server.broadcast_playback_state(self._state(None, False))
                stop.wait(TICK if wait is None else min(wait, TICK))
        finally:
            self._server.stop()

    def control(self, command: Any, speed: float, seek_ns: int | None, request_id: str
                ) -> Any:
        """Obey one playback control request; the state to answer it with."""
        from foxglove.websocket import PlaybackCommand

        with self._lock:
            now = time.monotonic()
            if seek_ns is not None:
                self._playback.seek(seek_ns, now)
            self._playback.set_speed(speed, now)
            if command == PlaybackCommand.Play:
                self._playback.play(now)
            elif command == PlaybackCommand.Pause:
                self._playback.pause(now)
            return self._state(request_id, seek_ns is not None)

    def _state(self, request_id: str | None, did_seek: bool) -> Any:
        from foxglove.websocket import PlaybackState, PlaybackStatus

        status = {Status.PLAYING: PlaybackStatus.Playing, Status.PAUSED: PlaybackStatus.Paused,
                  Status.ENDED: PlaybackStatus.Ended}[self._playback.status]
        return PlaybackState(status=status, current_time=self._playback.time_ns,
                             playback_speed=self._playback.speed, did_seek=did_seek,
                             request_id=request_id)


def _listener(server: BagServer) -> Any:
    """The SDK's server listener: playback control requests go to ``server``."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_playback_control_request(self, request: Any) -> Any:
            return server.control(request.playback_command, request.playback_speed,
                                  request.seek_time, request.request_id)

    return Listener()


def _channel(foxglove: Any, context: Any, topic: BagTopic) -> Any:
    """A raw CDR channel for ``topic`` with its ROS 2 message definition as the schema."""
    definition, _ = TYPESTORE.generate_msgdef(topic.msgtype, ros_version=2)
    schema = foxglove.Schema(name=topic.msgtype, encoding=ROS2_ENCODING,
                             data=definition.encode())
    return foxglove.Channel(topic.name, message_encoding="cdr", schema=schema, context=context)
