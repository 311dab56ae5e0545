"""A scenario's ``links:`` section: each follower's posture link validated into the link model,
a bad value refused naming its field, and the verbs that run it or say they cannot."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from fwds_bringup.analysis.run_data import read_run
from fwds_bringup.cli import main
from fwds_bringup.scenario.scenario import load_scenario, parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_bringup.verbs.common import EXIT_OK
from fwds_kinematics.errors import ConfigError
from fwds_kinematics.leader_input import STALE_TIMEOUT
from fwds_kinematics.link import Bursts, CorruptionKind, Jitter, JitterKind, LinkSpec
from fwds_sim.wire.contract import Mode


def _with_links(links: object, duration: float | None = None) -> str:
    document = yaml.safe_load(resolve("default").read_text())
    document["links"] = links
    if duration is not None:
        document["timing"]["duration"] = duration
    return yaml.safe_dump(document)


def test_every_field_of_a_link_reaches_the_link_model_and_followers_can_have_their_own() -> None:
    scenario = parse_scenario(_with_links({
        "posture": {"delay": 0.1, "jitter": {"kind": "normal", "scale": 0.01, "bound": 0.05},
                    "loss": 0.05, "bursts": {"p": 0.01, "r": 0.2, "loss_bad": 0.9},
                    "duplicate": 0.02, "reorder": {"probability": 0.05, "delay": 0.03},
                    "corrupt": {"probability": 0.01, "kind": "bits"},
                    "outages": [[10, 12], [20.5, 21]], "seed": 7},
        "followers": {"follower2": {"posture": {"delay": 0.2}}}}), "x.yaml")
    assert scenario.links.posture == {
        "follower1": LinkSpec(0.1, Jitter(JitterKind.NORMAL, 0.01, 0.05), 0.05,
                              Bursts(0.01, 0.2, 0.0, 0.9), 0.02, 0.05, 0.03, 0.01,
                              CorruptionKind.BITS, ((10.0, 12.0), (20.5, 21.0)), 7),
        "follower2": LinkSpec(delay=0.2)}
    assert scenario.links.impaired == ["follower1", "follower2"]
    assert scenario.links.command == {"follower1": LinkSpec(), "follower2": LinkSpec()}


def test_command_links_are_read_like_posture_links_shared_or_a_followers_own() -> None:
    scenario = parse_scenario(_with_links({
        "command": {"delay": 0.02, "seed": 1},
        "followers": {"follower2": {"command": {"loss": 0.3}}}}), "x.yaml")
    assert scenario.links.command == {"follower1": LinkSpec(delay=0.02, seed=1),
                                      "follower2": LinkSpec(loss=0.3)}
    assert scenario.links.impaired_postures == []
    assert scenario.links.impaired == scenario.links.impaired_commands == [
        "follower1", "follower2"]


def test_a_scenario_without_links_has_perfect_ones() -> None:
    scenario = load_scenario(resolve("default"))
    assert scenario.links.impaired == []
    assert set(scenario.links.posture) == {"follower1", "follower2"}
    assert scenario.links.prediction_horizon == STALE_TIMEOUT  # the default: predict


@pytest.mark.parametrize(("links", "field"), [
    ({"posture": {"loss": 1.5}}, "links.posture.loss"),
    ({"posture": {"delay": -0.1}}, "links.posture.delay"),
    ({"posture": {"outages": [[3, 1]]}}, "links.posture.outages[0]"),
    ({"posture": {"outages": [3, 1]}}, "links.posture.outages[0]"),
    ({"posture": {"jitter": {"kind": "cauchy", "scale": 1, "bound": 1}}},
     "links.posture.jitter.kind"),
    ({"posture": {"bursts": {"p": 0.1}}}, "links.posture.bursts.r"),
    ({"posture": {"corrupt": {"probability": 0.1, "kind": "zeros"}}},
     "links.posture.corrupt.kind"),
    ({"posture": {"lag": 2}}, "links.posture.lag"),
    ({"followers": {"nobody": {"posture": {}}}}, "links.followers.nobody"),
    ({"command": {"delay": -0.1}}, "links.command.delay"),
])
def test_an_impossible_link_is_refused_naming_its_field(links: object, field: str) -> None:
    with pytest.raises(ConfigError) as caught:
        parse_scenario(_with_links(links), "x.yaml")
    assert (caught.value.source, caught.value.field) == ("x.yaml", field)


def test_fwds_sim_runs_an_outage_and_its_bag_shows_the_stale_input_and_the_refusals(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "outage.yaml"
    scenario.write_text(_with_links({"posture": {"outages": [[2.0, 3.0]], "corrupt": {
        "probability": 0.1}, "duplicate": 0.1, "seed": 3}}, duration=5.0))
    out = tmp_path / "run"
    assert main(["sim", str(scenario), "--out", str(out), "--no-figures"]) == EXIT_OK
    assert "running on numpy" in capsys.readouterr().err
    run = read_run(out / "bag")
    for series in run.followers.values():
        stale = [t for t, mode in zip(series.time, series.mode, strict=True)
                 if mode == Mode.STALE_INPUT]
        assert stale and 2.4 < stale[0] < 2.6 and stale[-1] < 3.05
        assert series.rejected[-1] > 0  # corrupted copies refused, duplicates dropped


def test_prediction_is_on_by_default_to_the_stale_timeout_and_none_turns_it_off() -> None:
    assert load_scenario(resolve("default")).links.prediction_horizon == STALE_TIMEOUT
    assert parse_scenario(_with_links({"prediction": {}}),
                          "x.yaml").links.prediction_horizon == STALE_TIMEOUT
    assert parse_scenario(_with_links({"prediction": {"kind": "model"}}),
                          "x.yaml").links.prediction_horizon == 0.5
    assert parse_scenario(_with_links({"prediction": {"kind": "model", "horizon": 0.3}}),
                          "x.yaml").links.prediction_horizon == 0.3
    assert parse_scenario(_with_links({"prediction": {"kind": "none"}}),
                          "x.yaml").links.prediction_horizon == 0.0
    with pytest.raises(ConfigError, match=r"links\.prediction\.kind"):
        parse_scenario(_with_links({"prediction": {"kind": "kalman"}}), "x.yaml")
