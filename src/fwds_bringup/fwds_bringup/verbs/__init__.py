"""The verbs of the ``fwds`` command, one module each: ``HELP`` (its line in ``fwds --help``),
``add_arguments(parser)`` and ``main(args) -> exit code``.

:mod:`fwds_bringup.cli` imports every verb module to list them, so a verb module imports only
the standard library and :mod:`~fwds_bringup.verbs.common` at its top: ``fwds --help`` must not
pay for numpy, matplotlib or rclpy. What a verb needs goes inside ``add_arguments`` (run only
for the verb on the command line) and ``main``; errors are left to the command, which turns
them into exit codes in one place.
"""
