"""Each arena surface meets only the robot geoms that can reach it (model/mjcf.py's contact bits,
issue 26): the filter removes no contact that occurs, and the bumper ring shields the rest of the
robot from the surfaces that meet only the ring."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from model.arenas import ARENAS, SHIELDED_MIN_HEIGHT_M, SHIELDED_MIN_RADIUS_M, get_arena
from model.mjcf import BUMPER_CONTACT, HULL_CONTACT, TYRE_CONTACT
from model.scene import load_scene
from twin.api import wheel_counts
from twin.runtime import Twin, TwinConfig

# Per arena: a start pose (x, y, yaw) a short drive from a wall or object, the wheels' heading
# on the chassis for that drive (degrees) and its length (m): the drive ends against it.
SCENARIOS = {
    "open": ((0.0, 0.0, 0.0), 30.0, 0.3),
    "rectangle": ((0.9, 0.0, 0.0), 0.0, 0.4),  # the east wall's inner face is 1.23 m out
    "rectangle-circle": ((0.95, 0.0, math.pi), 0.0, 0.3),  # the 0.6 m object ahead
    "objects": ((1.15, 0.0, 0.0), 0.0, 0.3),  # the spur's end face, its two exposed edges
}


def every_pair(model: mujoco.MjModel) -> None:
    """The model as if every arena surface met every collision geom (no filter)."""
    everything = TYRE_CONTACT | BUMPER_CONTACT | HULL_CONTACT
    model.geom_conaffinity[model.geom_bodyid == 0] = everything
    model.body_conaffinity[0] = everything


def _drive(arena: str, unfiltered: bool) -> tuple[set[tuple[str, str]], np.ndarray]:
    """The contact pairs seen over the arena's scenario (steer, drive, steer while driving), and
    the state at its end."""
    pose, heading_deg, length_m = SCENARIOS[arena]
    scene = load_scene(dataclasses.replace(get_arena(arena), start_pose=pose), "tile", visuals=False)
    if unfiltered:
        every_pair(scene.model)
    twin = Twin(TwinConfig(arena=arena), scene=scene)
    model, data, h = twin._model, twin._data, twin._model.opt.timestep
    pairs: set[tuple[str, str]] = set()

    def run(seconds: float) -> None:
        for _ in range(round(seconds / h)):  # every step: a bump lasts a few
            twin.run_for(h)
            pairs.update((model.geom(c.geom1).name, model.geom(c.geom2).name) for c in data.contact[:data.ncon])

    twin._steering.move_to(wheel_counts(twin, heading_deg + 20.0))
    run(0.6)
    twin._steering.move_to(wheel_counts(twin, heading_deg))
    run(0.6)
    twin._drive.trapezoidal_move(round(length_m * twin.params.odometry.counts_per_m), 4, 5)
    run(1.5)
    twin._steering.move_to(wheel_counts(twin, heading_deg - 10.0))
    run(1.5)
    return pairs, np.concatenate([data.qpos, data.qvel])


@pytest.mark.parametrize("arena", list(ARENAS))
def test_the_filter_removes_no_contact_that_occurs(arena):
    filtered, state = _drive(arena, unfiltered=False)
    everything, unfiltered_state = _drive(arena, unfiltered=True)
    assert filtered == everything
    assert {"wheel_contact_1", "wheel_contact_2", "wheel_contact_3", "odometry_contact"} <= {b for _, b in filtered}
    if arena != "open":
        assert any(b.startswith("bumper_") for _, b in filtered), "the drive should end against the arena"
    assert np.array_equal(state.view(np.uint64), unfiltered_state.view(np.uint64))


def _horizontal_support(model: mujoco.MjModel, data: mujoco.MjData, geom: int, u: np.ndarray) -> float:
    """How far geom reaches along the horizontal direction ``u`` from the chassis's axis."""
    centre = data.geom_xpos[geom] - data.xpos[model.body("chassis").id]
    axes, size = data.geom_xmat[geom].reshape(3, 3), model.geom_size[geom]
    kind = model.geom_type[geom]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return float(centre @ u + np.abs(axes.T @ u) @ size)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        along = abs(float(axes[:, 2] @ u))
        return float(centre @ u + size[0] * math.sqrt(max(0.0, 1.0 - along ** 2)) + size[1] * along)
    return float(centre @ u + size[0])  # a sphere


def test_the_bumper_ring_shields_the_rest_of_the_robot():
    """A surface that meets only the bumpers (a flat face, or a round object of at least
    SHIELDED_MIN_RADIUS_M) must be unable to reach any other part first: in every horizontal
    direction every other collision geom lies inside the ring by more than such a surface can bulge
    into the widest gap between two bumpers, and the surface covers the ring's height."""
    scene = load_scene("open", "tile", visuals=False)
    model, data = scene.model, scene.make_data()
    robot = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
    bumpers = [g for g in robot if model.geom_contype[g] & BUMPER_CONTACT]
    tyres = [g for g in robot if model.geom_contype[g] & TYRE_CONTACT]
    assert len(bumpers) == 8 and len(tyres) == 4
    head = model.body("head").id
    on_head = [g for g in robot if g not in bumpers and g not in tyres and model.geom_bodyid[g] == head]
    below = [g for g in robot if g not in bumpers and g not in on_head]  # the chassis's parts and the tyres
    assert len(on_head) >= 9 and len(below) >= 10  # the head's disk and sonar housings; plates, batteries, tyres
    directions = [np.array([math.cos(a), math.sin(a), 0.0]) for a in np.linspace(0, 2 * math.pi, 720, endpoint=False)]
    ring = np.array([max(_horizontal_support(model, data, b, u) for b in bumpers) for u in directions])

    chassis = model.body("chassis").id
    corners = []
    for b in bumpers:
        centre, axes = data.geom_xpos[b] - data.xpos[chassis], data.geom_xmat[b].reshape(3, 3)
        signs = np.array([[sx, sy, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
        corners.append(centre[:2] + (signs * model.geom_size[b]) @ axes.T[:, :2])
    offsets = [data.geom_xpos[b] - data.xpos[chassis] for b in bumpers]
    angles = [math.atan2(v[1], v[0]) for v in offsets]
    order = np.argsort(angles)
    gap = max(min(np.linalg.norm(p - q) for p in corners[i] for q in corners[j])
              for i, j in zip(order, np.roll(order, -1)))
    bulge = SHIELDED_MIN_RADIUS_M - math.sqrt(SHIELDED_MIN_RADIUS_M ** 2 - (gap / 2) ** 2)
    assert 0.02 < gap < 2 * SHIELDED_MIN_RADIUS_M
    for g in on_head:  # turn with the ring
        reach = np.array([_horizontal_support(model, data, g, u) for u in directions])
        assert np.all(reach + bulge < ring), model.geom(g).name
    for g in below:  # the head turns over them: any direction of the ring
        assert max(_horizontal_support(model, data, g, u) for u in directions) + bulge < ring.min(), model.geom(g).name
    top_of_ring = max(data.geom_xpos[b][2] + model.geom_size[b][2] for b in bumpers)
    assert SHIELDED_MIN_HEIGHT_M >= top_of_ring
