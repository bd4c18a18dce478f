"""Task hooks: the code a card cannot express (initial-state sampling and the scripted expert).

A card's ``task.hooks`` names a module that is a :class:`TaskModule`: it defines

* ``sample_episode(ctx: SampleContext) -> Episode`` — draw an initial state from ``ctx.rng``;
* ``Expert`` — a class taking the unwrapped env (and ``random_choice=`` if it makes instructed
  choices), making :class:`TaskExpert` instances;

and optionally (the default, when the module leaves one out, in brackets)

* ``Params`` — a frozen dataclass of the card's ``[params]`` [none: the card has no ``[params]``];
* ``extra_looks(spec) -> {object: [look, ...]}`` — looks an object may switch between per
  episode, compiled into the scene [none];
* ``check_spec(spec)`` — extra card validation, raising :class:`~wallbench.errors.CardError`
  [none];
* ``EXTRA_ENTITIES`` — names bound per episode besides the roles [none];
* ``GROUPS`` — names of entity groups bound per episode [none];
* ``Expert.CHOOSES_FROM_INSTRUCTION`` — whether the expert's choices come from the
  instruction, so that it can make them at random instead (the ``random_choice`` control) [False].

:class:`TaskHooks` reads a module through one typed accessor per hook, defaults applied, and is
the only reader of hooks modules. The card loader, in the engine below this package, reads the
four hooks that shape a card through its base, :class:`~wallbench.engine.spec.CardHooks`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from wallbench.engine.episode import (
    Episode,
    pick_instruction,
    sample_camera_offset,
    sample_lighting,
    sample_robot_init,
)
from wallbench.engine.spec import REQUIRED_HOOKS, CardHooks, TaskSpec
from wallbench.engine.variant import Variant

if TYPE_CHECKING:
    from wallbench.skills.context import Home

__all__ = ["REQUIRED_HOOKS", "SampleContext", "TaskExpert", "TaskHooks", "TaskModule", "hooks_for"]


@dataclass(frozen=True)
class SampleContext:
    """What a task's sampler is given on ``reset(seed=)``: the card, the split, the generator to draw
    from, the compiled scene's layout and the robot's map."""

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
    ) -> Episode:
        """Finish an episode the task's hooks have laid out: draws, in this order, the lighting, the
        head camera jitter, the robot's start and the instruction (from the split's templates,
        ``{placeholders}`` filled from ``words``, as subtask texts are)."""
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


class TaskExpert(Protocol):
    """A task's scripted expert: ``reset()`` after the env's reset, then ``act()`` every step."""

    def reset(self, home: Home | None = None) -> None:
        """Plan from the current state; ``home``: where the episode began
        (:class:`wallbench.skills.context.Home`), for an expert that takes over mid-episode."""
        ...

    def act(self) -> np.ndarray:
        """The next action, in the env's control mode (the experts command ``ee_pose``)."""
        ...

    @property
    def subtask(self) -> str:
        """The current subtask text (the paper's wording style)."""
        ...

    @property
    def thought(self) -> str:
        """The current chain-of-thought text ("" for tasks without one)."""
        ...


class TaskModule(Protocol):
    """What a hooks module must define; the optional hooks and their defaults are in this
    package's docstring (a Protocol has no optional members), read through :class:`TaskHooks`."""

    def sample_episode(self, ctx: SampleContext) -> Episode: ...

    Expert: Callable[..., TaskExpert]


class TaskHooks(CardHooks):
    """A task's hooks module read through typed accessors: the card's (``params_class``,
    ``extra_entities``, ``groups``, ``check_spec``, from :class:`~wallbench.engine.spec.CardHooks`),
    the scene's (``extra_looks``) and the env's (``sample``, ``expert``, ``chooses_from_instruction``).
    Raises TypeError for a module without the required hooks."""

    module: TaskModule

    def extra_looks(self, spec: TaskSpec) -> dict[str, list[str]]:
        """``extra_looks(spec)``: per object, the looks it may switch between per episode (none by default)."""
        fn: Callable[[TaskSpec], dict[str, list[str]]] | None = self._optional("extra_looks", None)
        return fn(spec) if fn else {}

    def sample(self, ctx: SampleContext) -> Episode:
        """``sample_episode(ctx)``: the episode the task lays out from ``ctx.rng``."""
        return self.module.sample_episode(ctx)

    @property
    def chooses_from_instruction(self) -> bool:
        """``Expert.CHOOSES_FROM_INSTRUCTION``: whether the expert's choices come from the instruction,
        so that ``random_choice`` applies (False by default)."""
        return bool(getattr(self.module.Expert, "CHOOSES_FROM_INSTRUCTION", False))

    def expert(self, env: Any, random_choice: np.random.Generator | None = None) -> TaskExpert:
        """The task's scripted expert; ``random_choice`` makes its instructed choices at random."""
        if random_choice is None:
            return self.module.Expert(env)
        return self.module.Expert(env, random_choice=random_choice)


def hooks_for(spec: TaskSpec) -> TaskHooks:
    """The hooks module the card ``spec`` names (``task.hooks``), found by name."""
    return TaskHooks(importlib.import_module(spec.hooks))
