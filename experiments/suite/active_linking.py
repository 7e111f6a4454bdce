"""§8.3 (active linking) on the twin: a map from coverage exploration, with branches that see
each other but are not linked (or are joined only far round), repaired by active linking
(navigation/linking.py, the same code as on the 2-D simulator).

The map is the behaviour-based mapping's (experiments/suite/behaviour_mapping.py) of the rectangle
with the circular object, where two arms of the map grow round the object. Active linking links
the pairs of nodes that see each other, are within three delta and are far apart through the
map. A link added is "illegal" when the straight line between its nodes, placed in the arena by
the odometry from the start, crosses the object or a wall: the ground truth judges it (scoring
only); on the robot, navigation removes such a link when it sticks on it. Whether the map goes
round the object before and after linking is scored the same way (experiments/seams.py).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from experiments.suite.behaviour_mapping import ring_words, run_variant
from experiments.context import ExperimentContext
from experiments.figures import Comparison
from experiments.plots import draw_arena, draw_topomap
from experiments.registry import SUITE
from experiments.seams import seams_round_object
from navigation.linking import active_link, components, connectivity
from navigation.topomap import TopoMap

MAPPING_S, QUICK_MAPPING_S = 600.0, 30.0  # CHOSEN: 2.5 times the mapping run (arms round the object had 240 s)


def illegal(topomap: TopoMap, links: list[tuple[int, int]], arena, start_xy: tuple[float, float]) -> list[tuple[int, int]]:
    """The links that cross an object or a wall of the arena (the nodes placed from the start)."""
    sx, sy = start_xy

    def at(n: int) -> tuple[float, float]:
        node = topomap.nodes[n]
        return sx + node.x_m, sy + node.y_m

    return [(a, b) for a, b in links if arena.blocks_segment(at(a), at(b))]


@dataclass
class ActiveLinkingResult:
    components_before: int
    components_after: int
    links_added: int
    illegal_links_added: int
    connectivity_before: float | None
    connectivity_after: float | None
    nodes: int
    links_before: int
    # the links that close a loop round the object before and after linking (0: the map does not
    # go round it; experiments/seams.py)
    seam_links_before: int | None
    seam_links_after: int | None
    sim_time_s: float
    added: list[tuple[int, int]]
    illegal: list[tuple[int, int]]


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def section(r: ActiveLinkingResult) -> list[str]:
    return [
        "| measure | twin |", "| --- | --- |",
        f"| map from coverage exploration ({r.sim_time_s:.0f} s) | {r.nodes} nodes, {r.links_before} links |",
        f"| separate pieces before, after | {r.components_before}, {r.components_after} |",
        f"| connectivity (path through the map over straight distance) before, after | "
        f"{_number(r.connectivity_before)}, {_number(r.connectivity_after)} |",
        f"| links added; crossing the object or a wall | {r.links_added}; {r.illegal_links_added} |",
        f"| the map goes round the object (links where it closes) before, after | "
        f"{ring_words(r.seam_links_before)}, {ring_words(r.seam_links_after)} |",
        "", "The thesis (§8.3): branches that see each other across free space are linked; a link added across an",
        "object is removed when navigation sticks on it.", "",
        "![active-linking](active-linking/active_linking.png)",
    ]


def _ring_change(g) -> str:
    """The row's clause on the ring round the object: closed while mapping, by the links added,
    or not at all (empty from a summary older than the figure, or in a room without an object)."""
    if not g.has("seam_links_before") or g("seam_links_before") is None:
        return ""
    if g("seam_links_before"):
        return "; the map went round the object before linking"
    return ("; the links added close the map round the object" if g("seam_links_after") else
            "; the map does not go round the object, before or after")


COMPARISONS = (
    Comparison("8.3 active linking on the circle map", "unconnected branches linked",
               lambda g: f"{g('nodes')} nodes in {g('components_before')} piece(s); {g('links_added')} links added "
                         f"({g('illegal_links_added')} illegal)" + _ring_change(g)),
)


@SUITE.add("active-linking", chapter=8, place="8.3.5", title="§8.3 active linking",
           summary="§8.3: the circle's behaviour-made map, its branches linked by active linking; illegal links scored",
           variant={"variant": "circle"}, full={"mapping_s": MAPPING_S}, quick={"mapping_s": QUICK_MAPPING_S},
           report=section, comparisons=COMPARISONS)
def run(context: ExperimentContext, variant: str, mapping_s: float) -> ActiveLinkingResult:
    mapping, mapper, twin = run_variant(context, variant, mapping_s)
    arena = twin.experimenter.arena
    start = arena.start_pose[:2]
    before = copy.deepcopy(mapper.map)
    after = copy.deepcopy(mapper.map)
    added = active_link(after)
    bad = illegal(after, added, arena, start)
    after.save(context.out_dir / f"map_{variant}_linked.json")
    metrics = ActiveLinkingResult(components(before), components(after), len(added), len(bad), connectivity(before),
                                  connectivity(after), len(before.nodes), len(before.links),
                                  seams_round_object(arena, before), seams_round_object(arena, after),
                                  mapping.sim_time_s,
                                  [tuple(e) for e in added], [tuple(e) for e in bad])
    _plot(context.out_dir / "active_linking.png", arena, before, after, added, bad, start)
    _log(context, after, added, bad, start)
    return metrics


def _plot(path, arena, before: TopoMap, after: TopoMap, added, bad, start) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sx, sy = start
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
    for ax, m, title in ((axes[0], before, "from coverage exploration"), (axes[1], after, "after active linking")):
        draw_arena(ax, arena)
        draw_topomap(ax, m, (sx, sy), ms=3, label=f"{len(m.nodes)} nodes, {len(m.links)} links")
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=9)
    for a, b in added:
        na, nb = after.nodes[a], after.nodes[b]
        colour = "tab:red" if (a, b) in bad else "tab:green"
        axes[1].plot([sx + na.x_m, sx + nb.x_m], [sy + na.y_m, sy + nb.y_m], "-", color=colour, lw=1.6)
    axes[1].plot([], [], "-", color="tab:green", label=f"added ({len(added) - len(bad)} legal)")
    axes[1].plot([], [], "-", color="tab:red", label=f"added, crossing an object ({len(bad)})")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle("Active linking of a map's branches (§8.3)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _log(context: ExperimentContext, after: TopoMap, added, bad, start) -> None:
    rec = context.recording()
    if rec is None:
        return
    import rerun as rr

    sx, sy = start

    def strip(a: int, b: int) -> list[list[float]]:
        na, nb = after.nodes[a], after.nodes[b]
        return [[sx + na.x_m, sy + na.y_m, 0.0], [sx + nb.x_m, sy + nb.y_m, 0.0]]

    rec.log("/active_linking/nodes", rr.Points3D([[sx + n.x_m, sy + n.y_m, 0.0] for n in after.nodes.values()],
                                                  radii=0.02), static=True)
    rec.log("/active_linking/links", rr.LineStrips3D([strip(a, b) for a, b in after.links if (a, b) not in added],
                                                     radii=0.004), static=True)
    rec.log("/active_linking/added", rr.LineStrips3D([strip(a, b) for a, b in added], radii=0.008,
                                                     colors=[[220, 40, 40] if e in bad else [40, 160, 40] for e in added]),
            static=True)
