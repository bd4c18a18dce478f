"""Episodes of the reference policies in this process: the episode loop
(:func:`wallbench.evaluation.loop.run_episode`) with a reference policy from the registry and a
seed of one's own, for interactive use, the demo and tests.

    env = make_env("PickPlaceCup", "id")          # the control mode the expert acts in
    record = run_episode(env, "expert", seed=3)   # an EpisodeRecord
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

from wallbench.env import WallbenchEnv
from wallbench.evaluation.jobs import Job, make_config
from wallbench.evaluation.loop import run_episode as _run_episode
from wallbench.evaluation.policies import instantiate, resolve
from wallbench.evaluation.records import EpisodeRecord

REFERENCE_POLICIES = ("expert", "random_choice", "zero_delta", "zero_joint")
"""The built-in references (:mod:`wallbench.evaluation.reference`) the expert check runs."""


def _check(policy: str) -> None:
    if policy not in REFERENCE_POLICIES:
        raise ValueError(f"unknown reference policy {policy!r}; choose from {', '.join(REFERENCE_POLICIES)}")


def make_env(task: str, split: str, policy: str = "expert", **kwargs: Any) -> WallbenchEnv:
    """An env in the control mode ``policy`` acts in (state observations unless told otherwise)."""
    _check(policy)
    kwargs.setdefault("obs_mode", "state")
    return WallbenchEnv(task, split=split, control_mode=resolve(policy).control_mode, **kwargs)


class _EachStep:
    """An observer calling ``on_step(env, obs, info, policy)`` after every step."""

    def __init__(self, env: Any, policy: Any, on_step: Callable[..., None]) -> None:
        self.env, self.policy, self.on_step = env, policy, on_step

    def observe(self, t: int, obs: Mapping[str, Any], images: Any, info: Mapping[str, Any]) -> None:
        if t > 0:
            self.on_step(self.env, obs, info, self.policy)


def run_episode(
    env: Any,
    policy: str,
    seed: int,
    max_steps: int | None = None,
    on_step: Callable[..., None] | None = None,
    observers: tuple[Any, ...] = (),
) -> EpisodeRecord:
    """One episode of a reference policy on ``seed``; ``on_step(env, obs, info, policy)`` runs after
    each step. ``env`` may be the bare env or a ``gym.make`` one (its wrappers then run too)."""
    _check(policy)
    base = env.unwrapped
    config = dataclasses.replace(make_config(policy), obs_mode=base.obs_mode, control_mode=base.controller.layout.mode)
    agent = instantiate(policy)
    extra = (*observers, _EachStep(env, agent, on_step)) if on_step is not None else observers
    job = Job(base.spec_task.id, base.variant.split, 0, fixed_seed=seed)
    return _run_episode(env, agent, job, config=config, observers=extra, max_steps=max_steps)
