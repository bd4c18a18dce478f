"""Running episodes: the scripted expert and reference policies, one episode at a time."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from wallbench.env import WallbenchEnv
from wallbench.tasks import hooks_for

#: Reference policies: ``expert`` (scripted, privileged), ``random_choice`` (the expert's motions,
#: but the block or object the instruction asks for chosen at random: BlockSpell and
#: InstructionPickPlace), ``zero_delta`` (all-zero ``ee_delta`` actions: hold still),
#: ``zero_joint`` (all-zero ``joint_pos`` targets).
REFERENCE_POLICIES: dict[str, str] = {
    "expert": "ee_pose",
    "random_choice": "ee_pose",
    "zero_delta": "ee_delta",
    "zero_joint": "joint_pos",
}
RANDOM_CHOICE_STREAM = 0x5EED
"""Mixed with the episode seed for the ``random_choice`` policy's generator (kept apart from the env's)."""


@dataclass
class EpisodeResult:
    task: str
    split: str
    seed: int
    policy: str
    success: bool
    progress: float
    steps: int
    wall_s: float
    env_step_s: float
    """Seconds spent inside ``env.step`` (the environment's own cost; the policy's is excluded)."""
    stages: list[dict[str, Any]] = field(default_factory=list)
    subtasks: list[tuple[int, str]] = field(default_factory=list)
    """(step, text) each time the expert's subtask changed."""
    thoughts: list[tuple[int, str]] = field(default_factory=list)
    """(step, text) each time the expert's chain-of-thought text changed (tasks that have one)."""
    first_touch: dict[str, Any] | None = None
    """The first-touch record at the end (tasks whose card has ``[first_touch]``)."""
    physics_failure: str | None = None
    """Why the episode ended in a physics instability (:mod:`wallbench.sim.stability`), if it did."""

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def make_env(task: str, split: str, policy: str = "expert", **kwargs: Any) -> WallbenchEnv:
    if policy not in REFERENCE_POLICIES:
        raise ValueError(f"unknown reference policy {policy!r}; choose from {', '.join(REFERENCE_POLICIES)}")
    kwargs.setdefault("obs_mode", "state")
    return WallbenchEnv(task, split=split, control_mode=REFERENCE_POLICIES[policy], **kwargs)


def run_episode(
    env: WallbenchEnv,
    policy: str,
    seed: int,
    max_steps: int | None = None,
    on_step: Callable[[WallbenchEnv, dict[str, Any], dict[str, Any], Any], None] | None = None,
) -> EpisodeResult:
    """Run one episode of a reference policy; ``on_step(env, obs, info, expert)`` runs after each step.

    ``env`` may be the bare env or a ``gym.make`` one (its wrappers then run too)."""
    start = time.perf_counter()
    base: WallbenchEnv = env.unwrapped
    obs, info = env.reset(seed=seed)
    expert = None
    if policy in ("expert", "random_choice"):
        chooser = np.random.default_rng([RANDOM_CHOICE_STREAM, seed]) if policy == "random_choice" else None
        expert = hooks_for(base.spec_task).expert(base, random_choice=chooser)
    if expert is not None:
        expert.reset()
    zero = np.zeros(base.controller.layout.size)
    limit = max_steps or base.spec_task.max_episode_steps
    subtasks: list[tuple[int, str]] = []
    thoughts: list[tuple[int, str]] = []
    steps, in_step = 0, 0.0
    for steps in range(1, limit + 1):
        action = expert.act() if expert is not None else zero
        if expert is not None and (not subtasks or subtasks[-1][1] != expert.subtask):
            subtasks.append((steps - 1, expert.subtask))
        if expert is not None and expert.thought and (not thoughts or thoughts[-1][1] != expert.thought):
            thoughts.append((steps - 1, expert.thought))
        step_start = time.perf_counter()
        obs, _, terminated, truncated, info = env.step(action)
        in_step += time.perf_counter() - step_start
        if on_step is not None:
            on_step(env, obs, info, expert)
        if terminated or truncated:
            break
    return EpisodeResult(
        task=base.spec_task.id,
        split=base.variant.split,
        seed=seed,
        policy=policy,
        success=bool(info["success"]),
        progress=float(info["progress"]),
        steps=steps,
        wall_s=time.perf_counter() - start,
        env_step_s=in_step,
        stages=info["stages"],
        subtasks=subtasks,
        thoughts=thoughts,
        first_touch=info.get("first_touch"),
        physics_failure=info.get("physics_failure"),
    )
