"""The ``custom_data`` keys of a bag this project writes (rosbag2 metadata), in a module of
their own so that reading them imports nothing heavy."""

from __future__ import annotations

SCENARIO_KEY = "fwds.scenario"
"""``custom_data`` key of the scenario's YAML text."""
SCENARIO_NAME_KEY = "fwds.scenario_name"
"""``custom_data`` key of the scenario's name."""
NETWORK_KEY = "fwds.network"
"""``custom_data`` key of a host run's network (YAML: hosts, discovery, packet faults)."""
PUBLISHERS_KEY = "fwds.publishers"
"""``custom_data`` key of every publisher the run's recorder saw on a topic of the run (YAML:
a list of :meth:`fwds_sim.wire.origin.PublisherNote.record`)."""
