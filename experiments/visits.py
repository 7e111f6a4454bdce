"""The experimenter's side of the visiting runs (§8.2-8.4): each visit scored against the
ground truth (never seen by the robot), the per-visit table, the summary and the plot."""

from __future__ import annotations

import csv
import math
from dataclasses import asdict, dataclass
from typing import Callable

from experiments.figures import cm
from navigation.onboard.visiting import Visit

# The head's step count when a map's nodes are recorded: the mapping never turns the head, and
# a node surveyed on a first visit is recorded before any correction turns it (§8.2-8.4).
RECORD_HEAD_STEPS = 0


def _wrap_deg(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


def truth_scorer(twin, rows: list[dict], origin: tuple[float, float, float] | None = None) -> Callable[[Visit], None]:
    """A visit callback that scores each visit against the ground truth in the frame of the
    odometry's start, ``origin`` = (x, y, yaw) in the world (default: where the robot is now),
    never seen by the robot, and appends the row to ``rows``.

    Besides the estimate's true errors a row holds the magnetometer's: the heading it implied
    (the estimate before the correction plus e_theta) less the true heading, and the part of
    that which the head stepper's magnets make because the head stood at another step than when
    the nodes were recorded (RECORD_HEAD_STEPS; experiments/heading.py splits the rest)."""
    sx, sy, syaw = origin if origin is not None else (*(float(v) for v in twin.experimenter.truth.xy), twin.experimenter.truth.yaw)
    experimenter = twin.experimenter

    def score(v: Visit) -> None:
        tx, ty = experimenter.truth.xy
        c, s = math.cos(-syaw), math.sin(-syaw)
        rx, ry = c * (tx - sx) - s * (ty - sy), s * (tx - sx) + c * (ty - sy)
        true_theta = math.degrees((experimenter.truth.yaw - syaw + math.pi) % (2 * math.pi) - math.pi)
        implied = v.estimated_theta_deg - v.correction_theta_deg + v.error_theta_deg
        stepper = (experimenter.stepper_field_error_deg(RECORD_HEAD_STEPS % 4)
                   - experimenter.stepper_field_error_deg(v.head_steps % 4))
        rows.append({**asdict(v), "estimated_error_m": v.estimated_error_m,
                     "true_error_m": math.hypot(v.estimated_x_m - rx, v.estimated_y_m - ry),
                     "true_angle_error_deg": _wrap_deg(v.estimated_theta_deg - true_theta),
                     "magnetometer_error_deg": _wrap_deg(implied - true_theta), "stepper_part_deg": stepper})

    return score


ENDINGS = ("visits", "collision", "stalled", "time limit")
# CHOSEN: the experimenter stops a robot that has made no visit for five minutes (a leg takes
# 5-15 s on the twin): the thesis ran navigation "until the experimenter stopped it".
STALL_S = 300.0


@dataclass
class NavigationSummary:
    """A navigation run: visits made, the largest errors seen at the nodes (|S_e|, the angle the
    magnetometer showed) and true, the first collision's visit (the visit reached after it, or
    the one it ended; None: none) and what ended the run (ENDINGS)."""

    visits: int
    max_estimated_error_m: float
    max_estimated_angle_error_deg: float
    max_true_error_m: float
    max_true_angle_error_deg: float
    collision_visit: int | None
    ended_by: str


def summarise(rows: list[dict], ended_by: str = "visits") -> NavigationSummary:
    if ended_by not in ENDINGS:
        raise ValueError(f"a run ends by one of {ENDINGS}, got {ended_by!r}")
    collided = next((r["visit"] for r in rows if r["collided"]), None)
    if ended_by == "collision" and collided is None:
        collided = len(rows) + 1  # the collision ended the visit it was making
    return NavigationSummary(len(rows), max((r["estimated_error_m"] for r in rows), default=0.0),
                             max((abs(r["error_theta_deg"]) for r in rows), default=0.0),
                             max((r["true_error_m"] for r in rows), default=0.0),
                             max((abs(r["true_angle_error_deg"]) for r in rows), default=0.0), collided, ended_by)


def navigation_words(g) -> str:
    """A §8.3/§8.4 navigation's two runs in words, from its figures (``g(path)``, experiments/figures.py):
    visits, the largest errors seen and true, and how each run ended."""

    def run(key: str, label: str) -> str:
        collision = g(f"{key}.collision_visit")
        ending = ("no collision" if collision is None else f"a collision at visit {collision}"
                  + (", which ended it" if g(f"{key}.ended_by") == "collision" else ""))
        if g(f"{key}.ended_by") == "time limit":
            ending += "; the run's time limit ended it short of its visit budget"
        if g(f"{key}.ended_by") == "stalled":
            ending += f"; stopped after {STALL_S:.0f} s without a visit"
        return (f"{label}: {g(f'{key}.visits')} visits, largest error {cm(g(f'{key}.max_estimated_error_m'))} seen "
                f"at the nodes (|S_e|), {cm(g(f'{key}.max_true_error_m'))} and "
                f"{g(f'{key}.max_true_angle_error_deg'):.1f} degrees true, {ending}")

    return run("without_correction", "without correction") + "; " + run("with_correction", "with K = 0.5")


def run_navigation(twin, robot, correcting: bool, limit_s: float) -> str:
    """The experimenter's rule for a navigation run (§8.3, §8.4): without correction a collision
    ends it, as it ended the thesis's runs; with correction a bump is recorded and the run goes
    on to its visit budget; either way a robot that makes no visit for STALL_S is stopped.
    Returns what ended it (ENDINGS)."""
    bumped = (lambda: False) if correcting else (lambda: robot.collisions > 0)
    start = twin.time_s
    twin.run_until(lambda: robot.done or bumped() or stalled(twin, robot, start), limit_s)
    return ("visits" if robot.done else "collision" if bumped() else "stalled" if stalled(twin, robot, start)
            else "time limit")


def stalled(twin, robot, start_s: float) -> bool:
    """Whether ``robot`` (a NodeVisitor) has made no visit for STALL_S (since ``start_s`` if none)."""
    return twin.time_s - (robot.visits[-1].time_s if robot.visits else start_s) > STALL_S


def navigation_rows(without: NavigationSummary, with_correction: NavigationSummary,
                    second: str = "with K_xy = K_theta = 0.5") -> list[str]:
    """The report's table of the two navigation runs."""
    def row(label: str, n: NavigationSummary) -> str:
        collision = "none" if n.collision_visit is None else f"at visit {n.collision_visit}"
        if n.ended_by == "collision":
            collision += ", which ended the run"
        return (f"| {label} | {n.visits} | {100 * n.max_true_error_m:.1f} cm, {n.max_true_angle_error_deg:.1f} deg | "
                f"{100 * n.max_estimated_error_m:.1f} cm, {n.max_estimated_angle_error_deg:.1f} deg | {collision} |")

    return ["| run | visits | largest true error | largest error seen at a node | collision |",
            "| --- | --- | --- | --- | --- |", row("without correction", without), row(second, with_correction)]


CSV_FIELDS = ["visit", "node", "time_s", "k_xy", "k_theta", "error_x_m", "error_y_m", "error_theta_deg",
              "correction_x_m", "correction_y_m", "correction_theta_deg", "estimated_x_m", "estimated_y_m",
              "estimated_theta_deg", "estimated_error_m", "true_error_m", "true_angle_error_deg", "collided",
              "head_steps", "heading_sensed", "magnetometer_error_deg", "stepper_part_deg"]


def write_visits_csv(path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: r[k] for k in CSV_FIELDS})


