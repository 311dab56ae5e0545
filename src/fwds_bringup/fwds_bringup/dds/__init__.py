"""Everything of ``fwds`` that starts DDS (with fwds_sim.ros, the only rclpy importer outside
the nodes): the confined environment, child processes, session helpers, the recorders, the
lockstep clock, the orchestrator of ``fwds run``, the replay player and ``fwds recontrol``.
Imports analysis, launch, bag, scenario, fwds_sim.wire and fwds_sim.ros.
"""
