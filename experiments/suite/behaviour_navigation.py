"""§8.3, Fig 8.12-8.20 (second part): navigation on the maps that behaviour-based exploration
made, without and with odometric correction.

- rect: the rectangle is mapped from the first triangle (experiments/suite/behaviour_mapping.py), then
  the robot goes on in navigation mode: again and again to the least visited node, by A* through
  the map; K_xy = K_theta = 0 for the first block of visits (to watch the errors grow), then 0.5
  for as many more, in the same run.
- circle: the map of the rectangle with the circular object is saved; the robot is put back at
  its start on a fresh twin, the map loaded, the odometry zero, and it visits every node in the
  order of creation, round and round: once with no correction, once with 0.5.

Between nodes the robot drives the A* route's legs (navigation/onboard/visiting.py); on arrival it
stands, fires the sensors, reads the magnetometer and corrects against the node's data as first
recorded (navigation/README.md). The ground truth scores each visit and never reaches the
robot's code.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from experiments.suite.behaviour_mapping import MAPPING_S, QUICK_MAPPING_S, VARIANTS, run_variant
from experiments.common import MAPPING_PERIOD_S
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.heading import HeadingParts, heading_clause, heading_parts, heading_words, plot_heading_parts
from experiments.registry import SUITE
from experiments.visits import (NavigationSummary, navigation_rows, navigation_words, plot_visit_errors, run_navigation,
                                stalled, summarise, truth_scorer, write_visits_csv)
from navigation.onboard.visiting import NodeVisitor, in_turn, least_visited
from navigation.topomap import TopoMap
from twin.runtime import TwinConfig
from twin.sensors.eeruf import EERUFParams

K_CORRECTION = 0.5  # §8.3: K_xy = K_theta
RECT_VISITS_PER_BLOCK, QUICK_VISITS_PER_BLOCK = 100, 3  # §8.3: 100 visits without correction, then 100 with
CIRCLE_VISITS = 60  # issue 15: at least 60 visits round the circle map, long enough for slow drift to show
LIMIT_S = 3600.0  # CHOSEN: give up after this (the visits made are reported)


@dataclass
class MapMade:
    nodes: int
    links: int
    triangles: int
    coverage: float
    sim_time_s: float


@dataclass
class BehaviourNavigationResult:
    mapping: MapMade
    without_correction: NavigationSummary
    with_correction: NavigationSummary
    heading: HeadingParts | None  # the corrected visits' magnetometer error in its parts (experiments/heading.py)


def section(r: BehaviourNavigationResult, name: str) -> list[str]:
    how = ("least visited node by A*; the first block without correction, then the same number with it, in one run"
           if name.endswith("rect") else "the saved map loaded at the start; every node in order of creation, round and round")
    return [
        f"Map: {r.mapping.nodes} nodes, {r.mapping.links} links after {r.mapping.sim_time_s:.0f} s of exploration. "
        f"Navigation: {how}.", "",
        *navigation_rows(r.without_correction, r.with_correction),
        "", "The thesis (§8.3): without correction the errors grow with the distance driven; with it they stay bounded",
        "by the errors frozen into the map when its nodes were made.", "",
        f"![{name} errors]({name}/errors.png)",
        *([] if r.heading is None else ["", heading_words(r.heading), "", f"![{name} heading]({name}/heading.png)"]),
    ]


def _navigation(variant: str) -> tuple[Comparison, ...]:
    return (Comparison(f"8.3 navigation on that map, {variant}", "errors grow without correction, stay bounded with it",
                       lambda g: navigation_words(g) + heading_clause(g)),)


@SUITE.add("behaviour-navigation-rect", chapter=8, place="8.3.2", title="§8.3 navigation on the behaviour-made map, the rectangle",
           summary="§8.3: the rectangle mapped, then least-visited navigation, without then with correction",
           variant={"variant": "rect"},
           full={"mapping_s": MAPPING_S, "visits_per_block": RECT_VISITS_PER_BLOCK, "circle_visits": CIRCLE_VISITS},
           quick={"mapping_s": QUICK_MAPPING_S, "visits_per_block": QUICK_VISITS_PER_BLOCK, "circle_visits": None},
           report=lambda r: section(r, "behaviour-navigation-rect"), comparisons=_navigation("rect"))
@SUITE.add("behaviour-navigation-circle", chapter=8, place="8.3.4",
           title="§8.3 navigation on the behaviour-made map, round the circular object",
           summary="§8.3: the circle's saved map loaded, its nodes visited in order, without and with correction",
           variant={"variant": "circle"},
           full={"mapping_s": MAPPING_S, "visits_per_block": RECT_VISITS_PER_BLOCK, "circle_visits": CIRCLE_VISITS},
           quick={"mapping_s": QUICK_MAPPING_S, "visits_per_block": QUICK_VISITS_PER_BLOCK, "circle_visits": None},
           report=lambda r: section(r, "behaviour-navigation-circle"), comparisons=_navigation("circle"))
def run(context: ExperimentContext, variant: str, mapping_s: float, visits_per_block: int,
        circle_visits: int | None) -> BehaviourNavigationResult:
    """``circle_visits`` None: each node once (a quick run). Without correction a collision ends
    a run (experiments/visits.py run_navigation)."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; known: {', '.join(VARIANTS)}")
    mapping, mapper, twin = run_variant(context, variant, mapping_s)
    saved = context.out_dir / f"map_{variant}.json"
    topomap = TopoMap.load(saved, arena=twin.experimenter.arena.name)
    made = MapMade(mapping.nodes, mapping.links, mapping.triangles, mapping.coverage, mapping.sim_time_s)
    if variant == "rect":
        runs, endings = _least_visited_blocks(context, twin, topomap, visits_per_block)
    else:
        runs, endings = {}, {}
        for key, k in (("without_correction", 0.0), ("with_correction", K_CORRECTION)):
            runs[key], endings[key] = _in_order_run(context, variant, topomap, k, circle_visits)
    for key, rows in runs.items():
        write_visits_csv(context.out_dir / f"visits_{key}.csv", rows)
    plot_visit_errors(context.out_dir / "errors.png", runs,
                      f"Navigation on the behaviour-made map ({variant}): error per visit (compare Fig 8.12-8.20)")
    plot_heading_parts(context.out_dir / "heading.png", runs["without_correction"], runs["with_correction"],
                       f"Navigation on the behaviour-made map ({variant}): the magnetometer's heading error in its parts")
    return BehaviourNavigationResult(made, *(summarise(runs[key], endings[key])
                                             for key in ("without_correction", "with_correction")),
                                     heading_parts(runs["without_correction"], runs["with_correction"]))


