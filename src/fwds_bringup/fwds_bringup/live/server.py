"""Runs and bags served to Foxglove over its WebSocket protocol (the Foxglove SDK's server,
imported here alone): every topic advertised with its ``ros2msg`` schema and each message's
CDR bytes sent as they are, at their log times.

:class:`LiveServer` is a running formation's: the recorder hands it every message it writes
to the bag (``fwds run --live``), and in lockstep the server's time is the run's sim time.
:class:`BagServer` is a recorded bag's (``fwds view``): the Foxglove timeline's play, pause,
seek and speed obeyed (:mod:`fwds_bringup.live.playback`), its time the bag's.

Each server owns its channels (a context of its own), binds loopback unless told otherwise,
and drops the oldest messages for a client that does not keep up (the SDK's per-client
backlog; one that falls a whole backlog behind on its control messages is disconnected): a
slow or vanished client never holds a run or a playback back.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from fwds_bringup.bag.format import definition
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


@dataclass(frozen=True)
class Refusal:
    """A parameter value a node would not take, and its reason."""

    name: str
    reason: str


class ParameterStore(Protocol):
    """The run's nodes' parameters, by name (:mod:`fwds_bringup.dds.live_parameters`)."""

    def get(self, names: Sequence[str]) -> dict[str, Any]:
        """The values of ``names`` (all of them when empty)."""

    def set(self, values: dict[str, Any]) -> list[Refusal]:
        """Set each; what was refused."""


class LiveServer:
    """A running formation's topics on a Foxglove WebSocket server (see the module);
    ``clock``: the server's time is given (:meth:`time`), as a lockstep run's sim time. Its
    Parameters are the nodes' once :meth:`serve_parameters` has a store."""

    def __init__(self, topics: Sequence[tuple[str, str]], host: str, port: int,
                 clock: bool) -> None:
        import foxglove
        from foxglove.websocket import Capability

        self._parameters: ParameterStore | None = None
        self._context = foxglove.Context()
        self._channels = {name: _channel(foxglove, self._context, name, msgtype)
                          for name, msgtype in topics}
        self._server = _start(foxglove, f"fwds run ({len(topics)} topics)", host, port,
                              self._context, server_listener=_parameter_listener(self),
                              capabilities=[Capability.Parameters,
                                            *([Capability.Time] if clock else [])])
        self.url = f"ws://{host}:{self._server.port}"

    def serve_parameters(self, store: ParameterStore | None) -> None:
        """The nodes' parameters from ``store`` (None: none, as before the nodes start)."""
        self._parameters = store

    def get_parameters(self, names: Sequence[str]) -> list[Any]:
        """Foxglove's parameters of ``names`` (all when empty)."""
        import foxglove

        store = self._parameters
        values = {} if store is None else store.get(names)
        return [foxglove.Parameter(name, value=value) for name, value in values.items()]

    def set_parameters(self, parameters: Sequence[Any]) -> list[Any]:
        """Set Foxglove's ``parameters`` on the nodes; each refusal is said to the clients as
        an error status with the node's reason. Their values now."""
        from foxglove import StatusLevel

        store = self._parameters
        values = {p.name: p.get_value() for p in parameters if p.get_value() is not None}
        if store is None or not values:
            return []
        for refusal in store.set(values):
            self._server.publish_status(f"{refusal.name}: refused: {refusal.reason}",
                                        StatusLevel.Error)
        return self.get_parameters(list(values))

    def log(self, topic: str, log_ns: int, raw: bytes) -> None:
        """Send ``raw`` (CDR) on ``topic`` at ``log_ns`` to every client subscribed to it."""
        channel = self._channels.get(topic)
        if channel is not None:
            channel.log(raw, log_time=log_ns)

    def time(self, time_ns: int) -> None:
        """The run's time is ``time_ns``."""
        self._server.broadcast_time(time_ns)

    def close(self) -> None:
        self._server.stop()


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
        self._channels = {topic.name: _channel(foxglove, self._context, topic.name,
                                               topic.msgtype) for topic in topics}
        self._server = _start(
            foxglove, f"fwds view {bag.path}", host, port, self._context,
            capabilities=[Capability.PlaybackControl, Capability.Time],
            playback_time_range=(self._playback.start_ns, self._playback.end_ns),
            server_listener=_listener(self))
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


def _parameter_listener(server: LiveServer) -> Any:
    """The SDK's server listener: parameter requests go to ``server``'s nodes."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_get_parameters(self, client: Any, param_names: list[str],
                              request_id: str | None = None) -> list[Any]:
            return server.get_parameters(param_names)

        def on_set_parameters(self, client: Any, parameters: list[Any],
                              request_id: str | None = None) -> list[Any]:
            return server.set_parameters(parameters)

    return Listener()


def _listener(server: BagServer) -> Any:
    """The SDK's server listener: playback control requests go to ``server``."""
    from foxglove.websocket import ServerListener

    class Listener(ServerListener):
        def on_playback_control_request(self, request: Any) -> Any:
            return server.control(request.playback_command, request.playback_speed,
                                  request.seek_time, request.request_id)

    return Listener()


def _start(foxglove: Any, name: str, host: str, port: int, context: Any, **options: Any
           ) -> Any:
    """A server of ``context``'s channels on ``host:port``; a port that cannot be bound is
    refused naming it."""
    try:
        return foxglove.start_server(name=name, host=host, port=port, context=context,
                                     message_backlog_size=BACKLOG, **options)
    except RuntimeError as error:
        raise ConfigError(name, "--port", "a TCP port free on the host",
                          f"{host}:{port} ({error})") from error


def _channel(foxglove: Any, context: Any, topic: str, msgtype: str) -> Any:
    """A raw CDR channel for ``topic`` with ``msgtype``'s ROS 2 definition as the schema."""
    text, _ = definition(msgtype)
    schema = foxglove.Schema(name=msgtype, encoding=ROS2_ENCODING, data=text.encode())
    return foxglove.Channel(topic, message_encoding="cdr", schema=schema, context=context)
