"""Where the daemon listens, what travels on its socket, and the calls the ``fwds`` command
makes: :func:`delegate` (run a command in a worker of the daemon, on this terminal),
:func:`ask` (ping, stop).

The socket is ``daemon-<workspace>.sock`` in ``$FWDS_DAEMON_DIR``, else
``$XDG_RUNTIME_DIR/fwds``, else ``/tmp/fwds-<uid>``: a directory only this user may enter,
one socket per workspace (a clone never reaches another clone's daemon and its older code).
A message is 4 bytes of length (big-endian) and that much JSON; a ``run`` request carries the
caller's standard input, output and error as file descriptors (SCM_RIGHTS), so the worker
writes to the caller's terminal or pipe directly. Stdlib only: ``fwds`` imports this before
it parses a verb.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import signal
import socket
import stat
import sys
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from fwds_bringup.daemon import SERVED_VERBS
from fwds_kinematics.errors import ConfigError, FwdsError

NO_DAEMON = "FWDS_NO_DAEMON"
"""Set (to anything but empty) to run every command in its own process."""
DIR_VARIABLE = "FWDS_DAEMON_DIR"
FORWARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""What the caller receives and its worker is sent: Ctrl-C ends the worker as it ends fwds."""
_LENGTH = 4
STANDARD_STREAMS = (0, 1, 2)
"""The descriptors a ``run`` request hands over: standard input, output and error."""


class DaemonError(FwdsError):
    """The daemon cannot be reached, started or understood."""


class ClosedSocketError(DaemonError):
    """The other end closed the socket before a whole message arrived."""


def socket_dir() -> Path:
    """The directory of the daemon's socket and log (not created here)."""
    configured = os.environ.get(DIR_VARIABLE)
    if configured:
        return Path(configured)
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    return Path(runtime) / "fwds" if runtime else Path(f"/tmp/fwds-{os.getuid()}")


def workspace_key() -> str:
    """Which workspace's code this is: its package directory, hashed."""
    package = str(Path(__file__).resolve().parents[1])
    return hashlib.sha256(package.encode()).hexdigest()[:12]


def socket_path() -> Path:
    """This workspace's daemon socket."""
    return socket_dir() / f"daemon-{workspace_key()}.sock"


def unsafe_dir_reason(directory: Path) -> str | None:
    """Why ``directory`` may not hold the socket (someone else could listen there), or None:
    it must be a real directory of this user that no one else may enter or write."""
    try:
        status = directory.lstat()
    except FileNotFoundError:
        return None
    if not stat.S_ISDIR(status.st_mode):
        return "not a directory"
    if status.st_uid != os.getuid():
        return f"owned by uid {status.st_uid}, not {os.getuid()}"
    if status.st_mode & 0o077:
        return f"mode {stat.S_IMODE(status.st_mode):o} lets other users in"
    return None


def checked_dir() -> Path:
    """:func:`socket_dir`, created private if missing; :class:`ConfigError` if unsafe."""
    directory = socket_dir()
    reason = unsafe_dir_reason(directory)
    if reason is not None:
        raise ConfigError(str(directory), f"the daemon's directory (${DIR_VARIABLE})",
                          f"a directory of uid {os.getuid()} with mode 700", reason)
    directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    return directory


def send(connection: socket.socket, message: dict[str, Any],
         fds: Sequence[int] = ()) -> None:
    """Write ``message`` (and ``fds``, with its first bytes)."""
    body = json.dumps(message).encode()
    head = len(body).to_bytes(_LENGTH, "big")
    if fds:
        socket.send_fds(connection, [head], list(fds))
    else:
        connection.sendall(head)
    connection.sendall(body)


def _exactly(connection: socket.socket, size: int, start: bytes = b"") -> bytes:
    data = bytearray(start)
    while len(data) < size:
        chunk = connection.recv(size - len(data))
        if not chunk:
            raise ClosedSocketError(f"the socket closed after {len(data)} of {size} bytes")
        data += chunk
    return bytes(data)


def receive(connection: socket.socket) -> dict[str, Any]:
    """Read one message."""
    size = int.from_bytes(_exactly(connection, _LENGTH), "big")
    return _decoded(_exactly(connection, size))


