"""§8.4 round the circular object: the exhaustive mesh search under each reading of its
free-space test that the thesis's text allows (issue 25 item 3), on the twin and on the 2-D
simulator, with whether the search's two arms meet round the object.

The alternatives (navigation/mesh_search.py, ``FreeSpaceReading``): which reading's beam
"overlays" the vertex (``beam``: polygon, nearest, flanking-min), where a stored range runs from
(``range_from``: the transducer's face or the robot's centre) and, on the twin, the sonar's mode
(short: minimum range about 10 cm; long, the module as made: about 40 cm, sensors.md). The
object stands at the room's centre, as the spec gives it (experiments.md, Ch 8), so its position
is no alternative. The 2-D simulator's point robot ranges from its centre to the walls grown by
its radius, i.e. from its rim (its ``face_m`` is its radius); it has no modes. A vertex near a
wall is found to be in the way by the range test or, where the test passes it, by driving there
and bumping (§8.4's loop); that is not a separate switch: the reading decides which.

The arms meet: the map holds a link whose two nodes it reached round opposite sides of the
object (experiments/seams.py, ``seam_links``).

    python benchmarks/mesh_search_readings.py [--seed 0] [--limit-s 1200] [--only twin|2d]
        [--beams polygon nearest flanking-min] [--origins face centre] [--modes short long]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from experiments.context import ExperimentContext
from experiments.suite.compare_2d import arena_grid
from experiments.seams import seam_links
from experiments.suite.mesh_search import ROBOT_RADIUS_M, VARIANTS, loop_margin, map_by_search
from model.arenas import RECT_X_M, RECT_Y_M, get_arena
from model.params import DEFAULT_PARAMS
from navigation.mesh_search import BEAMS, OBJECT_IN_THE_WAY, RANGE_ORIGINS, FreeSpaceReading, MeshSearch
from navigation.onboard.behaviour import MAX_SPEED_M_S
from simulator2d.simulator import Demand, ForceModel, Simulator2D, SUPPLY_V

VARIANT = "circle"
MODES = ("short", "long")
CELL_M = 0.02  # CHOSEN: the 2-D grid's cells; arena_grid thickens each surface by half a cell (1 cm here)


@dataclass
class Outcome:
    simulator: str
    beam: str
    range_from: str
    mode: str
    nodes: int
    complete: bool
    seam: int  # links where the arms met
    collisions: int
    object_in_the_way: int
    sim_time_s: float
    wall_s: float
    highest_side_node_m: tuple[float, float]  # the highest node in the left and right passages (arena y)
    nearest_surface_m: float  # the nodes' nearest approach to a wall or the object (map positions)


def side_heights(search: MeshSearch, start: tuple[float, float]) -> tuple[float, float]:
    """How far up each side passage (|x| beyond the object's 60 cm) the search got: the highest
    node's arena y there (nan: none in it)."""
    xy = [(start[0] + n.x_m, start[1] + n.y_m) for n in search.map.nodes.values()]
    left = [y for x, y in xy if x < -0.6]
    right = [y for x, y in xy if x > 0.6]
    return max(left, default=math.nan), max(right, default=math.nan)


def nearest_surface(search: MeshSearch, start: tuple[float, float]) -> float:
    """The nodes' smallest distance (m) to a wall face or the object, at their map positions."""
    arena = get_arena(VARIANTS[VARIANT][0])
    (cx, cy), radius = arena.cylinders[0].centre, arena.cylinders[0].radius_m
    out = math.inf
    for n in search.map.nodes.values():
        x, y = start[0] + n.x_m, start[1] + n.y_m
        out = min(out, RECT_X_M / 2 - abs(x), RECT_Y_M / 2 - abs(y), math.hypot(x - cx, y - cy) - radius)
    return out


def outcome(simulator, reading, mode, search, collisions, sim_time_s, wall_s, start) -> Outcome:
    centre = (-start[0], -start[1])  # the object at the arena's origin, in the odometric frame
    return Outcome(simulator, reading.beam, reading.range_from, mode, len(search.map.nodes), search.complete,
                   len(seam_links(search.map, centre)), collisions,
                   sum(c.status == OBJECT_IN_THE_WAY for c in search.candidates.values()), sim_time_s, wall_s,
                   side_heights(search, start), nearest_surface(search, start))


def on_twin(reading: FreeSpaceReading, mode: str, seed: int, limit_s: float) -> Outcome:
    start = get_arena(VARIANTS[VARIANT][0]).start_pose[:2]
    with tempfile.TemporaryDirectory() as out:
        context = ExperimentContext(out_dir=Path(out), seed=seed, quick=True, rerun=False, progress=False)
        t0 = time.perf_counter()
        m, search, _, _ = map_by_search(context, VARIANT, limit_s, reading, mode)
        wall = time.perf_counter() - t0
    return outcome("twin", reading, mode, search, m.mapping_collisions, m.sim_time_s, wall, start)


def on_2d(reading: FreeSpaceReading, seed: int, limit_s: float) -> Outcome:
    arena_name, _, spacing, clearance, _ = VARIANTS[VARIANT]
    arena = get_arena(arena_name)
    env, origin = arena_grid(arena, CELL_M)
    start = arena.start_pose[:2]
    sim = Simulator2D(env, (origin[0] + start[0], origin[1] + start[1]), seed=seed)
    search = MeshSearch(spacing, clearance, arena_name,
                        FreeSpaceReading(reading.beam, reading.range_from, face_m=env.robot_radius_m))
    power = MAX_SPEED_M_S / ForceModel().terminal_velocity(SUPPLY_V)  # the twin's 8.5 cm/s, as compare-2d-twin
    t0 = time.perf_counter()
    r = sim.sense()
    while r.time_s < limit_s and not search.complete:
        d = search.step(r.time_s, r.x_m, r.y_m, r.ranges_m, r.collided, power=power)
        r = sim.act(Demand(d.direction_rad, d.power))
    return outcome("2-D", reading, "-", search, search.log.collisions, r.time_s, time.perf_counter() - t0, start)


def margins(own: float | None, scan: bool) -> str:
    """Why the arms can or cannot meet whatever the reading: the largest margin from the surfaces
    at which the search's lattice (and, with ``scan``, any lattice of its spacing: turned every
    5 degrees, shifted over a cell in steps of a third) goes round the object, against the robot's radius."""
    arena_name, _, spacing, clearance, _ = VARIANTS[VARIANT]
    arena = get_arena(arena_name)
    start = arena.start_pose[:2]
    text = (f"A loop of {100 * spacing:.0f} cm triangles round the object: the search's lattice (start triangle "
            f"pointing up from the start) keeps at most {_cm(own)} from every surface; the robot's radius is "
            f"{100 * ROBOT_RADIUS_M:.0f} cm, the face's reading with the clearance keeps "
            f"{100 * (DEFAULT_PARAMS.sonar_face_radius_m() + clearance):.1f} cm along the test beams.")
    if scan:
        h = spacing * math.sqrt(3) / 2
        best = max(((loop_margin(arena, spacing, (start[0] - i * spacing / 3, start[1] - j * h / 3),
                                 math.radians(deg)) or 0.0), deg, i, j)
                   for deg in range(0, 60, 5) for i in range(3) for j in range(3))
        text += (f" Any lattice of that spacing (turned every 5 degrees, shifted in thirds of a cell): at most "
                 f"{_cm(best[0])} (turned {best[1]} degrees).")
    return text


def _cm(metres: float | None) -> str:
    return "none" if metres is None else f"{100 * metres:.1f} cm"


def why(o: Outcome, margin: float | None) -> str:
    """Why the arms met or did not, from the run and the lattice's loop margin."""
    if o.seam:
        return "met"
    text = (f"its nodes keep {100 * o.nearest_surface_m:.1f} cm or more from the surfaces; a loop of its lattice "
            f"round the object keeps at most {_cm(margin)}")
    if o.collisions:
        text += f"; the test passed vertices nearer, the robot bumped them ({o.collisions} contacts)"
    if not o.complete:
        text += "; the search was given up unfinished"
    return text


def table(rows: list[Outcome], margin: float | None) -> str:
    lines = ["| simulator | beam | range from | mode | nodes | complete | arms meet (seam links) | collisions | "
             "object in the way | sim time (s) | wall (s) | highest node left / right passage (arena y, m) | "
             "nodes' nearest surface (cm) | why |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for o in rows:
        left, right = o.highest_side_node_m
        lines.append(f"| {o.simulator} | {o.beam} | {o.range_from} | {o.mode} | {o.nodes} | "
                     f"{'yes' if o.complete else 'no'} | {'yes' if o.seam else 'no'} ({o.seam}) | {o.collisions} | "
                     f"{o.object_in_the_way} | {o.sim_time_s:.0f} | {o.wall_s:.0f} | {left:+.2f} / {right:+.2f} | "
                     f"{100 * o.nearest_surface_m:.1f} | {why(o, margin)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--limit-s", type=float, default=1200.0, help="simulated seconds before a search is given up")
    parser.add_argument("--only", choices=("twin", "2d"), default=None)
    parser.add_argument("--beams", nargs="+", choices=BEAMS, default=list(BEAMS))
    parser.add_argument("--origins", nargs="+", choices=RANGE_ORIGINS, default=list(RANGE_ORIGINS))
    parser.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    parser.add_argument("--lattices", action="store_true",
                        help="also scan every lattice of the spacing for the largest margin round the object (minutes)")
    args = parser.parse_args(argv)
    if args.limit_s <= 0:
        parser.error(f"--limit-s must be positive, got {args.limit_s}")
    arena_name, _, spacing, _, _ = VARIANTS[VARIANT]
    arena = get_arena(arena_name)
    margin = loop_margin(arena, spacing, arena.start_pose[:2])
    rows: list[Outcome] = []
    for beam in args.beams:
        for origin in args.origins:
            reading = FreeSpaceReading(beam, origin)
            runs = [] if args.only == "twin" else [("2-D", None)]
            runs += [] if args.only == "2d" else [("twin", mode) for mode in args.modes]
            for simulator, mode in runs:
                print(f"{simulator} {beam} {origin} {mode or ''} ...", file=sys.stderr, flush=True)
                rows.append(on_2d(reading, args.seed, args.limit_s) if mode is None
                            else on_twin(reading, mode, args.seed, args.limit_s))
                print(table(rows[-1:], margin).splitlines()[-1], file=sys.stderr, flush=True)
    print(table(rows, margin))
    print()
    print(margins(margin, args.lattices))
    return 0


if __name__ == "__main__":
    sys.exit(main())
