"""The README's result tables are rendered from the committed results/summary.json
(reports/readme.py); a table edited by hand, or a summary committed without its tables, fails here."""

import copy
import json

import pytest

from calibration.bands import read_bands
from experiments.suite import turn_test
from reports import readme


@pytest.fixture(scope="module")
def summary():
    return json.loads(readme.SUMMARY.read_text())


@pytest.fixture(scope="module")
def full():
    return json.loads(readme.DISTRIBUTIONS.read_text()) if readme.DISTRIBUTIONS.exists() else None


@pytest.fixture(scope="module")
def bands():
    return read_bands(readme.BANDS)


def test_the_readmes_tables_are_what_the_summary_renders(summary, full, bands):
    text = readme.README.read_text()
    names = [m["name"] for m in readme.BLOCK.finditer(text)]
    assert set(names) == set(readme.TABLES), "every renderer has its table in the README and no other"
    assert readme.differing_tables(text, summary, full, bands) == []


def test_the_check_sees_a_changed_figure(summary, full, bands):
    """A different run (one figure changed) renders a different table: the check would fail."""
    changed = copy.deepcopy(summary)
    changed["experiments"]["step-response"]["cases.1.overshoot_pct"] += 1.0
    assert readme.differing_tables(readme.README.read_text(), changed, full, bands) == ["chapter-7"]


def test_the_summary_is_from_a_full_run_of_every_chapter(summary):
    from experiments.registry import SUITE

    assert summary["run"]["quick"] is False and summary["run"]["seed"] == 0
    assert set(summary["experiments"]) == set(SUITE.names())
    assert summary["provenance"]["git_commit"] and summary["calibration"]


def test_an_unknown_table_is_an_error():
    with pytest.raises(KeyError, match="no renderer knows"):
        readme.render("<!-- table: nonsense -->\n<!-- end table -->", {"experiments": {}})


def test_the_check_command_exits_1_on_a_stale_readme(tmp_path):
    stale = tmp_path / "README.md"
    stale.write_text(readme.README.read_text().replace("<!-- end table -->", "| stale |\n<!-- end table -->", 1))
    assert readme.main(["--check", "--readme", str(stale)]) == 1
    assert readme.main(["--readme", str(stale)]) == 0  # rewritten from the summary
    assert readme.main(["--check", "--readme", str(stale)]) == 0


def test_the_distribution_table_shows_full_s_figures_and_says_when_they_are_missing(summary):
    """Without `--full`'s file the table says so; with it, where it came from, each shown
    figure's median and spread (cm for distances), and the parameter that moves it."""
    assert "`twin reproduce --full` writes it" in "\n".join(readme.chapter_8_distributions_table(readme.Figures(summary)))
    figure = {"seed_0": 0.05, "median": 0.04, "q25": 0.03, "q75": 0.06, "min": 0.01, "max": 0.09,
              "moved_most_by": "tyre_friction", "rho": -0.71}
    full = {"written_utc": "2026-12-16T23:00:00+00:00", "provenance": {"git_commit": "0123456789abcdef", "git_dirty": False},
            "run": {"seeds": 16, "hypercube_samples": 12, "jobs": 2, "runs": 28, "runs_wall_s": 10860.0,
                    "runs_commits": ["fedcba9876"]},
            "distributions": {"resync-both": {
                "seeded_runs": 16, "seeded_complete": 15, "hypercube_runs": 12, "hypercube_complete": 12,
                "figures": {"final_true_error_m": figure, "visits_to_settle": dict(figure, moved_most_by=None, rho=0.0),
                            "not_shown": figure},
                "collisions": {"without_correction.collision_visit": {"runs_with": 3, "runs": 15, "seed_0": None,
                                                                      "median": 40.0, "min": 12, "max": 51}}}}}
    lines = readme.chapter_8_distributions_table(readme.Figures(summary, full))
    assert lines[0].startswith("From `twin reproduce --full` at commit 0123456789, 2026-12-16: 16 seeds")
    assert ("28 runs (made at fedcba9876) whose own clocks add up to 3 h 01 min, about 1 h 30 min with 2 at a time"
            in lines[0])
    rows = lines[4:]
    assert rows == ["| resync-both (15/16 seeds, 12/12 points) | final_true_error_m | 5.0 cm | 4.0 cm | 3.0 cm to 6.0 cm "
                    "| 1.0 cm to 9.0 cm | `tyre_friction` (-0.71) |",
                    "|  | visits_to_settle | 0.05 | 0.04 | 0.03 to 0.06 | 0.01 to 0.09 | none (constant over the hypercube) |",
                    "|  | without_correction.collision_visit | none | a collision in 3 of 15 runs, at visit 40 (median; "
                    "12 to 51) | - | - | - |"]


def _turn_summary(motor_turned_deg: float, case_yaw_deg: float, off_yaw_deg: float = 1.0) -> dict:
    """A summary's turn-test figures (the loop off, at the model's and at a creeping contact's
    impedance, and cases 1, 2, 3 on each floor)."""
    figures = {"turn_deg": 180.0, "backlash_deg": 1.0}
    for floor in turn_test.FLOORS:
        run = {"frame_yaw_deg": off_yaw_deg, "odometry_counts": 5,
               "steering_turned_deg": 180.0 if floor != "carpet" else 24.0}
        figures.update({f"loop_off.{floor}.{k}": v for k, v in dict(run, peak_patch_torque_nm=0.5,
                                                                      lateral_grip_nm=3.5).items()})
        figures[f"creeping.{floor}.frame_yaw_deg"] = 1.2
        for case in "123":
            figures.update({f"cases.{floor}.{case}.{k}": v for k, v in dict(
                run, frame_yaw_deg=case_yaw_deg, max_abs_error_counts=4, dead_band_counts=67.0,
                drive_motor_turned_deg=motor_turned_deg).items()})
    return {"experiments": {"turn-test": figures}}


