"""Prediction bands (issue 29, item 3): the Chapter 7 experiments whose figures depend on the
fitted unknowns, run over the fit's confidence region, each figure's spread beside its seed-0 value.

The region is read from the fit's record (calibration/RESULTS.json, `twin calibrate --results`):

* the determined unknowns: F_c, K and R from a multivariate normal at the committed values
  (model/fitted.json: the fit) with the fit's linearised covariance (the targets' tolerances as
  95% bounds), the tile's spin coefficient from its own fit's normal (independent: its target is
  the stepper's torque, which the drive's unknowns do not enter); truncated to their bounds (a
  draw outside them is drawn again);
* the undetermined ones, uniformly: the breakaway ratio and the backlash over their intervals
  alone (the others held at the fit, as these draws hold them: the values that move the targets,
  linearised, by less than their tolerances; cut to their bounds), the Stribeck speed over
  STRIBECK_RANGE_RAD_S (CHOSEN: no target sees it, its interval is unbounded, and with a
  breakaway ratio near 1 it hardly acts).

Sample 0 is the committed set itself (no override at all), so each band holds the value the
report shows for seed 0; every sample runs seed 0 (the experiments here have no random input:
the band is the fit's, not the noise's). Each run is a run spec (experiments/spec.py: the drive's
unknowns as parameter overrides, the tile's spin as the ``tile_spin_m`` configuration
override), run on the sweep engine into a folder of runs (resumable: a complete run is not run
again; sample k is drawn from its own seed, so a larger N reuses the smaller one's runs).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Callable

import numpy as np

from calibration.targets import (OVERSHOOT_TOLERANCE, STEP_TIME_TOLERANCE, TARGET_CASE1_OVERSHOOT_PCT,
                                 TARGET_CASE1_PEAK_S, TARGET_CASE1_RISE_S)
from experiments.output import FolderLock, now_utc, write_json_atomic
from experiments.provenance import provenance
from experiments.registry import get_experiment
from experiments.spec import RunSpec, check_overrides
from experiments.sweep import SweepProgress, check_sweep_folder, finished, run_spec
from model import thesis
from model.fitted import FITTED

BANDS_VERSION = 1
# The Chapter 7 experiments whose figures depend on the fitted unknowns: the drive's through the
# plant and the gearbox's friction (the steps, the trapezoid, the turn test's hold; the curvature's
# slow profile, which a breakaway ratio of 2.5 or a backlash of 2.4 degrees changes, measured), the
# tile's spin through the tyres' contact patches on tile and carpet (the steering gain on carpet,
# the turn test). step-response is here for its non-target figures and cases 2 and 3. Not here:
# the sonar and magnetometer tests (no fitted unknown enters them). The carpet's curvature may
# be asked for (--experiments); the README shows the tile's.
BAND_EXPERIMENTS = ("step-response", "step-response-carpet", "trapezoidal", "turn-test", "steering-gain", "curvature")
ALLOWED_EXPERIMENTS = (*BAND_EXPERIMENTS, "curvature-carpet")
# CHOSEN: 48 samples (47 draws and the committed set), the curvature for the first 12 of them.
# Measured (`/usr/bin/time`, under load): 3 sets of the five cheaper experiments and 2 curvature
# runs took 91 s of CPU, about 7-11 s a set for the five and 30-35 s a curvature run (16
# directions of 1 m at 4.6 cm/s); the draws are nested (sample k does not depend on N), so the
# curvature runs for the first CURVATURE_SAMPLES sets only. Together 800-960 s of CPU: 7-8
# minutes on 2 quiet cores. The 5th and 95th percentiles of 48 lie between the 3rd and 4th
# values from each end; the curvature's 12 give little more than its extremes.
DEFAULT_SAMPLES = 48
CURVATURE_SAMPLES = 12
CAPPED = ("curvature", "curvature-carpet")  # the experiments that run for the first --curvature-samples sets
PERCENTILES = (5.0, 95.0)
STRIBECK_RANGE_RAD_S = (0.05, 0.2)  # CHOSEN: half to twice the CHOSEN 0.1 rad/s (model/params.py)
UNIFORM_ALONE = ("drive.gearbox_breakaway_ratio", "drive.backlash_deg")  # over their intervals alone
STRIBECK = "drive.gearbox_stribeck_speed_rad_s"
SPIN = "floor.tile.spin_m"
CONFIG_PATHS = {SPIN: "tile_spin_m"}  # a fitted key that is a configuration override, not a parameter
MAX_REDRAWS = 1000  # a region whose draws keep falling outside the bounds is not a region to sample


class BandsError(ValueError):
    """The bands cannot be made (the message says why, in one line); nothing has been written."""


@dataclass(frozen=True)
class Region:
    """The fit's confidence region as a distribution to draw from."""

    mean: dict[str, float]  # the determined drive unknowns at the committed set
    covariance: np.ndarray  # theirs, in ``mean``'s order
    spin: tuple[float, float]  # the tile's spin: the committed value and its standard deviation
    uniform: dict[str, tuple[float, float]]  # the undetermined unknowns' ranges
    bounds: dict[str, tuple[float, float]]  # every drawn unknown's
    source: dict[str, Any] = field(default_factory=dict)  # where the fit came from (its provenance)

    def described(self) -> dict[str, Any]:
        """The region as bands.json records it."""
        sd = np.sqrt(np.diag(self.covariance))
        return {"normal": {"keys": list(self.mean), "mean": list(self.mean.values()),
                           "covariance": self.covariance.tolist(), "standard_deviation": sd.tolist()},
                "normal_independent": {SPIN: {"mean": self.spin[0], "standard_deviation": self.spin[1]}},
                "uniform": {k: list(v) for k, v in self.uniform.items()},
                "bounds": {k: [None if not math.isfinite(b) else b for b in v] for k, v in self.bounds.items()},
                "fit": self.source}


