"""A bag served to Foxglove (live/server.py, ``fwds view``), through a WebSocket client that
speaks the protocol as the Foxglove app does: every topic advertised with a schema that parses,
the bag's own bytes at their log times and in order, the timeline's pause, seek and resume
obeyed, and the verb serving until Ctrl-C and refusing a bad bag or a port in use (exit 2)."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator

import pytest
from rosbags.typesys import get_types_from_msg

from fwds_bringup.bag.reader import Bag, read_bag
from fwds_bringup.cli import EXIT_BAD_INPUT, main
from fwds_bringup.live.server import BagServer
from fwds_sim.wire.contract import MARKERS_TOPIC, controller_state_topic, odom_topic
from fwds_sim.wire.time import NS_PER_S
from tests.support.bringup_support import run_sim
from tests.support.dds_support import ROOT, wait_for_line
from tests.support.foxglove_client import (
    ENDED,
    PAUSE,
    PAUSED,
    PLAY,
    PLAYING,
    Client,
    Data,
    State,
    connected,
)

WATCHED = (MARKERS_TOPIC, odom_topic("follower1"), controller_state_topic("follower1"))


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Bag:
    return read_bag(run_sim(tmp_path_factory.mktemp("view"), "default", 2.0) / "bag")


@pytest.fixture
def client(bag: Bag) -> Iterator[Client]:
    server = BagServer(bag, bag.topics, "127.0.0.1", 0)
    stop = threading.Event()
    worker = threading.Thread(target=server.serve, args=(stop,), daemon=True)
    worker.start()
    try:
        with connected(server.served.url) as connection:
            yield connection
    finally:
        stop.set()
        worker.join(timeout=10)


def _until_ended(client: Client) -> tuple[list[Data], list[State]]:
    """The messages and states received until the playback ends, and the messages still on
    their way then (data and states go out on two queues: either may overtake the other)."""
    received, states = [], []
    while not isinstance(got := client.next(10.0), State) or got.status != ENDED:
        assert got is not None, "the playback never ended"
        if isinstance(got, Data):
            received.append(got)
        else:
            states.append(got)
    while (late := client.next(0.5)) is not None:
        assert isinstance(late, Data), late
        received.append(late)
    return received, states


def test_every_topic_is_advertised_with_its_ros2_schema_and_the_bags_time_range(
        client: Client, bag: Bag) -> None:
    assert {"playbackControl", "time"} <= set(client.info["capabilities"])
    start, end = client.info["dataStartTime"], client.info["dataEndTime"]
    assert (start["sec"] * NS_PER_S + start["nsec"], end["sec"] * NS_PER_S + end["nsec"]) == (
        bag.start_ns, bag.end_ns)
    assert set(client.channels) == {topic.name for topic in bag.topics}
    for topic in bag.topics:
        channel = client.channels[topic.name]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == (
            "cdr", "ros2msg", topic.msgtype)
        # The definition names the type's own fields first, then each nested type's.
        assert topic.msgtype in get_types_from_msg(channel["schema"].split("\n===")[0],
                                                   topic.msgtype)


def test_a_subscriber_gets_the_bags_own_bytes_in_log_time_order(
        client: Client, bag: Bag) -> None:
    client.subscribe(*WATCHED)
    client.control(PLAY, speed=8.0, request_id="go")
    data, states = _until_ended(client)
    assert [(s.status, s.request_id) for s in states] == [(PLAYING, "go")]
    received = [(client.subscribed[d.subscription], d.log_ns, d.payload) for d in data]
    assert received == [(m.topic, m.log_ns, m.raw) for m in bag.messages if m.topic in WATCHED]


def test_a_pause_stops_the_messages_and_a_seek_resumes_from_its_time(
        client: Client, bag: Bag) -> None:
    client.subscribe(odom_topic("follower1"))
    seek_ns = bag.start_ns + NS_PER_S
    client.control(PAUSE, seek_ns=seek_ns, request_id="seek")
    state = client.next(10.0)
    assert isinstance(state, State)
    assert (state.status, state.time_ns, state.did_seek, state.request_id) == (
        PAUSED, seek_ns, True, "seek")
    assert client.next(0.5) is None  # paused: nothing comes
    client.control(PLAY, speed=4.0)
    received, _ = _until_ended(client)
    expected = [m.log_ns for m in bag.messages
                if m.topic == odom_topic("follower1") and m.log_ns >= seek_ns]
    assert [d.log_ns for d in received] == expected


def test_fwds_view_serves_until_ctrl_c_and_refuses_a_port_in_use(bag: Bag) -> None:
    command = [sys.executable, "-m", "fwds_bringup.cli", "view", str(bag.path), "--port", "0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, cwd=ROOT)
    said = wait_for_line(process, "fwds view:", 60)[-1]
    url = said.split()[2].rstrip(":")
    with connected(url) as client:
        assert set(client.channels) == {topic.name for topic in bag.topics}
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=20) == 0, said
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        refused = subprocess.run([*command[:-1], str(port)], capture_output=True, text=True,
                                 cwd=ROOT, timeout=60)
    assert refused.returncode == 2 and "--port" in refused.stderr, refused


@pytest.mark.parametrize(("arguments", "option"), [
    (["--live", "--loop"], "--loop"), (["--live", "--remap", "/a:=/b"], "--remap"),
    (["--live-port", "0"], "--live-port")])
def test_fwds_replay_refuses_the_options_of_the_other_way_to_replay(
        bag: Bag, capsys: pytest.CaptureFixture[str], arguments: list[str], option: str) -> None:
    assert main(["replay", str(bag.path), *arguments]) == EXIT_BAD_INPUT
    assert f"{option}: expected only with" in capsys.readouterr().err


def test_fwds_replay_live_serves_the_bag_as_fwds_view_does(bag: Bag) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "fwds_bringup.cli", "replay", str(bag.path), "--live",
         "--live-port", "0", "--topics", MARKERS_TOPIC], stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    said = wait_for_line(process, "fwds view:", 60)[-1]
    with connected(said.split()[2].rstrip(":")) as client:
        assert set(client.channels) == {MARKERS_TOPIC}
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=20) == 0, said
