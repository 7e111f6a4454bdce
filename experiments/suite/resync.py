"""§8.2, Fig 8.1-8.8: re-synchronising map and environment on the twin.

In the rectangle the robot makes a triangular map by hand: it fires the sensors and reads the
magnetometer at the start, drives to the second and third vertices doing the same, and returns.
Then it visits the nodes in turn, correcting after each visit with K_xy = K_theta = 0.5
(navigation/onboard/visiting.py). After the 15th visit, back at the start, the experimenter lifts the
robot and moves it 50 cm up and 50 cm right (translation), turns it 45 degrees anticlockwise
(rotation), or both, so that no encoder sees it (twin.experimenter.displace_robot); 45 visits in all. The
corrections per visit show the map pulling the estimate back onto the world; the ground truth
scores the end.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from experiments.common import MAPPING_PERIOD_S
from experiments.context import ExperimentContext
from experiments.figures import Comparison, cm
from experiments.registry import SUITE
from experiments.visits import plot_visit_errors, truth_scorer, write_visits_csv
from model.thesis import SONAR_COUNT
from navigation.onboard.visiting import NodeVisitor, in_turn
from navigation.topomap import TopoMap
from twin.runtime import TwinConfig
from twin.sensors.eeruf import EERUFParams

K_CORRECTION = 0.5  # §8.2: K_xy = K_theta
VISITS = 45  # §8.2
DISTURB_AFTER_VISIT = 15  # §8.2
QUICK_VISITS, QUICK_DISTURB_AFTER_VISIT = 9, 3
DISTURBANCES = {  # §8.2: (x, y, theta): 50 cm up and 50 cm right; about 45 degrees anticlockwise; both
    "translation": (0.5, 0.5, 0.0),
    "rotation": (0.0, 0.0, 45.0),
    "both": (0.5, 0.5, 45.0),
}
# CHOSEN (§8.2 gives no size): a 50 cm equilateral triangle with its first vertex 0.45 m left of
# and 0.55 m below the rectangle's centre, so that the triangle moved 50 cm up and right still
# keeps the transducers beyond the long mode's 40 cm minimum range from the walls.
START_XY = (-0.45, -0.55)
TRIANGLE_SIDE_M = 0.5
# CHOSEN: §8.2 gives no speed; the sensors are fired at rest on each node, so the robot may
# drive at half its top speed between them (EERUF's rejection on the move does not matter here).
SPEED_M_S = 0.15
LIMIT_S = 1200.0  # CHOSEN: give up after this (reported)


def triangle_map(side_m: float = TRIANGLE_SIDE_M) -> TopoMap:
    """The three vertices in the odometric frame (the first at the start), linked, with no
    readings yet (the survey takes them)."""
    m = TopoMap(delta_m=side_m, epsilon=0.0, arena="rectangle")
    for x, y in ((0.0, 0.0), (side_m, 0.0), (side_m / 2, side_m * math.sqrt(3) / 2)):
        m.add_node(x, y, [0.0] * SONAR_COUNT)
    for a, b in ((0, 1), (1, 2), (0, 2)):
        m.link(a, b)
    m.close_triangle(0, 1, 2)
    return m


@dataclass
class Disturbance:
    x_m: float
    y_m: float
    theta_deg: float


@dataclass
class VisitCorrection:
    visit: int
    correction_x_m: float
    correction_y_m: float
    correction_theta_deg: float
    accumulated_correction_theta_deg: float
    true_error_m: float
    true_angle_error_deg: float


SETTLED_M, SETTLED_DEG = 0.05, 3.0  # CHOSEN: "back on the map": within 5 cm and 3 degrees of the truth


@dataclass
class ResyncResult:
    """The corrections per visit, and the headline figures: the first correction after the
    disturbance, how many visits after it the estimate is back within SETTLED_M and SETTLED_DEG
    of the truth (None: never), the angular correction accumulated five visits after it."""

    disturbance: Disturbance
    disturbed_after_visit: int
    visits: list[VisitCorrection]
    final_true_error_m: float
    final_true_error_deg: float
    collisions: int
    sim_time_s: float
    triangle_side_m: float
    first_correction: VisitCorrection
    visits_to_settle: int | None
    accumulated_theta_after_5_deg: float


def _settled_after(series: list[VisitCorrection], disturbed_after: int) -> int | None:
    later = series[disturbed_after:]
    return next((k + 1 for k, v in enumerate(later)
                 if v.true_error_m < SETTLED_M and abs(v.true_angle_error_deg) < SETTLED_DEG), None)


def _cm(metres: float) -> str:
    return f"{100 * metres:.1f} cm"


def section(r: ResyncResult, name: str) -> list[str]:
    d = r.disturbance
    after = r.visits[r.disturbed_after_visit]  # the first visit after the disturbance
    settled = None if r.visits_to_settle is None else r.disturbed_after_visit + r.visits_to_settle
    return [
        "| measure | twin |", "| --- | --- |",
        f"| disturbance after visit {r.disturbed_after_visit} | {_cm(d.x_m)} right, {_cm(d.y_m)} up, "
        f"{d.theta_deg:.0f} deg anticlockwise |",
        f"| first correction after it (x, y, angle) | {_cm(after.correction_x_m)}, {_cm(after.correction_y_m)}, "
        f"{after.correction_theta_deg:.1f} deg |",
        f"| first visit back within {100 * SETTLED_M:.0f} cm and {SETTLED_DEG:.0f} deg of the truth | {settled if settled is not None else 'never'} |",
        f"| after {len(r.visits)} visits: true error | {_cm(r.final_true_error_m)}, {r.final_true_error_deg:.1f} deg |",
        f"| collisions | {r.collisions} |",
        "", "The thesis (§8.2): with K = 0.5 each visit halves the error the node shows; the accumulated angular",
        "correction climbs to the turn made and the x, y corrections die away within a few visits of the disturbance.",
        "", f"![{name}]({name}/corrections.png)",
    ]


FULL = {"visits": VISITS, "disturb_after": DISTURB_AFTER_VISIT}
QUICK = {"visits": QUICK_VISITS, "disturb_after": QUICK_DISTURB_AFTER_VISIT}


def _resync_words(g) -> str:
    settle = g("visits_to_settle")
    return (f"first correction after the disturbance {cm(g('first_correction.correction_x_m'))}, "
            f"{cm(g('first_correction.correction_y_m'))}, {g('first_correction.correction_theta_deg'):.1f} degrees; "
            f"{g('accumulated_theta_after_5_deg'):.1f} degrees accumulated by the 5th visit after; "
            + (f"back within 5 cm and 3 degrees {settle} visits after" if settle else "never back within 5 cm")
            + f"; final true error {cm(g('final_true_error_m'))}, {g('final_true_error_deg'):.1f} degrees")


def _resync(kind: str, thesis_says: str) -> tuple[Comparison, ...]:
    return (Comparison(f"8.2 resync, {kind}", thesis_says, _resync_words),)


@SUITE.add("resync-translation", chapter=8, place="8.2.1", title="§8.2 re-synchronising map and environment: translation",
           summary="§8.2 Fig 8.2-8.4: a triangle map, then the robot moved 50 cm up and right unseen; corrections per visit",
           variant={"disturbance": "translation"}, full=FULL, quick=QUICK,
           report=lambda r: section(r, "resync-translation"),
           comparisons=_resync("translation", "corrections halve the error each visit"))
@SUITE.add("resync-rotation", chapter=8, place="8.2.2", title="§8.2 re-synchronising map and environment: rotation",
           summary="§8.2 Fig 8.5-8.6: the same, the robot turned 45 degrees anticlockwise unseen",
           variant={"disturbance": "rotation"}, full=FULL, quick=QUICK, report=lambda r: section(r, "resync-rotation"),
           comparisons=_resync("rotation", "the accumulated angular correction climbs to the turn"))
@SUITE.add("resync-both", chapter=8, place="8.2.3", title="§8.2 re-synchronising map and environment: translation and rotation",
           summary="§8.2 Fig 8.7-8.8: the same, moved 50 cm up and right and turned 45 degrees",
           variant={"disturbance": "both"}, full=FULL, quick=QUICK, report=lambda r: section(r, "resync-both"),
           comparisons=_resync("both", "both corrected"))
def run(context: ExperimentContext, disturbance: str, visits: int, disturb_after: int) -> ResyncResult:
    if disturbance not in DISTURBANCES:
        raise ValueError(f"unknown disturbance {disturbance!r}; known: {', '.join(DISTURBANCES)}")
    dx, dy, dtheta = DISTURBANCES[disturbance]
    config = TwinConfig(arena="rectangle", floor="tile", start_pose=(*START_XY, 0.0),
                        eeruf=EERUFParams(period_s=MAPPING_PERIOD_S, mode="long"), keep_rounds=False)
    twin = context.make_twin(config, f"resync_{disturbance}")
    origin = (*(float(v) for v in twin.experimenter.truth.xy), twin.experimenter.truth.yaw)  # the odometry's frame, for scoring
    topomap = triangle_map()
    progress = context.progress_bar(f"resync-{disturbance}", visits, "visits")
    visited = [0]
    twin.experimenter.every(1.0, lambda t: progress(visited[0]), "progress", phase_s=0.0)
    twin.hardware.sensing.start(None)

    survey = NodeVisitor(twin.robot, topomap, in_turn([0, 1, 2, 0]), 4, lambda v: (0.0, 0.0),
                         max_speed_m_s=SPEED_M_S, survey={0, 1, 2})
    twin.robot.install(survey)
    twin.run_until(lambda: survey.done, LIMIT_S)
    topomap.save(context.out_dir / "map_triangle.json")

    rows: list[dict] = []
    score = truth_scorer(twin, rows, origin)

    def on_visit(visit) -> None:  # the experimenter: scores the visit, then disturbs after the 15th
        score(visit)
        visited[0] = visit.visit
        if visit.visit == disturb_after:
            twin.experimenter.displace_robot(dx, dy, math.radians(dtheta))

    robot = NodeVisitor(twin.robot, topomap, in_turn([1, 2, 0]), visits, lambda v: (K_CORRECTION, K_CORRECTION),
                        on_visit=on_visit, max_speed_m_s=SPEED_M_S)
    twin.robot.install(robot)
    twin.run_until(lambda: robot.done, LIMIT_S)
    progress.done()
    twin.hardware.sensing.stop()
    if survey.unsurveyed or not robot.done:
        raise RuntimeError(f"resync-{disturbance}: the robot made {len(robot.visits)} of {visits} visits in "
                           f"{twin.time_s:.0f} s (survey left: {sorted(survey.unsurveyed)})")

    write_visits_csv(context.out_dir / "visits.csv", rows)
    accumulated = 0.0
    series = []
    for r in rows:
        accumulated += r["correction_theta_deg"]
        series.append(VisitCorrection(r["visit"], r["correction_x_m"], r["correction_y_m"], r["correction_theta_deg"],
                                      accumulated, r["true_error_m"], r["true_angle_error_deg"]))
    last = rows[-1]
    fifth = series[min(len(series), disturb_after + 5) - 1]
    metrics = ResyncResult(Disturbance(dx, dy, dtheta), disturb_after, series, last["true_error_m"],
                           abs(last["true_angle_error_deg"]), sum(r["collided"] for r in rows), twin.time_s,
                           TRIANGLE_SIDE_M, series[disturb_after], _settled_after(series, disturb_after),
                           fifth.accumulated_correction_theta_deg)
    _plot(context, disturbance, series, disturb_after)
    plot_visit_errors(context.out_dir / "errors.png", {f"resync {disturbance}": rows},
                      f"Re-synchronisation after the disturbance ({disturbance}): error per visit")
    _log(context, series)
    return metrics


def _plot(context: ExperimentContext, disturbance: str, series: list[VisitCorrection], disturb_after: int) -> None:
    """The corrections per visit, as Fig 8.2-8.8 plot them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = [asdict(s) for s in series]
    v = [s["visit"] for s in series]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    ax1.plot(v, [100 * s["correction_x_m"] for s in series], "o-", ms=3, label="x correction")
    ax1.plot(v, [100 * s["correction_y_m"] for s in series], "s-", ms=3, label="y correction")
    ax1.set_ylabel("correction per visit (cm)")
    ax2.plot(v, [s["accumulated_correction_theta_deg"] for s in series], "o-", ms=3, color="tab:green",
             label="accumulated angular correction")
    ax2.set_ylabel("degrees")
    ax2.set_xlabel("visit")
    for ax in (ax1, ax2):
        ax.axvline(disturb_after + 0.5, color="tab:red", lw=0.8, label="disturbance")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Re-synchronising map and environment: {disturbance} (compare Fig 8.2-8.8)", fontsize=10)
    fig.tight_layout()
    fig.savefig(context.out_dir / "corrections.png", dpi=100)
    plt.close(fig)


def _log(context: ExperimentContext, series: list[VisitCorrection]) -> None:
    rec = context.recording()
    if rec is None:
        return
    series = [asdict(s) for s in series]
    import rerun as rr

    for s in series:
        rec.set_time("visit", sequence=s["visit"])
        rec.log("/resync/correction/x", rr.Scalars([s["correction_x_m"]]))
        rec.log("/resync/correction/y", rr.Scalars([s["correction_y_m"]]))
        rec.log("/resync/accumulated_theta_deg", rr.Scalars([s["accumulated_correction_theta_deg"]]))
        rec.log("/resync/true_error_m", rr.Scalars([s["true_error_m"]]))
