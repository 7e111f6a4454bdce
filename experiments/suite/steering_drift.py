"""The frame's heading change per steering change (issue 24, item 4): §7.2b's background, the
frame gyrating while the wheels turn on a floor that grips, measured as the base's drift.

On the open floor, standing, with the drive loop holding its position, the stepper turns the
wheels by each size in turn (30 to 180 degrees), anticlockwise and back; per move the chassis's
true heading change (degrees, positive anticlockwise) from the command to the steering chip's
settling (twin/api.py wait_for_steering). Every size in case 2 (Position Control's, §7.2); the
other cases at one size (90 degrees), enough to show whether the case matters. The spin resistance acts at the tyres' contact patches
(``SimulationParams.spin_resistance = "patch"``: a sticking tyre passes the stepper's reaction
to the floor and turns the frame); the comparison runs the same moves with it on the steering
shafts (``"shafts"``, inside the robot), where the frame cannot gyrate.

A path that steers by a size every so many metres drifts by the move's heading change over that
distance: the section gives it for §8.2's triangle (120 degrees every 50 cm); the drift budget
(experiments/suite/drift_budget.py) measures the drift per metre on the paths with the gyration
switched off in turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from experiments.context import ExperimentContext
from experiments.registry import SUITE
from model.params import RobotParams
from twin.api import wait_for_steering
from twin.runtime import Twin, TwinConfig

SIZES_DEG = (30.0, 90.0, 120.0, 180.0)  # issue 24, item 4 (30-180; the heading change is nearly linear in the size)
FLOORS = ("smooth", "tile", "carpet")
CASES = ("1", "2", "3")
COMPARISON = "shafts"  # the spin resistance inside the robot (model/scene.py apply_spin_friction)
SIZE_CASE = "2"  # the case every size is run in: Position Control's (§7.2); the comparison's too
CASE_SIZES_DEG = (90.0,)  # CHOSEN: the sizes the other cases are run at
SLOWEST_STEER_DEG_S = 2.0  # CHOSEN: a move is given 2 s and its size at this rate to settle (a margin:
# a 90-degree turn settles in 1.1-1.9 s on tile and carpet); one that has not is reported so
TRIANGLE_TURN_DEG, TRIANGLE_SIDE_M = 120.0, 0.5  # §8.2's triangle (experiments/suite/resync.py)


@dataclass
class SteeringMove:
    """One move of the wheels from standing: the command, what the chip turned, the frame's turn."""

    command_deg: float  # positive anticlockwise on the chassis
    turned_deg: float  # the steering chip's count change
    heading_change_deg: float  # the chassis's true heading change, positive anticlockwise
    duration_s: float
    settled: bool


@dataclass
class SteeringSeries:
    """Every move on one floor in one drive case, with the spin resistance at ``spin_resistance``."""

    floor: str
    case: str
    spin_resistance: str
    moves: list[SteeringMove]
    heading_per_steering_deg_per_deg: float  # sum of |heading change| over sum of |turned|
    max_abs_heading_change_deg: float


@dataclass
class SteeringDriftResult:
    series: dict[str, SteeringSeries]  # by "floor, case N" (and "floor, case N, shafts")
    sizes_deg: list[float]


def steering_series(context: ExperimentContext, floor: str, case: str, sizes_deg,
                    params: RobotParams | None = None) -> SteeringSeries:
    """The moves on ``floor`` in drive ``case``: each size anticlockwise, then back. ``params``
    (default the run's) may move the spin resistance; such a run is not recorded."""
    config = TwinConfig(arena="open", floor=floor, drive_case=case)
    if params is None:
        twin = context.make_twin(config, f"{floor}_case{case}")
    else:
        twin = Twin(context.configure(config), params)
        context.twins.append(twin)
    twin.run_for(0.2)
    per_degree = twin.params.steering.counts_per_wheel_degree
    moves = []
    for size in sizes_deg:
        for command in (size, -size):
            yaw, counts, start = twin.experimenter.truth.yaw, twin.hardware.steer_chip.actual_position, twin.time_s
            twin.hardware.steering.move_to(twin.hardware.steer_chip.command + round(command * per_degree))
            settled = wait_for_steering(twin, 2.0 + size / SLOWEST_STEER_DEG_S)
            moves.append(SteeringMove(command, (twin.hardware.steer_chip.actual_position - counts) / per_degree,
                                      math.degrees(math.remainder(twin.experimenter.truth.yaw - yaw, 2 * math.pi)),
                                      round(twin.time_s - start, 4), settled))
    turned = sum(abs(m.turned_deg) for m in moves)
    change = sum(abs(m.heading_change_deg) for m in moves)
    return SteeringSeries(floor, case, twin.params.simulation.spin_resistance, moves, change / max(turned, 1e-9),
                          max(abs(m.heading_change_deg) for m in moves))


