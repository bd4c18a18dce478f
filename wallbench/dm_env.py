"""A wallbench task as a ``dm_env.Environment`` (DeepMind's RL environment API), for agents written
against it (Acme, dm-control style code). Needs the ``dm`` extra (``pip install "wallbench[dm]"``).

    from wallbench.dm_env import make

    env = make("PickPlaceCup", obs_mode="state", control_mode="ee_delta", seed=3)
    timestep = env.reset()  # StepType.FIRST
    timestep = env.step(env.action_spec().generate_value())
    timestep.observation["proprio_ee"], env.last_info["progress"]

It wraps ``gym.make`` of the task (so the card's step limit applies) and keeps its observations:

* specs follow the Gymnasium spaces: ``Box`` -> ``BoundedArray`` (finite bounds, e.g. images
  0..255 uint8) or ``Array`` (unbounded, e.g. proprioception), ``Dict`` -> a dict of specs, the
  ``Text`` instruction -> ``StringArray(shape=())`` holding a ``str``; ``obs_mode="flat"`` gives one
  float32 ``Array`` (its instruction is in :attr:`WallbenchDmEnv.last_info`, as in every mode);
* ``reset()`` gives FIRST; ``step`` gives MID, or LAST when the episode ends: discount 0 when
  the task is done (Gymnasium's ``terminated``: success), 1 when it is cut off (``truncated``: the
  step limit, or a physics failure, whose ``last_info`` has ``physics_failure``). A ``step`` after
  LAST (or before any ``reset``) starts the next episode and gives FIRST, as dm_env specifies;
* dm_env has no ``info``: the Gymnasium ``info`` of the latest ``reset``/``step`` is
  :attr:`WallbenchDmEnv.last_info` (``progress``, ``success``, ``stages``, ``subtask``,
  ``instruction``; after a reset also ``episode``);
* ``seed`` seeds the first reset; the episodes after it follow from it (Gymnasium's
  ``reset(seed=None)``), so the same seed gives the same sequence of episodes.
"""

from __future__ import annotations

from typing import Any

import dm_env
import gymnasium as gym
import numpy as np
from dm_env import specs

from wallbench.errors import ConfigError

__all__ = ["WallbenchDmEnv", "make", "spec_of"]


def gym_id(task: str) -> str:
    """``"PickPlaceCup"`` or ``"wallbench/PickPlaceCup-v2"`` -> the registered gym id."""
    from wallbench.registry import task_table

    rows = task_table()
    for row in rows:
        if task in (row["task"], row["gym_id"]):
            return row["gym_id"]
    raise ConfigError(f"unknown task {task!r}; tasks: {', '.join(r['task'] for r in rows)}")


def spec_of(space: gym.Space, name: str | None = None) -> Any:
    """The dm_env spec of a Gymnasium space (``Box``, ``Dict``, ``Text``; what wallbench uses)."""
    if isinstance(space, gym.spaces.Dict):
        return {key: spec_of(sub, key if name is None else f"{name}/{key}") for key, sub in space.spaces.items()}
    if isinstance(space, gym.spaces.Text):
        return specs.StringArray(shape=(), string_type=str, name=name)
    if isinstance(space, gym.spaces.Box):
        if np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)):
            return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name=name)
        return specs.Array(space.shape, space.dtype, name=name)
    raise ConfigError(f"no dm_env spec for the Gymnasium space {space!r}")


class WallbenchDmEnv(dm_env.Environment):
    """A Gymnasium wallbench env (``gym.make``-wrapped) seen through ``dm_env``."""

    def __init__(self, env: gym.Env, seed: int | None = None) -> None:
        self.gym_env = env
        self._seed = seed
        self._observation_spec = spec_of(env.observation_space)
        self._action_spec = spec_of(env.action_space, "action")
        self._needs_reset = True
        self.last_info: dict[str, Any] = {}
        """The Gymnasium ``info`` of the latest ``reset()`` or ``step()``."""

    def reset(self) -> dm_env.TimeStep:
        seed, self._seed = self._seed, None
        observation, self.last_info = self.gym_env.reset(seed=seed)
        self._needs_reset = False
        return dm_env.restart(observation)

    def step(self, action) -> dm_env.TimeStep:
        if self._needs_reset:
            return self.reset()
        observation, reward, terminated, truncated, self.last_info = self.gym_env.step(action)
        reward = float(reward)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, observation)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, observation)
        return dm_env.transition(reward, observation)

    def observation_spec(self) -> Any:
        return self._observation_spec

    def action_spec(self) -> specs.BoundedArray:
        return self._action_spec

    def reward_spec(self) -> specs.Array:
        return specs.Array((), np.float64, name="reward")

    def discount_spec(self) -> specs.BoundedArray:
        return specs.BoundedArray((), np.float64, 0.0, 1.0, name="discount")

    def close(self) -> None:
        self.gym_env.close()


def make(task: str, seed: int | None = None, **gym_kwargs: Any) -> WallbenchDmEnv:
    """``task`` (a task id or its gym id) as a ``dm_env.Environment``; ``gym_kwargs`` go to ``gym.make``
    (``split``, ``obs_mode``, ``control_mode``, ``image_size``, ``max_episode_steps``, ...)."""
    import wallbench  # noqa: F401  (registration)

    return WallbenchDmEnv(gym.make(gym_id(task), **gym_kwargs), seed=seed)
