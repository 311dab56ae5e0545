"""The reproduction document's Markdown: a pure function of its findings.

Numbers are printed at fixed precision, and a value that rounds to zero prints without a sign,
so the text is the same bytes whenever the runs are (the same pinned versions). Nothing here
is measured: every number comes from :class:`fwds_bringup.reproduction.facts.Findings` or
from the paper's own data (:mod:`fwds_bringup.reproduction.paper_data`).
"""

# The document writes the paper's Greek symbols and typographic minus signs and dashes.
# ruff: noqa: RUF001

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from fwds_bringup.analysis.report_page import markdown_table
from fwds_bringup.reproduction.facts import (
    EXPERIMENT,
    JAMMING,
    SIMULATION,
    ControllerRow,
    Findings,
    JamRow,
)
from fwds_bringup.reproduction.paper_data import STATED_SIMULATION_BEARING_DEG, Point
from fwds_bringup.scenario.scenario import Scenario, gains_of
from fwds_kinematics.controllers import ControllerName
from fwds_kinematics.follower import BLOW_UP_FACTOR
from fwds_kinematics.frame import SWITCH_WINDOW
from fwds_kinematics.leader import Circle, ConstantInputs, FigureEight, Segment, Straight
from fwds_kinematics.state import ModelKind

COMMAND = "./fwds reproduce"


def num(value: float | None, digits: int = 2) -> str:
    """``value`` at ``digits`` decimals ("-" for None); never "-0.00"."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{round(value, digits) + 0.0:.{digits}f}"


def _deg(radians: float) -> str:
    return num(math.degrees(radians), 2)


def _point(point: Point, digits: int = 2) -> str:
    return f"({num(point.x, digits)}, {num(point.y, digits)})"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _segment(segment: Segment) -> str:
    if isinstance(segment, ConstantInputs):
        text = f"constant inputs ν = {num(segment.nu, 4)} m/s, ω = {num(segment.omega, 4)} rad/s"
    elif isinstance(segment, Circle):
        text = (f"a {segment.turn.value} circle of radius {num(segment.radius)} m at "
                f"{num(segment.speed)} m/s")
    elif isinstance(segment, Straight):
        text = f"straight on at {num(segment.speed)} m/s"
    else:
        assert isinstance(segment, FigureEight)
        text = f"a figure-eight at {num(segment.speed)} m/s, {num(segment.period)} s an eight"
    return text if math.isinf(segment.duration) else f"{text} for {num(segment.duration)} s"


def _gains(pairs: Iterable[tuple[str, float]]) -> str:
    return ", ".join(f"{name} {value:g}" for name, value in pairs)


def setup(scenario: Scenario) -> list[str]:
    """The scenario's set-up as a bullet list, from the scenario itself."""
    formation, initial = scenario.formation, scenario.initial
    leader = formation.leader
    robot = leader.robot
    start = initial.leader
    profile = "; then ".join(_segment(s) for s in leader.profile.segments)
    lines = [
        f"- leader `{leader.name}` ({robot.model.value}, d = {num(robot.wheelbase)} m) from "
        f"(x, y, θ, φ) = ({num(float(start.x))} m, {num(float(start.y))} m, "
        f"{_deg(float(start.theta))}°, {_deg(float(start.phi))}°), driving {profile};",
    ]
    for spec, posture in zip(formation.followers, initial.followers, strict=True):
        law = spec.controller
        gains = _gains(gains_of(law).items())
        limits = spec.robot.limits
        lines.append(
            f"- follower `{spec.name}` ({spec.robot.model.value}, d = "
            f"{num(spec.robot.wheelbase)} m) from ({num(float(posture.x))} m, "
            f"{num(float(posture.y))} m, {_deg(float(posture.theta))}°, "
            f"{_deg(float(posture.phi))}°), slot l = {num(float(spec.slot.distance), 3)} m at "
            f"bearing {_deg(float(spec.slot.bearing))}°, on `{law.name.value}` ({gains}; "
            f"{law.reference.value} reference); limits |ν| ≤ {num(limits.max_speed)} m/s, "
            f"|ω| ≤ {num(limits.max_steer_rate)} rad/s, |φ| ≤ {_deg(limits.max_steer)}°"
            + (f", jams past {_deg(limits.jam_angle)}° under drive;"
               if spec.robot.model is ModelKind.CONVENTIONAL else ";"))
    timing = scenario.timing
    lines.append(f"- {num(timing.duration)} s at dt = {num(timing.dt, 3)} s; convergence "
                 f"threshold {num(scenario.convergence_threshold, 3)} m, divergence distance "
                 f"{num(timing.divergence_distance, 1)} m.")
    return lines


