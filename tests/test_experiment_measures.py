"""The experiments' public measures, which calibration calls (calibration/targets.py), give the
experiments' own numbers: a run's step, sonar reading and magnetometer sweep, not a second
procedure beside it."""

from __future__ import annotations

import dataclasses

import pytest

from experiments.context import ExperimentContext
from experiments.registry import SUITE
from experiments.runner import run_experiment
from experiments.suite.magnetometer import calibrate_from_head_sweep
from experiments.suite.sonar_accuracy import mean_range_to_wall
from experiments.suite.step_response import RECORD_S, StepFigures, measure_step

SEED = 3  # not the default: the measures take the run's seed too


def _context(tmp_path, name: str) -> ExperimentContext:
    return ExperimentContext(tmp_path / name, seed=SEED, rerun=False, progress=False)


def test_the_step_calibration_fits_is_the_experiments_case_1(tmp_path):
    assert SUITE["step-response"].full["record_s"] == RECORD_S  # calibration's default: the full run's length
    seconds = SUITE["step-response"].quick["record_s"]
    result = run_experiment("step-response", tmp_path / "run", seed=SEED, quick=True, rerun=False, progress=False)
    own = result.cases["1"]
    assert measure_step(_context(tmp_path, "measure"), "1", seconds) == \
        StepFigures(**{f.name: getattr(own, f.name) for f in dataclasses.fields(StepFigures)})


def test_the_sonar_reading_calibration_checks_is_the_experiments(tmp_path):
    result = run_experiment("sonar-accuracy", tmp_path / "run", seed=SEED, quick=True, rerun=False, progress=False)
    for distance in (0.1, 1.0):
        assert mean_range_to_wall(distance, "short", SEED) == pytest.approx(distance + result.short.error_at(distance),
                                                                            abs=1e-12)


def test_the_magnetometer_figures_calibration_checks_are_the_experiments(tmp_path):
    result = run_experiment("magnetometer", tmp_path / "run", seed=SEED, quick=True, rerun=False, progress=False)
    assert calibrate_from_head_sweep(_context(tmp_path, "measure")) == result
    assert not (tmp_path / "measure").exists()  # the measure writes nothing
