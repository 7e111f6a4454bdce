"""The environments: dm_env's own test mixin on both tasks, Gymnasium's env checker on both
registered ids, seeded episodes that repeat, observations that carry only the robot's own
information, and a hand-written controller that reaches the goal."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from absl.testing import absltest
from dm_env import test_utils
from gymnasium.utils.env_checker import check_env

import envs.gym  # noqa: F401  (registers the ids)
from envs.dm import ROBOT_OBSERVATIONS, SynchroDriveEnv
from envs.tasks import GOAL_RADIUS_M, Score


class TestReachGoalWithDmEnvsMixin(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own checks: specs, reset, steps, the episode's end and restart."""

    def make_object_under_test(self):
        return SynchroDriveEnv("reach_goal", seed=0)


class TestExploreWithDmEnvsMixin(test_utils.EnvironmentTestMixin, absltest.TestCase):
    def make_object_under_test(self):
        return SynchroDriveEnv("explore", seed=0)


@pytest.mark.parametrize("env_id", sorted(envs.gym.IDS))
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # the actions are in SI units, by design
def test_gymnasium_checker_passes(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8 and frame.std() > 5.0


@pytest.mark.parametrize("env_id", sorted(envs.gym.NORMALIZED_IDS))
@pytest.mark.filterwarnings("error")  # with actions in [-1, 1] the checker has nothing to warn of
def test_gymnasium_checker_passes_the_normalized_ids_without_a_warning(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    assert env.action_space.low.tolist() == [-1.0] * 3 and env.action_space.high.tolist() == [1.0] * 3


def test_a_normalized_action_spans_the_si_range():
    si = gymnasium.make("SynchroDrive/ReachGoal-v0").unwrapped
    normalized = gymnasium.make("SynchroDrive/ReachGoalNormalized-v0").unwrapped
    np.testing.assert_allclose(normalized.si_action([1, 1, 1]), si.action_space.high, rtol=1e-6)
    np.testing.assert_allclose(normalized.si_action([-1, -1, -1]), si.action_space.low, rtol=1e-6)
    np.testing.assert_allclose(normalized.si_action([0, 0, 0]), [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(normalized.si_action([0.5, 0, 0]), [0.15, 0, 0])


@pytest.mark.parametrize("env_id", sorted(envs.gym.IDS) + sorted(envs.gym.NORMALIZED_IDS))
def test_each_id_has_its_episode_length(env_id):
    task = (envs.gym.IDS | envs.gym.NORMALIZED_IDS)[env_id]
    from envs.tasks import TASKS
    from envs.dm import CONTROL_PERIOD_S

    assert gymnasium.spec(env_id).max_episode_steps == round(TASKS[task].time_limit_s / CONTROL_PERIOD_S)


def test_the_docstring_tables_name_every_action_and_observation():
    doc = envs.gym.__doc__
    env = gymnasium.make("SynchroDrive/ReachGoal-v0").unwrapped
    lines = doc.splitlines()
    for name, space in env.observation_space.spaces.items():
        assert any(f"``{name}``" in line and str(space.shape) in line for line in lines), name
    for index in range(env.action_space.shape[0]):
        assert any(line.startswith(f"{index}    ") for line in lines), index
    for env_id in envs.gym.IDS | envs.gym.NORMALIZED_IDS:
        assert f"``{env_id}``" in doc


def test_a_step_after_the_episode_ended_asks_for_a_reset():
    env = gymnasium.make("SynchroDrive/ReachGoal-v0").unwrapped
    with pytest.raises(gymnasium.error.ResetNeeded, match="call reset"):
        env.step(env.action_space.sample())  # before the first reset
    env.reset(seed=0)
    env._env.task.score = lambda truth_xy, new_bumps: Score(0.0, True)  # the task ends the episode now
    *_, terminated, truncated, _ = env.step(np.zeros(3, dtype=np.float32))
    assert terminated and not truncated
    with pytest.raises(gymnasium.error.ResetNeeded, match="call reset"):
        env.step(np.zeros(3, dtype=np.float32))
    env.reset(seed=0)
    env.step(np.zeros(3, dtype=np.float32))  # a new episode steps again


def test_a_seed_repeats_its_episode_and_another_differs():
    def episode(seed):
        env = gymnasium.make("SynchroDrive/ReachGoal-v0")
        obs, _ = env.reset(seed=seed)
        out = [obs["goal_m"].copy()]
        for _ in range(6):
            obs, *_ = env.step(np.array([0.15, 0.5, 0.3], dtype=np.float32))
            out.append(np.concatenate([obs["odometry"], obs["sonar_ranges_m"]]))
        return out

    a, b, c = episode(3), episode(3), episode(4)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])  # another seed, another goal


@pytest.mark.parametrize("task", ["explore", "reach_goal"])
def test_observations_are_the_robots_own(task):
    env = SynchroDriveEnv(task, seed=0)
    assert set(env.observation_spec()) == set(ROBOT_OBSERVATIONS) | set(env.task.observation_shapes())
    step = env.reset()
    for _ in range(8):
        step = env.step([0.2, 0.0, 0.5])
    o = step.observation
    assert o["odometry"][0] > 0.2  # it drove
    assert abs(o["head_angle_rad"][0] - 0.5) < math.radians(0.75)  # the head went where it was sent
    assert o["sonar_valid"].sum() > 0 and 0.4 < np.hypot(*o["magnetometer_oe"]) < 0.6  # the sensors read
    # The experimenter moves the robot 30 cm and turns it 40 degrees, unseen by its encoders,
    # before its sensors read again: what the robot's computer has is unchanged, so is every
    # observation; an observation drawn from the truth would move with it.
    before = {name: value.copy() for name, value in env._observation().items()}
    truth = (*env.twin.experimenter.truth.xy, env.twin.experimenter.truth.yaw)
    env.twin.experimenter.displace_robot(0.2, -0.22, math.radians(40))
    assert np.hypot(env.twin.experimenter.truth.xy[0] - truth[0], env.twin.experimenter.truth.xy[1] - truth[1]) > 0.29
    after = env._observation()
    assert set(after) == set(before) and all(np.array_equal(after[name], before[name]) for name in before)


def test_a_hand_written_controller_reaches_the_goal():
    env = SynchroDriveEnv("reach_goal", seed=0)
    step, total = env.reset(), 0.0
    while not step.last():
        x, y, theta = step.observation["odometry"]
        dx, dy = step.observation["goal_m"] - (x, y)
        step = env.step([min(0.2, 0.8 * math.hypot(dx, dy)), math.atan2(dy, dx) - theta, 0.0])
        total += step.reward
    goal = env.task.goal
    assert step.discount == 0.0 and np.hypot(*(env.twin.experimenter.truth.xy - goal)) <= GOAL_RADIUS_M and total > 1.0


def test_a_bad_action_or_task_is_a_clear_error():
    with pytest.raises(ValueError, match="known tasks: reach_goal, explore"):
        SynchroDriveEnv("fly")
    env = SynchroDriveEnv("explore")
    env.reset()
    with pytest.raises(ValueError, match="three finite numbers"):
        env.step([float("nan"), 0.0, 0.0])
