"""Ch 4: the growing cell structure grown from random samples against a wandering robot's
samples (500, 1000 and 2000 s at 0.5 s a sample), with and without each remedy (a shift
register of 2 and of 10 taps, random sampling from a 400-sample memory), in the 2-D simulator
(a room with a central object). The sequential correlation of the robot's samples (biased
autocorrelation, autocovariance, correlation coefficient of x, y and d) beside the random
samples', and the networks' distortion: the fraction of links crossing the object and the spread
of link lengths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from experiments.context import ExperimentContext
from experiments.figures import Comparison, pct
from experiments.registry import SUITE
from navigation.behaviours import Gains, avoid, fuse, wander
from navigation.gcs import (
    GCS, GCSParams, MemoryBank, ShiftRegister, autocovariance, biased_autocorrelation, correlation_coefficient,
    crossing_fraction, link_length_spread,
)
from simulator2d.environment import GridEnvironment
from simulator2d.simulator import Demand, Simulator2D

TIMES_S = (500, 1000, 2000)
SAMPLE_S = 0.5
RANGE_SCALE = 0.25  # CHOSEN: ranges weigh a quarter of the position in the vector (metres either way)


def ch4_room() -> GridEnvironment:
    """A 4 m room with a central object (CHOSEN: the spec gives no Ch 4 layout)."""
    grid = np.zeros((32, 32), dtype=bool)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = True
    grid[12:20, 12:20] = True
    return GridEnvironment(grid, cell_m=0.125, robot_radius_m=0.2)


def robot_samples(env: GridEnvironment, count: int, seed: int) -> np.ndarray:
    sim = Simulator2D(env, (0.8, 0.8), seed=seed)
    rng = np.random.default_rng(seed)
    gains = Gains(wander=1.0, avoid=0.3, coverage=0.0)
    direction = 0.0
    out = []
    reading = sim.sense()
    for _ in range(count):
        d = fuse(wander(direction, rng), avoid(reading.ranges_m), np.zeros(2), gains, max_power=0.4)
        direction = d.direction_rad
        reading = sim.act(Demand(d.direction_rad, d.power), SAMPLE_S)
        out.append([sim.x, sim.y] + [RANGE_SCALE * r for r in reading.ranges_m])
    return np.array(out)


def random_samples(env: GridEnvironment, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    w, h = env.size_m
    out = []
    while len(out) < count:
        x, y = rng.uniform(0, w), rng.uniform(0, h)
        if env.blocked(x, y):
            continue
        sim = Simulator2D(env, (x, y), seed=seed)
        out.append([x, y] + [RANGE_SCALE * r for r in sim.ranges()])
    return np.array(out)


def grow(samples: np.ndarray, feeder, times: tuple[int, ...]) -> dict[int, GCS]:
    """The network at each of ``times`` (s; fed through ``feeder`` when given)."""
    g = GCS.start([samples[0] + np.r_[0.05 * np.cos(a), 0.05 * np.sin(a), np.zeros(8)]
                   for a in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)], GCSParams())
    snapshots = {}
    checkpoints = {int(t / SAMPLE_S): t for t in times}
    for k, s in enumerate(samples, start=1):
        g.present(feeder(s) if feeder is not None else s)
        if k in checkpoints:
            snapshots[checkpoints[k]] = _copy(g)
    return snapshots


def _copy(g: GCS) -> GCS:
    return GCS(g.params, [v.copy() for v in g.vectors], list(g.tau), list(g.alive), set(g.edges), set(g.triangles),
               g.inputs)


def correlation(samples: np.ndarray) -> dict[str, SeriesCorrelation]:
    x, y = samples[:, 0], samples[:, 1]
    d = np.hypot(x - x.mean(), y - y.mean())
    out = {}
    for name, series in (("x", x), ("y", y), ("d", d)):
        out[name] = SeriesCorrelation(float(biased_autocorrelation(series - series.mean(), 1)),
                                      float(autocovariance(series, 1)), float(correlation_coefficient(series, 1)),
                                      float(correlation_coefficient(series, 10)))
    return out


@dataclass
class SeriesCorrelation:
    biased_autocorrelation_lag1: float
    autocovariance_lag1: float
    correlation_coefficient_lag1: float
    correlation_coefficient_lag10: float


@dataclass
class Distortion:
    nodes: int
    crossing_fraction: float
    link_length_spread: float


@dataclass
class GCSResult:
    """Per condition, per time (s): the network's distortion; per sample source, per series (x,
    y, d): the sequential correlation."""

    distortion: dict[str, dict[str, Distortion]]
    correlation: dict[str, dict[str, SeriesCorrelation]]
    times_s: list[int]


def section(r: GCSResult) -> list[str]:
    """Ch 4: the samples' sequential correlation and the networks' distortion."""
    last = str(max(r.times_s))
    lines = ["| samples | correlation coefficient of x at lag 1 | of the distance d at lag 1 |", "| --- | --- | --- |"]
    for name in ("random", "robot"):
        c = r.correlation[name]
        lines.append(f"| {name} | {c['x'].correlation_coefficient_lag1:.3f} | {c['d'].correlation_coefficient_lag1:.3f} |")
    lines += ["", f"After {last} s of samples ({SAMPLE_S} s apart):", "",
              "| network grown from | nodes | links crossing the object | spread of link lengths |",
              "| --- | --- | --- | --- |"]
    for name, by_time in r.distortion.items():
        d = by_time[last]
        lines.append(f"| {name.replace('_', ' ')} | {d.nodes} | {100 * d.crossing_fraction:.0f}% | "
                     f"{d.link_length_spread:.2f} |")
    return lines + ["", "The thesis (Ch 4): a robot's samples are strongly correlated in sequence, which distorts the",
                    "network; the shift register and random sampling from a memory bank are its remedies.", "",
                    "![gcs](ch4-gcs/gcs.png)"]


def _remedies(g) -> str:
    last = str(max(g("times_s")))
    return f"links crossing the object after {last} s: " + ", ".join(
        f"{name.replace('_', ' ')} {pct(g(f'distortion.{name}.{last}.crossing_fraction'))}"
        for name in ("random", "robot", "robot_shift_2", "robot_shift_10", "robot_memory_400"))


COMPARISONS = (
    Comparison("Ch 4 sequential correlation", "a robot's samples strongly correlated, random ones not",
               lambda g: f"correlation coefficient of x at lag 1: "
                         f"{g('correlation.robot.x.correlation_coefficient_lag1'):.3f} (robot) against "
                         f"{g('correlation.random.x.correlation_coefficient_lag1'):.3f} (random)"),
    Comparison("Ch 4 remedies", "a shift register and random sampling from a memory bank reduce the distortion", _remedies),
)


@SUITE.add("ch4-gcs", chapter=4, place="4", title="Ch 4 The growing cell structure from a robot's samples",
           summary="Ch 4: growing cell structure, random against robot samples, with the remedies (2-D sim)",
           full={"times_s": TIMES_S}, quick={"times_s": (500,)}, report=section, comparisons=COMPARISONS)
def run(context: ExperimentContext, times_s: tuple[int, ...]) -> GCSResult:
    times = times_s
    env = ch4_room()
    count = int(max(times) / SAMPLE_S)
    robot = robot_samples(env, count, context.seed)
    random_ = random_samples(env, count, context.seed + 1)
    conditions = {
        "random": (random_, None),
        "robot": (robot, None),
        "robot_shift_2": (robot, ShiftRegister(2, seed=context.seed)),
        "robot_shift_10": (robot, ShiftRegister(10, seed=context.seed)),
        "robot_memory_400": (robot, MemoryBank(400, seed=context.seed)),
    }
    blocked = lambda x, y: env.inside(x, y) and bool(env.occupied[env.cell_of(x, y)])  # noqa: E731
    networks, results = {}, {}
    for name, (samples, feeder) in conditions.items():
        snaps = grow(samples, feeder, times)
        networks[name] = snaps
        results[name] = {str(t): Distortion(len(g.nodes()), float(crossing_fraction(g, blocked)),
                                            float(link_length_spread(g))) for t, g in snaps.items()}
    _plot(context.out_dir / "gcs.png", env, {n: s[max(times)] for n, s in networks.items()})
    rec = context.recording()
    if rec is not None:
        import rerun as rr

        for name, snaps in networks.items():
            for t, g in snaps.items():
                rec.set_time("sim_time", duration=float(t))
                strips = [[[*g.vectors[a][:2], 0.0], [*g.vectors[b][:2], 0.0]] for a, b in g.edges]
                rec.log(f"/gcs/{name}", rr.LineStrips3D(strips, radii=[0.005]))
    return GCSResult(results, {"robot": correlation(robot), "random": correlation(random_)}, list(times))


def _plot(path, env, networks) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(networks), figsize=(4 * len(networks), 4))
    w, h = env.size_m
    for ax, (name, g) in zip(axes, networks.items()):
        ax.imshow(env.occupied, cmap="Greys", extent=(0, w, 0, h), origin="upper", alpha=0.6)
        for a, b in g.edges:
            ax.plot([g.vectors[a][0], g.vectors[b][0]], [g.vectors[a][1], g.vectors[b][1]], "-", color="tab:blue", lw=0.6)
        ax.set_title(name.replace("_", " "))
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Growing cell structure after the run (compare Ch 4)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
