"""Task hooks: the code a card cannot express (initial-state sampling and the scripted expert).

A card's ``task.hooks`` names a module that defines

* ``sample_episode(ctx: SampleContext) -> Episode`` — draw an initial state from ``ctx.rng``;
* ``Expert`` — a class taking the unwrapped env, with ``reset()``, ``act() -> ee_pose action``
  and ``subtask`` (the current subtask text);

and optionally ``Params`` (a frozen dataclass of the card's ``[params]``), ``extra_looks(spec)``
(looks an object may switch between per episode), ``EXTRA_ENTITIES`` (names bound per episode
besides the roles), ``GROUPS`` (names of entity groups bound per episode) and
``check_spec(spec)`` (extra card validation).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from wallbench.engine.spec import TaskSpec
from wallbench.engine.variant import Variant


@dataclass(frozen=True)
class SampleContext:
    spec: TaskSpec
    variant: Variant
    rng: np.random.Generator
    seed: int | None
    layout: Any
    """The compiled scene's :class:`~wallbench.sim.scene.SceneLayout` (object geometry)."""
    embodiment: Any
    """The robot's :class:`~wallbench.embodiment.base.EmbodimentMap`."""

    @property
    def params(self) -> Any:
        return self.spec.params

    def episode(
        self,
        bindings: dict[str, str],
        poses: dict[str, Any],
        looks: dict[str, str],
        words: dict[str, str] | None = None,
        details: dict[str, Any] | None = None,
        joint_qpos: dict[str, tuple[float, ...]] | None = None,
        base_jitter: float = 0.01,
        groups: dict[str, tuple[str, ...]] | None = None,
    ):
        """Finish an episode the task's hooks have laid out: draws, in this order, the lighting, the
        head camera jitter, the robot's start and the instruction (from the split's templates,
        ``{placeholders}`` filled from ``words``, as subtask texts are)."""
        from wallbench.engine.episode import (
            Episode,
            pick_instruction,
            sample_camera_offset,
            sample_lighting,
            sample_robot_init,
        )

        spec, variant, rng = self.spec, self.variant, self.rng
        return Episode(
            task=spec.id,
            seed=self.seed,
            split=variant.split,
            ood_axes=tuple(sorted(variant.ood_axes)),
            bindings=bindings,
            poses=poses,
            looks=looks,
            lighting=sample_lighting(spec, variant, rng),
            camera_offset=sample_camera_offset(spec, variant, rng),
            robot=sample_robot_init(spec, self.embodiment, rng, base_jitter=base_jitter),
            instruction=pick_instruction(spec, variant, rng, **(words or {})),
            words=words or {},
            details=details or {},
            joint_qpos=joint_qpos or {},
            groups={k: tuple(v) for k, v in (groups or {}).items()},
        )


class TaskHooks:
    def __init__(self, module: ModuleType) -> None:
        self.module = module

    def extra_looks(self, spec: TaskSpec) -> dict[str, list[str]]:
        fn = getattr(self.module, "extra_looks", None)
        return fn(spec) if fn else {}

    def sample_episode(self, ctx: SampleContext):
        return self.module.sample_episode(ctx)

    def expert(self, env: Any, random_choice: np.random.Generator | None = None):
        """The task's scripted expert; ``random_choice`` makes its instructed choices at random."""
        if random_choice is None:
            return self.module.Expert(env)
        return self.module.Expert(env, random_choice=random_choice)


def hooks_for(spec: TaskSpec) -> TaskHooks:
    return TaskHooks(importlib.import_module(spec.hooks))