def receive_with_fds(connection: socket.socket, most: int) -> tuple[dict[str, Any], list[int]]:
    """Read one message and the descriptors sent with it (at most ``most``)."""
    head, fds, _, _ = socket.recv_fds(connection, _LENGTH, most)
    if not head:
        raise ClosedSocketError("the socket closed before a message")
    size = int.from_bytes(_exactly(connection, _LENGTH, head), "big")
    return _decoded(_exactly(connection, size)), fds


def _decoded(body: bytes) -> dict[str, Any]:
    message = json.loads(body)
    if not isinstance(message, dict):
        raise DaemonError(f"expected a JSON object on the daemon's socket, found {body[:80]!r}")
    return message


def connect() -> socket.socket | None:
    """A connection to this workspace's daemon, or None when none listens (or its directory
    is not private, so that no one else's process could be listening)."""
    path = socket_path()
    if unsafe_dir_reason(path.parent) is not None:
        return None
    connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        connection.connect(str(path))
    except OSError:  # no socket file, or one left by a daemon that died
        connection.close()
        return None
    return connection


def ask(op: str) -> dict[str, Any] | None:
    """The daemon's answer to ``op`` (``ping`` or ``stop``), None when no daemon listens."""
    connection = connect()
    if connection is None:
        return None
    with connection:
        send(connection, {"op": op})
        return receive(connection)


def _standard_streams() -> tuple[list[int], list[int]]:
    """The descriptors 0, 1 and 2 to hand over (/dev/null for any that is closed), and those
    opened here to be closed after."""
    handed, opened = [], []
    for fd in STANDARD_STREAMS:
        try:
            os.fstat(fd)
            handed.append(fd)
        except OSError:
            null = os.open(os.devnull, os.O_RDWR)
            handed.append(null)
            opened.append(null)
    return handed, opened


class _Forwarder:
    """Passes the signals this process receives to the worker's process group (the worker and
    what it started, as a Ctrl-C at a terminal reaches a command's processes), once known."""

    def __init__(self) -> None:
        self.worker: int | None = None
        self.received: list[int] = []
        self._previous = {number: signal.signal(number, self._handle)
                          for number in FORWARDED_SIGNALS}

    def _handle(self, number: int, _frame: FrameType | None) -> None:
        self.received.append(number)
        if self.worker is not None:
            _signal_group(self.worker, number)

    def start(self, worker: int) -> None:
        self.worker = worker
        for number in self.received:
            _signal_group(worker, number)

    def restore(self) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)


def _signal_group(leader: int, number: int) -> None:
    with contextlib.suppress(ProcessLookupError):  # it has just ended
        os.killpg(leader, number)


def delegate(argv: Sequence[str]) -> int | None:
    """The exit code of ``fwds argv`` run by this workspace's daemon, on this process's
    standard streams; None when it should run here: not a served verb, no daemon,
    ``$FWDS_NO_DAEMON``, or a daemon whose code is older than the workspace's (it says so)."""
    if os.environ.get(NO_DAEMON) or not argv or argv[0] not in SERVED_VERBS:
        return None
    connection = connect()
    if connection is None:
        return None
    streams, opened = _standard_streams()
    forwarder = _Forwarder()
    try:
        with connection:
            send(connection, {"op": "run", "argv": list(argv), "cwd": os.getcwd(),
                              "env": dict(os.environ), "umask": _umask()}, streams)
            answer = receive(connection)
            if "refused" in answer:
                print(f"fwds: note: {answer['refused']}; running without it", file=sys.stderr)
                return None
            forwarder.start(int(answer["worker"]))
            try:
                return int(receive(connection)["exit"])
            except ClosedSocketError:
                if forwarder.received:  # ended by the signal it was passed, as fwds would be
                    return 128 + forwarder.received[-1]
                print(f"fwds: failed: the daemon's worker (pid {forwarder.worker}) ended "
                      "without an exit code", file=sys.stderr)
                return 1
    finally:
        forwarder.restore()
        for fd in opened:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
