"""The same mapping run on the thesis's 2-D simulator and on the 3-D twin: what the twin's
physics changes (odometric drift, sonar specularity and EERUF's rejections, the chips' drive).

§8.3's rectangle: avoid plus coverage, delta 40 cm, the same explorer code and gains, the same
seed and start, 240 s. The 2-D world is the twin's arena rasterised (the walls' inner faces, any
cylinder); the 2-D robot's power is capped so that its terminal speed is the twin's 8.5 cm/s
(App A's force model, eq 3.3). The twin's run is behaviour-mapping-rect's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.suite import behaviour_mapping
from experiments.context import ExperimentContext
from experiments.figures import SideBySide, cm, pct
from experiments.plots import draw_arena, draw_topomap
from experiments.registry import SUITE
from model.arenas import Arena, get_arena
from navigation.behaviours import Gains
from navigation.explorer import Explorer
from navigation.onboard.behaviour import MAX_SPEED_M_S
from navigation.onboard.mapping import AVOID_GAIN, EPSILON
from navigation.topomap import TopoMap
from simulator2d.environment import GridEnvironment
from simulator2d.simulator import Demand, ForceModel, Simulator2D, SUPPLY_V

CELL_M = 0.05  # CHOSEN: 5 cm cells (a 2.46 m wall spans 49): finer than the thesis's 64 x 64 world
SECONDS, QUICK_SECONDS = behaviour_mapping.MAPPING_S, behaviour_mapping.QUICK_MAPPING_S  # as behaviour-mapping-rect


@dataclass
class MappingOn:
    """The same mapping run on one simulator."""

    nodes: int
    links: int
    triangles: int
    coverage: float
    collisions: int
    path_length_m: float
    final_odometric_error_m: float
    valid_reading_fraction: float
    sim_time_s: float


@dataclass
class Compare2DResult:
    sim2d: MappingOn
    twin: MappingOn


def arena_grid(arena: Arena, cell_m: float = CELL_M) -> tuple[GridEnvironment, tuple[float, float]]:
    """The arena as an occupancy grid, and the arena frame's origin in the grid's frame."""
    w, h = arena.extent_m
    cols, rows = int(math.ceil(w / cell_m)), int(math.ceil(h / cell_m))
    origin = (cols * cell_m / 2, rows * cell_m / 2)
    xs = (np.arange(cols) + 0.5) * cell_m - origin[0]
    ys = origin[1] - (np.arange(rows) + 0.5) * cell_m  # row 0 at the top
    gx, gy = np.meshgrid(xs, ys)
    occupied = np.zeros((rows, cols), dtype=bool)
    for wall in arena.walls:
        (x0, y0), (x1, y1) = wall.start, wall.end
        dx, dy = x1 - x0, y1 - y0
        t = np.clip(((gx - x0) * dx + (gy - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        occupied |= np.hypot(gx - (x0 + t * dx), gy - (y0 + t * dy)) <= wall.thickness_m / 2 + cell_m / 2
    for c in arena.cylinders:
        occupied |= np.hypot(gx - c.centre[0], gy - c.centre[1]) <= c.radius_m
    # everything outside the walls is out of reach: fill from the robot's start (an object may
    # stand at the room's centre)
    sx, sy = arena.start_pose[:2]
    start = (int((origin[1] - sy) // cell_m), int((origin[0] + sx) // cell_m))
    return GridEnvironment(occupied | ~_inside(occupied, start), cell_m), origin


def _inside(occupied: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The cells reachable from the cell ``start`` (row, column) without crossing an occupied cell."""
    seen = np.zeros_like(occupied)
    rows, cols = occupied.shape
    stack = [start]
    while stack:
        r, c = stack.pop()
        if not (0 <= r < rows and 0 <= c < cols) or seen[r, c] or occupied[r, c]:
            continue
        seen[r, c] = True
        stack += [(r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)]
    return seen | occupied


def run_2d(context: ExperimentContext, seconds: float) -> tuple[MappingOn, Explorer, Simulator2D, tuple[float, float]]:
    arena_name, start, delta, mode = behaviour_mapping.VARIANTS["rect"]
    env, origin = arena_grid(get_arena(arena_name))
    start_xy = (origin[0] + start[0], origin[1] + start[1])
    sim = Simulator2D(env, start_xy, seed=context.seed)
    gains = Gains(wander=0.0, avoid=AVOID_GAIN[mode], coverage=1.0)
    explorer = Explorer(TopoMap(delta_m=delta, epsilon=EPSILON, refer_to_node=True), gains,
                        navigate=False, seed=context.seed)
    power = MAX_SPEED_M_S / ForceModel().terminal_velocity(SUPPLY_V)
    reading = sim.sense()
    while reading.time_s < seconds:
        demand = explorer.step(reading.time_s, reading.x_m, reading.y_m, reading.ranges_m, power=power)
        reading = sim.act(Demand(demand.direction_rad, demand.power))
    path = np.array(sim.path)
    m = explorer.map
    metrics = MappingOn(len(m.nodes), len(m.links), len(m.triangles), explorer.coverage, sim.collisions,
                        float(np.sum(np.hypot(*np.diff(path, axis=0).T))),
                        math.hypot(sim.est_x - sim.x, sim.est_y - sim.y), 1.0, reading.time_s)
    return metrics, explorer, sim, origin


