"""The typed model of metrics.json: what :func:`~fwds_bringup.analysis.metrics.compute_metrics`
returns and :func:`read_metrics` reads back, key for key (docs/metrics.schema.json states the
same as a JSON Schema, and a test keeps the two equal).

Every number is a finite float or int, or ``None`` (JSON ``null``) where it is undefined (each
key's docstring says when); a statistic of a series is taken over its finite samples, and
``non_finite`` says which were not; times in s from the start of sim time, lengths in m,
angles in deg. The key order of each TypedDict is the order metrics.json writes.

No ``from __future__ import annotations`` here: TypedDict tells ``NotRequired`` keys apart at
run time only from evaluated annotations, and the schema test reads them.
"""

import json
from pathlib import Path
from typing import NotRequired, TypedDict, cast


class LinkCounts(TypedDict):
    """What a link did to the messages sent over it, counted from both sides of the bag."""

    sent: int
    """Messages sent (the leader's postures, or the controller's commands)."""
    delivered: int
    """Copies the link delivered (duplicates and corrupted ones included)."""
    lost: int
    """Messages the link dropped, every copy: they never arrive (its loss, bursts and outages,
    from the link model replayed on the sent stamps; without the scenario, every message no
    copy of which is in the bag)."""
    in_flight: int
    """The other messages no copy of which is in the bag: on their way when the run ended
    (over DDS, also any the network or the recorder dropped); 0 without the scenario."""
    duplicated: int
    """Copies beyond the first of a message."""
    reordered: int
    """Copies that arrived after a newer message's (overtaken on the way)."""
    rejected: int
    """Copies the receiver refused (corrupted)."""


class LinkMetrics(LinkCounts):
    """``link`` of a follower whose posture link was impaired (the bag has both sides)."""

    posture_age_p50_s: float | None
    """Median age (s) of the posture the controller used, over its samples after the first
    posture; null if none arrived."""
    posture_age_p99_s: float | None
    posture_age_max_s: float | None
    stale_time_s: float
    """Time (s) in mode "stale input" (slowing to a stop)."""
    rms_slot_error_m: float | None
    """Over the run (m): the follower's distance from its slot (eq. 11) of where the leader
    really is (its odometry), not of the posture the follower had; null without the scenario."""
    max_slot_error_m: float | None


class CommandLinkMetrics(LinkCounts):
    """``command_link`` of a follower whose command link (controller to car) was impaired."""

    delay_p50_s: float | None
    """Median time (s) from a command's stamp to a valid copy's arrival; null if none
    arrived."""
    delay_p99_s: float | None
    delay_max_s: float | None


class InputMetrics(TypedDict):
    """``input`` of every follower: how old and how stale its leader postures were, as its
    controller reported them (on the follower's own clock: across hosts, what the network did
    to them)."""

    posture_age_p50_s: float | None
    """Median age (s) of the newest posture taken, over the controller's samples after the
    first posture; null if none came (or the recording predates the report)."""
    posture_age_p99_s: float | None
    posture_age_max_s: float | None
    stale_time_s: float
    """Time (s) in mode "stale input" (slowing to a stop): the stall."""
    longest_stale_s: float
    """The longest stretch (s) in mode "stale input"."""


class PlannerMetrics(TypedDict):
    """``planner`` of a follower on the mpc law: its solves, how long they took (wall time, on
    the machine that ran the controller) and how many its fallback law took instead."""

    solves: int
    """Controller samples answered by a solve."""
    solve_time_p50_s: float | None
    solve_time_p99_s: float | None
    solve_time_max_s: float | None
    fallbacks: int
    """Samples whose plan could not be solved (the fallback law answered them)."""


class NonFiniteRecord(TypedDict):
    """Samples of one field of one topic that were not finite, which the statistics of
    :class:`FollowerMetrics` pass over."""

    topic: str
    """The topic (and for ``/diagnostics`` the status's name)."""
    field: str
    """The field of its messages (a status key, or a message field)."""
    reason: str
    """Why: "before the first leader posture: no target to measure against" (a controller
    status sent while it had no posture yet: it slows to a stop), or "not finite"."""
    samples: int
    first_time_s: float
    last_time_s: float


class FollowerMetrics(TypedDict):
    """One follower's entry of ``followers``."""

    converged: bool
    """``convergence_time_s`` is not null."""
    convergence_time_s: float | None
    """First stamp (s) from which the position error stays below ``threshold_m`` to the end
    (its samples that are not finite passed over); null: it did not converge."""
    rms_position_error_m: float | None
    """Over the whole run (m); null only if no sample is finite (no controller status)."""
    rms_position_error_after_convergence_m: float | None
    """Null: it did not converge."""
    final_position_error_m: float | None
    """The last finite sample (m); null only if no sample is finite."""
    max_abs_nu: float | None
    """Front-point speed |V| (m/s), from odometry; null only if no sample is finite."""
    max_abs_omega: float | None
    """Commanded steering rate |omega| (rad/s); null only if no command is finite."""
    max_abs_phi_deg: float | None
    """Steering angle |phi| (deg); null only if no sample is finite."""
    max_abs_heading_error_after_convergence_deg: float | None
    """Null: it did not converge."""
    final_heading_error_deg: float | None
    """Signed (deg), the last finite sample; null only if no sample is finite."""
    frame_switches: int
    """Final count."""
    saturation_time_s: float
    """Time (s) with a limit cutting a non-zero command (not while stopped by the guard)."""
    guarded_samples: int
    """Controller samples with a guard active."""
    blown_up: bool
    """A raw command was huge or not finite."""
    first_blow_up_time_s: float | None
    """First stamp (s) with a blow-up; null: none."""
    jam_events: int | None
    """Jams so far at the end; null without car status in the bag."""
    jammed_time_s: float | None
    """Time (s) driving without moving, at every odometry sample; null without car status."""
    diverged: bool
    diverged_time_s: float | None
    """First stamp (s) with the controller diverged (and stopped); null: it did not."""
    non_finite_samples: int
    """Samples the statistics above passed over, not being finite (the sum of
    ``non_finite``)."""
    non_finite: list[NonFiniteRecord]
    """Where they were, by topic, field and why (empty: none)."""
    input: InputMetrics
    link: NotRequired[LinkMetrics]
    """Only for a follower whose posture link was impaired."""
    command_link: NotRequired[CommandLinkMetrics]
    """Only for a follower whose command link was impaired."""
    planner: NotRequired[PlannerMetrics]
    """Only for a follower that ran the mpc law."""


