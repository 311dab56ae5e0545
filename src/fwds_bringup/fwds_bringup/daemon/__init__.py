"""The fwds daemon: a warm process that keeps numba's kernels, rosbags, the analysis and
matplotlib loaded, and forks a worker for each ``fwds sim``, ``report``, ``info`` or
``reproduce`` it is handed, as ``ros2 daemon`` keeps the graph for ``ros2`` commands.

:mod:`~fwds_bringup.daemon.client` (stdlib only: the ``fwds`` command imports it before any
verb) finds the socket and hands a command over with the caller's terminal;
:mod:`~fwds_bringup.daemon.server` is the daemon (it imports the whole CLI).
"""

SERVED_VERBS = frozenset({"sim", "report", "info", "reproduce"})
"""The verbs a daemon runs: they start no DDS and pay most of their time in imports. Here, so
that ``fwds`` imports the client (sockets, JSON) only for them."""