def _bounds(record: dict, key: str) -> tuple[float, float]:
    low, high = record.get("bounds") or (None, None)
    return (-math.inf if low is None else float(low), math.inf if high is None else float(high))


def load_region(path: Path, committed: dict[str, float] | None = None) -> Region:
    """The region from the fit's record at ``path`` (RESULTS.json), centred on ``committed``
    (the fitted values, model/fitted.json); BandsError naming what is missing."""
    committed = FITTED if committed is None else committed
    try:
        record = json.loads(Path(path).read_text())
        unknowns, cov = record["unknowns"], record["covariance"]
        keys = list(cov["keys"])
        matrix = np.asarray(cov["matrix"], float)
        spin = unknowns[SPIN]
        alone = {k: unknowns[k]["interval_alone_95"] for k in UNIFORM_ALONE}
        bounds = {k: _bounds(unknowns[k], k) for k in (*keys, SPIN, *UNIFORM_ALONE, STRIBECK)}
    except (OSError, ValueError) as error:
        raise BandsError(f"cannot read the fit's record {path}: {error}") from None
    except (KeyError, TypeError) as error:
        raise BandsError(f"{path} lacks {error} (an older record): run `twin calibrate --results` to rewrite it") \
            from None
    if matrix.shape != (len(keys), len(keys)) or not np.all(np.isfinite(matrix)) or \
            np.any(np.linalg.eigvalsh(matrix) <= 0):
        raise BandsError(f"{path}: the covariance of {keys} is not a finite positive-definite matrix")
    if spin.get("half_width_95") is None or any(v is None for v in alone.values()):
        raise BandsError(f"{path}: the tile's spin or an undetermined unknown has no finite interval to draw from")
    missing = [k for k in (*keys, SPIN) if k not in committed]
    if missing:
        raise BandsError(f"the committed fitted values lack {missing}")
    uniform = {k: (float(v[0]), float(v[1])) for k, v in alone.items()} | {STRIBECK: STRIBECK_RANGE_RAD_S}
    return Region({k: float(committed[k]) for k in keys}, matrix, (float(committed[SPIN]), spin["half_width_95"] / 1.96),
                  uniform, bounds, {"file": str(path), "provenance": record.get("provenance")})


def _inside(values: dict[str, float], bounds: dict[str, tuple[float, float]]) -> bool:
    return all(bounds[k][0] <= v <= bounds[k][1] for k, v in values.items() if k in bounds)


def draw(region: Region, k: int, sample_seed: int = 0) -> dict[str, float]:
    """Sample ``k`` of the region (its own random stream, so it does not depend on N); sample 0
    is the committed set (an empty dict: every value the committed one)."""
    if k == 0:
        return {}
    rng = np.random.default_rng((sample_seed, k))
    chol = np.linalg.cholesky(region.covariance)
    mean = np.array(list(region.mean.values()))
    for _ in range(MAX_REDRAWS):
        values = dict(zip(region.mean, mean + chol @ rng.standard_normal(len(mean))))
        values[SPIN] = region.spin[0] + region.spin[1] * rng.standard_normal()
        values |= {key: rng.uniform(*span) for key, span in region.uniform.items()}
        if _inside(values, region.bounds):
            return {key: float(f"{v:.6g}") for key, v in values.items()}
    raise BandsError(f"sample {k}: {MAX_REDRAWS} draws fell outside the unknowns' bounds")


