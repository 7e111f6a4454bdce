"""§8.4, Fig 8.21-8.31: mapping by exhaustive mesh search on the twin, then navigation on the
map made, retracing the nodes in the order they were made, once without correction and once
with K_xy = K_theta = 0.5.

Mapping: the search (navigation/mesh_search.py, the same code as on the 2-D simulator) takes
full control: each sensing round (250 ms) its demand sets the steering chip's position and the
drive chip's integral velocity; a bumper is its collision, which marks the vertex driven to
object in the way (§8.4's loop), counted once per contact (the search's log). Navigation: a fresh twin at the same
start (the thesis put the robot back and reset its odometry), the saved map, A* between
consecutive nodes in the order of creation, round and round (navigation/onboard/visiting.py); at
each arrival the correction (navigation/correction.py) against the node's stored ranges and
magnetic field (read on every round while mapping). The twin's ground truth scores the runs and
never reaches the robot's code.

Round the circular object the result says whether the search's two arms met (``seam_links``:
links whose nodes the map reached round opposite sides of the object) and how far from the
surfaces a loop of the search's lattice round the object could keep at best (``loop_margin``).
At 25 cm spacing that is 10.9 cm, under the robot's 20 cm radius: no reading of the free-space
test lets the arms meet in this room (benchmarks/mesh_search_readings.py sweeps them, on the
twin and on the 2-D simulator), so there is no seam whose ranges, late against early, §8.4's
figure could show.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

from experiments.common import MAPPING_PERIOD_S
from experiments.context import ExperimentContext
from experiments.figures import Comparison, cm
from experiments.heading import HeadingParts, heading_clause, heading_parts, heading_words, plot_heading_parts
from experiments.registry import SUITE
from experiments.seams import seam_links, seams_round_object
from experiments.plots import draw_arena, draw_topomap, log_map_growth, plot_map_frames, plot_node_fields
from experiments.visits import (NavigationSummary, navigation_rows, navigation_words, plot_visit_errors, run_navigation,
                                summarise, truth_scorer, write_visits_csv)
from model.arenas import RECT_X_M, RECT_Y_M, Arena
from model.params import DEFAULT_PARAMS
from navigation.mesh_search import ADOPTED, OBJECT_IN_THE_WAY, FreeSpaceReading, MeshSearch
from navigation.onboard.mapping import SearchBehaviour
from navigation.onboard.visiting import NodeVisitor, in_turn
from navigation.topomap import SENSORS, Node, TopoMap
from twin.runtime import TwinConfig
from twin.sensors.eeruf import EERUFParams

K_CORRECTION = 0.5  # §8.4: K_xy = K_theta
ROBOT_RADIUS_M = DEFAULT_PARAMS.chassis.body_diameter_m / 2  # §6.2: the 40 cm circle
VARIANTS = {
    # arena, start (x, y) in the arena or None for the arena's own, spacing (m), clearance (m), sonar mode
    "rect": ("rectangle", (0.0, 0.0), 0.50, 0.10, "long"),  # §8.4
    # §8.4: start in the bottom right corner; the short mode as in behaviour_mapping.py (walls
    # inside the long mode's minimum range at the start)
    "circle": ("rectangle-circle", None, 0.25, 0.05, "short"),
}
MAP_LIMIT_S = {"rect": 900.0, "circle": 2400.0}  # CHOSEN: give up mapping after this (reported)
QUICK_MAP_LIMIT_S = 240.0  # CHOSEN: enough for the rectangle (about 180 s), so the tests see a finished search
VISIT_ROUNDS = 4  # issue 15: at least four rounds of the retrace, long enough for slow drift to show
QUICK_VISITS = 3
NAVIGATION_LIMIT_S = 2400.0  # CHOSEN: give up a navigation run after this (the visits made are reported)


def _config(variant: str, mode: str | None = None) -> TwinConfig:
    """The variant's twin (the run's seed and overrides are added by ``context.make_twin``);
    ``mode``: the sonar's mode, default the variant's."""
    arena, start, _, _, variant_mode = VARIANTS[variant]
    mode = mode or variant_mode
    return TwinConfig(arena=arena, floor="tile",
                      start_pose=None if start is None else (start[0], start[1], 0.0),
                      eeruf=EERUFParams(period_s=MAPPING_PERIOD_S, mode=mode), keep_rounds=False)


@dataclass
class SearchedMap:
    nodes: int
    links: int
    triangles: int
    complete: bool
    object_in_the_way: int
    potential_left: int
    sim_time_s: float
    spacing_m: float
    clearance_m: float
    mapping_collisions: int  # contacts while mapping; each on a vertex leg marks that vertex object in the way
    # round an object: the links where the search's two arms met (seam_links; None: no object),
    # and the largest margin from the surfaces at which the search's lattice can go round it at
    # all (loop_margin; None: no object, or not even at 0)
    seam_links: int | None
    loop_margin_m: float | None


@dataclass
class MeshSearchResult(SearchedMap):
    without_correction: NavigationSummary
    with_correction: NavigationSummary
    heading: HeadingParts | None  # the corrected visits' magnetometer error in its parts (experiments/heading.py)


def loop_margin(arena: Arena, spacing_m: float, start: tuple[float, float], theta_rad: float = 0.0) -> float | None:
    """The largest distance (m, to 1 mm) from the walls of Ch 8's rectangle and its object that the nodes and links of a
    lattice of ``spacing_m`` equilateral triangles can keep while an edge-connected strip of its
    triangles, grown from the start triangle, goes round the arena's first object; None: not
    even at 0. The lattice is the search's: its start triangle points up (TopoMap.start) from
    ``start`` (arena frame), turned by ``theta_rad``. A node nearer a surface than the robot's
    radius cannot be reached, so where this margin is under the radius no reading of the
    free-space test lets the search's arms meet."""
    centre, radius = arena.cylinders[0].centre, arena.cylinders[0].radius_m
    x0, x1, y0, y1 = -RECT_X_M / 2, RECT_X_M / 2, -RECT_Y_M / 2, RECT_Y_M / 2  # Ch 8's rectangle's inner faces
    r = spacing_m / math.sqrt(3)
    apex0 = (start[0] - r * math.sin(theta_rad), start[1] + r * math.cos(theta_rad))
    e1 = (spacing_m * math.cos(theta_rad), spacing_m * math.sin(theta_rad))
    e2 = (spacing_m * math.cos(theta_rad + math.pi / 3), spacing_m * math.sin(theta_rad + math.pi / 3))

    def at(n: tuple[int, int]) -> tuple[float, float]:
        return apex0[0] + n[0] * e1[0] + n[1] * e2[0], apex0[1] + n[0] * e1[1] + n[1] * e2[1]

    def clear(p, q, margin: float) -> bool:
        if not all(x0 + margin <= x <= x1 - margin and y0 + margin <= y <= y1 - margin for x, y in (p, q)):
            return False
        return _segment_distance(centre, p, q) - radius >= margin

    def around(margin: float) -> bool:
        first = tuple(sorted(((0, 0), (0, -1), (1, -1))))
        ok = lambda tri: all(clear(at(tri[i]), at(tri[(i + 1) % 3]), margin) for i in range(3))
        if not ok(first):
            return False
        order, seen = [first], {first}
        for tri in order:
            for i in range(3):
                a, b, c = tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]
                other = tuple(sorted((a, b, (a[0] + b[0] - c[0], a[1] + b[1] - c[1]))))
                if other not in seen and ok(other):
                    seen.add(other)
                    order.append(other)
        ids: dict[tuple[int, int], int] = {}
        for tri in order:
            for n in tri:
                ids.setdefault(n, len(ids))
        lattice = TopoMap(delta_m=spacing_m)
        for n, i in ids.items():
            lattice.nodes[i] = Node(i, *at(n), [0.0] * SENSORS)
        for tri in order:
            for i in range(3):
                lattice.link(ids[tri[i]], ids[tri[(i + 1) % 3]])
        return bool(seam_links(lattice, centre))

    if not around(0.0):
        return None
    low, high = 0.0, spacing_m
    while high - low > 0.001:
        low, high = ((low + high) / 2, high) if around((low + high) / 2) else (low, (low + high) / 2)
    return low


