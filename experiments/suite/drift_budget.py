"""The drift budget (issue 15, point 5; issue 24, item 4): the odometry's error per metre driven
without correction on Chapter 8's paths, broken down by cause, each switched off in turn: the
three §7.2d names, the wheels' misalignment (0.24 and 0.48 degrees, §7.2), the belts' stretch
under load and the wheels' slip under their direction-dependent loads; and the two of the tyres'
spin resistance at their contact patches (twin/tyre_patch.py), the frame's gyration while the
wheels steer and the patches' torque following each tyre's load.

The paths: §8.2's 50 cm triangle from its start, and a 1 m square of eight nodes in the
rectangle (the scale of §8.4's 50 cm lattice), each visited in turn, round and round, with
K_xy = K_theta = 0 (navigation/onboard/visiting.py; the nodes surveyed on the first round as
§8.2's map was made). Switching a cause off is the experimenter's change to the physics, never
the robot's: misalignment 0; belts twice as stiff (steering belts and the drive's
transmission: stiffer ones destabilise the physics step, see STIFFER); a floor whose tyres grip
with a friction of 10 (no slip) instead of tile's 0.6; the spin resistance on the steering shafts
at the static wheel load (``SimulationParams.spin_resistance = "shafts"``, the earlier model:
inside the robot, it cannot turn the frame, so no gyration); the patches kept but each given its
tyre's load at rest instead of its contact's normal force (``SimulationParams.patch_load =
"static"``: no load following). "none" switches every cause off (the shafts' model has no load
following either).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from experiments.common import MAPPING_PERIOD_S
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from experiments.suite.resync import SPEED_M_S, START_XY, triangle_map
from model.params import RobotParams
from model.thesis import SONAR_COUNT
from navigation.onboard.visiting import NodeVisitor, in_turn
from navigation.topomap import TopoMap
from twin.runtime import Twin, TwinConfig, TwinNumericalError
from twin.sensors.eeruf import EERUFParams

CAUSES = ("all causes", "no misalignment", "stiff belts", "no slip", "no gyration", "no load following", "none")
STIFFER = 2.0  # CHOSEN: "switched off" belts: twice as stiff, which the 1.024 ms step keeps stable on
# every path (ten times diverged within 10 ms, four times after 50 s round the triangle): their
# stretch halves, so the drop from "all causes" is half the belts' share. A run that still
# diverges is reported as such, not dropped.
NO_SLIP_FRICTION = 10.0  # CHOSEN: a tyre friction no load here can overcome
SQUARE_SIDE_M = 1.0  # CHOSEN: the square path's side
SQUARE_START_XY = (-0.5, -0.5)  # CHOSEN: the square centred in the rectangle
LIMIT_S = 1800.0  # CHOSEN: give up a run after this (reported as the visits made)


def square_map(side_m: float = SQUARE_SIDE_M) -> TopoMap:
    """Eight nodes round a square (corners and midpoints), linked in a ring, readings to survey."""
    h = side_m / 2
    points = [(0, 0), (h, 0), (2 * h, 0), (2 * h, h), (2 * h, 2 * h), (h, 2 * h), (0, 2 * h), (0, h)]
    m = TopoMap(delta_m=h, epsilon=0.0, arena="rectangle")
    for x, y in points:
        m.add_node(float(x), float(y), [0.0] * SONAR_COUNT)
    for a in range(len(points)):
        m.link(a, (a + 1) % len(points))
    return m


PATHS = {"triangle": (START_XY, triangle_map), "square": (SQUARE_START_XY, square_map)}


@dataclass
class Drift:
    """One path under one condition: what was driven and the odometry's true error at the end."""

    path: str
    cause_off: str
    visits: int
    distance_m: float
    position_error_m: float | None  # None: the physics diverged (diverged_at_s)
    heading_error_deg: float | None
    position_error_per_m: float | None
    heading_error_deg_per_m: float | None
    diverged_at_s: float | None = None


