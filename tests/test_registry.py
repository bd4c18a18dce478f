"""Registry conformance: every card registers, builds and passes Gymnasium's env checker."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from conftest import GYM_IDS, TASKS
from gymnasium.utils.env_checker import check_env

from wallbench.errors import UnknownTaskError, VariantError


def test_every_card_is_registered():
    assert TASKS, "no task cards found"
    for gym_id in GYM_IDS:
        assert gym_id in gym.registry
        spec = gym.spec(gym_id)
        assert spec.max_episode_steps and spec.max_episode_steps > 0


@pytest.mark.parametrize("gym_id", GYM_IDS)
@pytest.mark.parametrize("split", ["id", "ood"])
def test_check_env_state(gym_id, split):
    env = gym.make(gym_id, split=split, obs_mode="state")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the checker's advice on unbounded/normalised Boxes
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("gym_id", GYM_IDS)
def test_check_env_rgb_with_render(gym_id):
    env = gym.make(gym_id, obs_mode="rgb+state", render_mode="rgb_array", image_size=64)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.std() > 1.0
    env.close()


@pytest.mark.parametrize("mode", ["joint_pos", "ee_delta", "ee_pose"])
def test_control_modes_make_and_step(mode):
    env = gym.make(GYM_IDS[0], obs_mode="state", control_mode=mode)
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == ((22,) if mode == "joint_pos" else (20,))
    action = {"joint_pos": obs["proprio_joint"], "ee_pose": obs["proprio_ee"], "ee_delta": np.zeros(20)}[mode]
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(action)
    assert not terminated and info["progress"] == 0.0
    env.close()


def test_time_limit_comes_from_the_card():
    from wallbench.engine.spec import load_task

    for task, gym_id in zip(TASKS, GYM_IDS):
        assert gym.spec(gym_id).max_episode_steps == load_task(task).max_episode_steps


def test_unknown_task_id_is_a_clear_error():
    with pytest.raises(gym.error.Error):
        gym.make("wallbench/NoSuchTask-v0")
    from wallbench.env import WallbenchEnv

    with pytest.raises(UnknownTaskError, match="unknown task 'NoSuchTask'; known tasks: .*PickPlaceCup"):
        WallbenchEnv("NoSuchTask")


def test_bad_split_and_axis_are_clear_errors():
    with pytest.raises(VariantError, match="unknown split 'test'; splits are id, ood"):
        gym.make(GYM_IDS[0], split="test")
    with pytest.raises(VariantError, match="OOD axis 'weather' is not defined.*its OOD axes are"):
        gym.make(GYM_IDS[0], split="ood", ood_axes=("weather",))
    with pytest.raises(VariantError, match="needs split='ood'"):
        gym.make(GYM_IDS[0], split="id", ood_axes=("lighting",))


def test_bad_env_arguments_are_clear_errors():
    from wallbench.errors import ConfigError

    for kwargs, pattern in (
        ({"obs_mode": "pixels"}, "unknown obs_mode 'pixels'"),
        ({"control_mode": "torque"}, "unknown control_mode 'torque'"),
        ({"cameras": ("nose_cam",)}, "unknown camera 'nose_cam'"),
        ({"render_preset": "ultra"}, "unknown render preset 'ultra'"),
        ({"image_size": 4}, "image_size must be"),
    ):
        with pytest.raises(ConfigError, match=pattern):
            gym.make(GYM_IDS[0], **kwargs)


def test_every_entry_point_defaults_to_one_control_mode(tmp_path):
    """gym.make, an in-process class that does not say, SB3 and LeRobot specs: all ee_pose."""
    import inspect

    from wallbench.env import DEFAULT_CONTROL_MODE, WallbenchEnv
    from wallbench.evaluation.lerobot_policy import LeRobotSpec
    from wallbench.evaluation.policies import resolve

    assert DEFAULT_CONTROL_MODE == "ee_pose"
    env = gym.make(GYM_IDS[0], obs_mode="state")
    assert env.unwrapped.controller.mode == DEFAULT_CONTROL_MODE and env.action_space.shape == (20,)
    env.close()
    assert inspect.signature(WallbenchEnv).parameters["control_mode"].default == DEFAULT_CONTROL_MODE
    policy = tmp_path / "quiet.py"
    policy.write_text("class Quiet:\n    def reset(self, info): pass\n    def act(self, obs): return None\n")
    assert resolve(f"{policy}:Quiet").control_mode == DEFAULT_CONTROL_MODE
    assert LeRobotSpec(tmp_path).control_mode == DEFAULT_CONTROL_MODE
    model = tmp_path / "model.zip"
    model.write_bytes(b"PK\x05\x06" + b"\0" * 18)  # an empty zip: parse_spec only needs the file
    from wallbench.evaluation.sb3 import parse_spec

    assert parse_spec(f"sb3:ppo:{model}")[2] == DEFAULT_CONTROL_MODE
