"""The dm_env view (``wallbench.dm_env``): dm_env's own contract tests
(``dm_env.test_utils.EnvironmentTestMixin``) on a dict and on the flat observation mode, specs
that follow the Gymnasium spaces, and the step types and discounts at the ends of episodes
(success: discount 0; the step limit: discount 1). Skipped where dm-env (or dm-tree, which its
test utilities need) is not installed."""

from __future__ import annotations

import math
import unittest

import gymnasium as gym
import numpy as np
import pytest

dm_env = pytest.importorskip("dm_env", reason="dm-env is not installed (pip install 'wallbench[dm]')")
test_utils = pytest.importorskip(
    "dm_env.test_utils", reason="dm_env.test_utils needs dm-tree (pip install dm-tree), which the dev extra brings"
)
from absl.testing import absltest  # noqa: E402  (absl-py comes with dm-env)
from conftest import put_object  # noqa: E402
from dm_env import specs  # noqa: E402

from wallbench.dm_env import make  # noqa: E402
from wallbench.registry import task_table  # noqa: E402

TASK = "PickPlaceCup"
GYM_ID = next(row["gym_id"] for row in task_table() if row["task"] == TASK)
SMALL = {"image_size": 32, "cameras": ("face_view", "left_wrist_view")}


class _Contract(test_utils.EnvironmentTestMixin):
    """dm_env's checks: reset gives FIRST, a fresh env's step gives FIRST, steps conform to the specs,
    FIRST comes only after LAST. Episodes of 5 steps, so that 12 actions cross two episode ends."""

    kwargs: dict = {}

    def make_object_under_test(self):
        return make(TASK, seed=0, control_mode="ee_delta", max_episode_steps=5, **self.kwargs)

    def make_action_sequence(self):
        rng = np.random.default_rng(0)
        spec = self.environment.action_spec()
        for _ in range(12):
            yield (rng.uniform(-1, 1, spec.shape) * 0.1).clip(spec.minimum, spec.maximum).astype(spec.dtype)


class DictObservationContract(_Contract, absltest.TestCase):
    kwargs = {"obs_mode": "rgb+state+privileged", **SMALL}


class FlatObservationContract(_Contract, unittest.TestCase):
    kwargs = {"obs_mode": "flat"}


def test_specs_follow_the_gymnasium_spaces():
    env = make(GYM_ID, obs_mode="rgb+state+privileged", **SMALL)  # a gym id works as well as a task id
    space = env.gym_env.observation_space
    spec = env.observation_spec()
    assert set(spec) == set(space.spaces)
    assert isinstance(spec["instruction"], specs.StringArray) and spec["instruction"].shape == ()
    for key in ("proprio_ee", "proprio_joint", "privileged"):
        assert type(spec[key]) is specs.Array  # unbounded
        assert (spec[key].shape, spec[key].dtype) == (space[key].shape, space[key].dtype)
    for cam, image in spec["images"].items():
        assert isinstance(image, specs.BoundedArray) and image.shape == (32, 32, 3) and image.dtype == np.uint8
        assert image.minimum.min() == 0 and image.maximum.max() == 255 and image.name == f"images/{cam}"
    action = env.action_spec()
    assert isinstance(action, specs.BoundedArray) and action.shape == env.gym_env.action_space.shape
    assert np.array_equal(action.minimum, env.gym_env.action_space.low)
    timestep = env.reset()
    spec["instruction"].validate(timestep.observation["instruction"])
    assert isinstance(timestep.observation["instruction"], str)
    assert timestep.observation["instruction"] == env.last_info["instruction"]
    env.close()
    flat = make(TASK, obs_mode="flat")
    assert type(flat.observation_spec()) is specs.Array and flat.observation_spec().dtype == np.float32
    assert flat.observation_spec().shape == flat.gym_env.observation_space.shape
    flat.close()


def test_same_seed_same_episodes_as_gymnasium():
    env = make(TASK, seed=5, obs_mode="state")
    reference = gym.make(GYM_ID, obs_mode="state")
    first, _ = reference.reset(seed=5)
    second, _ = reference.reset()
    for expected in (first, second):
        timestep = env.reset()
        assert timestep.observation["instruction"] == expected["instruction"]
        assert np.array_equal(timestep.observation["proprio_joint"], expected["proprio_joint"])
    env.close()
    reference.close()


def test_the_step_limit_is_last_with_discount_one_then_a_new_episode():
    env = make(TASK, seed=1, obs_mode="state", control_mode="ee_delta", max_episode_steps=3)
    zero = np.zeros(env.action_spec().shape, np.float32)
    assert env.step(zero).first()  # before any reset: the first episode begins
    steps = [env.step(zero) for _ in range(3)]
    assert [s.step_type for s in steps] == [dm_env.StepType.MID, dm_env.StepType.MID, dm_env.StepType.LAST]
    assert steps[-1].discount == 1.0 and all(s.discount == 1.0 for s in steps)
    assert not env.last_info["success"]
    again = env.step(zero)
    assert again.first() and again.reward is None and again.discount is None
    env.close()


def test_success_is_last_with_discount_zero():
    """Set the task's end state (the cup upright on the centred plate, handle right) and hold still."""
    env = make(TASK, seed=0, obs_mode="state", control_mode="ee_delta")
    env.reset()
    base = env.gym_env.unwrapped
    centre = base.sim.anchors["table_center"]
    plate, cup = base.sim.entity("plate").geometry, base.sim.entity("cup").geometry
    put_object(base, "plate", centre + [0, 0, plate.half_height])
    put_object(base, "cup", centre + [0, 0, 2 * plate.half_height + cup.half_height + 0.0005], yaw=-math.pi / 2)
    zero = np.zeros(env.action_spec().shape, np.float32)
    for _ in range(100):
        timestep = env.step(zero)
        if timestep.last():
            break
    assert timestep.last() and timestep.discount == 0.0
    assert env.last_info["success"] and env.last_info["progress"] == 1.0
    assert env.step(zero).first()
    env.close()