def _segment_distance(c: tuple[float, float], p: tuple[float, float], q: tuple[float, float]) -> float:
    dx, dy = q[0] - p[0], q[1] - p[1]
    t = max(0.0, min(1.0, ((c[0] - p[0]) * dx + (c[1] - p[1]) * dy) / (dx * dx + dy * dy)))
    return math.hypot(p[0] + t * dx - c[0], p[1] + t * dy - c[1])


def _round_the_object(arena: Arena, topomap: TopoMap, spacing_m: float) -> tuple[int | None, float | None]:
    """The seam links round the room's object and the search lattice's loop margin (None, None
    in a room without one)."""
    seams = seams_round_object(arena, topomap)
    return seams, None if seams is None else loop_margin(arena, spacing_m, arena.start_pose[:2])


def map_by_search(context: ExperimentContext, variant: str, limit: float, reading: FreeSpaceReading = ADOPTED,
                  mode: str | None = None) -> tuple[SearchedMap, MeshSearch, list, object]:
    """The mapping run: until no potential vertex remains or the limit; ``reading`` and ``mode``
    (the free-space test's reading, the sonar's mode) for the sweep of their alternatives
    (benchmarks/mesh_search_readings.py)."""
    _, _, spacing, clearance, _ = VARIANTS[variant]
    twin = context.make_twin(_config(variant, mode), f"mesh_search_{variant}")
    robot = SearchBehaviour(twin.robot, spacing, clearance, twin.config.arena, reading)
    twin.robot.install(robot)
    truth: list[tuple[float, float]] = []
    twin.experimenter.every(0.5, lambda t: truth.append(tuple(twin.experimenter.truth.xy)), "truth.path", phase_s=0.0)
    twin.hardware.sensing.start(None)
    progress = context.progress_bar(f"mesh-search-{variant}: mapping", limit)
    twin.experimenter.every(1.0, progress, "progress", phase_s=0.0)
    twin.run_until(lambda: robot.search.complete, limit)
    progress.done()
    twin.hardware.sensing.stop()
    search = robot.search
    search.map.save(context.out_dir / f"map_{variant}.json")
    metrics = SearchedMap(len(search.map.nodes), len(search.map.links), len(search.map.triangles), search.complete,
                          sum(c.status == OBJECT_IN_THE_WAY for c in search.candidates.values()),
                          len(search.potential()), twin.time_s, spacing, clearance, search.log.collisions,
                          *_round_the_object(twin.experimenter.arena, search.map, spacing))
    start_xy = twin.experimenter.arena.start_pose[:2]
    plot_map_frames(context.out_dir / f"growth_{variant}.png", twin.experimenter.arena, robot.snapshots, start_xy,
                    f"Exhaustive mesh search ({variant}): the map's growth (compare Figs 8.21-8.31)")
    plot_node_fields(context.out_dir / f"field_{variant}.png", twin.experimenter.arena, search.map, start_xy,
                     f"The magnetic field stored at the nodes ({variant}; compare Fig 8.27)")
    rec = context.recording_of(twin)
    if rec is not None:  # the map growing beside the robot in the twin's recording
        log_map_growth(rec, "/world/map", robot.snapshots, twin.experimenter.arena.start_pose[:2])
    return metrics, search, truth, twin


