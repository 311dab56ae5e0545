"""``fwds run``'s and ``fwds base-station``'s options: every option that does not apply to the
chosen mode or hosts is refused the same way (exit 2, naming it and when it applies), before
anything loads; a repeated option adds up however it is spelled; the defaults the help prints
are the values used; and the base station's command a dry run tells describes that run."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from fwds_bringup.cli import EXIT_BAD_INPUT, build_parser, main
from fwds_bringup.cli_reference import verb_help
from fwds_bringup.launch.hosts import HEARTBEAT_PERIOD, Discovery
from fwds_bringup.launch.layout import Layout
from fwds_bringup.launch.options import (
    HostOptions,
    LiveOptions,
    RunOptions,
    base_station_command,
)
from fwds_bringup.verbs import base_station, common, run
from fwds_kinematics.errors import ConfigError
from fwds_sim.wire.contract import RunMode
from fwds_sim.wire.qos import DEFAULT_REALTIME, RealtimeInputs, RealtimeQos

A_VALUE = {"--realtime-inputs": ["reliable"], "--history-depth": ["5"],
           "--discovery": ["server"], "--heartbeat-period": ["0.2"], "--link-loss": ["0.1"],
           "--link-rate": ["2mbit"], "--link-outage": ["1:2"], "--layout": ["single"],
           "--live": [], "--live-host": ["127.0.0.1"], "--live-port": ["0"]}
"""A valid value of each option that applies only sometimes."""
WHERE_REFUSED = {"--layout": ["--hosts", "per-robot"], "--live": ["--dry-run"]}
"""Where an option is refused, when not in a lockstep run on one host without --live."""


def _refusal(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == EXIT_BAD_INPUT
    return capsys.readouterr().err


def test_every_option_with_a_condition_has_a_value_to_try() -> None:
    assert set(run.RULES) == set(A_VALUE)


@pytest.mark.parametrize("option", sorted(run.RULES))
def test_an_option_that_does_not_apply_is_refused_naming_it_and_when_it_applies(
        option: str, capsys: pytest.CaptureFixture[str]) -> None:
    # Lockstep on one host refuses every realtime, host and live option; across hosts,
    # --layout; a dry run, --live.
    err = _refusal(["run", "no_such_scenario", "--out", "unused",
                    *WHERE_REFUSED.get(option, []), option, *A_VALUE[option]], capsys)
    assert option in err and f"only with {run.RULES[option].condition}" in err
    assert "no_such_scenario" not in err  # refused before the scenario is even looked for


def test_the_base_station_refuses_realtime_options_in_lockstep(
        capsys: pytest.CaptureFixture[str]) -> None:
    err = _refusal(["base-station", "default", "--out", "unused", "--domain-id", "7",
                    "--mode", "lockstep", "--history-depth", "3"], capsys)
    assert "--history-depth" in err and "only with --mode realtime" in err


def test_a_repeated_option_adds_up_however_it_is_spelled() -> None:
    parser = build_parser(["run"])
    once = parser.parse_args(["run", "x", "--out", "y", "--link-loss", "a=0.1", "b=0.2"])
    twice = parser.parse_args(["run", "x", "--out", "y", "--link-loss", "a=0.1",
                               "--link-loss", "b=0.2"])
    assert once.link_loss == twice.link_loss == ["a=0.1", "b=0.2"]


def test_the_defaults_the_verbs_print_are_those_they_use() -> None:
    assert DEFAULT_REALTIME.reading.value == common.DEFAULT_REALTIME_INPUTS
    assert DEFAULT_REALTIME.depth == common.DEFAULT_HISTORY_DEPTH
    assert run.HEARTBEAT_PERIOD == HEARTBEAT_PERIOD
    assert run.DISCOVERY[0] == Discovery.SIMPLE.value == HostOptions().discovery.value
    help_text = verb_help("run")
    assert "(default: best_effort)" in help_text and "(default: 10)" in help_text
    assert "README" not in help_text


def test_a_run_across_hosts_is_served_live_on_loopback_only() -> None:
    with pytest.raises(ConfigError, match="--live-host"):
        RunOptions(Path("x"), hosts=HostOptions(), live=LiveOptions("0.0.0.0"))
    assert RunOptions(Path("x"), hosts=HostOptions(), live=LiveOptions()).live is not None


def test_options_across_hosts_take_no_layout_but_per_node() -> None:
    with pytest.raises(ConfigError, match="--layout"):
        RunOptions(Path("x"), hosts=HostOptions(), layout=Layout.SINGLE)
    assert RunOptions(Path("x"), hosts=HostOptions()).layout_for(30) is Layout.PER_NODE


@pytest.mark.parametrize("mode", list(RunMode))
def test_the_base_station_command_of_a_dry_run_describes_its_run(mode: RunMode,
                                                                  tmp_path: Path) -> None:
    options = RunOptions(tmp_path, mode, 42, realtime=RealtimeQos(RealtimeInputs.RELIABLE, 3)
                         if mode is RunMode.REALTIME else DEFAULT_REALTIME)
    command = base_station_command(options, tmp_path / "scenario.yaml", tmp_path / "run")
    assert command[1:4] == ["-m", "fwds_bringup.cli", "base-station"]
    args = build_parser(["base-station"]).parse_args(command[3:])
    assert isinstance(args, argparse.Namespace)
    assert base_station.run_options(args) == RunOptions(tmp_path / "run", mode, 42,
                                                        realtime=options.realtime)