def controller_table(rows: Sequence[ControllerRow]) -> list[str]:
    """One line per controller and follower."""
    header = ("controller", "gains", "run (s)", "follower", "converged", "t_conv (s)",
              "final error (m)", "RMS error (m)", "first blow-up (s)", "diverged (s)")
    return markdown_table(header, (
        (f"`{r.controller}`" + (" (as stated)" if r.as_stated else ""), _gains(r.gains),
         num(r.duration), r.follower, _yes(r.converged), num(r.convergence_time),
         num(r.final_error, _error_digits(r)), num(r.rms_error, _error_digits(r)),
         num(r.blow_up_time), num(r.diverged_time)) for r in rows))


def _error_digits(row: ControllerRow) -> int:
    """Decimals of a row's errors: to the mm where the follower converged, to 0.1 m where it
    did not (those depend on the floating point's last bits, which differ between CPUs)."""
    return 3 if row.converged else 1


def _rows_of(rows: Sequence[ControllerRow], name: ControllerName) -> list[ControllerRow]:
    return [row for row in rows if row.controller == name.value]


def _outcome(rows: Sequence[ControllerRow]) -> str:
    """How a law did over its followers, in words."""
    done = [row for row in rows if row.converged]
    times = ", ".join(f"`{row.follower}` in {num(row.convergence_time)} s" for row in done)
    blown = [row.blow_up_time for row in rows if row.blow_up_time is not None]
    if len(done) == len(rows):
        after = f", after a blow-up at {num(min(blown))} s" if blown else ""
        return f"converges ({times}){after}"
    # Only without a blow-up: after one, when the error dips depends on the last bits.
    lost = [row for row in rows if not row.converged and row.first_within is not None
            and row.blow_up_time is None]
    left = "".join(f" (`{row.follower}` came within the threshold at {num(row.first_within)} s "
                   "but did not stay)" for row in lost)
    blow = f", its commands blowing up first at {num(min(blown))} s" if blown else ""
    if not done:
        return f"does not converge{left}{blow}"
    others = " and ".join(f"`{row.follower}`" for row in rows if not row.converged)
    return f"converges for {times} but not for {others}{left}{blow}"


