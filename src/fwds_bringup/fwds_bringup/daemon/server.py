"""The daemon: ``python -m fwds_bringup.daemon.server`` (``fwds daemon start`` runs it).

It loads what the served verbs load (the CLI, rosbags, the analysis, matplotlib's Agg) and
warms it: one short compiled simulation loads numba's cached kernels, one figure loads the
fonts. Then, for each ``run`` request, it forks a worker that takes the caller's standard
streams, working directory, environment and umask, runs the command
(:func:`fwds_bringup.cli.run_here`) in a process group of its own, which the caller's signals
are sent to, and sends back the exit code. A worker is the daemon's copy, so a run in it
equals a run in a fresh process (tested: the same bag bytes, output and exit codes).

A daemon runs only the code it loaded: each request first compares the files of every
``fwds_*`` module it loaded with their size and time when it started; if one changed, it
refuses (the caller runs the command itself) and exits. Single-threaded, so forking is safe;
workers are reaped by ignoring SIGCHLD, which each worker sets back for its own children.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import socket
import struct
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

from fwds_bringup import cli
from fwds_bringup.daemon import SERVED_VERBS, client
from fwds_bringup.verbs.common import EXIT_FAILED


@dataclass(frozen=True)
class Fingerprint:
    """Size and modification time of each source file of the loaded ``fwds_*`` modules."""

    files: tuple[tuple[str, int, int], ...]

    @staticmethod
    def of(paths: list[str]) -> Fingerprint:
        return Fingerprint(tuple((path, *_size_and_time(path)) for path in sorted(paths)))

    @staticmethod
    def of_loaded_modules() -> Fingerprint:
        paths = {module.__file__ for name, module in list(sys.modules.items())
                 if name.split(".")[0].startswith("fwds_")
                 and getattr(module, "__file__", None)}
        return Fingerprint.of([str(path) for path in paths])

    def changed(self) -> list[str]:
        """The files that differ now (or are gone)."""
        return [path for path, size, mtime in self.files
                if _size_and_time(path) != (size, mtime)]


def _size_and_time(path: str) -> tuple[int, int]:
    try:
        status = os.stat(path)
    except OSError:
        return -1, -1
    return status.st_size, status.st_mtime_ns


def warm_up() -> None:
    """Load and exercise what the served verbs use, so that no worker pays for it."""
    from fwds_bringup.analysis import figures, pipeline
    from fwds_bringup.analysis.run_data import read_run
    from fwds_bringup.bag import info, reader  # noqa: F401  (loaded for the workers)
    from fwds_bringup.reproduction import runner  # noqa: F401
    from fwds_bringup.scenario.scenario import load_scenario
    from fwds_bringup.scenario.shipped import resolve
    from fwds_kinematics.batch import Timing
    from fwds_kinematics.compiled.engine import Engine, run

    pipeline.preload_figures()
    scenario = load_scenario(resolve("default"))
    short = Timing(scenario.timing.dt, 10 * scenario.timing.dt)
    result = run(Engine.NUMBA, scenario.formation, scenario.initial, short)
    with tempfile.TemporaryDirectory(prefix="fwds-daemon-") as scratch:
        summary = pipeline.write_all(scenario, result, Path(scratch), figures=False)
        run_data = read_run(summary.bag)
        figures.save_figure(figures.trajectories_figure(run_data), Path(scratch) / "warm.png")


class Daemon:
    """The listening socket and the loop that answers it."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.started = time.time()
        self.served = 0
        self.fingerprint = Fingerprint.of_loaded_modules()
        self.listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.listener.bind(str(path))
        self.listener.listen(16)
        self._inode = path.stat().st_ino

    def serve(self) -> None:
        """Answer requests until one says stop, the code changes, or SIGTERM."""
        try:
            while self._answer_one():
                pass
        finally:
            self.listener.close()
            with contextlib.suppress(FileNotFoundError):
                if self.path.stat().st_ino == self._inode:  # not a newer daemon's socket
                    self.path.unlink()

    def _answer_one(self) -> bool:
        connection, _ = self.listener.accept()
        fds: list[int] = []
        try:
            if _peer_uid(connection) != os.getuid():
                return True
            request, fds = client.receive_with_fds(connection, len(client.STANDARD_STREAMS))
            return self._handle(connection, request, fds)
        except (client.DaemonError, OSError, ValueError) as error:
            print(f"fwds daemon: a request failed: {error}", file=sys.stderr, flush=True)
            return True
        finally:
            for fd in fds:
                os.close(fd)
            connection.close()

    def _handle(self, connection: socket.socket, request: dict[str, Any],
                fds: list[int]) -> bool:
        op = request.get("op")
        if op == "ping":
            client.send(connection, {"pid": os.getpid(), "started": self.started,
                                     "served": self.served, "socket": str(self.path)})
            return True
        if op == "stop":
            client.send(connection, {"stopping": os.getpid()})
            return False
        if op != "run" or len(fds) != len(client.STANDARD_STREAMS):
            raise client.DaemonError(f"expected a ping, stop or run request with 3 "
                                     f"descriptors, found {op!r} with {len(fds)}")
        changed = self.fingerprint.changed()
        if changed:
            client.send(connection, {"refused": f"the daemon (pid {os.getpid()}) has older "
                                                f"code than {changed[0]}; it stopped"})
            return False
        if os.fork() == 0:
            _work(connection, self.listener, request, fds)
        self.served += 1
        return True


