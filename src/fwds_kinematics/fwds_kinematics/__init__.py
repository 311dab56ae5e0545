"""fwds_kinematics: the FWDS car's kinematics and formation control, as a pure numpy library.

Models (eq. 4 and eq. 2), the corrected chained form, the eq. (11) formation target and its
feasible reference, the tracking laws and a batch simulator; ``compiled/`` holds the same
batch loop as numba kernels (numba imported only when that engine is asked for). No ROS
imports: the nodes in ``fwds_sim`` and ``fwds_controller`` convert messages and call this code.
"""
