"""`twin reproduce --full`'s statistics: the per-visit error bands over seeds, the rank
correlation's significance, and the command line's size options (issue 25, items 4 and 5)."""

import csv
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from reports.distributions import PARAMETER_RANGES, SIGNIFICANCE, _most, moved_most_text
from reports.visit_bands import visit_bands


def _write_visits(path, true_errors, sensed_errors):
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, ["visit", "estimated_error_m", "true_error_m"])
        writer.writeheader()
        for k, (t, e) in enumerate(zip(true_errors, sensed_errors), start=1):
            writer.writerow({"visit": k, "estimated_error_m": e, "true_error_m": t})


def test_a_visit_s_band_is_over_the_runs_that_reached_it(tmp_path):
    """Three seeds, one ended early by a collision: visit 1's band is over three runs, visit 3's
    over the two that reached it; the sensed and true columns are kept apart."""
    _write_visits(tmp_path / "s0" / "visits_with_correction.csv", [0.01, 0.02, 0.03], [0.1, 0.2, 0.3])
    _write_visits(tmp_path / "s1" / "visits_with_correction.csv", [0.03, 0.04, 0.05], [0.3, 0.4, 0.5])
    _write_visits(tmp_path / "s2" / "visits_with_correction.csv", [0.05, 0.06], [0.5, 0.6])
    _write_visits(tmp_path / "s0" / "visits_without_correction.csv", [0.07], [0.7])
    bands = visit_bands(tmp_path)
    corrected = bands["with correction"]
    assert corrected["runs"] == 3 and corrected["reached"] == [3, 3, 2]
    assert corrected["true_error_m"]["median"] == [0.03, 0.04, 0.04]
    assert corrected["true_error_m"]["q25"] == [0.02, 0.03, 0.035] and corrected["true_error_m"]["q75"][0] == 0.04
    assert corrected["estimated_error_m"]["median"] == [0.3, 0.4, 0.4]
    assert bands["without correction"]["runs"] == 1 and bands["without correction"]["true_error_m"]["median"] == [0.07]
    assert visit_bands(tmp_path / "nothing") == {}


def _cube(figure, n=32, seed=1):
    rng = np.random.default_rng(seed)
    rows = [{path: float(rng.uniform()) for path in PARAMETER_RANGES} for _ in range(n)]
    for row in rows:
        row["y"] = figure(row)
    return rows


def test_a_parameter_moves_a_figure_only_where_its_correlation_is_significant():
    """A figure made of one parameter is moved by it, significantly; pure noise has a largest
    |rho| too, but it is said to be none significant."""
    driven = _cube(lambda r: 3.0 * r["tyre_friction"])
    path, rho, p = _most("y", driven)
    assert path == "tyre_friction" and rho == pytest.approx(1.0) and p < 1e-6
    noise_rng = np.random.default_rng(1)  # a draw of noise (about 1 in 20 would pass the test by chance)
    noise = _cube(lambda r: float(noise_rng.normal()))
    path, rho, p = _most("y", noise)
    assert path in PARAMETER_RANGES and p > SIGNIFICANCE / len(PARAMETER_RANGES)
    cell = moved_most_text({"moved_most_by": path, "rho": rho, "p": p, "significant": False})
    assert cell.startswith("none significant (largest: `") and f"p = {p:.2g}" in cell
    assert moved_most_text({"moved_most_by": "tyre_friction", "rho": 0.9, "p": 1e-9, "significant": True}) == \
        "`tyre_friction` (+0.90, p = 1e-09)"
    assert moved_most_text({"moved_most_by": "tyre_friction", "rho": -0.71}) == "`tyre_friction` (-0.71)"
    assert _most("y", driven[:3]) == (None, None, None)
    assert _most("y", [dict(r, y=1.0) for r in driven]) == (None, 0.0, None)


