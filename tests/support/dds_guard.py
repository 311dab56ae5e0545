"""The guard that keeps DDS out of tests not marked ``dds`` (imported as
``tests.support.dds_guard``; tests/conftest.py sets it up).

For a test without the marker, conftest sets :data:`NO_DDS` to a message naming the test;
every helper here that would start DDS calls :func:`refuse_unmarked` first, so a missing
marker fails the test at once instead of making ``make test-fast`` slow.
"""

from __future__ import annotations

import os

NO_DDS = "FWDS_TEST_NO_DDS"
"""Set (to the message to raise) while a test without the ``dds`` marker runs."""


class UnmarkedDdsError(RuntimeError):
    """A test without the ``dds`` marker tried to start DDS."""


def refuse_unmarked() -> None:
    """Raise if the running test may not start DDS."""
    message = os.environ.get(NO_DDS)
    if message:
        raise UnmarkedDdsError(message)
