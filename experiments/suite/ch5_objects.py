"""§5.5.1-5.5.3 in the 2-D simulator: map growth under wander and avoid in an asymmetric room
with straight edges, sharp corners and three circular objects (simulator2d/maps/objects.txt);
the same path with active linking every 50 s; then A* navigation on that map between two chosen
goals, a link that crosses an object removed when the robot sticks on it, and re-planning.

The explorer (navigation/explorer.py, the code the twin runs) sees only its ranges and odometry;
wander and avoid do not read the map, so with one seed the two mapping runs drive the same path
and differ only in the links. The ground truth (the grid) judges which links cross an object.
The room fits the twin (model/arenas.py `objects`): §5.5.1 and §5.5.2 also run there, with the
same explorer, gains and delta, at §8.3's 8.5 cm/s.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

from experiments.suite.active_linking import illegal
from experiments.common import MAPPING_PERIOD_S
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.plots import draw_topomap
from experiments.registry import SUITE
from navigation.behaviours import Gains
from navigation.explorer import Explorer
from navigation.linking import active_link, components, connectivity
from navigation.onboard.mapping import BehaviourMapper
from navigation.topomap import TopoMap
from simulator2d.environment import GridEnvironment, load_text
from simulator2d.simulator import Demand, Simulator2D
from twin.runtime import TwinConfig
from twin.sensors.eeruf import EERUFParams

START_XY_M = (2.8, 2.0)  # CHOSEN: the open middle of the room
DELTA_M = 0.40  # CHOSEN: as the maze's (§5.5.4); the thesis gives none for §5.5.1
GAINS = Gains(wander=1.0, avoid=0.3, coverage=0.0)  # §5.5.1: wander and avoid; CHOSEN K1 = 1, K2 = 0.3
SNAPSHOTS_S = (0.0, 60.0, 350.0)  # §5.5.1: the network at 0, 60 and 350 s
LINK_EVERY_S = 50.0  # §5.5.2
# CHOSEN goals (§5.5.3: "two user-chosen goals"): either side of the middle object, round which
# the map grows a loop; the robot goes to the first, the second, and back to the first.
GOALS_XY_M = ((1.9, 3.2), (4.7, 3.5))
NAVIGATION_GAINS = Gains(wander=0.0, avoid=0.3, coverage=1.0)  # the route's vector takes coverage's place
NAVIGATE_LIMIT_S = 300.0  # CHOSEN: per leg
TWIN_QUICK_S = 30.0  # the twin's run in the tests


@dataclass
class MapFigures:
    nodes: int
    links: int
    triangles: int
    components: int
    connectivity: float | None


@dataclass
class TwinRun(MapFigures):
    """The same exploration on the twin."""

    snapshots: dict[str, MapFigures]
    collisions: int
    sim_time_s: float
    path_length_m: float
    links_added: int | None = None
    illegal_links_added: int | None = None


@dataclass
class Leg:
    goal_node: int
    goal_xy_m: tuple[float, float]
    reached: bool
    time_s: float
    collisions: int
    path_length_m: float
    removed_links: list[tuple[int, int]]


@dataclass
class NavigationRun:
    legs: list[Leg]
    reached_goals: int
    goals: int
    removed_links: list[tuple[int, int]]
    removed_links_crossing_objects: int


@dataclass
class Ch5ObjectsResult(MapFigures):
    """The map at the end and at each snapshot (s); with active linking the links added (time,
    link) and those crossing an object, and the same path's map without linking; the twin's run
    (not for navigation); the navigation legs (navigation only)."""

    delta_m: float
    start_xy_m: tuple[float, float]
    sim_time_s: float
    collisions: int
    snapshots: dict[str, MapFigures]
    links_added: int | None = None
    illegal_links_added: int | None = None
    added: list[tuple[float, tuple[int, int]]] | None = None
    illegal: list[tuple[int, int]] | None = None
    without_linking: MapFigures | None = None
    twin: TwinRun | None = None
    navigation: NavigationRun | None = None


def environment() -> GridEnvironment:
    with resources.as_file(resources.files("simulator2d") / "maps" / "objects.txt") as path:
        return load_text(path)


def crosses_object(env: GridEnvironment, topomap: TopoMap, link: tuple[int, int], origin_xy: tuple[float, float]) -> bool:
    """Whether the straight line of a link passes through an object (grown by the robot's
    radius: where the robot cannot be)."""
    a, b = (topomap.nodes[n] for n in link)
    ox, oy = origin_xy
    steps = max(2, int(math.hypot(a.x_m - b.x_m, a.y_m - b.y_m) / (env.fine_m / 2)))
    return any(env.blocked(ox + a.x_m + t * (b.x_m - a.x_m), oy + a.y_m + t * (b.y_m - a.y_m))
               for t in np.linspace(0.0, 1.0, steps + 1))


def explore(context: ExperimentContext, linking: bool, seconds: float):
    """The wander-and-avoid run: the map at each snapshot time, the path, the links added."""
    env = environment()
    sim = Simulator2D(env, START_XY_M, seed=context.seed)
    explorer = Explorer(TopoMap(delta_m=DELTA_M), gains=GAINS, seed=context.seed, navigate=False)
    snapshots: dict[float, tuple[TopoMap, int]] = {}
    added: list[tuple[float, tuple[int, int]]] = []
    progress = context.progress_bar("ch5 objects: exploring" + (" with active linking" if linking else ""), seconds)
    reading = sim.sense()
    next_link = LINK_EVERY_S
    while True:
        if linking and reading.time_s >= next_link - 1e-9:
            added += [(reading.time_s, e) for e in active_link(explorer.map)]
            next_link += LINK_EVERY_S
        demand = explorer.step(reading.time_s, reading.x_m, reading.y_m, reading.ranges_m)
        for t in SNAPSHOTS_S:  # after the sample: at 0 s the first triangle
            if t not in snapshots and reading.time_s >= t - 1e-9:
                snapshots[t] = (copy.deepcopy(explorer.map), len(sim.path))
        if reading.time_s >= seconds - 1e-9:
            break
        reading = sim.act(Demand(demand.direction_rad, demand.power))
        progress(reading.time_s)
    progress.done()
    return env, sim, explorer, snapshots, added, reading


def explore_twin(context: ExperimentContext, linking: bool, seconds: float) -> TwinRun:
    """The same run on the 3-D twin in the same room (model/arenas.py `objects`): the same
    explorer, gains, delta and linking, the robot's own sensors and chips at §8.3's 8.5 cm/s."""
    config = TwinConfig(arena="objects", floor="tile",
                        eeruf=EERUFParams(period_s=MAPPING_PERIOD_S, mode="long"), keep_rounds=False)
    twin = context.make_twin(config, "objects_twin" + ("_linking" if linking else ""))
    mapper = BehaviourMapper(twin.robot, DELTA_M, "objects", seed=context.seed, gains=GAINS)
    twin.robot.install(mapper)
    snapshots: dict[float, TopoMap] = {}
    added: list[tuple[float, tuple[int, int]]] = []
    truth: list[tuple[float, float]] = []

    def watch(now: float) -> None:  # the experimenter's: the map at the snapshot times, the path
        truth.append(tuple(float(v) for v in twin.experimenter.truth.xy))
        for t in SNAPSHOTS_S:
            if t not in snapshots and now >= t - 1e-9 and mapper.map.nodes:
                snapshots[t] = copy.deepcopy(mapper.map)

    twin.experimenter.every(0.25, watch, "snapshots", phase_s=0.0)
    if linking:  # the robot's own software, every 50 s
        twin.experimenter.every(LINK_EVERY_S, lambda now: added.extend((now, e) for e in active_link(mapper.map)),
                             "active_linking", phase_s=LINK_EVERY_S)
    progress = context.progress_bar("ch5 objects on the twin" + (" with active linking" if linking else ""), seconds)
    twin.experimenter.every(1.0, progress, "progress", phase_s=0.0)
    twin.hardware.sensing.start(None)
    twin.run_for(seconds)
    watch(seconds)  # the last snapshot, at the end of the run
    progress.done()
    twin.hardware.sensing.stop()
    arena = twin.experimenter.arena
    out = TwinRun(**vars(_map_metrics(mapper.map)),
                  snapshots={f"{t:g}": _map_metrics(m) for t, m in sorted(snapshots.items())},
                  collisions=mapper.collisions, sim_time_s=twin.time_s,
                  path_length_m=float(sum(math.dist(a, b) for a, b in zip(truth, truth[1:]))))
    if linking:
        links = [e for _, e in added]
        out.links_added = len(links)
        out.illegal_links_added = len(illegal(mapper.map, links, arena, arena.start_pose[:2]))
    return out


def _map_metrics(topomap: TopoMap) -> MapFigures:
    return MapFigures(len(topomap.nodes), len(topomap.links), len(topomap.triangles), components(topomap),
                      connectivity(topomap) if topomap.nodes else None)


def _growth_rows(r: Ch5ObjectsResult) -> list[str]:
    """The map at each snapshot on the 2-D simulator and, where it ran, on the twin."""
    on_twin = r.twin.snapshots if r.twin is not None else {}
    rows = ["| time | 2-D: nodes, links, triangles | connectivity | twin: nodes, links, triangles | connectivity |",
            "| --- | --- | --- | --- | --- |"]

    def cells(g: MapFigures | None) -> str:
        if g is None:
            return "- | -"
        c = "-" if g.connectivity is None else f"{g.connectivity:.2f}"
        return f"{g.nodes}, {g.links}, {g.triangles} | {c}"

    for t in sorted(r.snapshots, key=float):
        rows.append(f"| {t} s | {cells(r.snapshots[t])} | {cells(on_twin.get(t))} |")
    if r.twin is not None:
        rows += ["", f"Collisions: {r.collisions} (2-D), {r.twin.collisions} (twin); the twin drove "
                 f"{r.twin.path_length_m:.1f} m at up to 8.5 cm/s, the 2-D robot at its force model's speed (up to 0.49 m/s)."]
    return rows


def basic_map_section(r: Ch5ObjectsResult) -> list[str]:
    """§5.5.1: growth under wander and avoid."""
    return [*_growth_rows(r), "", "The thesis (§5.5.1): the map grows round the objects;",
            "branches that see each other are left unlinked, which the connectivity measure shows.", "",
            "![growth](ch5-basic-map/growth.png)"]


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def active_linking_section(r: Ch5ObjectsResult) -> list[str]:
    """§5.5.2: the same path with active linking every 50 s."""
    plain = r.without_linking
    twin_row = ([f"| on the twin: links added; crossing an object | - | {r.twin.links_added}; "
                 f"{r.twin.illegal_links_added} |"] if r.twin is not None else [])
    return [
        "| measure | without active linking | with it every 50 s |", "| --- | --- | --- |",
        f"| links | {plain.links} | {r.links} |",
        f"| connectivity (1 is perfect) | {_number(plain.connectivity)} | {_number(r.connectivity)} |",
        f"| links added; crossing an object (ground truth) | - | {r.links_added}; {r.illegal_links_added} |",
        *twin_row,
        "", *_growth_rows(r),
        "", "The thesis (§5.5.2): active linking joins the branches; it can add an illegal link across an object,",
        "which navigation removes later.", "", "![growth](ch5-active-linking/growth.png)"]


def navigation_section(r: Ch5ObjectsResult) -> list[str]:
    """§5.5.3: A* between two goals, links removed when stuck."""
    nav = r.navigation
    rows = ["| leg | goal node | reached | time | path | collisions | links removed |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for k, leg in enumerate(nav.legs, start=1):
        rows.append(f"| {k} | {leg.goal_node} | {'yes' if leg.reached else 'no'} | {leg.time_s:.0f} s | "
                    f"{leg.path_length_m:.1f} m | {leg.collisions} | {len(leg.removed_links)} |")
    return rows + ["", f"Links removed when the robot stuck: {len(nav.removed_links)} "
                   f"({nav.removed_links_crossing_objects} of them across an object). The thesis (§5.5.3): a link "
                   "across an obstacle is removed when the robot sticks on it and the route is planned again.", "",
                   "![navigation](ch5-navigation/navigation.png)"]


FULL = {"seconds": SNAPSHOTS_S[-1], "twin_s": SNAPSHOTS_S[-1]}
QUICK = {"seconds": SNAPSHOTS_S[-1], "twin_s": TWIN_QUICK_S}  # the 2-D runs are fast: always whole


def _basic_map(g) -> str:
    snaps = [g(f"snapshots.{t}.nodes") for t in ("0", "60", "350")]
    twin = [g(f"twin.snapshots.{t}.nodes") for t in ("0", "60", "350")]
    return (f"{snaps[0]}, {snaps[1]}, {snaps[2]} nodes at 0, 60, 350 s; connectivity {g('connectivity'):.2f}. On the "
            f"twin: {', '.join(map(str, twin))} nodes, {g('twin.path_length_m'):.1f} m driven, {g('twin.collisions')} bumps")


BASIC_MAP_COMPARISONS = (
    Comparison("§5.5.1 wander and avoid, no active linking", "the map grows round the objects; branches stay unlinked",
               _basic_map),
)
ACTIVE_LINKING_COMPARISONS = (
    Comparison("§5.5.2 active linking every 50 s, the same path", "joins the branches; may add an illegal link",
               lambda g: f"{g('links_added')} links added ({g('illegal_links_added')} illegal), connectivity "
                         f"{g('without_linking.connectivity'):.2f} to {g('connectivity'):.2f}. On the twin: "
                         f"{g('twin.links_added')} added"),
)
NAVIGATION_COMPARISONS = (
    Comparison("§5.5.3 A* between two goals, links removed when stuck", "the robot removes the illegal link and re-plans",
               lambda g: f"{g('navigation.reached_goals')} of {g('navigation.goals')} legs reached; "
                         f"{len(g('navigation.removed_links'))} links removed"),
)


@SUITE.add("ch5-basic-map", chapter=5, place="5.5.1", title="§5.5.1 map growth under wander and avoid",
           summary="§5.5.1: map growth under wander and avoid among three circular objects, no active linking "
                   "(2-D sim and the twin)", variant={"part": "basic-map"}, full=FULL, quick=QUICK,
           report=basic_map_section, comparisons=BASIC_MAP_COMPARISONS)
@SUITE.add("ch5-active-linking", chapter=5, place="5.5.2", title="§5.5.2 active linking every 50 s",
           summary="§5.5.2: the same path with active linking every 50 s; links crossing objects counted "
                   "(2-D sim and the twin)", variant={"part": "active-linking"}, full=FULL, quick=QUICK,
           report=active_linking_section, comparisons=ACTIVE_LINKING_COMPARISONS)
@SUITE.add("ch5-navigation", chapter=5, place="5.5.3", title="§5.5.3 A* navigation, links removed when stuck",
           summary="§5.5.3: A* between two goals on that map, links removed when stuck, re-planning (2-D sim)",
           variant={"part": "navigation"}, full=FULL, quick=QUICK, report=navigation_section,
           comparisons=NAVIGATION_COMPARISONS)
def run(context: ExperimentContext, part: str, seconds: float, twin_s: float) -> Ch5ObjectsResult:
    if part not in ("basic-map", "active-linking", "navigation"):
        raise ValueError(f"unknown part {part!r}; known: basic-map, active-linking, navigation")
    env, sim, explorer, snapshots, added, reading = explore(context, part != "basic-map", seconds)
    metrics = Ch5ObjectsResult(**vars(_map_metrics(explorer.map)), delta_m=DELTA_M, start_xy_m=START_XY_M,
                               sim_time_s=reading.time_s, collisions=sim.collisions,
                               snapshots={f"{t:g}": _map_metrics(m) for t, (m, _) in sorted(snapshots.items())})
    if part != "basic-map":
        crossing = [e for _, e in added if crosses_object(env, explorer.map, e, START_XY_M)]
        metrics.links_added, metrics.illegal_links_added = len(added), len(crossing)
        metrics.added, metrics.illegal = [(t, tuple(e)) for t, e in added], [tuple(e) for e in crossing]
        plain = explore(context, False, seconds)[2].map  # the same path without linking, for the comparison
        metrics.without_linking = _map_metrics(plain)
    if part != "navigation":  # the room fits the twin: the same run there
        metrics.twin = explore_twin(context, part == "active-linking", twin_s)
    if part == "navigation":
        metrics.navigation, nav_path = navigate(context, env, sim, explorer, reading)
        _plot_navigation(context.out_dir / "navigation.png", env, explorer.map, nav_path, metrics.navigation)
    _plot_growth(context.out_dir / "growth.png", env, sim.path, snapshots, added if part != "basic-map" else [],
                 part)
    _log(context, sim.path, snapshots)
    return metrics


def navigate(context: ExperimentContext, env, sim: Simulator2D, explorer: Explorer, reading) -> tuple[NavigationRun, np.ndarray]:
    """A* to each goal in turn and back, with the explorer's stuck detection (link removal and
    re-planning); metrics per leg."""
    explorer.gains = NAVIGATION_GAINS
    ox, oy = START_XY_M
    goals = [explorer.map.nearest(gx - ox, gy - oy) for gx, gy in GOALS_XY_M]
    start_index = len(sim.path) - 1
    legs = []
    for goal in goals + goals[:1]:
        explorer.navigate_to(goal)
        t0, c0, p0, removed0 = sim.time_s, sim.collisions, len(sim.path) - 1, len(explorer.log.removed_links)
        while not explorer.arrived and sim.time_s - t0 < NAVIGATE_LIMIT_S:
            demand = explorer.step(reading.time_s, reading.x_m, reading.y_m, reading.ranges_m)
            reading = sim.act(Demand(demand.direction_rad, demand.power))
        leg = np.array(sim.path[p0:])
        node = explorer.map.nodes[goal]
        legs.append(Leg(goal, (node.x_m + ox, node.y_m + oy), explorer.arrived, sim.time_s - t0, sim.collisions - c0,
                        float(np.sum(np.hypot(*np.diff(leg, axis=0).T))) if len(leg) > 1 else 0.0,
                        [tuple(e) for e in explorer.log.removed_links[removed0:]]))
    removed = [tuple(e) for e in explorer.log.removed_links]
    # a removed link's nodes stay in the map: its line can still be judged
    summary = NavigationRun(legs, sum(leg.reached for leg in legs), len(legs), removed,
                            sum(crosses_object(env, explorer.map, e, START_XY_M) for e in removed))
    return summary, np.array(sim.path[start_index:])


def _plot_growth(path, env, robot_path, snapshots, added, part: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = env.size_m
    ox, oy = START_XY_M
    fig, axes = plt.subplots(1, len(snapshots), figsize=(5 * len(snapshots), 4.4))
    for ax, (t, (m, n_path)) in zip(axes, sorted(snapshots.items())):
        ax.imshow(env.occupied, cmap="Greys", extent=(0, w, 0, h), origin="upper", alpha=0.6)
        p = np.array(robot_path[:n_path])
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:orange", lw=0.6, alpha=0.8)
        draw_topomap(ax, m, (ox, oy), lw=0.7, marker=".", label=f"{len(m.nodes)} nodes, {len(m.links)} links")
        for when, (a, b) in added:
            if when <= t and a in m.nodes and b in m.nodes:
                na, nb = m.nodes[a], m.nodes[b]
                ax.plot([ox + na.x_m, ox + nb.x_m], [oy + na.y_m, oy + nb.y_m], "-", color="tab:green", lw=1.8)
        ax.set_title(f"t = {t:g} s", fontsize=9)
        ax.set_aspect("equal")
        ax.legend(loc="upper right", fontsize=7)
    title = {"basic-map": "§5.5.1 map growth under wander and avoid, no active linking",
             "active-linking": "§5.5.2 the same path with active linking every 50 s (links added in green)",
             "navigation": "§5.5.2 map for §5.5.3 (links added in green)"}[part]
    fig.suptitle(title + " (2-D simulator)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _plot_navigation(path, env, topomap: TopoMap, nav_path: np.ndarray, summary: NavigationRun) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w, h = env.size_m
    ox, oy = START_XY_M
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    ax.imshow(env.occupied, cmap="Greys", extent=(0, w, 0, h), origin="upper", alpha=0.6)
    draw_topomap(ax, topomap, (ox, oy), lw=0.6, marker=".")
    ax.plot(nav_path[:, 0], nav_path[:, 1], "-", color="tab:red", lw=1.2, label="navigation path")
    for a, b in summary.removed_links:
        na, nb = topomap.nodes[a], topomap.nodes[b]
        ax.plot([ox + na.x_m, ox + nb.x_m], [oy + na.y_m, oy + nb.y_m], ":", color="k", lw=2.0)
    ax.plot([], [], ":", color="k", lw=2.0, label=f"links removed when stuck ({len(summary.removed_links)})")
    for leg in summary.legs:
        ax.plot(*leg.goal_xy_m, "*", color="tab:purple", ms=12)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"§5.5.3 A* navigation between two goals: {summary.reached_goals} of {summary.goals} legs "
                 "reached (2-D simulator)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _log(context: ExperimentContext, robot_path, snapshots) -> None:
    rec = context.recording()
    if rec is None:
        return
    import rerun as rr

    ox, oy = START_XY_M
    for t, (m, n_path) in sorted(snapshots.items()):
        rec.set_time("sim_time", duration=float(t))
        rec.log("/ch5/nodes", rr.Points3D([[n.x_m + ox, n.y_m + oy, 0.0] for n in m.nodes.values()], radii=0.04))
        rec.log("/ch5/links", rr.LineStrips3D([[[m.nodes[a].x_m + ox, m.nodes[a].y_m + oy, 0.0],
                                                [m.nodes[b].x_m + ox, m.nodes[b].y_m + oy, 0.0]] for a, b in m.links],
                                              radii=0.01))
        rec.log("/ch5/path", rr.LineStrips3D([[[x, y, 0.0] for x, y in robot_path[:n_path]]], radii=0.01))
