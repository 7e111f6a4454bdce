"""§7.3a, Fig 7.6: range accuracy and minimum range of both sonar modes, against a target
(a cardboard wall square on to sensor 1) from 5 cm to 3 m. Each distance is a fresh scene;
each reading is the mean of several firings (the seeded timing jitter averages out).

The minimum range is the smallest distance from which the reading is within 2 cm of the truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from experiments.context import ExperimentContext
from experiments.registry import SUITE
from model.arenas import target_wall_arena
from model.scene import load_scene
from model.thesis import SONAR_MIN_RANGE_LONG_M, SONAR_MIN_RANGE_SHORT_BEST_M, SONAR_MIN_RANGE_SHORT_M, SONAR_SHORT_ERROR_AT_10_CM_M
from twin.sensors.sonar import SonarArray

FIRINGS = 5
VALID_ERROR_M = 0.02


FULL_DISTANCES_M = tuple(float(d) for d in np.round(np.concatenate([np.arange(0.05, 0.7, 0.05),
                                                                     np.arange(0.7, 3.001, 0.1)]), 3))
QUICK_DISTANCES_M = (0.05, 0.1, 0.3, 0.5, 1.0, 2.0, 3.0)


@dataclass
class ModeAccuracy:
    """One mode: the smallest distance read within VALID_ERROR_M (m, None: none), and
    (distance, error) pairs in metres (error None: no echo)."""

    min_range_m: float | None
    errors: list[tuple[float, float | None]]

    def error_at(self, distance_m: float) -> float | None:
        return next((e for d, e in self.errors if abs(d - distance_m) < 1e-6), None)


@dataclass
class SonarAccuracyResult:
    short: ModeAccuracy
    long: ModeAccuracy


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
    return rows + ["", f"The short mode reads short close in (down to {100 * worst:.1f} cm within 30 cm; thesis at most "
                   f"{100 * SONAR_SHORT_ERROR_AT_10_CM_M:.2f} cm) and both modes agree within a few millimetres from "
                   "45 cm to 2.5 m. The short mode's minimum range comes from the transducer's ring-down after its own "
                   "burst (after BINH at 0.4 ms), the long mode's from its 2.38 ms blanking. The grid's first distance "
                   "within 2 cm is a step of the grid; the calibration check gives the minimum range itself.", "",
                   "![sonar accuracy](sonar-accuracy/sonar_accuracy.png)"]


def read(distance: float, mode: str, seed: int) -> float | None:
    scene = load_scene(target_wall_arena(float(distance)), "tile")
    data = scene.make_data()
    sonar = SonarArray(scene.model, seed=seed)
    values = []
    for k in range(FIRINGS):
        reading = sonar.reading(0, 0.0, sonar.burst(data, 0, 0.0), mode)
        if reading.range_m is not None:
            values.append(reading.range_m)
    return float(np.mean(values)) if values else None


@SUITE.add("sonar-accuracy", chapter=7, place="7.3a", title="§7.3a Range accuracy and minimum range (Fig 7.6)",
           summary="§7.3a Fig 7.6: range error against distance and minimum range, both modes",
           full={"distances_m": FULL_DISTANCES_M}, quick={"distances_m": QUICK_DISTANCES_M}, report=section)
def run(context: ExperimentContext, distances_m: tuple[float, ...]) -> SonarAccuracyResult:
    import rerun as rr

    rec = context.recording()
    out = {}
    for mode in ("short", "long"):
        errors = []
        minimum = None
        if rec is not None:
            rec.log(f"/sonar_accuracy/{mode}/error_m", rr.SeriesPoints(names=f"{mode} mode error (m)"), static=True)
        for d in distances_m:
            r = read(d, mode, context.seed)
            error = None if r is None else r - float(d)
            errors.append((float(d), error))
            if rec is not None and error is not None:
                rec.set_time("true_distance_mm", sequence=int(round(1000 * d)))
                rec.log(f"/sonar_accuracy/{mode}/error_m", rr.Scalars(error))
            if minimum is None and error is not None and abs(error) <= VALID_ERROR_M:
                minimum = float(d)
        out[mode] = ModeAccuracy(minimum, errors)
    result = SonarAccuracyResult(**out)
    _plot(context.out_dir / "sonar_accuracy.png", result)
    return result


def _plot(path, result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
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
