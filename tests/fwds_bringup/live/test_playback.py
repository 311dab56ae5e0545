"""Where a bag served live stands (live/playback.py): paused until played, each message once
and in order as bag time runs at the speed asked, frozen by a pause, moved by a seek, and
ended at the last message."""

from __future__ import annotations

import pytest

from fwds_bringup.bag.reader import BagMessage
from fwds_bringup.live.playback import MAX_SPEED, Playback, Status
from fwds_sim.wire.time import NS_PER_S

STEP_NS = NS_PER_S // 10
"""A message every 0.1 s, from 1 s to 2 s."""


def _playback() -> Playback:
    return Playback([BagMessage("/a" if k % 2 else "/b", NS_PER_S + k * STEP_NS, bytes([k]))
                     for k in range(11)])


def _times(messages: list[BagMessage]) -> list[float]:
    return [m.log_ns / NS_PER_S for m in messages]


def test_a_playback_is_paused_at_its_first_message_until_played() -> None:
    playback = _playback()
    assert playback.status is Status.PAUSED and playback.time_ns == NS_PER_S
    assert playback.due(100.0) == [] and playback.wait(100.0) is None


def test_playing_hands_out_each_message_once_as_bag_time_runs_at_its_speed() -> None:
    playback = _playback()
    playback.play(10.0)
    assert _times(playback.due(10.0)) == [1.0]
    assert playback.wait(10.0) == pytest.approx(0.1)
    assert _times(playback.due(10.25)) == [1.1, 1.2]
    playback.set_speed(4.0, 10.25)  # from 1.25 s of bag time, four times as fast
    assert playback.wait(10.25) == pytest.approx(0.05 / 4)
    assert _times(playback.due(10.35)) == [1.3, 1.4, 1.5, 1.6]
    assert playback.due(10.35) == []


def test_a_pause_freezes_bag_time_and_a_seek_moves_it_within_the_bag() -> None:
    playback = _playback()
    playback.play(0.0)
    playback.due(0.32)
    playback.pause(0.32)
    assert playback.time_ns == round(1.32 * NS_PER_S)
    assert playback.due(50.0) == []
    playback.seek(round(1.75 * NS_PER_S), 50.0)
    playback.play(50.0)
    assert _times(playback.due(50.0)) == []
    assert _times(playback.due(50.06)) == [1.8]
    playback.seek(0, 60.0)  # before the bag: its start
    assert playback.time_ns == NS_PER_S and _times(playback.due(60.0)) == [1.0]


def test_the_last_message_ends_it_and_playing_again_starts_over() -> None:
    playback = _playback()
    playback.set_speed(1e6, 0.0)
    assert playback.speed == MAX_SPEED
    playback.play(0.0)
    assert len(playback.due(1.0)) == 11
    assert _status(playback) is Status.ENDED and playback.time_ns == 2 * NS_PER_S
    playback.play(1.0)
    assert _status(playback) is Status.PLAYING and _times(playback.due(1.0)) == [1.0]


def _status(playback: Playback) -> Status:
    return playback.status