@pytest.mark.parametrize("argv, said", [
    (["reproduce", "--seeds", "8"], "--seeds sizes --full's distributions: give --full too"),
    (["reproduce", "--full", "--points", "3"], "--points must be at least 4, got 3"),
    (["reproduce", "--full", "--seeds", "1"], "--seeds must be at least 2, got 1"),
])
def test_the_distributions_size_is_checked_before_anything_runs(argv, said, capsys, tmp_path):
    assert main(argv + ["--out", str(tmp_path / "out")]) != 0
    assert said in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_every_point_of_the_full_hypercube_is_a_run_that_can_start():
    """`--full`'s hypercube at its default size passes the specs' checks for every distributed
    experiment: a sampled misalignment near 0 (0.000434 degrees, inside PARAMETER_RANGES's
    aligned-to-measured range) once stopped the whole run after its main job."""
    from experiments.registry import SUITE
    from experiments.sweep import check_plan
    from reports.distributions import FULL_SEEDS, HYPERCUBE_SAMPLES, NOT_DISTRIBUTED

    names = [n for n in SUITE.names(8) if n not in NOT_DISTRIBUTED]
    for name in names:
        plan = check_plan(name, [0], ranges=PARAMETER_RANGES, samples=HYPERCUBE_SAMPLES)
        assert len(plan.specs) == HYPERCUBE_SAMPLES
        assert len(check_plan(name, list(range(FULL_SEEDS))).specs) == FULL_SEEDS
    smallest = min(min(v for v in dict(spec.overrides)["steering.misalignment_deg"] if v > 0)
                   for spec in check_plan(names[0], [0], ranges=PARAMETER_RANGES, samples=HYPERCUBE_SAMPLES).specs)
    assert smallest < 0.48 / 1000  # the sample that was refused is among them


def test_a_full_run_with_a_point_that_cannot_run_stops_before_its_main_job(tmp_path, monkeypatch):
    """`twin reproduce --full` checks every sweep's points before anything runs: a point out of
    its parameter's span is a one-line error at once, not after the main job's minutes."""
    import reports.distributions as distributions
    from experiments.sweep import SweepError
    from reports.reproduce import reproduce

    import reports.reproduce

    monkeypatch.setitem(distributions.PARAMETER_RANGES, "drive.transmission_stiffness_nm_per_rad", (1e6, 2e6))
    monkeypatch.setattr(reports.reproduce, "load_scene", lambda *a, **k: pytest.fail("the main job began"))
    out = tmp_path / "out"
    with pytest.raises(SweepError, match="drive.transmission_stiffness_nm_per_rad=.* is out of range"):
        reproduce(out, progress=False, full=True, jobs=1)
    assert not out.exists() or not any(out.iterdir())


def test_each_of_full_s_sweeps_says_which_it_is_of_how_many(monkeypatch):
    """`--full` runs twenty sweeps for hours: each progress line names its experiment, its kind
    and its place among them."""
    import reports.distributions as distributions

    labels = []
    monkeypatch.setattr(distributions, "run_sweep",
                        lambda plan, folder, engine, progress, label: labels.append(label) or type("R", (), {"rows": []}))
    plans = distributions.plan_distributions(seeds=2, samples=4, names=["resync-translation", "active-linking"])
    distributions.run_distributions(Path("/nonexistent"), 1, plans, progress=True)
    assert labels == ["sweep 1 of 4, resync-translation over seeds", "sweep 2 of 4, resync-translation over the hypercube",
                      "sweep 3 of 4, active-linking over seeds", "sweep 4 of 4, active-linking over the hypercube"]


def test_full_says_how_many_runs_are_done_and_about_how_long_the_rest_take(tmp_path):
    """Before each sweep: the runs done of all of them, and the rest at each experiment's time in
    the main job, the engine's jobs at a time; nothing where the main job's times are missing."""
    import json

    import reports.distributions as distributions

    plans = distributions.plan_distributions(seeds=2, samples=4, names=["resync-translation", "active-linking"])
    assert distributions.time_left_text(tmp_path, plans, 2) is None
    for name, wall_s in (("resync-translation", 60.0), ("active-linking", 600.0)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "run.json").write_text(json.dumps({"status": "complete", "wall_s": wall_s}))
    seeds = plans["resync-translation"][0]
    for spec, status in zip(seeds.specs, ("complete", "interrupted")):
        folder = tmp_path / "distributions" / "resync-translation" / "seeds" / "runs" / spec.key
        folder.mkdir(parents=True)
        (folder / "run.json").write_text(json.dumps({"status": status}))
    # left: 1 + 4 resync runs at 60 s, 6 active-linking runs at 600 s: 3900 s, 2 at a time
    assert distributions.time_left_text(tmp_path, plans, 2) == (
        "1 of 12 runs done; about 0 h 32 min left (2 at a time, each run at its experiment's time in the main job)")
