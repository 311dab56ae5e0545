"""A node process's ``main``: rclpy set-up, the EventsExecutor spun in short slices, and a clean
exit on Ctrl-C, on an external shutdown and on bad parameters (exit code 2). One process may
host several nodes on the one executor (:func:`run_nodes`).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import get_default_context, try_shutdown

from fwds_kinematics.errors import ConfigError

EXIT_BAD_PARAMETER = 2
"""A node that refuses its parameters exits with this code (docs/architecture.md: 2 = bad input)."""


SPIN_SLICE = 0.1
"""Longest wait (s) in one ``spin_once``: how soon :func:`run` notices a shutdown."""


def run(node_factory: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """The body of every node's ``main()``: :func:`run_nodes` of the one node."""
    return run_nodes([node_factory], args)


def run_nodes(node_factories: Sequence[Callable[[], Node]],
              args: Sequence[str] | None = None) -> int:
    """Init, make the nodes, spin them on one EventsExecutor until SIGINT (Ctrl-C) or
    SIGTERM, clean up. Returns the exit code: :data:`EXIT_BAD_PARAMETER` if a node refused
    its parameters (the reason on stderr).

    The executor is spun in :data:`SPIN_SLICE` slices: rclpy 7.1.6's ``EventsExecutor.spin()``
    does not return when the context shuts down, ``spin_once`` does. The signals only ask for
    the stop, which happens between two slices: rclpy's own handlers would shut the context
    down while a callback may be publishing (which then raises), and Python's SIGINT handler
    would raise KeyboardInterrupt inside whichever callback runs.
    """
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda signum, frame: stop.set())
    rclpy.init(args=None if args is None else list(args),
               signal_handler_options=SignalHandlerOptions.NO)
    # An external shutdown stops the loop too: asking the context each time round was about
    # 5 % of a busy node process (one event a slice).
    get_default_context().on_shutdown(stop.set)
    nodes: list[Node] = []
    executor: Executor | None = None
    try:
        for factory in node_factories:
            nodes.append(factory())
        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
            node.get_logger().info(  # type: ignore[no-untyped-call]
                "spinning with the EventsExecutor")
        while not stop.is_set():
            executor.spin_once(timeout_sec=SPIN_SLICE)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr, flush=True)
        # No clean-up: destroying a participant whose discovery is still in flight can spin
        # for ever in Fast DDS's set_listener (seen under gdb, once in some hundred refusals).
        # What the process leaves in /dev/shm is removed as a dead owner's (dds/shm.py).
        os._exit(EXIT_BAD_PARAMETER)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # The executor lets go of the node's entities before they are destroyed: destroying
        # them while it holds their event callbacks is the crash of ros2/rclpy#1644.
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()  # type: ignore[no-untyped-call]
        try_shutdown()
    return 0
