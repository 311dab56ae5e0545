"""docs/metrics.schema.json: it states the TypedDict model key for key and type for type, the
metrics.json files ``fwds sim`` and ``fwds report`` write match it, and it rejects broken
documents."""

from __future__ import annotations

import copy
import json
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jsonschema  # type: ignore[import-untyped]
import pytest
import yaml

from fwds_bringup.analysis.metrics_model import (
    CommandLinkMetrics,
    EventFollowerMetrics,
    EventMetrics,
    FollowerMetrics,
    LatencyMetrics,
    LinkMetrics,
    Metrics,
    NonFiniteRecord,
    PairSeparation,
    PublisherRecord,
    SeparationMetrics,
)
from fwds_bringup.analysis.pipeline import report, write_all
from fwds_bringup.scenario.events import EVENT_KINDS
from fwds_bringup.scenario.scenario import parse_scenario
from fwds_bringup.scenario.shipped import resolve
from fwds_kinematics.batch import simulate
from tests.support.bag_support import with_publishers
from tests.support.metrics_support import metrics_schema, valid_metrics, validator

_JSON_TYPES = {bool: "boolean", int: "integer", float: "number", str: "string",
               type(None): "null"}


def _json_types(annotation: object) -> set[str]:
    """The JSON types a key's annotation allows (``float | None``: number and null)."""
    if typing.get_origin(annotation) is typing.NotRequired:
        (annotation,) = typing.get_args(annotation)
    if isinstance(annotation, types.UnionType):
        return {_JSON_TYPES[arg] for arg in typing.get_args(annotation)}
    if typing.get_origin(annotation) is dict or typing.is_typeddict(annotation):
        return {"object"}
    if typing.get_origin(annotation) is list:
        return {"array"}
    assert isinstance(annotation, type)
    return {_JSON_TYPES[annotation]}


def _schema_types(entry: dict[str, Any]) -> set[str]:
    schema = metrics_schema()
    if "$ref" in entry:
        entry = schema["$defs"][entry["$ref"].rpartition("/")[2]]
    stated = entry["type"]
    return {stated} if isinstance(stated, str) else set(stated)


@pytest.mark.parametrize(("model", "where"), [(Metrics, ()), (FollowerMetrics, ("follower",)),
                                              (LatencyMetrics, ("latency",)),
                                              (LinkMetrics, ("link",)),
                                              (CommandLinkMetrics, ("command_link",)),
                                              (PublisherRecord, ("publisher",)),
                                              (NonFiniteRecord, ("non_finite",)),
                                              (EventMetrics, ("event",)),
                                              (EventFollowerMetrics, ("event_follower",)),
                                              (SeparationMetrics, ("separation",)),
                                              (PairSeparation, ("pair_separation",))],
                         ids=["top", "follower", "latency", "link", "command_link",
                              "publisher", "non_finite", "event", "event_follower", "separation",
                              "pair_separation"])
def test_the_schema_states_each_typeddict_key_for_key_and_type_for_type(
        model: Any, where: tuple[str, ...]) -> None:
    schema = metrics_schema()
    node = schema["$defs"][where[0]] if where else schema
    hints = typing.get_type_hints(model, include_extras=True)
    assert list(node["properties"]) == list(hints)
    assert set(node["required"]) == model.__required_keys__
    assert node["additionalProperties"] is False
    for key, annotation in hints.items():
        assert _schema_types(node["properties"][key]) == _json_types(annotation), key


def test_the_realtime_publisher_and_event_keys_are_optional_and_come_in_pairs() -> None:
    assert Metrics.__optional_keys__ == {"latency", "missed_deadlines", "recorder_dropouts",
                                         "publishers", "unexpected_publishers", "events",
                                         "separation"}
    assert metrics_schema()["dependentRequired"] == {
        "latency": ["missed_deadlines"], "missed_deadlines": ["latency"],
        "publishers": ["unexpected_publishers"], "unexpected_publishers": ["publishers"]}


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """What ``fwds sim`` writes (its library path, :func:`write_all`) for the default formation
    cut to 3 s."""
    document = yaml.safe_load(resolve("default").read_text(encoding="utf-8"))
    document["timing"]["duration"] = 3.0
    scenario = parse_scenario(yaml.safe_dump(document), "default (3 s)")
    out = tmp_path_factory.mktemp("schema") / "run"
    write_all(scenario, simulate(scenario.formation, scenario.initial, scenario.timing), out)
    return out


