"""§5.5.4: the maze. Coverage-directed search (avoid plus coverage, no wander) with delta = 40 cm
in the 2-D simulator until the map is complete, then A* navigation from the right side to the
bottom left, stopping at the goal node.

"Complete" is the robot's own judgement: the map's coverage (§5.3) "rises as nodes are added and
tails off to a maximum below 1", so the search ends when the coverage has stopped rising (by
under PLATEAU_RISE over PLATEAU_S). The ground truth, which the explorer never sees, scores the
result: the fraction of the free map within one delta, and within two, of a node. The explorer
sees only its ranges and odometry, as on the robot (navigation/explorer.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

from experiments.context import ExperimentContext
from experiments.figures import Comparison, pct
from experiments.plots import draw_topomap
from experiments.registry import SUITE
from navigation.behaviours import Gains
from navigation.explorer import Explorer
from navigation.topomap import TopoMap
from simulator2d.environment import GridEnvironment, load_text
from simulator2d.simulator import Demand, Simulator2D

DELTA_M = 0.40  # §5.5.4
GAINS = Gains(wander=0.0, avoid=0.25, coverage=1.0)  # §5.5.4: coverage-directed; CHOSEN weights as §8.3's long-mode run
POWER = 0.25  # CHOSEN: a quarter of the supply, 0.12 m/s terminal: the rounds stay under delta/3 apart
START_XY_M = (7.4, 3.0)  # §5.5.4 "from the right side": the middle of the rightmost corridor
GOAL_XY_M = (0.6, 0.6)  # §5.5.4 "to the bottom left"
PLATEAU_S = 200.0  # CHOSEN: the coverage has tailed off when it has not risen for this long...
PLATEAU_RISE = 0.005  # ...by more than this
EXPLORE_LIMIT_S = 3000.0  # CHOSEN: give up exploring after this (reported as not complete)
QUICK_EXPLORE_LIMIT_S = 600.0
NAVIGATE_LIMIT_S = 600.0
CHECK_EVERY_S = 10.0


def maze() -> GridEnvironment:
    """The maze map shipped with the simulator (simulator2d/maps/maze.txt)."""
    with resources.as_file(resources.files("simulator2d") / "maps" / "maze.txt") as path:
        return load_text(path)


def free_points(env: GridEnvironment, spacing_m: float = 0.1) -> np.ndarray:
    """Sample points of the free space (the robot's centre can be there), on a regular grid."""
    w, h = env.size_m
    pts = [(x, y) for x in np.arange(spacing_m / 2, w, spacing_m) for y in np.arange(spacing_m / 2, h, spacing_m)
           if not env.blocked(x, y)]
    return np.array(pts)


def completeness(topomap: TopoMap, origin_xy: tuple[float, float], points: np.ndarray) -> float:
    """Fraction of the free points within delta of a node (nodes in world coordinates)."""
    if not topomap.nodes:
        return 0.0
    nodes = np.array([[n.x_m + origin_xy[0], n.y_m + origin_xy[1]] for n in topomap.nodes.values()])
    d = np.min(np.hypot(points[:, None, 0] - nodes[None, :, 0], points[:, None, 1] - nodes[None, :, 1]), axis=1)
    return float(np.mean(d <= topomap.delta_m))


def _drive(sim: Simulator2D, explorer: Explorer, reading, limit_s: float, until) -> object:
    end = reading.time_s + limit_s
    next_check = reading.time_s
    while reading.time_s < end:
        demand = explorer.step(reading.time_s, reading.x_m, reading.y_m, reading.ranges_m, power=POWER)
        reading = sim.act(Demand(demand.direction_rad, demand.power))
        if reading.time_s >= next_check:
            next_check += CHECK_EVERY_S
            if until():
                break
    return reading


@dataclass
class MazeNavigation:
    returned_to_the_right_side: bool
    goal_node: int
    goal_xy_m: tuple[float, float]
    start_xy_m: tuple[float, float]
    reached_goal: bool
    final_distance_to_goal_m: float
    time_s: float
    collisions: int
    path_length_m: float
    removed_links: list[tuple[int, int]]


@dataclass
class MazeResult:
    map_complete: bool
    coverage: float
    free_space_within_delta: float
    free_space_within_2_delta: float
    nodes: int
    links: int
    exploration_time_s: float
    exploration_collisions: int
    navigation: MazeNavigation


def section(r: MazeResult) -> list[str]:
    """§5.5.4: the search's result and the navigation leg."""
    nav = r.navigation
    return [
        "| measure | value |", "| --- | --- |",
        f"| the search judged the map complete (coverage tailed off) | {'yes' if r.map_complete else 'no'}, "
        f"after {r.exploration_time_s:.0f} s, {r.exploration_collisions} collisions |",
        f"| nodes, links | {r.nodes}, {r.links} |",
        f"| the map's coverage (§5.3) | {r.coverage:.2f} |",
        f"| free space within delta, within 2 delta of a node (ground truth) | "
        f"{100 * r.free_space_within_delta:.0f}%, {100 * r.free_space_within_2_delta:.0f}% |",
        f"| A* from the right side to the bottom left | {'reached' if nav.reached_goal else 'NOT reached'}: "
        f"{nav.path_length_m:.1f} m in {nav.time_s:.0f} s, {nav.collisions} collisions, "
        f"{len(nav.removed_links)} links removed |",
        "", "The thesis (§5.5.4): coverage-directed search maps the maze, then A* navigates it.", "",
        "![maze](ch5-maze/maze.png)",
    ]


COMPARISONS = (
    Comparison("§5.5.4 maze, delta 40 cm", "coverage-directed search maps the maze, then A* to the bottom left",
               lambda g: f"{'complete' if g('map_complete') else 'not complete'} in {g('exploration_time_s'):.0f} s "
                         f"({g('nodes')} nodes; {pct(g('free_space_within_2_delta'))} of the free space within 2 delta "
                         f"of a node), then A* {g('navigation.path_length_m'):.1f} m, "
                         f"{'reached' if g('navigation.reached_goal') else 'NOT reached'}, "
                         f"{g('navigation.collisions')} collisions"),
)


@SUITE.add("ch5-maze", chapter=5, place="5.5.4", title="§5.5.4 the maze",
           summary="§5.5.4: coverage-directed search of an 8 m maze (delta 40 cm), then A* to the bottom left (2-D sim)",
           full={"explore_limit_s": EXPLORE_LIMIT_S}, quick={"explore_limit_s": QUICK_EXPLORE_LIMIT_S}, report=section,
           comparisons=COMPARISONS)
def run(context: ExperimentContext, explore_limit_s: float) -> MazeResult:
    env = maze()
    sim = Simulator2D(env, START_XY_M, seed=context.seed)
    explorer = Explorer(TopoMap(delta_m=DELTA_M), gains=GAINS, seed=context.seed, navigate=False)
    points = free_points(env)
    limit = explore_limit_s
    progress = context.progress_bar("maze", limit)
    history: list[tuple[float, float]] = []

    def complete() -> bool:
        progress(sim.time_s)
        history.append((sim.time_s, explorer.coverage))
        earlier = [c for t, c in history if t <= sim.time_s - PLATEAU_S]
        return bool(earlier) and explorer.coverage - earlier[-1] < PLATEAU_RISE

    reading = _drive(sim, explorer, sim.sense(), limit, complete)
    map_complete = complete()
    progress.done()
    wide = TopoMap(delta_m=2 * DELTA_M)
    wide.nodes = explorer.map.nodes
    explore_s, explore_collisions, explore_path = sim.time_s, sim.collisions, len(sim.path)
    # §5.5.4: navigation "from the right side": go back to the start's node first (not scored)
    explorer.navigate_to(explorer.map.nearest(0.0, 0.0))
    reading = _drive(sim, explorer, reading, NAVIGATE_LIMIT_S, lambda: explorer.arrived)
    returned = explorer.arrived
    leg_start = len(sim.path)
    leg_collisions, leg_time = sim.collisions, sim.time_s
    goal = explorer.map.nearest(GOAL_XY_M[0] - START_XY_M[0], GOAL_XY_M[1] - START_XY_M[1])
    goal_node = explorer.map.nodes[goal]
    goal_world = (goal_node.x_m + START_XY_M[0], goal_node.y_m + START_XY_M[1])
    explorer.navigate_to(goal)
    start_nav = (sim.x, sim.y)
    _drive(sim, explorer, reading, NAVIGATE_LIMIT_S, lambda: explorer.arrived)
    nav_path = np.array(sim.path[leg_start - 1:])
    nav_length = float(np.sum(np.hypot(*np.diff(nav_path, axis=0).T))) if len(nav_path) > 1 else 0.0
    _plot(context.out_dir / "maze.png", env, explorer.map, sim.path[:explore_path], nav_path, goal_world)
    navigation = MazeNavigation(returned, goal, goal_world, start_nav, explorer.arrived,
                                math.hypot(sim.x - goal_world[0], sim.y - goal_world[1]), sim.time_s - leg_time,
                                sim.collisions - leg_collisions, nav_length,
                                [tuple(link) for link in explorer.log.removed_links])
    metrics = MazeResult(map_complete, explorer.coverage, float(completeness(explorer.map, START_XY_M, points)),
                         float(completeness(wide, START_XY_M, points)), len(explorer.map.nodes),
                         len(explorer.map.links), explore_s, explore_collisions, navigation)
    _log(context, explorer.map, sim.path, explore_path, leg_start)
    return metrics


def _log(context: ExperimentContext, topomap: TopoMap, path, explore_path: int, leg_start: int) -> None:
    rec = context.recording()
    if rec is None:
        return
    import rerun as rr

    ox, oy = START_XY_M
    rec.log("/maze/nodes", rr.Points3D([[n.x_m + ox, n.y_m + oy, 0.0] for n in topomap.nodes.values()], radii=0.04),
            static=True)
    rec.log("/maze/links", rr.LineStrips3D(
        [[[topomap.nodes[a].x_m + ox, topomap.nodes[a].y_m + oy, 0.0],
          [topomap.nodes[b].x_m + ox, topomap.nodes[b].y_m + oy, 0.0]] for a, b in topomap.links], radii=0.01),
        static=True)
    rec.log("/maze/exploration", rr.LineStrips3D([[[x, y, 0.0] for x, y in path[:explore_path]]], radii=0.01),
            static=True)
    rec.log("/maze/navigation", rr.LineStrips3D([[[x, y, 0.0] for x, y in path[leg_start - 1:]]], radii=0.02),
            static=True)


def _plot(path, env, topomap, explore_path, nav_path, goal_world) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    w, h = env.size_m
    ox, oy = START_XY_M
    for ax, title in zip(axes, ("exploration: the robot's path and the map", "A* navigation, right side to bottom left")):
        ax.imshow(env.occupied, cmap="Greys", extent=(0, w, 0, h), origin="upper", alpha=0.6)
        draw_topomap(ax, topomap, (ox, oy), lw=0.6, marker=".")
        ax.set_title(title)
        ax.set_aspect("equal")
    ex = np.array(explore_path)
    axes[0].plot(ex[:, 0], ex[:, 1], "-", color="tab:orange", lw=0.9, alpha=0.8)
    if len(nav_path):
        axes[1].plot(nav_path[:, 0], nav_path[:, 1], "-", color="tab:red", lw=1.5, label="navigation")
    axes[1].plot(*nav_path[0], "g^", label="start")
    axes[1].plot(*goal_world, "r*", ms=12, label="goal node")
    axes[1].legend(loc="upper center", fontsize=8)
    fig.suptitle(f"§5.5.4 maze, delta {DELTA_M * 100:.0f} cm (2-D simulator)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
