"""``fwds daemon start | stop | status``: the warm process that runs ``fwds sim``, ``report``,
``info`` and ``reproduce`` without their imports (:mod:`fwds_bringup.daemon`).

Like ``ros2 daemon``: it keeps numba's kernels, rosbags, the analysis and matplotlib loaded,
and while it runs those four verbs are handed to a worker it forks, on the caller's terminal,
working directory, environment and umask, with the same bag bytes, output and exit codes as
without it (Ctrl-C ends the worker and exits 130). Every other verb, and every verb with
``FWDS_NO_DAEMON=1``, runs in its own process. One daemon per workspace and user: its socket
is in ``$FWDS_DAEMON_DIR``, else ``$XDG_RUNTIME_DIR/fwds``, else ``/tmp/fwds-<uid>`` (a
directory of mode 700). It runs only the code it loaded: when a source file of it has changed,
it refuses the command (which runs in its own process, with a note) and exits.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from fwds_bringup.verbs.common import EXIT_FAILED, EXIT_OK, positive

HELP = "a warm process: sim, report, info and reproduce without start-up"
_POLL_S = 0.1
_STOP_S = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions = parser.add_subparsers(dest="action", required=True, metavar="start|stop|status")
    start = actions.add_parser("start", help="start this workspace's daemon (if not running)")
    start.add_argument("--timeout", type=positive, default=120.0, metavar="S",
                       help="seconds to wait for it to load: a first run after a change to "
                            "the compiled kernels compiles them (default: 120)")
    actions.add_parser("stop", help="stop it (its running commands finish)")
    actions.add_parser("status", help="whether it runs (exit 0) or not (exit 1)")


def main(args: argparse.Namespace) -> int:
    action = {"start": _start, "stop": _stop, "status": _status}[args.action]
    return action(args)


def _describe(answer: dict[str, Any]) -> str:
    from datetime import UTC, datetime

    since = datetime.fromtimestamp(float(answer["started"]), UTC).strftime("%Y-%m-%d %H:%M:%S")
    return (f"pid {answer['pid']}, {answer['served']} commands served since {since} UTC, "
            f"socket {answer['socket']}")


def _start(args: argparse.Namespace) -> int:
    import subprocess

    # Here, as every verb imports its layers: `fwds --help` loads no socket code.
    from fwds_bringup.daemon import client

    answer = client.ask("ping")
    if answer is not None:
        print(f"fwds daemon: already running: {_describe(answer)}")
        return EXIT_OK
    log = client.checked_dir() / f"daemon-{client.workspace_key()}.log"
    with log.open("ab") as output:
        daemon = subprocess.Popen(  # its own session: a Ctrl-C at this terminal spares it
            [sys.executable, "-m", "fwds_bringup.daemon.server"], stdin=subprocess.DEVNULL,
            stdout=output, stderr=output, cwd="/", start_new_session=True)
    deadline = time.monotonic() + args.timeout
    while time.monotonic() < deadline:
        if daemon.poll() is not None:
            print(f"fwds daemon: failed to start (exit code {daemon.returncode}); its log, "
                  f"{log}:\n{_tail(log)}", file=sys.stderr)
            return EXIT_FAILED
        answer = client.ask("ping")
        if answer is not None:
            print(f"fwds daemon: started: {_describe(answer)}")
            return EXIT_OK
        time.sleep(_POLL_S)
    daemon.kill()
    print(f"fwds daemon: not ready after {args.timeout:g} s, killed; its log, {log}:\n"
          f"{_tail(log)}", file=sys.stderr)
    return EXIT_FAILED


def _tail(log: Path, lines: int = 20) -> str:
    return "\n".join(log.read_text(errors="replace").splitlines()[-lines:])


def _stop(_args: argparse.Namespace) -> int:
    from fwds_bringup.daemon import client
    answer = client.ask("stop")
    if answer is None:
        print("fwds daemon: not running")
        return EXIT_OK
    pid = int(answer["stopping"])
    deadline = time.monotonic() + _STOP_S
    while _alive(pid):
        if time.monotonic() > deadline:
            print(f"fwds daemon: asked to stop, pid {pid} still there after {_STOP_S:g} s",
                  file=sys.stderr)
            return EXIT_FAILED
        time.sleep(_POLL_S)
    print(f"fwds daemon: stopped (pid {pid})")
    return EXIT_OK


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie left to a parent that has not reaped it does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def _status(_args: argparse.Namespace) -> int:
    from fwds_bringup.daemon import client
    answer = client.ask("ping")
    if answer is None:
        print(f"fwds daemon: not running (socket {client.socket_path()})")
        return EXIT_FAILED
    print(f"fwds daemon: running: {_describe(answer)}")
    return EXIT_OK