def section(r: Compare2DResult) -> list[str]:
    """What the twin's physics changes (the side-by-side table opens the section: SIDE_BY_SIDE)."""
    return ["What the twin's physics changes: the chips stop the drive while the wheels turn more than 30 degrees",
            "and accelerate at the profile's rate, so the twin drives a fraction of the 2-D robot's path in the same",
            "time; its odometry drifts (misaligned steering belts, wheel slip) where the 2-D estimate is exact; EERUF",
            "rejects some readings and the behaviours carry the last valid ones.", "",
            "![compare](compare-2d-twin/compare.png)"]


SIDE_BY_SIDE = SideBySide(
    corner=lambda f: f"after the same {f('sim2d.sim_time_s'):.0f} s",
    sides=(("2-D simulator", "sim2d"), ("3-D twin", "twin")),
    rows=(("nodes, links, triangles", lambda side: f"{side('nodes')}, {side('links')}, {side('triangles')}"),
          ("coverage", lambda side: f"{side('coverage'):.2f}"),
          ("path driven", lambda side: f"{side('path_length_m'):.1f} m"),
          ("collisions", lambda side: str(side("collisions"))),
          ("odometric error at the end", lambda side: cm(side("final_odometric_error_m"))),
          ("readings valid (EERUF)", lambda side: pct(side("valid_reading_fraction")))))


@SUITE.add("compare-2d-twin", chapter=5, place="5.6", title="The same mapping run on the 2-D simulator and on the twin",
           summary="the §8.3 rectangle mapped by the same code on the 2-D simulator and on the twin, side by side",
           full={"seconds": SECONDS}, quick={"seconds": QUICK_SECONDS}, report=section, side_by_side=SIDE_BY_SIDE)
def run(context: ExperimentContext, seconds: float) -> Compare2DResult:
    flat, explorer, sim, origin = run_2d(context, seconds)
    counts = {"readings": 0, "valid": 0}

    def count(sensing_round) -> None:
        counts["readings"] += len(sensing_round.valid)
        counts["valid"] += sum(bool(v) for v in sensing_round.valid)

    truth: list[tuple[float, float]] = []

    def listen(twin) -> None:  # the experimenter's: EERUF's valid readings, the true path
        twin.hardware.sensing.rounds.subscribe(count)
        twin.experimenter.every(0.5, lambda now: truth.append(tuple(float(v) for v in twin.experimenter.truth.xy)),
                                "truth.path", phase_s=0.0)

    twin_metrics, mapper, twin = behaviour_mapping.run_variant(context, "rect", seconds, listen=listen)
    sx, sy, _ = twin.experimenter.arena.start_pose
    tx, ty = twin.experimenter.truth.xy
    o = twin.robot.odometry
    tm = twin_metrics
    twin_side = MappingOn(tm.nodes, tm.links, tm.triangles, tm.coverage, tm.collisions, tm.path_length_m,
                          math.hypot(o.x_m - (tx - sx), o.y_m - (ty - sy)), counts["valid"] / max(1, counts["readings"]),
                          tm.sim_time_s)
    _plot(context.out_dir / "compare.png", sim, explorer, origin, twin, mapper, truth)
    return Compare2DResult(flat, twin_side)


def _plot(path, sim: Simulator2D, explorer: Explorer, origin, twin, mapper, truth) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    arena = twin.experimenter.arena
    sx, sy, _ = arena.start_pose
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
    p = np.array(sim.path) - np.array(origin)
    for ax, m, title in ((axes[0], explorer.map, "2-D simulator"), (axes[1], mapper.map, "3-D twin")):
        draw_arena(ax, arena)
        draw_topomap(ax, m, (sx, sy), ms=3, label=f"{len(m.nodes)} nodes, {len(m.links)} links")
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
        ax.legend(loc="upper right", fontsize=7)
    axes[0].plot(p[:, 0], p[:, 1], "-", color="0.5", lw=0.5, label="path")
    if truth:
        axes[1].plot(*zip(*truth), "-", color="0.5", lw=0.5, label="ground-truth path")
    fig.suptitle("The same behaviour-based mapping of the rectangle (§8.3) on both simulators", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
