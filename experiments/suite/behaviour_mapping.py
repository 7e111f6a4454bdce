"""§8.3, Fig 8.9-8.20 (first part): mapping by behaviour-based exploration on the twin. Avoid
plus coverage, no wander; the coverage vectors recomputed after each new node; maximum
velocity 8.5 cm/s. The robot first surveys the start triangle (stands on each of its nodes and
fires, as in §8.2's triangle), then explores. The behaviours see only the robot's own information: the EERUF ranges with
their confidence, the host's odometry and head angle, the magnetometer (stored at each node for
the angular correction) (navigation/).

Driving: each sensing round (250 ms, as on the robot) the fused demand sets the steering chip's
position (the wheels' direction, the shorter way round) and the drive chip's integral velocity.
A bumper stops the drive (LIMIT); the behaviour then clears it and backs away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from experiments.common import MAPPING_PERIOD_S
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.registry import SUITE
from experiments.seams import seams_round_object
from experiments.plots import draw_arena, draw_topomap, log_map_growth, plot_map_frames, plot_node_fields
from navigation.onboard.mapping import BehaviourMapper
from twin.runtime import Twin, TwinConfig
from twin.sensors.eeruf import EERUFParams

VARIANTS = {
    # arena, start (x, y) in the arena, delta (m), sonar mode
    "rect": ("rectangle", (0.0, 0.0), 0.4, "long"),  # CHOSEN: delta 40 cm in the plain rectangle
    # §8.3: bottom right corner, delta 30 cm. CHOSEN: the short mode: from the corner start the
    # walls are 16 cm from the transducers, inside the long mode's 40 cm minimum range (§7.3)
    "circle": ("rectangle-circle", None, 0.30, "short"),
}
MAPPING_S, QUICK_MAPPING_S = 240.0, 30.0  # CHOSEN: 240 s of exploration (§8.3 gives no length)


@dataclass
class GrowthPoint:
    t: float
    nodes: int
    coverage: float


@dataclass
class MappingResult:
    nodes: int
    links: int
    triangles: int
    coverage: float
    sim_time_s: float
    delta_m: float
    collisions: int
    path_length_m: float
    # the links where the map's ring closed round the room's object (experiments/seams.py; 0: it
    # does not go round it; None: a room without one)
    seam_links: int | None
    growth: list[GrowthPoint]


def run_variant(context: ExperimentContext, variant: str, seconds: float,
                listen: Callable[[Twin], None] | None = None) -> tuple[MappingResult, BehaviourMapper, Twin]:
    """The mapping run; ``listen(twin)`` may attach the experimenter's listeners first."""
    arena, start, delta, mode = VARIANTS[variant]
    config = TwinConfig(arena=arena, floor="tile",
                        start_pose=None if start is None else (start[0], start[1], 0.0),
                        eeruf=EERUFParams(period_s=MAPPING_PERIOD_S, mode=mode), keep_rounds=False)
    twin = context.make_twin(config, f"mapping_{variant}")
    if listen is not None:
        listen(twin)
    mapper = BehaviourMapper(twin.robot, delta, arena, seed=context.seed)
    twin.robot.install(mapper)
    truth = []
    twin.experimenter.every(0.5, lambda t: truth.append(tuple(twin.experimenter.truth.xy)), "truth.path", phase_s=0.0)
    twin.hardware.sensing.start(None)
    progress = context.progress_bar(f"behaviour-mapping-{variant}", seconds)
    twin.run_for(seconds, progress)
    progress.done()
    twin.hardware.sensing.stop()
    mapper.map.save(context.out_dir / f"map_{variant}.json")
    metrics = MappingResult(len(mapper.map.nodes), len(mapper.map.links), len(mapper.map.triangles), mapper.coverage,
                            twin.time_s, delta, mapper.collisions,
                            float(sum(math.dist(a, b) for a, b in zip(truth, truth[1:]))),
                            seams_round_object(twin.experimenter.arena, mapper.map),
                            [GrowthPoint(**h) for h in mapper.history[::8]])
    _plot(context.out_dir / f"map_{variant}.png", twin, mapper, truth)
    start_xy = twin.experimenter.arena.start_pose[:2]
    plot_map_frames(context.out_dir / f"growth_{variant}.png", twin.experimenter.arena, mapper.snapshots, start_xy,
                    f"Behaviour-based mapping ({variant}): the map's growth (compare Figs 8.9-8.20)")
    plot_node_fields(context.out_dir / f"field_{variant}.png", twin.experimenter.arena, mapper.map, start_xy,
                     f"The magnetic field stored at the nodes ({variant}; compare Fig 8.14)")
    rec = context.recording_of(twin)
    if rec is not None:  # the map beside the robot in the twin's recording
        log_map_growth(rec, "/world/map", mapper.snapshots, twin.experimenter.arena.start_pose[:2])
    return metrics, mapper, twin


