"""§5.5.4 on the 2-D simulator: the maze is searched by coverage until the coverage tails off,
then A* takes the robot from the right side to the bottom left."""

import json

from experiments.suite.ch5_maze import DELTA_M, free_points, maze
from experiments.context import ExperimentContext
from experiments.registry import get_experiment, result_to_json


def test_the_maze_map_is_the_thesis_size():
    env = maze()
    w, h = env.size_m
    assert abs(w - 8.0) < 1e-9  # §5.5.4: 8 m wide
    assert len(free_points(env)) > 1000


def test_the_maze_is_searched_and_navigated(tmp_path):
    context = ExperimentContext(out_dir=tmp_path, seed=0, quick=True, rerun=False, progress=False)
    metrics = get_experiment("ch5-maze").run(context)
    assert metrics.map_complete
    # the search reached the far end: the nodes span all four corridors of the serpentine
    assert metrics.free_space_within_2_delta > 0.8
    assert metrics.nodes > 8.0 * 6.0 / (4 * DELTA_M)  # more than a single corridor's worth
    nav = metrics.navigation
    assert nav.returned_to_the_right_side and nav.start_xy_m[0] > 6.0
    assert nav.reached_goal and nav.final_distance_to_goal_m < DELTA_M
    assert nav.goal_xy_m[0] < 2.0 and nav.goal_xy_m[1] < 2.0
    assert nav.collisions == 0
    assert nav.path_length_m > 10.0  # it followed the corridors: the straight line is about 6 m
    assert (tmp_path / "maze.png").stat().st_size > 10_000
    json.dumps(result_to_json(metrics))


def test_the_report_has_the_simulation_chapters(tmp_path):
    from cli.main import main

    assert main(["reproduce", "--out", str(tmp_path), "--chapter", "4", "--chapter", "5", "--quick", "--quiet"]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Chapter 4: the growing cell structure" in report and "## Chapter 5: the thesis's simulations" in report
    assert report.count("### §5.5.") == 4 and "### The same mapping run on the 2-D simulator and on the twin" in report
    assert "## Chapter 7" not in report  # only the chapters asked for
    assert "| robot memory 400 |" in report
    assert "reached:" in report
    for image in ("ch4-gcs/gcs.png", "ch5-maze/maze.png", "ch5-basic-map/growth.png", "ch5-navigation/navigation.png",
                  "compare-2d-twin/compare.png"):
        assert f"]({image})" in report and (tmp_path / image).exists()
