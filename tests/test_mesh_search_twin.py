"""§8.4 on the twin: the mesh search maps the rectangle, then the robot retraces the nodes
without and with correction (shortened)."""

import csv
import json
import math

import pytest

from experiments.context import ExperimentContext
from experiments.registry import get_experiment, result_to_json
from model.arenas import RECT_X_M, RECT_Y_M
from model.params import DEFAULT_PARAMS
from navigation.mesh_search import OBJECT_IN_THE_WAY
from navigation.topomap import TopoMap


def surface_distance(arena, vertex) -> float:
    """The true distance (m) from a vertex (odometric frame, from the arena's start) to the nearest
    wall face or object of Ch 8's rooms (negative: beyond a wall)."""
    x, y = arena.start_pose[0] + vertex[0], arena.start_pose[1] + vertex[1]
    walls = min(RECT_X_M / 2 - abs(x), RECT_Y_M / 2 - abs(y))
    return min([walls] + [math.hypot(x - c.centre[0], y - c.centre[1]) - c.radius_m for c in arena.cylinders])


def assert_bumps_find_objects_in_the_way(context, m) -> None:
    """§8.4's loop: "A collision sets the flag to Object in the Way and the robot re-attaches to the
    previous node". Every collision while mapping is one contact, on the leg to a potential vertex
    that truly lies within the robot's radius plus the clearance of a surface, and it marked that
    vertex object in the way."""
    twin = context.twins[0]  # the mapping run's
    search = twin._host.behaviour.search
    reach = DEFAULT_PARAMS.chassis.body_diameter_m / 2 + m.clearance_m
    assert m.mapping_collisions == len(search.log.bumps)
    for bump in search.log.bumps:
        assert bump.phase == "vertex", bump  # not on the way between nodes, not a held bumper counted again
        assert surface_distance(twin.experimenter.arena, bump.vertex) < reach, bump
        statuses = {c.status for c in search.candidates.values() if (c.x_m, c.y_m) == bump.vertex}
        assert statuses == {OBJECT_IN_THE_WAY}, bump


@pytest.fixture(scope="module")
def rect(tmp_path_factory):
    out = tmp_path_factory.mktemp("mesh_rect")
    context = ExperimentContext(out_dir=out, seed=0, quick=True, rerun=False, progress=False)
    return out, get_experiment("mesh-search-rect").run(context), context


def test_the_search_of_the_rectangle_completes_and_finds_the_walls_it_bumps(rect):
    """At the present model seed 0 maps the rectangle without a collision (182 s). Under the
    earlier patch model it bumped once, at t = 60 s, driving from node 6 to the vertex (0.50, -1.44) m, 8.8 cm
    beyond the south wall (/work/notes/s6/ch8_collisions.md): the nodes 5 and 6 beside it stand
    34.5 cm from the wall, whose echoes come back inside the long mode's 40 cm minimum range
    (sensors.md): no echo, so the free-space test reads the module's reach and keeps the vertex.
    With the tyres' spin resistance on the shafts a diagonal sensor's echo at 36 cm, heard as the
    receiver opened, showed the wall; with the patches the base's heading had drifted 1.8 degrees
    and the robot 2.3 cm towards the wall, that reading fell to 31 cm and no echo came. The
    estimate was 5.5 cm off at the bump, under the 10 cm clearance: the loop found the wall by the
    collision, as §8.4's loop does, not by a positional error beyond the clearance."""
    out, m, context = rect
    assert m.complete and m.potential_left == 0
    assert_bumps_find_objects_in_the_way(context, m)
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
    out, m, _ = rect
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


def test_round_the_circle_the_search_passes_the_wide_passage_and_its_arms_cannot_meet(tmp_path):
    """§8.4 round the circular object (25 cm lattice, 5 cm clearance) from the bottom right. A
    node records what it fired at rest (an echo or, with none, the module's reach), not a value
    carried from elsewhere: so the search passes the 75 cm passage below the object and stops at
    the 63 cm side passages. The free-space test reads the ranges from the transducers' faces,
    19.4 cm out, so it keeps a vertex about the face's distance plus the 5 cm clearance from a
    surface a test beam meets (the nodes' nearest approach, 21.2 cm at seed 0, where the polygon
    between two beams lets one through nearer). And no reading could let the arms meet: with the
    start triangle pointing up, a strip of 25 cm triangles up a side passage needs its nodes in a
    band 1.5 spacings (37.5 cm) wide, so a loop of the search's lattice round the object keeps at
    most 10.9 cm from the surfaces, under the robot's 20 cm radius
    (benchmarks/mesh_search_readings.py sweeps the readings).

    Seed 0 at the present model completes in 128 s with no collision. Under the earlier patch
    model it bumped the object once, at 125 s, on the leg to a vertex 21.9 cm from it
    (/work/notes/s6/ch8_collisions.md): a collision while mapping is the loop finding a vertex in
    the way, and the test below holds every one to that."""
    context = ExperimentContext(out_dir=tmp_path, seed=0, quick=True, rerun=False, progress=False)
    m = get_experiment("mesh-search-circle").run(context)
    saved = TopoMap.load(tmp_path / "map_circle.json", arena="rectangle-circle")
    start_x = 0.88  # the arena's start, bottom right
    assert m.complete and m.nodes >= 15
    assert_bumps_find_objects_in_the_way(context, m)
    assert min(n.x_m for n in saved.nodes.values()) + start_x < -0.5  # across the bottom, past the object
    assert max(n.y_m for n in saved.nodes.values()) < 0.5  # and not up either side
    assert m.seam_links == 0  # so the arms never met
    assert m.loop_margin_m < DEFAULT_PARAMS.chassis.body_diameter_m / 2  # nor could they
