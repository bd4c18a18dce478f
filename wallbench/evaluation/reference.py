"""The built-in reference policies, behind the policy protocol like any other.

* :class:`ExpertPolicy` — the task's scripted expert (privileged: it reads the simulator, so the
  runner binds it to the env; an upper bound and a self-check of the protocol);
* :class:`RandomChoicePolicy` — the expert's motions with the block or object the instruction
  asks for chosen at random (BlockSpell, InstructionPickPlace): what the motions alone score;
* :class:`ZeroDeltaPolicy` — all-zero ``ee_delta`` actions: holds still (a lower bound);
* :class:`ZeroJointPolicy` — all-zero ``joint_pos`` targets.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from wallbench.skills.context import Home

RANDOM_CHOICE_STREAM = 0x5EED
"""Mixed with the episode seed for the random-choice policy's generator (kept apart from the env's)."""


class ExpertPolicy:
    """The task's scripted expert. It is given the env through ``bind_env`` (only built-in
    references are: :data:`wallbench.evaluation.policies.SIMULATOR_ACCESS`)."""

    control_mode = "ee_pose"
    obs_mode = "state"
    """It reads the simulator, not the images: nothing is rendered for it."""

    def __init__(self) -> None:
        self._expert: Any = None
        self._env: Any = None
        self._home: tuple[Any, Home] | None = None
        """(the episode it belongs to, the home) taken in bind_env, for a takeover of that episode."""

    def bind_env(self, env: Any) -> None:
        """Give the expert the env. Bound right after the env's reset, it takes where the robot is
        then as its home (:class:`~wallbench.skills.context.Home`), which it keeps when it takes
        over mid-episode from a lead-in policy; an expert reset at the episode's first step takes
        its home then, wherever it was bound."""
        self._env = env
        self._home = self._home_now()

    def _home_now(self) -> tuple[Any, Home] | None:
        """(episode, Home) when the env is at its episode's first step, else None."""
        from wallbench.skills.context import Home

        base = self._env.unwrapped
        if base.episode is None or base.steps_taken != 0:
            return None
        return base.episode, Home.of(base)

    def _chooser(self, episode_info: Mapping[str, Any]) -> np.random.Generator | None:
        return None

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        from wallbench.tasks import hooks_for

        if self._env is None:
            raise RuntimeError("the scripted expert reads the simulator: bind_env(env) before reset()")
        base = self._env.unwrapped
        home = self._home_now() or self._home
        if home is None or home[0] is not base.episode:
            raise RuntimeError(
                f"the scripted expert takes over at step {base.steps_taken} of an episode it was not "
                "bound to at its start: call bind_env(env) right after the env's reset"
            )
        self._expert = hooks_for(base.spec_task).expert(base, random_choice=self._chooser(episode_info))
        self._expert.reset(home=home[1])

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return self._expert.act()

    @property
    def subtask(self) -> str:
        return self._expert.subtask if self._expert is not None else ""

    @property
    def thought(self) -> str:
        return (self._expert.thought or "") if self._expert is not None else ""


class RandomChoicePolicy(ExpertPolicy):
    """The expert, choosing the instructed block or object at random (seeded by the episode seed)."""

    def _chooser(self, episode_info: Mapping[str, Any]) -> np.random.Generator:
        if "seed" in episode_info:
            return np.random.default_rng([RANDOM_CHOICE_STREAM, int(episode_info["seed"])])
        # a sealed round tells no seed: the sampled episode itself (which it reads anyway) seeds it
        import hashlib
        import json

        episode = json.dumps(self._env.unwrapped.episode.to_json(), sort_keys=True).encode()
        return np.random.default_rng(
            [RANDOM_CHOICE_STREAM, int.from_bytes(hashlib.sha256(episode).digest()[:8], "little")]
        )

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        from wallbench.errors import SetupError

        try:
            super().reset(episode_info)
        except ValueError as exc:  # a task whose expert makes no instructed choice: no run, not a failed episode
            raise SetupError(str(exc)) from exc


class ZeroDeltaPolicy:
    """All-zero ``ee_delta`` actions (hold still)."""

    control_mode = "ee_delta"
    obs_mode = "state"

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        self._dim = int(episode_info["action_dim"])

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return np.zeros((1, self._dim))


ZeroPolicy = ZeroDeltaPolicy


class ZeroJointPolicy(ZeroDeltaPolicy):
    """All-zero ``joint_pos`` targets."""

    control_mode = "joint_pos"