def navigate(context: ExperimentContext, variant: str, topomap: TopoMap, k: float,
             visits: int) -> tuple[NavigationSummary, list]:
    """A navigation run on the map from the start, correcting with K_xy = K_theta = k; per-visit
    errors against the ground truth."""
    twin = context.make_twin(_config(variant), f"mesh_navigation_{variant}_k{k:g}")
    rows: list[dict] = []
    robot = NodeVisitor(twin.robot, copy.deepcopy(topomap), in_turn(sorted(topomap.nodes)), visits, lambda visit: (k, k),
                        on_visit=truth_scorer(twin, rows))
    twin.robot.install(robot)
    twin.hardware.sensing.start(None)
    label = "with" if k > 0 else "without"
    progress = context.progress_bar(f"mesh-search-{variant}: navigation {label} correction", visits, "visits")
    twin.experimenter.every(1.0, lambda t: progress(len(robot.visits)), "progress", phase_s=0.0)
    ended = run_navigation(twin, robot, k > 0, NAVIGATION_LIMIT_S)
    progress.done()
    twin.hardware.sensing.stop()
    return summarise(rows, ended), rows


def section(r: MeshSearchResult, name: str) -> list[str]:
    variant = name.rsplit("-", 1)[1]
    return [
        "| measure | twin |", "| --- | --- |",
        f"| spacing, clearance | {100 * r.spacing_m:.0f} cm, {100 * r.clearance_m:.0f} cm |",
        f"| search complete (no potential vertex left) | {'yes' if r.complete else 'no'}, after {r.sim_time_s:.0f} s |",
        f"| nodes, triangles; vertices marked object in the way | {r.nodes}, {r.triangles}; {r.object_in_the_way} |",
        f"| collisions while mapping | {r.mapping_collisions} |",
        *([] if r.seam_links is None else [
            f"| the search's arms meet round the object (links where they met) | {'yes' if r.seam_links else 'no'} "
            f"({r.seam_links}) |",
            "| the largest margin from the surfaces at which the search's lattice can go round the object | " +
            ("none" if r.loop_margin_m is None else f"{100 * r.loop_margin_m:.1f} cm") +
            f" (the robot's radius: {100 * ROBOT_RADIUS_M:.0f} cm) |"]),
        "",
        *navigation_rows(r.without_correction, r.with_correction),
        "", "The thesis (§8.4): the search maps until no potential vertex remains; navigation is collision free while",
        "the positional error stays under the clearance. While mapping, a collision on the way to a potential vertex is",
        "the loop's own way of finding it in the way: it marks the vertex object in the way.", "",
        *([] if r.seam_links is None or r.seam_links or (r.loop_margin_m or 0.0) >= ROBOT_RADIUS_M else [
            "Round the object the arms did not meet, and no reading of the free-space test could make them: a loop of",
            f"the search's {100 * r.spacing_m:.0f} cm lattice round it keeps at most "
            f"{100 * (r.loop_margin_m or 0.0):.1f} cm from the surfaces, under the robot's radius, so there is no seam",
            "to compare late nodes' ranges with early ones' (the readings swept: benchmarks/mesh_search_readings.py).",
            ""]),
        f"![{name}]({name}/map_{variant}.png)", "", f"![{name} growth]({name}/growth_{variant}.png)", "",
        f"![{name} field]({name}/field_{variant}.png)", "", f"![{name} errors]({name}/errors.png)",
        *([] if r.heading is None else ["", heading_words(r.heading), "", f"![{name} heading]({name}/heading.png)"]),
    ]


