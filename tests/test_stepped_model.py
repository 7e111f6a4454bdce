"""The twin steps its scene without the robot's visual geoms (issue 26): the same dynamics as the
full scene, and rendering still shows the robot's visuals."""

import mujoco
import numpy as np
import pytest

from model.mjcf import VISUAL_GROUP
from model.scene import load_scene
from twin.render import render_frame
from twin.runtime import Twin, TwinConfig


def _replay(scene, torques) -> np.ndarray:
    data = scene.make_data()
    qpos = np.empty((len(torques), scene.model.nq))
    for i, row in enumerate(torques):
        data.ctrl[:] = row
        mujoco.mj_step(scene.model, data)
        qpos[i] = data.qpos
    return qpos


@pytest.mark.parametrize("arena", ["rectangle", "open"])
def test_the_stepped_model_has_the_full_models_dynamics(arena):
    full, stepped = load_scene(arena, "tile"), load_scene(arena, "tile", visuals=False)
    f, s = full.model, stepped.model
    assert (f.geom_group == VISUAL_GROUP).sum() > 50 and (s.geom_group == VISUAL_GROUP).sum() == 0
    assert s.ngeom == f.ngeom - (f.geom_group == VISUAL_GROUP).sum()
    for name in ("nq", "nv", "nu", "nbody", "njnt", "ntendon", "neq", "nsensor", "nsite"):
        assert getattr(s, name) == getattr(f, name), name
    for name in ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat", "dof_armature",
                 "dof_damping", "jnt_stiffness", "tendon_stiffness", "qpos0", "key_qpos", "actuator_ctrlrange"):
        np.testing.assert_array_equal(getattr(s, name), getattr(f, name), err_msg=name)
    rng = np.random.default_rng(4)
    low, high = f.actuator_ctrlrange.T
    torques = np.repeat(rng.uniform(low, high, (25, f.nu)) * 0.3, 20, axis=0)  # 0.5 s, new torques every 20 steps
    np.testing.assert_allclose(_replay(stepped, torques), _replay(full, torques), rtol=0, atol=1e-12)


def test_the_twin_steps_without_visuals_and_renders_with_them():
    twin = Twin(TwinConfig(arena="rectangle"))
    assert not twin._scene.visuals and (twin._model.geom_group == VISUAL_GROUP).sum() == 0
    assert (twin._scene.render_model.geom_group == VISUAL_GROUP).sum() > 50
    twin.run_for(0.05)
    full = load_scene("rectangle", "tile")
    data = full.make_data()
    data.qpos[:] = twin._data.qpos
    mujoco.mj_forward(full.model, data)
    for view in ("robot", "arena"):
        shown = render_frame(twin._scene, twin._data, width=160, height=120, view=view)
        expected = render_frame(full, data, width=160, height=120, view=view)
        assert np.array_equal(shown, expected), view