def section(r: MappingResult, name: str) -> list[str]:
    variant = name.rsplit("-", 1)[1]
    return [
        "| measure | twin |", "| --- | --- |",
        f"| nodes, links, triangles | {r.nodes}, {r.links}, {r.triangles} |",
        f"| the map's coverage after {r.sim_time_s:.0f} s | {r.coverage:.2f} |",
        f"| collisions | {r.collisions} |",
        *([] if r.seam_links is None else [f"| the map closes its ring round the object (links where it closed) | "
                                           f"{ring_words(r.seam_links)} |"]),
        "", "The thesis (§8.3): avoid plus coverage grows the map from the first triangle; coverage rises and tails off.",
        "", f"![{name}]({name}/map_{variant}.png)", "", f"![{name} growth]({name}/growth_{variant}.png)", "",
        f"![{name} field]({name}/field_{variant}.png)",
    ]


def _mapping(variant: str) -> tuple[Comparison, ...]:
    return (Comparison(f"8.3 behaviour mapping, {variant}", "the map grows, coverage tails off",
                       lambda g: f"{g('nodes')} nodes, {g('links')} links, coverage {g('coverage'):.2f} in "
                                 f"{g('sim_time_s'):.0f} s, {g('collisions')} collisions" + ring_clause(g)),)


def ring_words(seams: int | None) -> str:
    """Whether a map closed its ring round the object, with the links where it did ("-": a room
    without one)."""
    if seams is None:
        return "-"
    return f"yes ({seams} links)" if seams else "no"


def ring_clause(g) -> str:
    """The Chapter 8 row's clause on the ring round the object (``g``: experiments/figures.py's
    FigureReader); empty in a room without one, or from a summary older than the figure."""
    seams = g("seam_links") if g.has("seam_links") else None
    if seams is None:
        return ""
    return f"; the ring round the object closed ({seams} links)" if seams else "; the map does not go round the object"


@SUITE.add("behaviour-mapping-rect", chapter=8, place="8.3.1", title="§8.3 behaviour-based mapping, the rectangle",
           summary="§8.3: avoid + coverage mapping of the cardboard rectangle (8.5 cm/s)", variant={"variant": "rect"},
           full={"seconds": MAPPING_S}, quick={"seconds": QUICK_MAPPING_S},
           report=lambda r: section(r, "behaviour-mapping-rect"), comparisons=_mapping("rect"))
@SUITE.add("behaviour-mapping-circle", chapter=8, place="8.3.3", title="§8.3 behaviour-based mapping, round the circular object",
           summary="§8.3: the same round the 60 cm circular object, from the bottom right", variant={"variant": "circle"},
           full={"seconds": MAPPING_S}, quick={"seconds": QUICK_MAPPING_S},
           report=lambda r: section(r, "behaviour-mapping-circle"), comparisons=_mapping("circle"))
def run(context: ExperimentContext, variant: str, seconds: float) -> MappingResult:
    metrics, _, _ = run_variant(context, variant, seconds)
    return metrics


def _plot(path, twin, mapper: BehaviourMapper, truth) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    draw_arena(ax, twin.experimenter.arena)
    sx, sy, _ = twin.experimenter.arena.start_pose
    m = mapper.map
    draw_topomap(ax, m, (sx, sy), label=f"map: {len(m.nodes)} nodes (odometric positions)")
    for node_id, (vx, vy) in mapper.vectors.items():
        n = m.nodes[node_id]
        ax.arrow(sx + n.x_m, sy + n.y_m, 0.12 * vx, 0.12 * vy, head_width=0.03, color="tab:orange", lw=0.6)
    if truth:
        ax.plot(*zip(*truth), "-", color="0.4", lw=0.6, label="ground-truth path")
    ax.set_aspect("equal")
    ax.set_title(f"Behaviour-based mapping, coverage {mapper.coverage:.2f} (compare Fig 8.9-8.20)")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