def _mesh_words(g) -> str:
    return (f"{'complete' if g('complete') else 'not complete'} in {g('sim_time_s'):.0f} s: {g('nodes')} nodes, "
            f"{g('triangles')} triangles, {g('object_in_the_way')} vertices object-in-the-way, "
            f"{g('mapping_collisions')} collisions" + _seam_words(g) + "; retracing: " + navigation_words(g)
            + heading_clause(g))


def _seam_words(g) -> str:
    """Round the object: whether the arms met, or why they could not (the lattice's loop margin)."""
    if g("seam_links") is None:
        return ""
    if g("seam_links"):
        return f"; the arms meet round the object ({g('seam_links')} links)"
    margin = g("loop_margin_m")
    if margin is not None and margin >= ROBOT_RADIUS_M:
        return (f"; the arms do not meet round the object, though a loop of its lattice could keep {cm(margin)} from "
                "the surfaces (**differs**: the thesis's arms met)")
    return ("; the arms do not meet round the object: a loop of its lattice could keep at most "
            + ("no distance" if margin is None else cm(margin)) + f" from the surfaces, under the robot's radius of "
            f"{cm(ROBOT_RADIUS_M, 0)} (**differs**: the thesis's arms met)")


def _mesh(variant: str) -> tuple[Comparison, ...]:
    _, _, spacing, clearance, _ = VARIANTS[variant]
    return (Comparison(f"8.4 mesh search, {variant} ({100 * spacing:.0f} cm, clearance {100 * clearance:.0f} cm)",
                       "the search maps until no potential vertex remains; navigation collision free", _mesh_words),)