def mean_abs_change_deg(series: SteeringSeries, size_deg: float) -> float | None:
    """The mean |heading change| of the series' moves of ``size_deg`` (either way; None: none of that size)."""
    changes = [abs(m.heading_change_deg) for m in series.moves if abs(m.command_deg) == size_deg]
    return sum(changes) / len(changes) if changes else None


def _per_degree(moves: list[SteeringMove]) -> tuple[float, float]:
    """The moves' |heading change| per degree turned and their mean steering rate (degrees per second)."""
    turned = sum(abs(m.turned_deg) for m in moves)
    return (sum(abs(m.heading_change_deg) for m in moves) / max(turned, 1e-9),
            turned / max(sum(m.duration_s for m in moves), 1e-9))


def _floor_text(floor: str, group: list[SteeringSeries]) -> str:
    """One floor's sentences: case 2's figure and its two directions, the cases side by side."""
    main = next((s for s in group if s.case == SIZE_CASE), group[0])
    ccw, ccw_rate = _per_degree([m for m in main.moves if m.command_deg > 0])
    cw, cw_rate = _per_degree([m for m in main.moves if m.command_deg < 0])
    against = sum(m.heading_change_deg * m.command_deg < 0 for m in main.moves)
    text = (f"On the {floor} (case {main.case}) the frame turns {main.heading_per_steering_deg_per_deg:.4f} degrees per "
            f"degree steered, at most {main.max_abs_heading_change_deg:.2f} degrees in one move, against the steering "
            f"in {against} of its {len(main.moves)} moves; {ccw:.4f} when the wheels turn anticlockwise (at {ccw_rate:.0f} degrees per second), {cw:.4f} clockwise "
            f"(at {cw_rate:.0f}).")
    others = [s for s in group if s is not main]
    common = [size for size in sorted({abs(m.command_deg) for m in main.moves})
              if all(mean_abs_change_deg(s, size) is not None for s in others)]
    if others and common:
        size = common[-1]
        changes = {s.case: mean_abs_change_deg(s, size) for s in [main] + others}
        text += (f" At {size:g} degrees the cases read " + ", ".join(f"case {c} {v:.3f}" for c, v in sorted(changes.items()))
                 + f" degrees (mean of the two ways): the drive loop's case moves it by "
                   f"{max(changes.values()) - min(changes.values()):.3f} degrees.")
    return text


def section(r: SteeringDriftResult) -> list[str]:
    sizes = r.sizes_deg
    rows = ["| floor | case | spin resistance | " + " | ".join(f"{s:g} deg" for s in sizes) +
            " | per degree steered | settled |", "| --- | --- | --- | " + " | ".join("---" for _ in sizes) + " | --- | --- |"]
    for s in r.series.values():
        cells = " | ".join("/".join(f"{m.heading_change_deg:+.3f}" for m in s.moves if abs(m.command_deg) == size)
                           or "-" for size in sizes)
        settled = sum(m.settled for m in s.moves)
        rows.append(f"| {s.floor} | {s.case} | {s.spin_resistance} | {cells} | {s.heading_per_steering_deg_per_deg:.4f} | "
                    f"{settled}/{len(s.moves)} |")
    patch = [s for s in r.series.values() if s.spin_resistance != COMPARISON]
    shafts = [s for s in r.series.values() if s.spin_resistance == COMPARISON]
    text = ["", "The frame's true heading change (degrees, + anticlockwise) for each steering move from standing, the "
            "wheels turned anticlockwise by the size and then back (the two figures per cell); the drive loop holds its "
            "position. \"Per degree steered\": the moves' summed |heading change| over the summed steering.", ""]
    by_floor: dict[str, list[SteeringSeries]] = {}
    for s in patch:
        by_floor.setdefault(s.floor, []).append(s)
    text += [_floor_text(floor, group) for floor, group in by_floor.items()]
    if shafts:
        worst = max(s.max_abs_heading_change_deg for s in shafts)
        least = min((s.max_abs_heading_change_deg for s in patch), default=0.0)
        text.append(f"With the spin resistance on the steering shafts (inside the robot) no move turns the frame by more "
                    f"than {worst:.4f} degrees" + (f", a tenth or less of the patches' least ({least:.4f}): the gyration is "
                                                   "the patches' reaction on the floor." if worst <= 0.1 * least else "."))
    per_metre = [(s.floor, mean_abs_change_deg(s, TRIANGLE_TURN_DEG) / TRIANGLE_SIDE_M) for s in patch
                 if s.case == SIZE_CASE and mean_abs_change_deg(s, TRIANGLE_TURN_DEG) is not None]
    if per_metre:
        text.append(f"Per metre driven: a path that steers {TRIANGLE_TURN_DEG:g} degrees every {100 * TRIANGLE_SIDE_M:g} cm, "
                    f"always the same way (§8.2's triangle), drifts from this alone by " +
                    ", ".join(f"{v:.2f} degrees per metre on the {f}" for f, v in per_metre) +
                    " (case 2, the mean of the two ways); the drift budget (on the tile) measures it round the triangle "
                    "and the square with the gyration switched off in turn.")
    return rows + text + ["", "![heading change per steering change](steering-drift/steering_drift.png)"]


