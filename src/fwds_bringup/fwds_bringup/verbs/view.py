"""``fwds view BAG``: serve a bag to Foxglove over its WebSocket protocol, with the timeline's
play, pause, seek and speed.

Every topic (or those of ``--topics``, less ``--exclude``) is advertised with its ROS 2
message definition and each message's recorded CDR bytes go out unchanged at its log time,
scaled by the speed (``--rate`` to begin with, then the Foxglove timeline's), so Foxglove's 3D
panel shows ``/formation/markers`` and its plots the odometry and the controllers' state as
they were. It starts paused (``--play``: playing) and serves until Ctrl-C (exit 0). It binds
127.0.0.1 (``--host`` another address, said in the output), port 8765 (``--port 0``: a free
one). In Foxglove: Open connection, Foxglove WebSocket, the address it prints. A missing or
damaged bag, a topic the bag lacks or a port in use exits 2. ``fwds replay BAG --live`` is the
same.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from fwds_bringup.verbs.common import EXIT_OK, Applies, add_repeatable, positive, value

HELP = "serve a bag to Foxglove over WebSocket: play, pause, seek"
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
"""Foxglove's own default address."""


LIVE = Applies("--live", lambda args: value(args, "--live", False))
LIVE_RULES = {"--live-host": LIVE, "--live-port": LIVE}
"""The options of ``--live`` (``fwds run``, ``fwds replay``) apply only with it."""


def add_live(parser: argparse.ArgumentParser, what: str) -> None:
    """``--live`` (doing ``what``), ``--live-host`` and ``--live-port``, in a group."""
    live = parser.add_argument_group("to Foxglove (--live)")
    live.add_argument("--live", action="store_true", default=argparse.SUPPRESS, help=what)
    live.add_argument("--live-host", default=argparse.SUPPRESS, metavar="ADDRESS",
                      help=f"address to bind (default: {DEFAULT_HOST})")
    live.add_argument("--live-port", type=int, default=argparse.SUPPRESS, metavar="P",
                      help=f"TCP port, 0 for a free one (default: {DEFAULT_PORT})")


def live_address(args: argparse.Namespace) -> tuple[str, int] | None:
    """Where ``--live`` serves (None without it)."""
    if not value(args, "--live", False):
        return None
    return value(args, "--live-host", DEFAULT_HOST), value(args, "--live-port", DEFAULT_PORT)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="rosbag2 directory or .mcap file")
    add_serving(parser)


def add_serving(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """The options of serving a bag (``fwds view``; ``fwds replay --live``)."""
    parser.add_argument("--host", default=DEFAULT_HOST, metavar="ADDRESS",
                        help=f"address to bind (default: {DEFAULT_HOST})")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, metavar="P",
                        help=f"TCP port, 0 for a free one (default: {DEFAULT_PORT})")
    parser.add_argument("--rate", type=positive, default=1.0, metavar="R",
                        help="speed factor to begin with (default: 1)")
    parser.add_argument("--play", action="store_true", help="start playing (default: paused)")
    add_repeatable(parser, "--topics", metavar="T", help="only these topics")
    add_repeatable(parser, "--exclude", metavar="T", help="not these topics")


def main(args: argparse.Namespace) -> int:
    return serve(args.bag, args.host, args.port, args.rate, args.play, args.topics or [],
                 args.exclude or [])


def serve(bag_path: Path, host: str, port: int, rate: float, play: bool,
          topics: list[str], exclude: list[str]) -> int:
    """Serve the bag at ``bag_path`` until Ctrl-C."""
    import threading
    import time

    from fwds_bringup.bag.reader import read_bag
    from fwds_bringup.bag.schedule import chosen_topics
    from fwds_bringup.live.server import BagServer

    bag = read_bag(bag_path)
    server = BagServer(bag, chosen_topics(bag, topics, exclude), host, port, rate, play)
    served = server.served
    stop = threading.Event()
    worker = threading.Thread(target=server.serve, args=(stop,), daemon=True)
    try:
        worker.start()
        # Said once Ctrl-C is this verb's to take: a user may press it as soon as it shows.
        print(f"fwds view: {served.url}: {served.messages} messages on {served.topics} "
              f"topics, {served.seconds:.2f} s, {'playing' if play else 'paused'}; in "
              "Foxglove: Open connection, Foxglove WebSocket, this address (Ctrl-C stops)",
              flush=True)
        while worker.is_alive():
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        worker.join(timeout=5.0)
    return EXIT_OK
