"""The controller statuses of a bag read column by column (every status with exactly the
plain keys: a clean run) equal the per-sample parser's reading; any other status, or a value
the parser refuses, leaves them to the per-sample parser, which names what is wrong."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fwds_bringup.analysis.run_data import _controller_series, _plain_controller_columns
from fwds_bringup.bag.errors import BagError
from fwds_kinematics.state import Posture
from fwds_sim.wire.contract import ControllerKey, Mode
from fwds_sim.wire.errors import RejectReason
from fwds_sim.wire.origin import Conflict
from fwds_sim.wire.status import ControllerStatus, StatusFields, controller_fields

BAG = Path("bag")


def _statuses(count: int, seed: int = 1) -> list[ControllerStatus]:
    rng = np.random.default_rng(seed)
    modes = [Mode.TRACKING, Mode.STALE_INPUT, Mode.STOPPED, Mode.LEADER_CONFLICT]
    statuses = []
    for i in range(count):
        saturated, guarded, blown_up, infeasible, diverged = (
            bool(flag) for flag in rng.integers(0, 2, size=5))
        statuses.append(ControllerStatus(
            "f1", float(rng.normal()), float(rng.normal()),
            Posture.of(*rng.normal(size=4) * 1e3), Posture.of(*rng.normal(size=4)),
            modes[i % len(modes)], i // 7, saturated, guarded, blown_up, infeasible, diverged,
            posture_age=float("nan") if i == 0 else float(rng.exponential())))
    return statuses


def _rows(statuses: list[ControllerStatus]) -> list[tuple[int, StatusFields]]:
    return [(1_000 * (len(statuses) - i), controller_fields(s))  # stamps out of order
            for i, s in enumerate(statuses)]


def _per_sample(rows: list[tuple[int, StatusFields]]) -> dict[str, np.ndarray]:
    # One status with a rejection sends the whole topic through the per-sample parser.
    rejected = ControllerStatus("f1", 0.0, 0.0, Posture.of(0, 0, 0, 0), Posture.of(0, 0, 0, 0),
                                "tracking", 0, False, False, False, False, False,
                                {RejectReason.MALFORMED: 2})
    series = _controller_series(BAG, "fwds/f1/controller",
                                [*rows, (0, controller_fields(rejected))], 0)
    return {field.name: getattr(series, field.name)[1:]
            for field in dataclasses.fields(series)}


def test_plain_statuses_read_by_column_equal_the_per_sample_parser() -> None:
    rows = _rows(_statuses(200))
    assert _plain_controller_columns([status for _, status in rows]) is not None
    by_column = _controller_series(BAG, "fwds/f1/controller", rows, 0)
    expected = _per_sample(rows)
    for name, values in expected.items():
        got = getattr(by_column, name)
        if name == "mode":
            assert got == tuple(values), name
        else:
            np.testing.assert_array_equal(got, values, err_msg=name)
            assert got.dtype == values.dtype, name


def test_a_status_with_a_rejection_or_a_conflict_is_not_read_by_column() -> None:
    plain = _statuses(3)
    rejected = dataclasses.replace(plain[1], rejected={RejectReason.MALFORMED: 1})
    intruder = Conflict("/fwds/leader/posture", "/intruder", "01.0f", "2026-12-23T00:00:00Z")
    conflicted = dataclasses.replace(plain[1], conflicts=(intruder,))
    for odd in (rejected, conflicted):
        fields = [controller_fields(s) for s in (plain[0], odd, plain[2])]
        assert _plain_controller_columns(fields) is None


@pytest.mark.parametrize(("key", "bad"), [(ControllerKey.SATURATED, "yes"),
                                          (ControllerKey.STATE_X, "north"),
                                          (ControllerKey.FRAME_SWITCHES, "1.5")])
def test_a_bad_value_is_named_by_the_per_sample_parser(key: str, bad: str) -> None:
    rows = _rows(_statuses(5))
    stamp, status = rows[2]
    values = [(k, bad if k == key else v) for k, v in status.values]
    rows[2] = (stamp, dataclasses.replace(status, values=values))
    assert _plain_controller_columns([s for _, s in rows]) is None
    with pytest.raises(BagError, match=r"status 'fwds/f1/controller'"):
        _controller_series(BAG, "fwds/f1/controller", rows, 0)