@SUITE.add("steering-drift", chapter=7, place="7.2b.1",
           title="§7.2b's background: the frame's heading change per steering change, by size, floor and case",
           summary="the chassis's heading change when the wheels turn from standing, 30-180 degrees, smooth, tile and "
                   "carpet, cases 1-3, beside the spin resistance on the shafts",
           full={"sizes_deg": SIZES_DEG, "floors": FLOORS, "cases": ("1", "3"), "case_sizes_deg": CASE_SIZES_DEG},
           quick={"sizes_deg": (60.0,), "floors": ("carpet",), "cases": (), "case_sizes_deg": ()}, report=section)
def run(context: ExperimentContext, sizes_deg: tuple[float, ...], floors: tuple[str, ...], cases: tuple[str, ...],
        case_sizes_deg: tuple[float, ...]) -> SteeringDriftResult:
    """Per floor: every size in case 2, with the patches and with the comparison's shafts; each
    of ``cases`` at ``case_sizes_deg``."""
    unknown = [f for f in floors if f not in FLOORS] + [c for c in cases if c not in CASES]
    sizes = list(sizes_deg) + list(case_sizes_deg)
    if unknown or not sizes_deg or (cases and not case_sizes_deg) or any(not 0 < s <= 360 for s in sizes):
        raise ValueError(f"unknown floors or cases {unknown} (floors: {', '.join(FLOORS)}; cases: {', '.join(CASES)}), "
                         f"or sizes {sizes} not within 0-360 degrees (cases need case_sizes_deg)")
    comparison = context.params.with_changes(simulation={"spin_resistance": COMPARISON})
    plan = [(SIZE_CASE, tuple(sizes_deg), None), (SIZE_CASE, tuple(sizes_deg), comparison)] + [
        (case, tuple(case_sizes_deg), None) for case in cases if case != SIZE_CASE]
    progress = context.progress_bar("steering-drift", len(floors) * len(plan), "series")
    series = {}
    for floor in floors:
        for case, case_sizes, params in plan:
            key = f"{floor}, case {case}" + (f", {COMPARISON}" if params is not None else "")
            series[key] = steering_series(context, floor, case, case_sizes, params)
            progress(len(series))
    progress.done()
    result = SteeringDriftResult(series, sorted({float(s) for s in sizes}))
    _plot(context.out_dir / "steering_drift.png", result)
    return result


def _plot(path, r: SteeringDriftResult) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    floors = list(dict.fromkeys(s.floor for s in r.series.values()))
    fig, axes = plt.subplots(1, len(floors), figsize=(4.5 * len(floors), 4), squeeze=False)  # each floor its own scale
    for ax, floor in zip(axes[0], floors):
        for s in (s for s in r.series.values() if s.floor == floor):
            style = {"color": "0.5", "ls": "--"} if s.spin_resistance == COMPARISON else {}
            label = f"case {s.case}" + (f", {s.spin_resistance}" if s.spin_resistance == COMPARISON else "")
            for sign, marker in ((1, "o"), (-1, "s")):
                moves = [m for m in s.moves if m.command_deg * sign > 0]
                line, = ax.plot([abs(m.command_deg) for m in moves], [m.heading_change_deg for m in moves],
                                marker=marker, label=label if sign > 0 else None, **style)
                style = {**style, "color": line.get_color(), "mfc": "none"}
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_title(f"{floor} floor")
        ax.set_xlabel("size of the steering change (degrees)")
    axes[0][0].set_ylabel("frame heading change (degrees, + anticlockwise)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("The frame's turn per steering move (filled: wheels anticlockwise; open: back)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