@SUITE.add("mesh-search-rect", chapter=8, place="8.4.1", title="§8.4 exhaustive mesh search, the rectangle",
           summary="§8.4: exhaustive mesh search of the rectangle (50 cm, clearance 10 cm), then retracing without/with correction",
           variant={"variant": "rect"}, full={"map_limit_s": MAP_LIMIT_S["rect"], "visit_rounds": VISIT_ROUNDS},
           quick={"map_limit_s": QUICK_MAP_LIMIT_S, "visit_rounds": None}, report=lambda r: section(r, "mesh-search-rect"),
           comparisons=_mesh("rect"))
@SUITE.add("mesh-search-circle", chapter=8, place="8.4.2", title="§8.4 exhaustive mesh search, round the circular object",
           summary="§8.4: the same round the circular object (25 cm, clearance 5 cm), from the bottom right",
           variant={"variant": "circle"}, full={"map_limit_s": MAP_LIMIT_S["circle"], "visit_rounds": VISIT_ROUNDS},
           quick={"map_limit_s": QUICK_MAP_LIMIT_S, "visit_rounds": None},
           report=lambda r: section(r, "mesh-search-circle"), comparisons=_mesh("circle"))
def run(context: ExperimentContext, variant: str, map_limit_s: float, visit_rounds: int | None) -> MeshSearchResult:
    """``visit_rounds`` None: QUICK_VISITS visits in all (a quick run)."""
    searched, search, truth, twin = map_by_search(context, variant, map_limit_s)
    visits = QUICK_VISITS if visit_rounds is None else visit_rounds * len(search.map.nodes)
    runs, summaries = {}, {}
    for key, k in (("without_correction", 0.0), ("with_correction", K_CORRECTION)):
        summaries[key], runs[key] = navigate(context, variant, search.map, k, visits)
        write_visits_csv(context.out_dir / f"visits_{key}.csv", runs[key])
    _plot_map(context.out_dir / f"map_{variant}.png", twin, search, truth)
    plot_visit_errors(context.out_dir / "errors.png", runs,
                      "Navigation on the searched map: error per visit (compare Fig 8.24-8.25)")
    plot_heading_parts(context.out_dir / "heading.png", runs["without_correction"], runs["with_correction"],
                       "Navigation on the searched map: the magnetometer's heading error in its parts")
    _log(context, search)
    return MeshSearchResult(**vars(searched), **summaries,
                            heading=heading_parts(runs["without_correction"], runs["with_correction"]))


def _log(context: ExperimentContext, search: MeshSearch) -> None:
    """The search's growth and its potential vertices over time (the map itself is in the
    mapping twin's recording, growing beside the robot)."""
    rec = context.recording()
    if rec is None:
        return
    import rerun as rr

    for t, nodes, potential in search.log.history:
        rec.set_time("sim_time", duration=float(t))
        rec.log("/mesh_search/growth", rr.Scalars([float(nodes)]))
        rec.log("/mesh_search/potential_vertices", rr.Scalars([float(potential)]))


def _plot_map(path, twin, search: MeshSearch, truth) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    draw_arena(ax, twin.experimenter.arena)
    sx, sy = truth[0] if truth else (0.0, 0.0)
    m = search.map
    draw_topomap(ax, m, (sx, sy), ms=3, label=f"map: {len(m.nodes)} nodes (odometric positions)")
    blocked = [c for c in search.candidates.values() if c.status == OBJECT_IN_THE_WAY]
    ax.plot([sx + c.x_m for c in blocked], [sy + c.y_m for c in blocked], "x", color="tab:red", ms=5,
            label=f"object in the way ({len(blocked)})")
    left = search.potential()
    if left:
        ax.plot([sx + c.x_m for c in left], [sy + c.y_m for c in left], "+", color="tab:green", ms=6,
                label=f"potential new vertex ({len(left)})")
    if truth:
        ax.plot(*zip(*truth), "-", color="0.5", lw=0.5, label="ground-truth path")
    ax.set_aspect("equal")
    ax.set_title(f"Exhaustive mesh search, spacing {search.spacing * 100:.0f} cm, clearance "
                 f"{search.clearance * 100:.0f} cm (compare Fig 8.21-8.31)", fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
