"""Plots shared by the experiments (matplotlib, headless)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def draw_arena(ax, arena) -> None:
    for wall in arena.walls:
        (x0, y0), (x1, y1) = wall.start, wall.end
        ax.plot([x0, x1], [y0, y1], color="saddlebrown", lw=3)
    for cyl in arena.cylinders:
        ax.add_patch(plt.Circle(cyl.centre, cyl.radius_m, color="0.8"))


def draw_topomap(ax, topomap, origin_xy: tuple[float, float], lw: float = 0.8, marker: str = "o", ms: float = 4,
                 label: str | None = None) -> None:
    """The map's links and nodes, its odometric positions placed at ``origin_xy`` (where the
    robot started) in the arena's frame."""
    ox, oy = origin_xy
    for a, b in topomap.links:
        na, nb = topomap.nodes[a], topomap.nodes[b]
        ax.plot([ox + na.x_m, ox + nb.x_m], [oy + na.y_m, oy + nb.y_m], "-", color="tab:blue", lw=lw)
    ax.plot([ox + n.x_m for n in topomap.nodes.values()], [oy + n.y_m for n in topomap.nodes.values()], marker,
            color="tab:blue", ms=ms, label=label)


def plot_paths(path: Path, twin, corners: list, rounds, title: str) -> Path:
    """Ground truth against odometry, and the accepted sonar echoes placed by the host's estimate."""
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    draw_arena(ax, twin.experimenter.arena)
    sx, sy, _ = twin.experimenter.arena.start_pose
    truth = [[sx, sy]] + [[sx + c.truth_m[0], sy + c.truth_m[1]] for c in corners]
    odo = [[sx, sy]] + [[sx + c.odometry_m[0], sy + c.odometry_m[1]] for c in corners]
    ax.plot(*zip(*truth), "k-o", label="ground truth (corners)")
    ax.plot(*zip(*odo), "b--s", label="host odometry (corners)")
    xs, ys = [], []
    radius = twin.params.chassis.body_diameter_m / 2
    for rnd in rounds:
        for sensor, (r, ok) in enumerate(zip(rnd.ranges_m, rnd.valid)):
            if r is None or not ok:
                continue
            reading = rnd.raw[[x.sensor for x in rnd.raw].index(sensor)] if rnd.raw else None
            pose = getattr(reading, "host_pose", None)
            if pose is None:
                continue
            x, y, angle = pose
            xs.append(sx + x + (radius + r) * math.cos(angle))
            ys.append(sy + y + (radius + r) * math.sin(angle))
    if xs:
        ax.plot(xs, ys, ".", color="tab:green", ms=3, label="accepted sonar echoes (host's estimate)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def log_map_growth(rec, entity: str, snapshots: list[tuple[float, list, list]], origin_xy: tuple[float, float]) -> None:
    """The map as a graph growing over time in a Rerun recording: ``snapshots`` of (time, node
    positions, links as position pairs) in the odometric frame, placed at ``origin_xy``."""
    import rerun as rr

    ox, oy = origin_xy
    for t, nodes, links in snapshots:
        rec.set_time("sim_time", duration=float(t))
        rec.log(f"{entity}/nodes", rr.Points3D([[x + ox, y + oy, 0.01] for x, y in nodes], radii=0.02,
                                                colors=[[30, 100, 220]]))
        rec.log(f"{entity}/links", rr.LineStrips3D([[[ax + ox, ay + oy, 0.01], [bx + ox, by + oy, 0.01]]
                                                    for (ax, ay), (bx, by) in links], radii=0.004,
                                                   colors=[[30, 100, 220]]))


GROWTH_FRAMES = 6  # CHOSEN: the map's growth in six frames, evenly spaced in the snapshots


def plot_map_frames(path: Path, arena, snapshots: list[tuple[float, list, list]], origin_xy: tuple[float, float],
                    title: str) -> None:
    """The map growing, in frames (as Figs 8.9-8.20 show it): ``snapshots`` of (time, node
    positions, links as position pairs) in the odometric frame, placed at ``origin_xy``."""
    if not snapshots:
        return
    picks = sorted({round(k * (len(snapshots) - 1) / (GROWTH_FRAMES - 1)) for k in range(GROWTH_FRAMES)})
    fig, axes = plt.subplots(1, len(picks), figsize=(2.8 * len(picks), 3.0), squeeze=False)
    ox, oy = origin_xy
    for ax, k in zip(axes[0], picks):
        t, nodes, links = snapshots[k]
        draw_arena(ax, arena)
        for (ax_, ay), (bx, by) in links:
            ax.plot([ox + ax_, ox + bx], [oy + ay, oy + by], "-", color="tab:blue", lw=0.6)
        ax.plot([ox + x for x, _ in nodes], [oy + y for _, y in nodes], "o", color="tab:blue", ms=2.5)
        ax.set_title(f"t = {t:.0f} s, {len(nodes)} nodes", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_node_fields(path: Path, arena, topomap, origin_xy: tuple[float, float], title: str) -> None:
    """The magnetic field stored at each node (Oe, the odometric frame, as Figs 8.14 and 8.27),
    drawn from the node at 0.4 m per oersted over the map."""
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_arena(ax, arena)
    draw_topomap(ax, topomap, origin_xy, lw=0.5, ms=3)
    ox, oy = origin_xy
    fielded = [n for n in topomap.nodes.values() if n.field is not None]
    if fielded:
        ax.quiver([ox + n.x_m for n in fielded], [oy + n.y_m for n in fielded], [n.field[0] for n in fielded],
                  [n.field[1] for n in fielded], angles="xy", scale_units="xy", scale=2.5, color="tab:purple",
                  width=0.004, label="stored field (0.4 m per oersted)")
        ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