def _wrap_deg(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


def _image(title: str, path: str) -> str:
    return f"![{title}]({path})"


def _panels(run: str, paths: Sequence[str]) -> list[str]:
    """Figure 4's four panels, then the steering panel."""
    titles = [f"{run}: Figure 4{letter}" for letter in "abcd"] + [f"{run}: steering angles"]
    return [_image(title, path) for title, path in zip(titles, paths, strict=True)]


def header(findings: Findings) -> list[str]:
    versions = ", ".join(f"{name} {version}" for name, version in findings.versions)
    return [
        "# The paper, reproduced",
        "",
        "<!-- Generated by `make reproduction`: edit fwds_bringup/reproduction*.py, not this "
        "file. -->",
        "",
        f"Made by `{COMMAND}` (`make reproduction`) from the shipped scenarios "
        f"`{SIMULATION}`, `{EXPERIMENT}` and `{JAMMING}`, with {versions}. A test regenerates "
        "it and fails when this page is not what the command makes.",
        "",
        "Every run is the batch run of `fwds sim`: the closed loop simulated in one process, "
        "recorded as a rosbag2 bag, and every number and figure here read back from that bag. "
        "A lockstep run over DDS (`fwds run`, one process per node) gives the same "
        "trajectories to 1e-9 m (`tests/fwds_bringup/test_run.py`), so these are also the "
        "DDS stack's results.",
        "",
        "Words used below: *converged*: the position error stays under the scenario's "
        "threshold from t_conv to the end of the run; *blow-up*: a raw command not finite or "
        f"over {BLOW_UP_FACTOR:g} times its limit (the car then applies its limits); "
        "*diverged*: the position error past the divergence distance, after which the "
        "follower is stopped. Errors are those of the front point from its target; where a "
        "follower did not converge they are given to 0.1 m, since past a blow-up they depend "
        "on the last bits of the floating-point arithmetic, which differ between CPUs.",
    ]


def simulation(findings: Findings) -> list[str]:
    rows = findings.simulation
    spiral = findings.spiral
    bearings = " and ".join(f"{_deg(float(f.slot.bearing))}°"
                            for f in findings.scenarios[SIMULATION].formation.followers)
    paper = _rows_of(rows, ControllerName.PAPER)
    backstepping = _rows_of(rows, ControllerName.BACKSTEPPING)
    psi90 = spiral.leader_psi_90_time
    reach = (f"; its direction of travel θ + φ reaches 90° at {num(psi90)} s" if psi90 is not None
             else "")
    blow_ups = "; ".join(
        f"`{b.follower}` at {num(b.time)} s, with its target's θ_d + φ_d at {num(b.target_psi)}° "
        f"(its own θ + φ: {num(b.psi)}°)" for b in spiral.blow_ups) or "never"
    lines = [
        "",
        "## 1. The paper's simulation as stated",
        "",
        f"Scenario `{SIMULATION}`, the paper's Figure 4 set-up with one fix: the paper gives "
        f"both followers a bearing of {num(STATED_SIMULATION_BEARING_DEG, 0)}°, which puts them "
        f"on one point, so they sit at {bearings}:",
        "",
        *setup(findings.scenarios[SIMULATION]),
        "",
        "Each law at the gains shown (the paper's printed law as the scenario states it, the "
        "corrected ones at their defaults):",
        "",
        *controller_table(rows),
        "",
        "### What diverges, and why",
        "",
        f"- The leader does not drive a circle. A constant steering *rate* turns its steering "
        f"angle from {num(spiral.leader_phi_start)}° to {num(spiral.leader_phi_end)}° within "
        f"the run, so its front point's turning radius d / |sin φ| shrinks to "
        f"{num(spiral.leader_radius_end)} m: a spiral{reach}.",
        f"- The printed law (`paper`: eqs. 23–24 on the chain of eqs. 7–8 and the target of "
        f"eq. 11, exactly as printed) {_outcome(paper)}. Blow-ups: {blow_ups}. Its reference "
        "terms hold sec³ and sec⁴ of the target's direction of travel θ_d + φ_d, and eq. 24 "
        "divides by cos(θ + φ), so the law cannot carry a target through ±90°, which a "
        "turning target reaches every half turn. Underneath, the design has no footing (the "
        "project's re-derivation, MATH.md, found each of these; the modules cite it):",
        "  - eqs. 7–8 are not a chained form. With z3 = tan(θ + φ), the FWDS kinematics (eq. 4) "
        "give ż3 − z2·u1 = ω sec²(θ + φ), not 0: z3 moves with the steering rate directly. A "
        "chained form does exist on the rear-axle point, z = (x_r, tan φ / (d cos³θ), tan θ, "
        "y_r) with u1 = ν cos φ cos θ (`fwds_kinematics/chained.py`); it needs |θ| < 90°, "
        "which is why the corrected chain laws rotate their frame;",
        "  - eq. 24 divides ω by d²[…] where inverting eq. 8 gives d[…]; the ξ list after "
        "eq. 23 flips the signs of ξ2 and ξ3 against eq. 16; the second line of eq. 17 should "
        "read ξ̇2 = u1d ξ3 − u2 ξ4;",
        "  - eq. 11's target posture (the leader's θ and φ at an offset point) is one no car "
        "can hold while the leader turns: the point slips sideways. The corrected laws keep "
        "eq. 11's point and take heading and steering from a virtual trailer pulled along it "
        "(`fwds_kinematics/reference.py`).",
        f"- Corrected backstepping (`backstepping`: eqs. 20 and 22 on the corrected chain, "
        f"frame rotation, a floor under eq. 22's denominator) {_outcome(backstepping)}."
        + ("" if all(row.converged for row in backstepping) else
           " Its Lyapunov function decreases only semi-definitely (V̇ = −k1 (ξ1 + ξ3)² − "
           "k2 ξ4²): nothing makes ξ1 and ξ2 settle unless the reference keeps exciting them, "
           "and eq. 22's denominator must stay positive. The law is local."),
        f"- The speed-scaled law (`cascade`: poles at λ per metre travelled, no denominator) "
        f"{_outcome(_rows_of(rows, ControllerName.CASCADE))}; the front-point law "
        f"(`front_point`: the front point steered as a unicycle with heading θ + φ, no chain, "
        f"so no singularity at θ or φ = ±90°) "
        f"{_outcome(_rows_of(rows, ControllerName.FRONT_POINT))}.",
        "",
        _image("position errors under every law", findings.figures.simulation_errors),
        "",
        f"Figure 4 of the paper, from our `{findings.figure4_run}` run of this scenario "
        "(trajectories, front-point speeds, position error, heading error), and the steering "
        "angles:",
        "",
        *_panels("simulation", findings.figures.simulation_panels),
    ]
    return lines


def _table1_rows(findings: Findings) -> list[str]:
    header = ("T (s)", "leader: Table 1", "leader: ours", "Δ (m)", "follower1: Table 1",
              "follower1: ours", "Δ (m)", "follower2: Table 1", "follower2: ours", "Δ (m)")
    return markdown_table(header, (
        (num(line.paper.time, 0), _point(line.paper.leader), _point(line.ours.leader, 3),
         num(line.leader_diff, 3), _point(line.paper.follower1), _point(line.ours.follower1, 3),
         num(line.follower1_diff, 3), _point(line.paper.follower2),
         _point(line.ours.follower2, 3), num(line.follower2_diff, 3))
        for line in findings.experiment.lines))


def experiment(findings: Findings) -> list[str]:
    facts = findings.experiment
    table, ours, stated = facts.table_circle, facts.our_circle, facts.stated
    summary = facts.summary
    sense = "clockwise" if table.clockwise else "counter-clockwise"
    stated_rows = [row for row in findings.experiment_rows if row.as_stated]
    paper = _rows_of(findings.experiment_rows, ControllerName.PAPER)
    spacing = "; ".join(
        f"`{s.follower}` {num(s.least)}–{num(s.largest)} m (mean {num(s.mean)} m, slot "
        f"{num(s.slot)} m)" for s in facts.spacing)
    settled = " and ".join(f"{num(row.convergence_time)} s" for row in stated_rows)
    headings = ", ".join(
        f"`{h.follower}` heads {num(h.heading)}° and its target {num(h.target_heading)}°"
        for h in facts.start_headings)
    gaps = [abs(_wrap_deg(h.target_heading - h.heading)) for h in facts.start_headings]
    window = math.degrees(SWITCH_WINDOW)
    singular = (
        f" ({' and '.join(f'{num(gap)}°' for gap in gaps)} apart): more than twice the chain "
        f"frame's ±{num(window, 0)}° window, so no rotation of the frame holds both headings "
        "in it, and the corrected chain (which needs |θ| < 90° in its frame, for the follower "
        "and the target alike) starts close to its singularity; that is where the chain laws' "
        "blow-ups at the start come from."
        if min(gaps) > 2.0 * window else ".")
    return [
        "",
        "## 2. The experiment: Table 1, row by row",
        "",
        f"Table 1's leader positions lie on a {sense} circle: a least-squares fit gives centre "
        f"{_point(table.centre, 3)}, radius {num(table.radius, 3)} m (no point further than "
        f"{num(table.max_residual, 3)} m from it), a lap in {num(table.lap_time, 1)} s at "
        f"{num(table.speed, 4)} m/s. The inputs the paper states reproduce neither: at "
        f"ν = {num(stated.nu)} m/s a lap of that circle would take "
        f"{num(stated.lap_time_at_nu, 1)} s, and ω = {num(stated.omega)} rad/s read as a yaw "
        f"rate draws a circle of radius ν / ω = {num(stated.radius_nu_over_omega)} m in "
        f"{num(stated.lap_time_at_omega, 1)} s a lap. Scenario `{EXPERIMENT}` therefore drives "
        f"the leader with constant inputs that do (ν = {num(facts.leader_nu, 4)} m/s, ω = 0 at "
        f"φ = {num(facts.leader_phi)}°); on our run up to T = {num(facts.lines[-1].paper.time, 0)}"
        f" s its circle is centre {_point(ours.centre, 3)}, radius {num(ours.radius, 3)} m, "
        f"{num(ours.lap_time, 1)} s a lap.",
        "",
        *setup(findings.scenarios[EXPERIMENT]),
        "",
        f"Every law runs for Table 1's span, {num(facts.lines[-1].paper.time, 0)} s (the paper "
        "reports nothing later), the printed law for at most "
        f"{num(paper[0].duration, 0)} s; the laws other than the scenario's at their default "
        "gains:",
        "",
        *controller_table(findings.experiment_rows),
        "",
        f"The leader sets off heading θ + φ = {num(facts.leader_psi_start)}°, so the printed "
        f"law's sec(θ_d + φ_d) terms are huge from the first step: it {_outcome(paper)}. "
        f"At the start {headings}{singular} Under them `backstepping` "
        f"{_outcome(_rows_of(findings.experiment_rows, ControllerName.BACKSTEPPING))}, and "
        f"`cascade` {_outcome(_rows_of(findings.experiment_rows, ControllerName.CASCADE))}: "
        "their gains act per metre travelled, and this target moves at "
        f"{num(facts.leader_nu, 4)} m/s. With the scenario's own gains `front_point` "
        f"{_outcome(stated_rows)}.",
        "",
        "Table 1 beside the run as stated, at the table's times (Δ: distance between the "
        "table's position and ours):",
        "",
        *_table1_rows(findings),
        "",
        f"Leader: largest difference {num(summary.leader_max, 3)} m, RMS "
        f"{num(summary.leader_rms, 3)} m. Followers: largest difference "
        f"{num(summary.follower1_max, 3)} m (follower1), {num(summary.follower2_max, 3)} m "
        "(follower2).",
        "",
        _image("Table 1 over our run", findings.figures.table1),
        "",
        "Why they differ:",
        "",
        f"- The leader: our circle is a constant-input fit to the table's own points, which "
        f"are up to {num(table.max_residual, 3)} m off their best circle (and the stated "
        "inputs would not draw it at all), so a few centimetres is as close as a circle gets.",
        f"- The followers: ours converge onto their slots (in {settled}) and stay within the "
        f"threshold; the table's followers only approximate theirs: their distance from the "
        f"leader over the rows is {spacing}. The paper reports communication delays and "
        "wrong or missing packets during the experiment, and its robots localise by odometry; "
        "our run has neither, and its 0.45 m slot is itself an estimate from the table.",
        "",
        "Figure 4 from the run as stated, and the steering angles:",
        "",
        *_panels("experiment", findings.figures.experiment_panels),
    ]


def _jam_table(rows: Sequence[JamRow]) -> list[str]:
    header = ("follower", "model", "jams past (°)", "jam events", "time jammed (s)",
              "first jam (s)", "max abs φ (°)", "max abs yaw rate (rad/s)", "t_conv (s)")
    return markdown_table(header, (
        (f"`{r.follower}`", r.model,
         num(r.jam_angle, 1) if r.model == ModelKind.CONVENTIONAL.value else "never",
         str(r.jam_events),
         num(r.jammed_time), num(r.first_jam), num(r.max_abs_phi), num(r.max_abs_yaw_rate, 3),
         num(r.convergence_time)) for r in rows))


def _jam_verdict(rows: Sequence[JamRow]) -> str:
    conventional = [r for r in rows if r.model == "conventional"]
    fwds = [r for r in rows if r.model == "fwds"]
    if not (conventional and fwds):
        return "The comparison needs one follower of each model."
    c, f = conventional[0], fwds[0]
    if c.jam_events >= 1 and f.jam_events == 0:
        wheel = 1.0 / math.cos(math.radians(c.jam_angle))
        return (
            f"**The conventional car jams near ±90°, the FWDS car does not.** The conventional "
            f"follower's steering reached its {num(c.jam_angle, 1)}° jam angle under drive and "
            f"it jammed {c.jam_events} times ({num(c.jammed_time)} s in all, the first at "
            f"{num(c.first_jam)} s): its rear wheels push a passive front wheel that must roll "
            f"at 1 / cos φ times their speed ({num(wheel, 1)} times at the jam angle). The FWDS "
            f"follower, whose front wheel drives itself, steered to {num(f.max_abs_phi, 1)}°, "
            f"past that angle, without a jam, and converged at {num(f.convergence_time)} s "
            f"against the conventional follower's {num(c.convergence_time)} s. A jammed car "
            "stops: the conventional follower's yaw rate falls to 0 at each jam and jumps back "
            f"(peaks of {num(c.max_abs_yaw_rate, 3)} rad/s against the FWDS follower's "
            f"{num(f.max_abs_yaw_rate, 3)} rad/s).")
    return (f"Not shown by this run: the conventional follower jammed {c.jam_events} times, the "
            f"FWDS follower {f.jam_events} times.")


def jamming(findings: Findings) -> list[str]:
    scenario = findings.scenarios[JAMMING]
    return [
        "",
        "## 3. Jamming: a conventional rear-drive follower and an FWDS follower",
        "",
        f"Scenario `{JAMMING}`: the paper's motivation. Both followers hold the same slot from "
        "the same start on the same law; the slot's target circles so tightly that holding it "
        "needs the front wheel turned close to 90°.",
        "",
        *setup(scenario),
        "",
        _image("jamming comparison: steering angles", findings.figures.jamming_steering),
        _image("jamming comparison: yaw rates and position errors",
               findings.figures.jamming_yaw),
        "",
        *_jam_table(findings.jamming),
        "",
        _jam_verdict(findings.jamming),
    ]


def render(findings: Findings) -> str:
    """The whole document."""
    lines = [*header(findings), *simulation(findings), *experiment(findings),
             *jamming(findings)]
    return "\n".join(lines) + "\n"