@dataclass
class DriftBudgetResult:
    runs: dict[str, Drift]  # by "path: cause switched off"


def _conditions(params: RobotParams, cause: str) -> tuple[RobotParams, float | None]:
    """The parameters and tyre friction (None: the floor's) with ``cause`` switched off."""
    s, d = params.steering, params.drive
    if cause in ("no misalignment", "none"):
        params = params.with_changes(steering={"misalignment_deg": (0.0, 0.0, 0.0)})
    if cause in ("stiff belts", "none"):
        params = params.with_changes(steering={"belt_axial_stiffness_n": s.belt_axial_stiffness_n * STIFFER},
                                     drive={"transmission_stiffness_nm_per_rad": d.transmission_stiffness_nm_per_rad * STIFFER})
    if cause in ("no gyration", "none"):
        params = params.with_changes(simulation={"spin_resistance": "shafts"})
    if cause == "no load following":
        params = params.with_changes(simulation={"patch_load": "static"})
    return params, NO_SLIP_FRICTION if cause in ("no slip", "none") else None


def drive_path(context: ExperimentContext, path: str, cause: str, rounds: int) -> Drift:
    start, make_map = PATHS[path]
    params, friction = _conditions(context.params, cause)
    config = context.configure(TwinConfig(arena="rectangle", floor="tile",
                                          start_pose=(*start, 0.0), eeruf=EERUFParams(period_s=MAPPING_PERIOD_S),
                                          keep_rounds=False))
    if friction is not None:  # the tyres grip so that they cannot slip
        config = dataclasses.replace(config, tyre_friction=friction)
    twin = Twin(config, params)
    context.twins.append(twin)
    topomap = make_map()
    nodes = sorted(topomap.nodes)
    visits = rounds * len(nodes) + 1
    robot = NodeVisitor(twin.robot, topomap, in_turn(nodes[1:] + nodes[:1]), visits, lambda v: (0.0, 0.0),
                        max_speed_m_s=SPEED_M_S, survey=set(nodes))
    sx, sy = (float(v) for v in twin.experimenter.truth.xy)
    syaw = twin.experimenter.truth.yaw
    twin.robot.install(robot)
    twin.hardware.sensing.start(None)
    try:
        twin.run_until(lambda: robot.done, LIMIT_S)
    except TwinNumericalError:
        return Drift(path, cause, len(robot.visits), twin.robot.odometry.distance_m, None, None, None, None,
                     round(twin.time_s, 3))
    twin.hardware.sensing.stop()
    o = twin.robot.odometry
    tx, ty = (float(v) for v in twin.experimenter.truth.xy)
    position = math.hypot(o.x_m - (tx - sx), o.y_m - (ty - sy))
    heading = abs(math.degrees((o.theta_rad - (twin.experimenter.truth.yaw - syaw) + math.pi) % (2 * math.pi) - math.pi))
    distance = max(o.distance_m, 1e-9)
    return Drift(path, cause, len(robot.visits), o.distance_m, position, heading, position / distance,
                 heading / distance)


