"""fwds_bringup: the ``fwds`` orchestrator, scenarios, recording, replay and analysis."""
