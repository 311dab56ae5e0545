"""The daemon's socket, its messages and when ``fwds`` hands a command over: where the socket
is, which directories may hold it, messages and descriptors across a socket pair, and the
cases that run in the caller's own process."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

from fwds_bringup.daemon import client
from fwds_kinematics.errors import ConfigError


def test_the_socket_is_in_the_configured_directory_and_names_this_workspace(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(client.DIR_VARIABLE, str(tmp_path))
    assert client.socket_path() == tmp_path / f"daemon-{client.workspace_key()}.sock"


def test_without_configuration_the_socket_is_in_the_runtime_directory_or_tmp(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(client.DIR_VARIABLE, raising=False)
    monkeypatch.setenv("XDG_RUNTIME_DIR", "/run/user/7")
    assert client.socket_dir() == Path("/run/user/7/fwds")
    monkeypatch.delenv("XDG_RUNTIME_DIR")
    assert client.socket_dir() == Path(f"/tmp/fwds-{os.getuid()}")


def test_a_directory_others_may_enter_is_refused_with_its_mode(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch,
                                                              ) -> None:
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    shared.chmod(0o755)
    monkeypatch.setenv(client.DIR_VARIABLE, str(shared))
    assert client.unsafe_dir_reason(shared) == "mode 755 lets other users in"
    with pytest.raises(ConfigError, match=r"FWDS_DAEMON_DIR.*mode 700.*mode 755"):
        client.checked_dir()
    assert client.connect() is None


def test_a_file_in_place_of_the_directory_is_refused(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    assert client.unsafe_dir_reason(tmp_path / "file") == "not a directory"


def test_a_missing_directory_is_created_private(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(client.DIR_VARIABLE, str(tmp_path / "new"))
    assert client.checked_dir() == tmp_path / "new"
    assert (tmp_path / "new").stat().st_mode & 0o777 == 0o700


def test_a_message_and_its_descriptors_cross_a_socket_whole() -> None:
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    read_end, write_end = os.pipe()
    with ours, theirs:
        message = {"op": "run", "argv": ["sim", "x" * 100_000], "env": {"A": "é"}}
        client.send(ours, message, [write_end])
        received, fds = client.receive_with_fds(theirs, 3)
        assert received == message and len(fds) == 1
        os.write(fds[0], b"through the passed descriptor")
        assert os.read(read_end, 100) == b"through the passed descriptor"
        for fd in (*fds, read_end, write_end):
            os.close(fd)


def test_a_socket_closed_mid_message_is_a_connection_closed_error() -> None:
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    with theirs:
        ours.sendall((10).to_bytes(4, "big") + b"{}")
        ours.close()
        with pytest.raises(client.ClosedSocketError, match="2 of 10 bytes"):
            client.receive(theirs)


def test_a_message_that_is_not_an_object_is_a_daemon_error() -> None:
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    with ours, theirs:
        ours.sendall((2).to_bytes(4, "big") + b"[]")
        with pytest.raises(client.DaemonError, match="expected a JSON object"):
            client.receive(theirs)


@pytest.mark.parametrize("argv", [[], ["run", "default", "--out", "x"], ["scenarios"],
                                  ["--help"]])
def test_commands_the_daemon_does_not_serve_run_here(argv: list[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(client.NO_DAEMON, raising=False)
    assert client.delegate(argv) is None


def test_served_commands_run_here_when_no_daemon_listens(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(client.DIR_VARIABLE, str(tmp_path))
    monkeypatch.delenv(client.NO_DAEMON, raising=False)
    tmp_path.chmod(0o700)
    assert client.delegate(["info", "bag"]) is None
    assert client.ask("ping") is None
