"""§7.3a, Fig 7.6: range accuracy and minimum range of both sonar modes, against a target
(a cardboard wall square on to sensor 1) from 5 cm to 3 m. Each distance is a fresh scene;
each reading is the mean of several firings (the seeded timing jitter averages out).

The minimum range is the smallest distance from which the reading is within 2 cm of the truth.

The reach (§7.3a: "both modes reached the documented 10.5 m on good reflectors"; "the long mode
gave steadier results on poor reflectors that the short mode missed"): both modes against a
large (8 m) flat painted wall, a good, specular reflector, and the same wall of corrugated
cardboard, a poor, diffuse one, out to the module's 10.5 m; the farthest distance each reads.
Nothing is set for it: the echo's strength comes from the reflection model, the module's gain
ramp (rising to 38 ms, about 6.5 m) and its threshold (twin/sensors/sonar.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from experiments.context import ExperimentContext
from experiments.figures import Comparison, cm
from experiments.registry import SUITE
from model.arenas import CARDBOARD, PAINTED, target_wall_arena
from model.scene import load_scene
from model.thesis import SONAR_MIN_RANGE_LONG_M, SONAR_MIN_RANGE_SHORT_BEST_M, SONAR_MIN_RANGE_SHORT_M, SONAR_SHORT_ERROR_AT_10_CM_M
from twin.sensors.sonar import SonarArray

FIRINGS = 5
VALID_ERROR_M = 0.02


FULL_DISTANCES_M = tuple(float(d) for d in np.round(np.concatenate([np.arange(0.05, 0.7, 0.05),
                                                                     np.arange(0.7, 3.001, 0.1)]), 3))
QUICK_DISTANCES_M = (0.05, 0.1, 0.3, 0.5, 1.0, 2.0, 3.0)
REACH_DISTANCES_M = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 10.4)  # to the module's 10.5 m
QUICK_REACH_DISTANCES_M = (1.0, 3.0, 6.0, 10.4)
REACH_WALL_WIDTH_M = 8.0  # CHOSEN: a large flat target (a lab wall)
REACH_ERROR_M = 0.05  # a reading counts as reaching the wall within 5 cm
REACH_SURFACES = {"painted": PAINTED, "cardboard": CARDBOARD}


@dataclass
class ModeAccuracy:
    """One mode: the smallest distance read within VALID_ERROR_M (m, None: none), and
    (distance, error) pairs in metres (error None: no echo)."""

    min_range_m: float | None
    errors: list[tuple[float, float | None]]

    def error_at(self, distance_m: float) -> float | None:
        return next((e for d, e in self.errors if abs(d - distance_m) < 1e-6), None)


@dataclass
class ModeReach:
    """One mode against one large wall: (distance, error) pairs (error None: no echo) and the
    farthest distance read within REACH_ERROR_M (None: none)."""

    errors: list[tuple[float, float | None]]
    farthest_m: float | None


@dataclass
class SonarAccuracyResult:
    short: ModeAccuracy
    long: ModeAccuracy
    reach: dict[str, dict[str, ModeReach]]  # surface -> mode -> reach


def section(r: SonarAccuracyResult) -> list[str]:
    rows = ["| mode | minimum range: thesis | twin (first distance within 2 cm) | error at 1 m: twin |",
            "| --- | --- | --- | --- |"]
    thesis = {"short": f"{100 * SONAR_MIN_RANGE_SHORT_M:.0f} cm ({100 * SONAR_MIN_RANGE_SHORT_BEST_M:.0f} cm at best)",
              "long": f"about {100 * SONAR_MIN_RANGE_LONG_M:.0f} cm"}
    for mode in ("short", "long"):
        m = getattr(r, mode)
        at1 = m.error_at(1.0)
        rows.append(f"| {mode} | {thesis[mode]} | {'-' if m.min_range_m is None else f'{100 * m.min_range_m:.0f} cm'} | "
                    f"{'-' if at1 is None else f'{1000 * at1:.1f} mm'} |")
    close = [e for d, e in r.short.errors if d <= 0.3 and e is not None]
    worst = min(close, default=0.0)
    rows += ["", "| surface | mode | farthest read (within 5 cm) | readings out to 10.4 m |", "| --- | --- | --- | --- |"]
    for surface, modes in r.reach.items():
        for mode, reach in modes.items():
            seen = sum(e is not None and abs(e) <= REACH_ERROR_M for _, e in reach.errors)
            far = "none" if reach.farthest_m is None else f"{reach.farthest_m:g} m"
            rows.append(f"| {surface} | {mode} | {far} | {seen} of {len(reach.errors)} |")
    painted = [m.farthest_m or 0.0 for m in r.reach["painted"].values()]
    short_card, long_card = (r.reach["cardboard"][m].farthest_m or 0.0 for m in ("short", "long"))
    rows += ["", f"On the large painted wall both modes read to {min(painted):g} m (the thesis: both reached the "
             f"documented 10.5 m on good reflectors); on the diffuse cardboard the long mode's 16 pulses read to "
             f"{long_card:g} m, the short mode's 4 only to {short_card:g} m (the thesis: the long mode gave steadier "
             "results on poor reflectors that the short mode missed). A painted wall reads about a centimetre short: "
             "its specular echo rises faster than the cardboard echo the ranging is calibrated on."]
    return rows + ["", f"The short mode reads short close in (down to {100 * worst:.1f} cm within 30 cm; thesis at most "
                   f"{100 * SONAR_SHORT_ERROR_AT_10_CM_M:.2f} cm) and both modes agree within a few millimetres from "
                   "45 cm to 2.5 m. The short mode's minimum range comes from the transducer's ring-down after its own "
                   "burst (after BINH at 0.4 ms), the long mode's from its 2.38 ms blanking. The grid's first distance "
                   "within 2 cm is a step of the grid; the calibration check gives the minimum range itself.", "",
                   "![sonar accuracy](sonar-accuracy/sonar_accuracy.png)"]


def mean_range_to_wall(distance_m: float, mode: str, seed: int, surface=CARDBOARD, width_m: float = 3.0) -> float | None:
    """Sensor 1's range (m) to a wall ``distance_m`` away square on (``surface``, ``width_m``
    wide), in ``mode`` ("short" or "long"): the mean of FIRINGS readings (None: none echoed). The
    experiment's grid and calibration's check at 10 cm (calibration/targets.py) both read so."""
    scene = load_scene(target_wall_arena(float(distance_m), surface=surface, width_m=width_m), "tile")
    data = scene.make_data()
    sonar = SonarArray(scene.model, seed=seed)
    values = []
    for k in range(FIRINGS):
        reading = sonar.reading(0, 0.0, sonar.burst(data, 0, 0.0), mode)
        if reading.range_m is not None:
            values.append(reading.range_m)
    return float(np.mean(values)) if values else None


def _accuracy(g) -> str:
    errors = [(d, x) for d, x in g("long.errors") + g("short.errors") if x is not None and 0.45 <= d <= 2.5]
    return f"{cm(g('short.errors')[1][1])} at 10 cm; within {1000 * max(abs(x) for _, x in errors):.1f} mm from 45 cm to 2.5 m, both modes"


COMPARISONS = (
    Comparison("7.3a accuracy", f"short mode down to {100 * SONAR_SHORT_ERROR_AT_10_CM_M:.2f} cm close in", _accuracy),
    Comparison("7.3a reach, large painted wall / cardboard",
               "both modes to 10.5 m on good reflectors; the long mode steadier on poor ones",
               lambda g: f"painted: {g('reach.painted.short.farthest_m'):g} / {g('reach.painted.long.farthest_m'):g} m "
                         f"(short / long); cardboard: {g('reach.cardboard.short.farthest_m'):g} / "
                         f"{g('reach.cardboard.long.farthest_m'):g} m"),
)


@SUITE.add("sonar-accuracy", chapter=7, place="7.3a", title="§7.3a Range accuracy and minimum range (Fig 7.6)",
           summary="§7.3a Fig 7.6: range error against distance and minimum range, both modes",
           full={"distances_m": FULL_DISTANCES_M, "reach_m": REACH_DISTANCES_M},
           quick={"distances_m": QUICK_DISTANCES_M, "reach_m": QUICK_REACH_DISTANCES_M}, report=section,
           comparisons=COMPARISONS)
def run(context: ExperimentContext, distances_m: tuple[float, ...], reach_m: tuple[float, ...]) -> SonarAccuracyResult:
    import rerun as rr

    rec = context.recording()
    out = {}
    for mode in ("short", "long"):
        errors = []
        minimum = None
        if rec is not None:
            rec.log(f"/sonar_accuracy/{mode}/error_m", rr.SeriesPoints(names=f"{mode} mode error (m)"), static=True)
        for d in distances_m:
            r = mean_range_to_wall(d, mode, context.seed)
            error = None if r is None else r - float(d)
            errors.append((float(d), error))
            if rec is not None and error is not None:
                rec.set_time("true_distance_mm", sequence=int(round(1000 * d)))
                rec.log(f"/sonar_accuracy/{mode}/error_m", rr.Scalars(error))
            if minimum is None and error is not None and abs(error) <= VALID_ERROR_M:
                minimum = float(d)
        out[mode] = ModeAccuracy(minimum, errors)
    reach = {surface: {mode: measure_reach(mode, kind, reach_m, context.seed) for mode in ("short", "long")}
             for surface, kind in REACH_SURFACES.items()}
    result = SonarAccuracyResult(**out, reach=reach)
    _plot(context.out_dir / "sonar_accuracy.png", result)
    return result


def measure_reach(mode: str, surface, distances_m: tuple[float, ...], seed: int) -> ModeReach:
    errors = []
    for d in distances_m:
        r = mean_range_to_wall(d, mode, seed, surface, REACH_WALL_WIDTH_M)
        errors.append((float(d), None if r is None else r - float(d)))
    within = [d for d, e in errors if e is not None and abs(e) <= REACH_ERROR_M]
    return ModeReach(errors, max(within) if within else None)


def _plot(path, result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, reach_ax) = plt.subplots(1, 2, figsize=(13, 4))
    for surface, colour in (("painted", "tab:blue"), ("cardboard", "tab:orange")):
        for mode, marker in (("short", "o-"), ("long", "s--")):
            pts = [(d, 100 * e) for d, e in result.reach[surface][mode].errors if e is not None]
            if pts:
                reach_ax.plot(*zip(*pts), marker, color=colour, label=f"{surface} wall, {mode} mode")
    reach_ax.set_xlabel("distance to a large wall (m)")
    reach_ax.set_ylabel("error (cm); a missing point: no echo")
    reach_ax.set_xlim(0, 10.5)
    reach_ax.set_title("Reach to the module's 10.5 m (§7.3a)")
    reach_ax.legend(fontsize=8)
    for mode, marker in (("short", "o-"), ("long", "s-")):
        pts = [(d, 100 * e) for d, e in getattr(result, mode).errors if e is not None]
        if pts:
            ax.plot(*zip(*pts), marker, label=f"{mode} range mode (twin)")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.axhline(100 * SONAR_SHORT_ERROR_AT_10_CM_M, color="tab:red", lw=0.8, ls="--",
               label=f"thesis: short mode at most {100 * SONAR_SHORT_ERROR_AT_10_CM_M:.2f} cm")
    ax.set_xlabel("true distance (m)")
    ax.set_ylabel("error (cm)")
    ax.set_title("Sonar range error against distance (compare Fig 7.6)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