def section(r: DriftBudgetResult) -> list[str]:
    rows = ["| path | switched off | visits | driven | position error | per metre | heading error | per metre |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for d in r.runs.values():
        if d.diverged_at_s is not None:
            rows.append(f"| {d.path} | {d.cause_off} | {d.visits} | {d.distance_m:.1f} m | the physics diverged at "
                        f"{d.diverged_at_s:.1f} s | - | - | - |")
            continue
        rows.append(f"| {d.path} | {d.cause_off} | {d.visits} | {d.distance_m:.1f} m | {100 * d.position_error_m:.1f} cm | "
                    f"{100 * d.position_error_per_m:.2f} cm/m | {d.heading_error_deg:.2f} deg | "
                    f"{d.heading_error_deg_per_m:.3f} deg/m |")
    return rows + ["", "Without correction the odometry's error grows with the distance driven; each row switches one "
                   "cause off: §7.2d's three (misalignment, belt stretch, slip) and the tyres' spin resistance's two "
                   "(\"no gyration\": the spin resistance on the steering shafts, inside the robot; \"no load "
                   "following\": the contact patches at each tyre's load at rest). \"none\" switches all off: what is "
                   "left is the integration of the odometry itself. The drop from \"all causes\" is that cause's share "
                   "of the budget."] + _shares(r)


def _shares(r: DriftBudgetResult) -> list[str]:
    """The heading drift per metre each cause makes (the drop from "all causes"), from the rows run."""
    lines = []
    for path in dict.fromkeys(d.path for d in r.runs.values()):
        base = r.runs.get(f"{path}: all causes")
        if base is None or base.heading_error_deg_per_m is None:
            continue
        shares = [f"{d.cause_off} {base.heading_error_deg_per_m - d.heading_error_deg_per_m:+.3f}"
                  for d in r.runs.values() if d.path == path and d.cause_off not in ("all causes", "none")
                  and d.heading_error_deg_per_m is not None]
        if shares:
            lines.append(f"On the {path} the heading drifts {base.heading_error_deg_per_m:.3f} degrees per metre with "
                         f"every cause on; switching one off lowers it by (deg/m; that cause's share, negative where the drift "
                         f"grows without it): "
                         + ", ".join(shares) + ".")
    return [""] + lines if lines else []


def _budget(path: str) -> tuple[Comparison, ...]:
    def words(g) -> str:
        cells = []
        for cause in (c for c in CAUSES if g.has(f"runs.{path}: {c}.position_error_per_m")):  # a quick run has fewer
            per_m = g(f"runs.{path}: {cause}.position_error_per_m")
            cells.append(f"{cause}: diverged" if per_m is None else
                         f"{cause}: {100 * per_m:.2f} cm/m, {g(f'runs.{path}: {cause}.heading_error_deg_per_m'):.3f} deg/m")
        return "; ".join(cells)

    return (Comparison(f"drift budget, {path}, without correction (switched off in turn)",
                       "misalignment, belt stretch, wheel slip and the frame's gyration make the drift (§7.2d, §7.2b)",
                       words),)


@SUITE.add("drift-budget-triangle", chapter=8, place="8.5.1",
           title="The drift budget on §8.2's triangle: odometric error per metre, by cause",
           summary="odometric drift per metre without correction round §8.2's triangle, each of §7.2d's causes "
                   "switched off in turn", variant={"paths": ("triangle",)},
           full={"rounds": 4, "causes": CAUSES}, quick={"rounds": 1, "causes": ("all causes", "none")}, report=section,
           comparisons=_budget("triangle"))
@SUITE.add("drift-budget-square", chapter=8, place="8.5.2",
           title="The drift budget on a 1 m square: odometric error per metre, by cause",
           summary="odometric drift per metre without correction round a 1 m square in the rectangle, each of "
                   "§7.2d's causes switched off in turn", variant={"paths": ("square",)},
           full={"rounds": 4, "causes": CAUSES}, quick={"rounds": 1, "causes": ("all causes", "none")}, report=section,
           comparisons=_budget("square"))
def run(context: ExperimentContext, paths: tuple[str, ...], rounds: int, causes: tuple[str, ...]) -> DriftBudgetResult:
    unknown = [c for c in causes if c not in CAUSES] + [p for p in paths if p not in PATHS]
    if unknown:
        raise ValueError(f"unknown causes or paths {unknown}; causes: {', '.join(CAUSES)}; paths: {', '.join(PATHS)}")
    progress = context.progress_bar("drift-budget", len(causes) * len(paths), "runs")
    runs = {}
    for path in paths:
        for cause in causes:
            runs[f"{path}: {cause}"] = drive_path(context, path, cause, rounds)
            progress(len(runs))
    progress.done()
    return DriftBudgetResult(runs)
