"""§8.4 on the twin: the mesh search maps the rectangle, then the robot retraces the nodes
without and with correction (shortened)."""

import csv
import json

import pytest

from experiments.context import ExperimentContext
from experiments.registry import get_experiment, result_to_json
from navigation.topomap import TopoMap


@pytest.fixture(scope="module")
def rect(tmp_path_factory):
    out = tmp_path_factory.mktemp("mesh_rect")
    context = ExperimentContext(out_dir=out, seed=0, quick=True, rerun=False, progress=False)
    return out, get_experiment("mesh-search-rect").run(context)


def test_the_search_of_the_rectangle_completes_without_collision(rect):
    out, m = rect
    assert m.complete and m.potential_left == 0
    assert m.mapping_collisions == 0  # the clearance keeps the robot off the walls
    # a 2.46 x 2.71 m rectangle at 50 cm spacing: a lattice of some 4 x 5 nodes, every edge
    # vertex beyond the clearance marked as an object in the way
    assert 12 <= m.nodes <= 30 and m.object_in_the_way >= 8
    saved = TopoMap.load(out / "map_rect.json", arena="rectangle")  # a valid mesh
    assert len(saved.nodes) == m.nodes
    # every node holds the magnetic field read there: about the Earth's 0.5 Oe
    assert all(n.field is not None and 0.4 < (n.field[0] ** 2 + n.field[1] ** 2) ** 0.5 < 0.6 for n in saved.nodes.values())
    json.dumps(result_to_json(m))


@pytest.mark.parametrize("key", ["without_correction", "with_correction"])
def test_navigation_on_the_searched_map_reports_every_visit(rect, key):
    out, m = rect
    n = getattr(m, key)
    assert set(vars(n)) == {"visits", "max_estimated_error_m", "max_estimated_angle_error_deg", "max_true_error_m",
                            "max_true_angle_error_deg", "collision_visit", "ended_by"}
    assert n.ended_by == "visits"
    assert n.visits == 3 and n.collision_visit is None
    assert n.max_true_error_m < 0.05  # three visits of the first nodes: the odometry is still good
    # the nodes hold the field read while mapping, so the magnetometer sees the chassis's angle:
    # a few degrees at most here (the stepper's magnets, the lab's distortion between positions)
    assert 0.0 < n.max_estimated_angle_error_deg < 5.0 and n.max_true_angle_error_deg < 3.0
    rows = list(csv.DictReader(open(out / f"visits_{key}.csv")))
    assert [int(r["visit"]) for r in rows] == [1, 2, 3]
    assert [int(r["node"]) for r in rows] == [0, 1, 2]  # the order of creation
    assert max(float(r["true_error_m"]) for r in rows) == pytest.approx(n.max_true_error_m)
    assert (out / "errors.png").stat().st_size > 10_000 and (out / "map_rect.png").stat().st_size > 10_000


def test_the_report_has_chapter_8(tmp_path):
    from cli.main import main

    assert main(["reproduce", "--out", str(tmp_path), "--chapter", "8", "--quick", "--quiet"]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Chapter 8: mapping and navigation on the twin" in report
    assert report.count("### §8.2 re-synchronising") == 3 and report.count("### §8.3 ") == 5
    assert report.count("### §8.4 exhaustive mesh search") == 2
    assert report.count("| with K_xy = K_theta = 0.5 | 3 |") >= 3  # the quick runs: 3 visits (mesh search, rect navigation)
    for image in ("mesh-search-rect/map_rect.png", "mesh-search-rect/errors.png", "behaviour-mapping-circle/map_circle.png",
                  "resync-both/corrections.png", "behaviour-navigation-rect/errors.png", "active-linking/active_linking.png"):
        assert f"]({image})" in report and (tmp_path / image).exists()


def test_round_the_circle_the_search_passes_the_wide_passage_and_not_the_narrow_ones(tmp_path):
    """§8.4 round the circular object (25 cm lattice, 5 cm clearance) from the bottom right. A
    node records what it fired at rest (an echo or, with none, the module's reach), not a value
    carried from elsewhere: so the search passes the 75 cm passage below the object and stops at
    the 63 cm side passages: the free-space test keeps a vertex about 22 cm (the transducers'
    17 cm and the 5 cm clearance) from a surface it faces, leaving about 31 cm for vertices below
    the object but 19 cm at the sides, less than a 25 cm triangle's height (21.7 cm)."""
    context = ExperimentContext(out_dir=tmp_path, seed=0, quick=True, rerun=False, progress=False)
    m = get_experiment("mesh-search-circle").run(context)
    saved = TopoMap.load(tmp_path / "map_circle.json", arena="rectangle-circle")
    start_x = 0.88  # the arena's start, bottom right
    assert m.complete and m.nodes >= 15 and m.mapping_collisions == 0
    assert min(n.x_m for n in saved.nodes.values()) + start_x < -0.5  # across the bottom, past the object
    assert max(n.y_m for n in saved.nodes.values()) < 0.5  # and not up either side
