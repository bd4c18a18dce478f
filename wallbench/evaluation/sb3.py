"""stable-baselines3 checkpoints as policies: ``sb3:ALGO:path/to/model.zip[?control=MODE&obs=MODE]``.

SB3 zips hold pickles, which run code when loaded: the runner loads one only with an explicit
trust flag (``wallbench eval --trust-pickles``). Such policies see the env's state observation
flattened by :class:`FlatState`, the wrapper to train them with:

    env = FlatState(gym.make("wallbench/PickPlaceCup-v2", obs_mode="state", control_mode="ee_delta"))
    PPO("MlpPolicy", env).learn(100_000).save("ppo_cup.zip")
    # wallbench eval --policy "sb3:ppo:ppo_cup.zip?control=ee_delta" --trust-pickles

``control=`` names the control mode the model was trained in; it defaults to ``ee_pose``, every
entry point's default (``wallbench.env.DEFAULT_CONTROL_MODE``): a zip does not record it, and an
``ee_delta`` model run as ``ee_pose`` (both 20 numbers) would act nonsense, so name it.

A model trained on ``obs_mode="state+privileged"`` (object poses too) is named with
``?obs=state+privileged``; its runs are then marked privileged. The env's own ``obs_mode="flat"``
is the same vector without a wrapper (``PPO("MlpPolicy", gym.make(id, obs_mode="flat"))``); such a
model is named with ``?obs=flat`` (or ``?obs=state+privileged``: the numbers are the same) and its
runs are privileged too.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

import gymnasium as gym
import numpy as np

from wallbench.env import DEFAULT_CONTROL_MODE
from wallbench.errors import ConfigError

ALGOS = ("ppo", "a2c", "sac", "td3", "ddpg", "dqn")
FLAT_KEYS = ("proprio_ee", "proprio_joint", "privileged")
"""What :class:`FlatState` concatenates, in this order (float32), of those the observation has
(``privileged`` only in the ``...+privileged`` observation modes). On ``state+privileged`` this is
the env's ``obs_mode="flat"`` vector, entry for entry (``env.unwrapped.flat_layout``)."""
OBS_MODES = ("state", "state+privileged", "flat")


def flatten(observation: Mapping[str, Any] | np.ndarray) -> np.ndarray:
    """:data:`FLAT_KEYS` of a dict observation concatenated; a ``flat`` observation as it is (float32)."""
    if not isinstance(observation, Mapping):
        return np.asarray(observation, dtype=np.float32).ravel()
    return np.concatenate([np.asarray(observation[k], dtype=np.float32).ravel() for k in FLAT_KEYS if k in observation])


class FlatState(gym.ObservationWrapper):
    """A wallbench env's state observation as one float32 vector (:data:`FLAT_KEYS`), for RL libraries.
    On an env already in ``obs_mode="flat"`` it changes nothing."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.observation_space
        if isinstance(space, gym.spaces.Box):
            size = int(np.prod(space.shape))
        else:
            size = sum(int(np.prod(space[k].shape)) for k in FLAT_KEYS if k in space.spaces)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (size,), np.float32)

    def observation(self, observation):
        return flatten(observation)


def parse_spec(spec: str) -> tuple[str, Path, str, str]:
    """``sb3:ALGO:PATH[?control=MODE&obs=MODE]`` -> (algo, path, control mode, observation mode)."""
    body = spec[len("sb3:") :]
    algo, sep, rest = body.partition(":")
    parts = urlsplit(rest)
    if not sep or algo.lower() not in ALGOS or not parts.path:
        raise ConfigError(f"policy {spec!r}: expected sb3:ALGO:path/to/model.zip with ALGO one of {', '.join(ALGOS)}")
    query = parse_qs(parts.query)
    control = (query.get("control") or [DEFAULT_CONTROL_MODE])[0]
    obs_mode = (query.get("obs") or ["state"])[0].replace(" ", "+")  # a query string reads "+" as a space
    if obs_mode not in OBS_MODES:
        raise ConfigError(f"policy {spec!r}: obs={obs_mode!r}; flat-state models see one of {', '.join(OBS_MODES)}")
    path = Path(parts.path)
    if not path.is_file():
        raise ConfigError(f"policy {spec!r}: no file {path}")
    return algo.lower(), path, control, obs_mode


def refuse_untrusted(spec: str, trust_pickles: bool) -> None:
    """Refuse a pickle-holding zip unless the caller trusts it."""
    if not trust_pickles:
        raise ConfigError(
            f"{spec}: stable-baselines3 zips contain pickles, which run code when loaded; "
            "pass --trust-pickles (trust_pickles=True) only for files you trust"
        )


class SB3Policy:
    """A trusted stable-baselines3 model: deterministic actions from the flattened state."""

    def __init__(self, spec: str, trust_pickles: bool) -> None:
        refuse_untrusted(spec, trust_pickles)
        try:
            import stable_baselines3 as sb3
        except ImportError:
            raise ConfigError("sb3: policies need stable-baselines3 (pip install stable-baselines3)") from None
        algo, path, self.control_mode, self.obs_mode = parse_spec(spec)
        self.model = getattr(sb3, algo.upper()).load(str(path), device="cpu")

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        dim = int(np.prod(self.model.action_space.shape))
        if dim != int(episode_info["action_dim"]):
            raise ConfigError(
                f"the model acts in {dim} dimensions; the env's {episode_info['control_mode']} "
                f"has {episode_info['action_dim']}"
            )

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        flat = flatten(observation)
        expected = int(np.prod(self.model.observation_space.shape))
        if flat.size != expected:
            raise ConfigError(
                f"the model reads {expected} numbers; obs_mode {self.obs_mode!r} gives {flat.size} "
                "(a model trained with object poses is named with ?obs=state+privileged or ?obs=flat)"
            )
        action, _ = self.model.predict(flat, deterministic=True)
        return np.asarray(action, dtype=np.float64)
