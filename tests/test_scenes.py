"""Every scene loads and survives random motor torques (MuJoCo Menagerie's standard test)."""

import numpy as np
import pytest

from model.arenas import ARENAS, FLOOR_TYPES
from model.robot import ACTUATOR_LIMIT_FACTOR
from model.scene import load_scene
from tests.support import assert_no_warnings, bare_scene

import mujoco


def run_random_torques(scene, scale: float, seconds: float = 2.0, seed: int = 0):
    model, data = scene.model, scene.make_data()
    rng = np.random.default_rng(seed)
    low, high = model.actuator_ctrlrange.T * scale
    for step in range(int(seconds / model.opt.timestep)):
        if step % 20 == 0:
            data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data)
    return model, data


@pytest.mark.parametrize("floor", list(FLOOR_TYPES))
@pytest.mark.parametrize("arena", list(ARENAS))
def test_scene_runs_under_random_torques_without_warnings(arena, floor):
    _, data = run_random_torques(bare_scene(arena, floor), scale=1.0)
    assert_no_warnings(data)


@pytest.mark.parametrize("floor", list(FLOOR_TYPES))
def test_robot_stays_upright_under_random_torques_its_motors_can_give(floor):
    model, data = run_random_torques(bare_scene("open", floor), scale=1.0 / ACTUATOR_LIMIT_FACTOR)
    assert_no_warnings(data)
    chassis = model.body("chassis").id
    assert data.xmat[chassis].reshape(3, 3)[2, 2] > 0.99
    assert abs(data.xpos[chassis][2]) < 0.005


def test_home_keyframe_starts_at_rest_on_the_floor():
    scene = load_scene("open", "tile")
    model, data = scene.model, scene.make_data()
    for _ in range(300):
        mujoco.mj_step(model, data)
    assert_no_warnings(data)
    assert np.linalg.norm(data.qvel) < 1e-2
    # Wheels carry the weight with a sink of well under a tenth of a millimetre (deliberately stiff contact).
    assert data.ncon == 4
    assert min(c.dist for c in data.contact[: data.ncon]) > -1e-4


def test_unknown_arena_and_floor_are_clear_errors():
    from model.arenas import UnknownNameError

    with pytest.raises(UnknownNameError, match="known arenas: open, rectangle, rectangle-circle"):
        load_scene("kitchen")
    with pytest.raises(UnknownNameError, match="known floor types: smooth, tile, carpet"):
        load_scene("open", "ice")