class LatencyMetrics(TypedDict):
    """``latency`` of a realtime bag: a command's receive time minus its stamp."""

    p50_ms: float | None
    p99_ms: float | None
    max_ms: float | None
    samples: int
    """Commands measured."""
    deadline_ms: float | None
    """One controller period (ms); null without the scenario."""


class RealtimeMetrics(TypedDict):
    """The realtime-only keys, as :func:`~fwds_bringup.analysis.metrics.latency_metrics`
    computes them."""

    latency: LatencyMetrics
    missed_deadlines: int | None
    """Commands later than one controller period; null without the scenario."""


class PublisherRecord(TypedDict):
    """A publisher the run's recorder saw (:class:`fwds_sim.wire.origin.PublisherNote`)."""

    topic: str
    node: str
    """Its node, fully qualified (``?`` while the graph did not name it)."""
    gid: str
    """Its endpoint GID (hex)."""
    first_seen: str
    """UTC, ISO 8601."""
    last_seen: str
    expected: bool
    """The run started it: the run's graph names its node as a publisher of the topic."""


class EventFollowerMetrics(TypedDict):
    """One follower an event touched, over the event's window (from the event to the next
    one, or the end)."""

    reconvergence_time_s: float | None
    """From the event until the position error is below the threshold for the rest of the
    window (s); null if it is not by the window's end."""
    peak_position_error_m: float | None
    """The largest position error in the window (m); null without a finite one."""
    max_abs_nu: float | None
    """The largest drive speed the car applied in the window (m/s)."""
    max_abs_omega: float | None
    """The largest steering rate commanded in the window (rad/s)."""
    saturation_time_s: float
    """How long the limits cut the command in the window (s)."""


class EventMetrics(TypedDict):
    """One event of the scenario's timeline."""

    t_s: float
    """When the event took effect (s): the first step at or after its stated time."""
    kind: str
    """slot, shape, gains, controller, follows or leader_profile."""
    window_end_s: float
    """The end of its window (s): the next event, or the run's end."""
    followers: dict[str, EventFollowerMetrics]
    """Each follower it touched, by name."""


class PairSeparation(TypedDict):
    """Two robots' least footprint separation."""

    robots: list[str]
    """The pair, in the scenario's order."""
    min_separation_m: float
    """The least distance between their footprints (m; 0 when they touch or overlap)."""
    at_s: float
    """When (s)."""


class SeparationMetrics(TypedDict):
    """How close the robots came (scenarios with ``safety:`` or obstacles)."""

    safety_filter: bool
    """Whether the safety filter ran."""
    pairs: list[PairSeparation]
    """Every pair of robots."""
    min_clearance_m: dict[str, float | None]
    """Per follower, the least distance of its footprint from an obstacle (m; null without
    obstacles)."""
    hold_time_s: dict[str, float]
    """Per follower, how long (s) it was in separation hold or deadlock (its controller's
    mode)."""
    contacts: list[str]
    """Each pair that touched and each follower that touched an obstacle, in words: any
    fails the run."""


class Metrics(TypedDict):
    """The whole of metrics.json."""

    scenario: str
    """The scenario's name ("" for a bag without one)."""
    duration_s: float
    """Last minus first leader odometry stamp (s)."""
    samples: int
    """Leader odometry messages."""
    threshold_m: float
    """The convergence threshold on the position error (m)."""
    all_converged: bool
    """Every follower converged (true with no followers)."""
    any_diverged: bool
    """Some follower's controller diverged (and stopped)."""
    followers: dict[str, FollowerMetrics]
    """By name, in the scenario's order."""
    latency: NotRequired[LatencyMetrics]
    """Realtime bags only (receive times as log times)."""
    missed_deadlines: NotRequired[int | None]
    """Realtime bags only."""
    recorder_dropouts: NotRequired[int]
    """States (odometry, joint states) the cars published up to their last status that the
    bag lacks; only where the car statuses count what they published."""
    publishers: NotRequired[list[PublisherRecord]]
    """Runs over DDS: every publisher seen on the run's topics."""
    unexpected_publishers: NotRequired[int]
    """Runs over DDS: how many of ``publishers`` the run did not start."""
    events: NotRequired[list[EventMetrics]]
    """Scenarios with an ``events:`` timeline: each event, in time order."""
    separation: NotRequired[SeparationMetrics]
    """Scenarios with ``safety:`` or obstacles: how close the robots came."""


def read_metrics(path: Path) -> Metrics:
    """metrics.json at ``path`` as written by
    :func:`~fwds_bringup.analysis.metrics.write_metrics` (trusted, not validated: the tests
    validate what the project writes against docs/metrics.schema.json)."""
    return cast(Metrics, json.loads(path.read_text(encoding="utf-8")))