def _peer_uid(connection: socket.socket) -> int:
    credentials = connection.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED,
                                        struct.calcsize("3i"))
    return int(struct.unpack("3i", credentials)[1])


def _work(connection: socket.socket, listener: socket.socket, request: dict[str, Any],
          fds: list[int]) -> None:
    """In the forked worker: become the caller's command, answer its exit code, exit."""
    code = EXIT_FAILED
    try:
        os.setpgid(0, 0)  # a group of its own, which the caller's signals are sent to
        listener.close()
        for number in client.FORWARDED_SIGNALS:
            signal.signal(number, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
            os.close(fd)
        fds.clear()
        sys.stdin = open(0, encoding=sys.stdin.encoding, closefd=False)  # noqa: SIM115
        sys.stdout = _text_stream(1, sys.stdout.encoding, "strict")
        sys.stderr = _text_stream(2, sys.stderr.encoding, "backslashreplace")
        os.chdir(request["cwd"])
        os.environ.clear()
        os.environ.update(request["env"])
        os.umask(int(request["umask"]))
        sys.argv = ["fwds", *request["argv"]]
        client.send(connection, {"worker": os.getpid()})
        code = exit_code(list(request["argv"]))
    finally:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        with contextlib.suppress(OSError):
            client.send(connection, {"exit": code})
        os._exit(0)


def _text_stream(fd: int, encoding: str, errors: str) -> io.TextIOWrapper:
    return open(fd, "w", encoding=encoding, errors=errors,
                buffering=1 if os.isatty(fd) else -1, closefd=False)


def exit_code(argv: list[str]) -> int:
    """What ``fwds argv`` exits with, as the console script's ``sys.exit(main())`` would."""
    try:
        return cli.run_here(argv)
    except SystemExit as done:  # argparse: --help (0) or a usage error (2)
        if done.code is None or isinstance(done.code, int):
            return done.code or 0
        print(done.code, file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130
    except BaseException:  # what Python would print before exiting 1
        traceback.print_exc()
        return EXIT_FAILED


def _stop(_number: int, _frame: FrameType | None) -> None:
    raise SystemExit(0)


def main() -> int:
    """Start listening on this workspace's socket (after warming up); serve until stopped."""
    directory = client.checked_dir()
    path = client.socket_path()
    if client.ask("ping") is not None:
        print(f"fwds daemon: already running on {path}", file=sys.stderr)
        return EXIT_FAILED
    warm_up()
    with contextlib.suppress(FileNotFoundError):
        path.unlink()  # a dead daemon's (a live one answered the ping)
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    daemon = Daemon(path)
    print(f"fwds daemon: pid {os.getpid()} serving {', '.join(sorted(SERVED_VERBS))} "
          f"on {path} ({directory})", file=sys.stderr, flush=True)
    daemon.serve()
    return 0


if __name__ == "__main__":
    sys.exit(main())