def _least_visited_blocks(context: ExperimentContext, twin, topomap: TopoMap,
                          block: int) -> tuple[dict[str, list[dict]], dict[str, str]]:
    """Navigation mode straight after the mapping, on the same twin: a block without correction
    (ended early by a collision, as the thesis's runs were), then ``block`` visits with it."""
    start = twin.experimenter.arena.start_pose
    rows: list[dict] = []
    switch = [block]  # the visits made without correction
    robot = NodeVisitor(twin.robot, topomap, least_visited, 2 * block,
                        lambda visit: (0.0, 0.0) if visit <= switch[0] else (K_CORRECTION, K_CORRECTION),
                        on_visit=truth_scorer(twin, rows, start))
    first_ended = ["visits"]
    begun = twin.time_s

    def done() -> bool:  # the experimenter: a collision without correction ends that block
        if first_ended[0] == "visits" and len(robot.visits) < switch[0] and robot.collisions > 0:
            first_ended[0], switch[0] = "collision", len(robot.visits)
            robot.total = switch[0] + block
            robot.begin_block()  # the leg under way, and its contacts, are the block's that its collision ended
        return robot.done or stalled(twin, robot, begun)
    twin.robot.install(robot)
    progress = context.progress_bar("behaviour-navigation-rect: least visited nodes", 2 * block, "visits")
    twin.experimenter.every(1.0, lambda t: progress(len(robot.visits)), "progress", phase_s=twin.time_s)
    twin.hardware.sensing.start(None)
    twin.run_until(done, LIMIT_S)
    progress.done()
    twin.hardware.sensing.stop()
    unfinished = "stalled" if stalled(twin, robot, begun) else "time limit"
    second_ended = "visits" if robot.done else unfinished
    if not robot.done and len(robot.visits) < switch[0]:
        first_ended[0] = unfinished
    return ({"without_correction": [r for r in rows if r["visit"] <= switch[0]],
             "with_correction": [r for r in rows if r["visit"] > switch[0]]},
            {"without_correction": first_ended[0], "with_correction": second_ended})


def _in_order_run(context: ExperimentContext, variant: str, topomap: TopoMap, k: float,
                  visits: int | None) -> tuple[list[dict], str]:
    """The saved map loaded on a fresh twin at the start; the nodes in order of creation,
    ``visits`` in all (None: each once); what ended the run."""
    arena, start, _, mode = VARIANTS[variant]
    config = TwinConfig(arena=arena, floor="tile",
                        start_pose=None if start is None else (start[0], start[1], 0.0),
                        eeruf=EERUFParams(period_s=MAPPING_PERIOD_S, mode=mode), keep_rounds=False)
    twin = context.make_twin(config, f"navigation_{variant}_k{k:g}")
    order = sorted(topomap.nodes)
    visits = len(order) if visits is None else visits
    rows: list[dict] = []
    robot = NodeVisitor(twin.robot, copy.deepcopy(topomap), in_turn(order), visits, lambda visit: (k, k),
                        on_visit=truth_scorer(twin, rows))
    twin.robot.install(robot)
    label = "with" if k > 0 else "without"
    progress = context.progress_bar(f"behaviour-navigation-{variant}: {label} correction", visits, "visits")
    twin.experimenter.every(1.0, lambda t: progress(len(robot.visits)), "progress", phase_s=0.0)
    twin.hardware.sensing.start(None)
    ended = run_navigation(twin, robot, k > 0, LIMIT_S)
    progress.done()
    twin.hardware.sensing.stop()
    return rows, ended

