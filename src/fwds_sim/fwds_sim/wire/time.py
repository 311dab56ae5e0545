"""Times on the wire: integer nanoseconds, and sim time ``t_k = k dt`` (s) as stamps."""

from __future__ import annotations

NS_PER_S = 1_000_000_000
"""Nanoseconds per second."""