def test_the_metrics_json_fwds_sim_writes_matches_the_schema(sim_dir: Path) -> None:
    metrics = valid_metrics(sim_dir / "metrics.json")
    assert metrics["scenario"] == "default"
    assert list(metrics["followers"]) == ["follower1", "follower2"]
    assert "latency" not in metrics  # a batch bag is not a realtime one


def test_the_schema_names_every_kind_of_event_a_scenario_may_have() -> None:
    kind = metrics_schema()["$defs"]["event"]["properties"]["kind"]
    assert kind["enum"] == list(EVENT_KINDS)


def test_the_shipped_reshape_s_metrics_with_every_follower_event_match_the_schema(
        tmp_path: Path) -> None:
    document = yaml.safe_load(resolve("reshape").read_text(encoding="utf-8"))
    document["events"].append({"t": 34.0, "controller": {"robot": "follower1",
                                                         "name": "cascade"}})
    document["events"].sort(key=lambda event: event["t"])
    scenario = parse_scenario(yaml.safe_dump(document), "reshape")
    assert {event.kind.value for event in scenario.events} == set(EVENT_KINDS) - {
        "leader_profile"}
    write_all(scenario, simulate(scenario.formation, scenario.initial, scenario.timing),
              tmp_path / "run", figures=False)
    valid_metrics(tmp_path / "run" / "metrics.json")


@pytest.mark.slow  # a whole batch run and report: seconds
def test_the_metrics_json_fwds_report_writes_matches_the_schema(sim_dir: Path,
                                                                  tmp_path: Path) -> None:
    report([sim_dir / "bag"], tmp_path / "one")
    assert valid_metrics(tmp_path / "one" / "metrics.json") == valid_metrics(
        sim_dir / "metrics.json")
    report([sim_dir / "bag", sim_dir / "bag"], tmp_path / "two", labels=["a", "b"])
    for label in ("a", "b"):
        valid_metrics(tmp_path / "two" / label / "metrics.json")


def _drop_top(document: dict[str, Any]) -> None:
    del document["followers"]


def _extra_top(document: dict[str, Any]) -> None:
    document["surprise"] = 1


def _null_not_nullable(document: dict[str, Any]) -> None:
    document["followers"]["follower1"]["saturation_time_s"] = None


def _string_for_number(document: dict[str, Any]) -> None:
    document["duration_s"] = "3.0"


def _bool_for_integer(document: dict[str, Any]) -> None:
    document["followers"]["follower1"]["frame_switches"] = True


def _negative_count(document: dict[str, Any]) -> None:
    document["followers"]["follower1"]["jam_events"] = -1


def _drop_follower_key(document: dict[str, Any]) -> None:
    del document["followers"]["follower2"]["jammed_time_s"]


def _extra_follower_key(document: dict[str, Any]) -> None:
    document["followers"]["follower2"]["jammed_steps"] = 3


def _latency_alone(document: dict[str, Any]) -> None:
    document["latency"] = {"p50_ms": 1.0, "p99_ms": 2.0, "samples": 3, "deadline_ms": 10.0}


@pytest.mark.parametrize("breaks", [_drop_top, _extra_top, _null_not_nullable,
                                    _string_for_number, _bool_for_integer, _negative_count,
                                    _drop_follower_key, _extra_follower_key, _latency_alone])
def test_a_broken_metrics_document_is_rejected(
        sim_dir: Path, breaks: Callable[[dict[str, Any]], None]) -> None:
    document = json.loads((sim_dir / "metrics.json").read_text(encoding="utf-8"))
    validator().validate(document)
    broken = copy.deepcopy(document)
    breaks(broken)
    with pytest.raises(jsonschema.ValidationError):
        validator().validate(broken)


def test_a_runs_publishers_come_into_metrics_json_valid(sim_dir: Path, tmp_path: Path) -> None:
    noted = with_publishers(sim_dir / "bag", tmp_path / "bag", [
        {"topic": "/clock", "node": "/fwds_recorder", "gid": "0a", "first_seen": "t0",
         "last_seen": "t1", "expected": True},
        {"topic": "/clock", "node": "/intruder", "gid": "0b", "first_seen": "t0",
         "last_seen": "t1", "expected": False}])
    report([noted], tmp_path / "report", figures=False)
    document = valid_metrics(tmp_path / "report" / "metrics.json")
    assert [p["node"] for p in document["publishers"]] == ["/fwds_recorder", "/intruder"]
    assert document["unexpected_publishers"] == 1
