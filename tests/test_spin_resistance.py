"""Where the tyres' spin resistance acts (SimulationParams.spin_resistance, issue 24's study):
at the contact patches (the model, tests/test_patch_spin.py), as MuJoCo's torsional friction at
each contact, or on the steering shafts (the earlier model, the drift budget's comparison)."""

from __future__ import annotations

import pytest

from model.arenas import FLOOR_TYPES
from model.params import DEFAULT_PARAMS, ParameterError
from model.scene import STEERING_SHAFTS, load_scene, spin_friction_torque_nm

SHAFTS = DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": "shafts"})
BEARINGS = DEFAULT_PARAMS.steering.shaft_bearing_friction_nm


def frictionloss(model, joint: str) -> float:
    return float(model.dof_frictionloss[model.joint(joint).dofadr[0]])


@pytest.mark.parametrize("floor", list(FLOOR_TYPES))
def test_on_the_shafts_the_steering_joints_carry_the_static_load_torque(floor):
    model = load_scene("open", floor, SHAFTS).model
    assert frictionloss(model, "steer_1") == pytest.approx(spin_friction_torque_nm(SHAFTS, FLOOR_TYPES[floor]))
    assert model.geom_friction[model.geom("floor").id][1] < 1e-4  # none at the contact


@pytest.mark.parametrize("floor", list(FLOOR_TYPES))
def test_at_the_contacts_the_floor_carries_the_spin_coefficient_and_the_shafts_their_bearings(floor):
    params = DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": "contact"})
    model = load_scene("rectangle", floor, params).model
    assert all(frictionloss(model, joint) == BEARINGS for joint in STEERING_SHAFTS)
    geom = model.geom("floor").id
    assert model.geom_friction[geom].tolist() == pytest.approx(list(FLOOR_TYPES[floor].friction))
    assert model.geom_condim[geom] == (6 if FLOOR_TYPES[floor].friction[2] > 0 else 4)
    assert model.geom_friction[model.geom("wall_south").id][1] < 1e-4  # the walls are not floor


def test_an_unknown_place_for_the_spin_resistance_is_refused():
    with pytest.raises(ParameterError, match="SimulationParams.spin_resistance: one of shafts, contact"):
        DEFAULT_PARAMS.with_changes(simulation={"spin_resistance": "wheels"})
    with pytest.raises(ParameterError, match="noslip_iterations"):
        DEFAULT_PARAMS.with_changes(simulation={"noslip_iterations": -1})
    with pytest.raises(ParameterError, match="shaft_bearing_friction_nm"):
        DEFAULT_PARAMS.with_changes(steering={"shaft_bearing_friction_nm": -0.001})