def plot_visit_errors(path, runs: dict[str, list[dict]], title: str) -> None:
    """Per run: the position error (true, and |S_e| as the node saw it) and the angle error per
    visit; a red line at each visit reached after a collision."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(runs), figsize=(5 * len(runs), 6), sharex="col", squeeze=False)
    for col, (key, rows) in enumerate(runs.items()):
        top, bottom = axes[0][col], axes[1][col]
        v = [r["visit"] for r in rows]
        top.plot(v, [r["true_error_m"] * 100 for r in rows], "o-", ms=3, label="true error of the estimate")
        top.plot(v, [r["estimated_error_m"] * 100 for r in rows], "s--", ms=3, label="|S_e| seen at the node")
        bottom.plot(v, [r["true_angle_error_deg"] for r in rows], "o-", ms=3, label="true angle error of the estimate")
        # e_theta is what the estimate lacks; minus it is the estimate's error as the magnetometer saw it
        bottom.plot(v, [-r["error_theta_deg"] for r in rows], "s--", ms=3, label="the same seen by the magnetometer")
        for r in rows:
            if r["collided"]:
                top.axvline(r["visit"], color="tab:red", lw=0.8)
        top.set_title(key.replace("_", " "), fontsize=9)
        bottom.set_xlabel("visit")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("position error (cm)")
    axes[1][0].set_ylabel("angle error (deg)")
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