def _turn_rows(summary: dict) -> list[tuple[str, str, str]]:
    """The turn test's rows beside the thesis (its declared comparisons), worded from ``summary``."""
    return [row for _, row in readme.experiment_rows(readme.Figures(summary), "turn-test")]


def test_the_turn_tests_rows_say_what_the_figures_say():
    """The loop-off row and the cases' row; their verdicts follow the figures: the carpet's short
    turn is named, a motor that turns beyond the play and a frame that yaws otherwise than
    unpowered change the words."""
    off, on = _turn_rows(_turn_summary(0.01, 1.0))
    assert off[0] == "7.2b turn test, drive loop off" and "frame yaw 1.00 / 1.00 / 1.00 degrees" in off[2]
    assert "on carpet the wheels turn only 24 of 180 degrees" in off[2] and "tile the wheels" not in off[2]
    assert "no case moves the motor" in on[2] and "(**alike**)" in on[2]
    moved = _turn_rows(_turn_summary(5.0, 0.5))[1][2]
    assert "a case moves the motor" in moved and "**alike**" not in moved
    assert "the tyres' grip of 3.5 / 3.5 / 3.5 N m" in off[2] and "(**differs**" not in off[2]
    held = _turn_rows(_turn_summary(0.01, 0.02, off_yaw_deg=0.02))[0][2]
    assert "would turn it 1.20 / 1.20 / 1.20 degrees" in held and "(**differs**: the grip holds the frame)" in held


def test_the_report_and_the_readme_word_the_model_table_once(summary):
    """The report's model table is the README's, line for line (reports/model_table.py), and it
    reads the thesis's gears from model/thesis.py."""
    from model import thesis
    from model.params import DEFAULT_PARAMS
    from reports.front_matter import opening_section

    table = readme.model_table(readme.Figures(summary))
    report = opening_section(summary["model"], DEFAULT_PARAMS)
    start = report.index(table[0])
    assert report[start:start + len(table)] == table
    gears = next(line for line in table if line.startswith("| steering gear"))
    assert f"{thesis.STEERING_GEAR_RATIO:g}:1, {thesis.HEAD_GEAR_RATIO:g}:1 (§6.3)" in gears


def test_a_renamed_result_field_fails_the_readme_at_once(summary, monkeypatch):
    """The tables read figures by path, each checked against the experiment's result type
    (experiments.figures.check_figure_path): a field renamed in the code fails the render now,
    though the committed summary still holds the old name."""
    import dataclasses

    from experiments.figures import FigurePathError, check_figure_path
    from experiments.registry import SUITE

    curvature = SUITE["curvature"]
    fields = [(f.name if f.name != "curvature_deg_per_m" else "curvature_per_m", f.type) for f in
              dataclasses.fields(curvature.result_type)]
    renamed = dataclasses.make_dataclass("CurvatureResult", fields)
    monkeypatch.setitem(SUITE._experiments, "curvature", dataclasses.replace(curvature, result_type=renamed))
    with pytest.raises(FigurePathError, match="has no figure 'curvature_deg_per_m'"):
        readme.chapter_7_table(readme.Figures(summary))
    check_figure_path(SUITE["turn-test"].result_type, "loop_off.tile.frame_yaw_deg")  # dict keys, nested fields
    check_figure_path(SUITE["drift-budget-triangle"].result_type, "runs.triangle: all causes.position_error_per_m")
    with pytest.raises(FigurePathError):
        check_figure_path(SUITE["turn-test"].result_type, "loop_off.tile.no_such_figure")


def _unflattened(figures: dict) -> dict:
    """A summary block's dotted paths as the nested JSON of a metrics file."""
    nested: dict = {}
    for path, value in figures.items():
        *parents, leaf = path.split(".")
        node = nested
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return nested


def test_the_report_and_the_readme_word_design_calibration_and_the_side_by_side_once(summary):
    """The design, calibration and 2-D-beside-twin tables of the README stand line for line in the
    report's sections: each is worded once (controllers.design.comparison_rows,
    calibration.targets.comparison_row, the experiment's SideBySide declaration)."""
    from calibration.targets import TargetResult, summary_entry
    from experiments.registry import SUITE, result_from_json
    from reports.chapters import calibration_check_section
    from reports.front_matter import design_section

    def inside(table: list[str], section: list[str]) -> bool:
        start = section.index(table[0])
        return section[start:start + len(table)] == table

    f = readme.Figures(summary)
    assert inside(readme.design_table(f), design_section(summary["design"], "root_locus.png"))

    results = [TargetResult("step: overshoot", 24.0, 25.5, "%", 0.1, True),
               TargetResult("sonar: minimum range", 0.4, 0.5, "m", 0.05, False)]
    table = readme.calibration_table(readme.Figures({"calibration": {r.name: summary_entry(r) for r in results}}))
    assert table[2:] == ["| step: overshoot | 24 % | 25.5 % | met |",
                         "| sonar: minimum range | 0.4 m | 0.5 m | **not met** (predicted) |"]
    assert inside(table, calibration_check_section(results, {}))

    experiment = SUITE["compare-2d-twin"]
    result = result_from_json(experiment.result_type, _unflattened(summary["experiments"]["compare-2d-twin"]))
    table = readme.TABLES["compare-2d-twin"](f)
    assert table[0] == "| after the same 240 s | 2-D simulator | 3-D twin |"
    assert experiment.section(result)[:len(table)] == table