def overrides(sample: dict[str, float]) -> list[tuple[str, float]]:
    """A sample as run-spec overrides: the drive's as parameters, the tile's spin as configuration."""
    return [(CONFIG_PATHS.get(key, key), value) for key, value in sample.items()]


def check_experiments(names: list[str]) -> list[str]:
    """The experiments asked for, each known and one that depends on the fit (BandsError otherwise)."""
    if not names:
        raise BandsError("--experiments names none: give one or more of " + ", ".join(BAND_EXPERIMENTS))
    for name in names:
        get_experiment(name)  # an unknown name: its own one-line error
        if name not in ALLOWED_EXPERIMENTS:
            raise BandsError(f"{name} is not one of the experiments that depend on the fit: "
                             f"{', '.join(ALLOWED_EXPERIMENTS)}")
    if len(set(names)) != len(names):
        raise BandsError(f"--experiments names one twice: {','.join(names)}")
    return names


def check_samples(samples: int, option: str = "--samples") -> int:
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise BandsError(f"{option} is how many parameter sets, the committed one included: at least 2, got {samples}")
    return samples


def plan_bands(region: Region, samples: int, experiments: list[str], sample_seed: int = 0, quick: bool = False,
               curvature_samples: int = CURVATURE_SAMPLES) -> tuple[list[dict[str, float]], list[tuple[int, RunSpec]]]:
    """The samples and, for each sample and experiment, its run spec (checked before anything
    runs); the CAPPED experiments for the first ``curvature_samples`` samples only."""
    check_samples(samples)
    check_samples(curvature_samples, "--curvature-samples")
    drawn = [draw(region, k, sample_seed) for k in range(samples)]
    specs = []
    for k, sample in enumerate(drawn):
        for name in experiments:
            if name in CAPPED and k >= curvature_samples:
                continue
            checked = check_overrides(get_experiment(name), overrides(sample))
            specs.append((k, RunSpec(name, 0, quick, checked.given)))
    return drawn, specs


def band(values: list[float], seed_0: float | None) -> dict[str, Any]:
    """One figure over the samples: the committed set's value, the percentiles, the extremes."""
    a = np.asarray(values, float)
    low, high = np.percentile(a, PERCENTILES)
    return {"seed_0": seed_0, f"p{PERCENTILES[0]:g}": float(low), f"p{PERCENTILES[1]:g}": float(high),
            "min": float(a.min()), "max": float(a.max()), "n": int(len(a))}


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def band_figures(figures: dict[int, dict[str, Any] | None]) -> dict[str, dict[str, Any]]:
    """Every numeric figure of one experiment over its complete samples (``figures``: sample ->
    its scalar figures, None where the run failed), keyed by figure; sample 0 gives seed 0."""
    complete = {k: f for k, f in figures.items() if f is not None}
    names = sorted({name for f in complete.values() for name, v in f.items() if _number(v)})
    out = {}
    for name in names:
        values = [f[name] for f in complete.values() if _number(f.get(name))]
        seed_0 = complete.get(0, {}).get(name)
        out[name] = band(values, seed_0 if _number(seed_0) else None)
    return out


def meets_case_1_target(figures: dict[str, Any]) -> bool:
    """The case-1 step's calibration target (§7.2a; calibration/targets.py's tolerances) met by
    one step-response run's figures."""
    def near(value, target, tolerance):
        return _number(value) and abs(value - target) <= tolerance * target

    return bool(near(figures.get("cases.1.overshoot_pct"), TARGET_CASE1_OVERSHOOT_PCT, OVERSHOOT_TOLERANCE)
                and near(figures.get("cases.1.rise_time_0_100_s"), TARGET_CASE1_RISE_S, STEP_TIME_TOLERANCE)
                and near(figures.get("cases.1.peak_time_s"), TARGET_CASE1_PEAK_S, STEP_TIME_TOLERANCE)
                and _number(figures.get("cases.1.final_value_m"))
                and 0 < figures["cases.1.final_value_m"] < thesis.STEP_CASE_1["step_m"])


