"""Base class of the scripted experts: runs a plan (a skill generator) one control step per ``act()``."""

from __future__ import annotations

from typing import Any

import numpy as np

from wallbench.skills.context import ExpertContext, ExpertEnv, Home, Skill


class ScriptedExpert:
    """Privileged expert. ``reset()`` after the env's reset, then ``act()`` every step.

    ``act()`` returns an action in the env's control mode; ``subtask`` is the current subtask
    text (the paper's wording style) and ``thought`` the chain-of-thought text where the task
    has one.

    ``random_choice``: for tasks whose choices come from the instruction (which block, which
    object; ``CHOOSES_FROM_INSTRUCTION``), make them at random from this generator instead, with
    the same motions: the control that shows a task needs the reasoning, not just the skills.
    """

    CHOOSES_FROM_INSTRUCTION = False

    def __init__(self, env: Any, random_choice: np.random.Generator | None = None) -> None:
        if random_choice is not None and not self.CHOOSES_FROM_INSTRUCTION:
            raise ValueError(f"{type(self).__module__}: this task's expert makes no instructed choices to randomise")
        self.random_choice = random_choice
        self.env: ExpertEnv = getattr(env, "unwrapped", env)
        self.ctx: ExpertContext | None = None
        self._plan: Skill | None = None
        self.done = False

    def reset(self, home: Home | None = None) -> None:
        """Plan from the current state. ``home``: where the episode began (:class:`Home`; None:
        here), for an expert taking over mid-episode from another policy."""
        self.ctx = ExpertContext(self.env, home)
        self._plan = self.plan(self.ctx)
        self.done = False

    def act(self) -> np.ndarray:
        if self.ctx is None or self._plan is None:
            self.reset()
        assert self.ctx is not None and self._plan is not None
        if not self.done:
            try:
                next(self._plan)
            except StopIteration:
                self.done = True
        return self.ctx.action()

    @property
    def subtask(self) -> str:
        return self.ctx.subtask if self.ctx is not None else ""

    @property
    def thought(self) -> str:
        return self.ctx.thought if self.ctx is not None else ""

    def plan(self, ctx: ExpertContext) -> Skill:
        raise NotImplementedError


def next_to_collect(ctx: ExpertContext, entities: list[str], reached: list[bool], container: str) -> str | None:
    """Of ``entities`` whose rubric stage is not ``reached`` and that are not yet in ``container``,
    the one nearest the container along world y (the long axis of the tables and the bed); None
    when all are collected."""
    todo = [e for e, done in zip(entities, reached, strict=True) if not done and not ctx.in_container(e, container)]
    if not todo:
        return None
    y = ctx.entity_pos(container)[1]
    return min(todo, key=lambda e: abs(ctx.entity_pos(e)[1] - y))