def run_bands(region: Region, runs_dir: Path, engine, samples: int = DEFAULT_SAMPLES,
              experiments: list[str] | None = None, sample_seed: int = 0, quick: bool = False,
              progress: bool = True, curvature_samples: int = CURVATURE_SAMPLES,
              command: str = "twin bands") -> dict[str, Any]:
    """Run every sample's experiments on ``engine`` into ``runs_dir/runs/`` (those complete
    already are read back) and return the bands document (bands.json)."""
    experiments = check_experiments(list(experiments or BAND_EXPERIMENTS))
    drawn, specs = plan_bands(region, samples, experiments, sample_seed, quick, curvature_samples)
    runs_dir = check_sweep_folder(Path(runs_dir))
    started = time.perf_counter()
    with FolderLock(runs_dir):
        runs = runs_dir / "runs"
        runs.mkdir(parents=True, exist_ok=True)
        results: dict[str, dict[str, Any] | None] = {}
        seconds: dict[str, float] = {}
        tasks: dict[str, Callable[[], Any]] = {}
        for _, spec in specs:
            earlier = finished(spec, runs / spec.key)
            if earlier is not None:
                results[spec.key] = earlier
            else:
                tasks[spec.key] = partial(run_spec, spec, runs / spec.key)
        bar = SweepProgress(len(specs), len(results), progress, label="bands")
        errors = {}
        for outcome in engine.run(tasks, on_done=bar, keep_going=True):
            results[outcome.key] = outcome.result
            seconds[outcome.key] = outcome.seconds
            if outcome.error:
                errors[outcome.key] = outcome.error
    by_experiment: dict[str, dict[int, dict[str, Any] | None]] = {name: {} for name in experiments}
    for k, spec in specs:
        by_experiment[spec.experiment][k] = results.get(spec.key)
    failed = [spec.key for k, spec in specs if k == 0 and results.get(spec.key) is None]
    if failed:
        raise BandsError(f"the committed set's own run failed ({', '.join(failed)}): "
                         f"{'; '.join(errors.get(key, '') for key in failed)}")
    document: dict[str, Any] = {
        "bands_version": BANDS_VERSION, "written_utc": now_utc(), "provenance": provenance(),
        "run": {"command": command, "samples": samples, "curvature_samples": min(samples, curvature_samples),
                "sample_seed": sample_seed, "seed": 0, "quick": quick,
                "experiments": experiments, "runs": len(specs), "ran": len(tasks), "failed": len(errors),
                "jobs": engine.jobs, "wall_s": round(time.perf_counter() - started, 1),
                "runs_wall_s": round(sum(seconds.values()), 1), "percentiles": list(PERCENTILES)},
        "region": region.described(),
        "samples": drawn,
        "bands": {name: band_figures(by_experiment[name]) for name in experiments},
    }
    if "step-response" in experiments:
        steps = [f for f in by_experiment["step-response"].values() if f is not None]
        document["case_1_target_met"] = {"samples": sum(meets_case_1_target(f) for f in steps), "of": len(steps)}
    if errors:
        document["errors"] = {key: error for key, error in sorted(errors.items())}
    return document


def write_bands(path: Path, document: dict[str, Any]) -> None:
    write_json_atomic(Path(path), document)


def read_bands(path: Path) -> dict[str, Any] | None:
    """A bands file, or None where there is none (the README and the report say so)."""
    path = Path(path)
    if not path.exists():
        return None
    document = json.loads(path.read_text())
    if document.get("bands_version") != BANDS_VERSION:
        raise BandsError(f"{path} is not a bands file of version {BANDS_VERSION}: run `twin bands`")
    return document


def is_current(band_figure: dict[str, Any], seed_0: Any) -> bool:
    """Whether a band's seed-0 value is ``seed_0`` (this run's): a band from other code is stale."""
    return (isinstance(seed_0, (int, float)) and band_figure["seed_0"] is not None
            and math.isclose(band_figure["seed_0"], seed_0, rel_tol=1e-9, abs_tol=1e-12))


def provenance_words(bands: dict[str, Any]) -> str:
    """Where a bands file came from, in one sentence (the report's bands section and the README's
    Chapter 7 table)."""
    run, met = bands["run"], bands.get("case_1_target_met")
    commit = (bands["provenance"].get("git_commit") or "no git")[:10] + (
        " (with local changes)" if bands["provenance"].get("git_dirty") else "")
    return (f"The 5th to 95th percentile of each prediction over {run['samples']} parameter sets drawn from the fit's "
            f"confidence region (calibration/bands.py; the committed set among them), each experiment at seed 0: "
            f"`twin bands` at commit {commit}, {bands['written_utc'][:10]}, {run['runs']} runs in {run['wall_s']:.0f} s "
            f"with {run['jobs']} at a time (`results/bands.json`)"
            + (f"; {met['samples']} of the {met['of']} sets meet the case-1 target." if met else "."))
