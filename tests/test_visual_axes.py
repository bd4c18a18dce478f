"""Every visual OOD axis visibly changes what the head camera sees, in the default ``fast`` preset.

For each task and each of its OOD axes (``TaskSpec.ood_axes``, read from the cards), the
``face_view`` at reset (224x224, ``fast``) with ``split="ood", ood_axes=(axis,)`` is compared with
``split="id"`` on the same seed: the mean absolute pixel change (grey levels, 0-255, over all
pixels and channels), averaged over ``SEEDS``, must reach the axis' threshold in ``MIN_CHANGE``.

The thresholds (``MIN_CHANGE``) come from measurements (fast, 224x224, seeds 0-2; the smallest
task mean of each group, after the light-budget fix):

- whole frame, 3.0 grey levels: lighting (smallest 9.7, PlaceByColor), textures (23.8,
  PickUpWaste), camera (8.9, InstructionPickPlace);
- some objects, 1.0: objects (13.9), colors (4.7, PlaceByColor), styles (1.65, BlockSpell: the
  blocks, a few % of the frame), layout (3.7, BlockSpell), occlusion (24.8);
- printed characters only, 0.3: BlockSpell's words (0.1-0.7 on seeds that draw nothing else
  differently: the letters on 3 cm blocks and the card cover about 1 % of the frame).

3 grey levels for whole-frame axes is what separates a visible change from the bug this file
guards against: before the light budget of ``wallbench/sim/scene.py`` the lighting axis changed
``fast`` images by only 0.3-5 grey levels (task means; 0.01-0.3 on each task's quietest seed)
against 7-20 in ``quality``,
because fixed-function lighting clamped the sum of the lights on textured surfaces. Axes that
change only some objects move the mean by their share of the frame, hence the lower floors.
(An OOD value may shift the episode's other draws, e.g. BlockSpell's ``words`` on seed 1 also
draws another ID block style; the averages include such seeds.)

Axes that by design change nothing visible at reset are listed in ``INVISIBLE_AT_RESET`` with the
reason, and are checked to really leave the image unchanged (so that a card change that makes them
visible moves them here). Every name of ``wallbench.engine.spec.AXES`` must be in one of the two.
The ``slow`` tests repeat this over more seeds and compare ``fast`` with ``quality`` on every task.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from conftest import TASKS

from wallbench.engine.spec import AXES, load_task
from wallbench.env import WallbenchEnv

SEEDS = (0, 1, 2)
SLOW_SEEDS = tuple(range(10))
IMAGE_SIZE = 224
CAMERA = "face_view"

WHOLE_FRAME = 3.0
"""Grey levels: axes that change the whole frame (light, surfaces, the camera's pose)."""
SOME_OBJECTS = 1.0
"""Grey levels: axes that change some objects' identity, colour, style, pose or a cover in front of them."""
PRINT = 0.3
"""Grey levels: printed characters only (BlockSpell's words: the blocks' letters and the card)."""
MIN_CHANGE: dict[str, float] = {
    "lighting": WHOLE_FRAME,
    "textures": WHOLE_FRAME,
    "camera": WHOLE_FRAME,
    "objects": SOME_OBJECTS,
    "colors": SOME_OBJECTS,
    "styles": SOME_OBJECTS,
    "layout": SOME_OBJECTS,
    "distractors": SOME_OBJECTS,
    "occlusion": SOME_OBJECTS,
    "words": PRINT,
}
INVISIBLE_AT_RESET: dict[tuple[str, str], str] = {
    ("*", "instruction"): "the instruction is text in the observation, not in the scene",
    ("TidyBedroom", "layout"): (
        "the basket moves from the bed's foot end to its head end; it is out of the head camera's view "
        "at reset in both splits (the robot has to turn to it)"
    ),
}
INVISIBLE_MAX = 0.05
"""Grey levels: an axis listed as invisible must leave the reset image (practically) unchanged."""
ORDER_OF_MAGNITUDE = 10.0
"""``fast``'s lighting change must be within this factor of ``quality``'s (measured: 0.5-0.9)."""
LIGHTING_TASK = "TidyBedroom"  # before the fix: fast 0.36 vs quality 7.1 grey levels


def _cases() -> list[tuple[str, str]]:
    return [(task, axis) for task in TASKS for axis in load_task(task).ood_axes]


def _invisible_reason(task: str, axis: str) -> str | None:
    return INVISIBLE_AT_RESET.get((task, axis)) or INVISIBLE_AT_RESET.get(("*", axis))


def _render(task: str, seeds: tuple[int, ...], split: str, axis: str | None, preset: str) -> list[np.ndarray]:
    env = WallbenchEnv(
        task,
        split=split,
        ood_axes=(axis,) if axis else None,
        cameras=(CAMERA,),
        image_size=IMAGE_SIZE,
        render_preset=preset,
    )
    try:
        return [env.reset(seed=s)[0]["images"][CAMERA].astype(np.int16) for s in seeds]
    finally:
        env.close()


@cache
def _id_images(task: str, seeds: tuple[int, ...], preset: str) -> tuple[np.ndarray, ...]:
    return tuple(_render(task, seeds, "id", None, preset))


def _changes(task: str, axis: str, seeds: tuple[int, ...], preset: str = "fast") -> list[float]:
    """Mean |pixel change| (grey levels) of the OOD-``axis`` image against ID, per seed."""
    ood = _render(task, seeds, "ood", axis, preset)
    return [float(np.abs(a - b).mean()) for a, b in zip(_id_images(task, seeds, preset), ood)]


def test_every_axis_has_a_threshold_or_a_reason():
    for axis in AXES:
        assert axis in MIN_CHANGE or ("*", axis) in INVISIBLE_AT_RESET, f"axis {axis!r}: give it a threshold"
    for (task, axis), reason in INVISIBLE_AT_RESET.items():
        assert axis in AXES and reason
        if task != "*":
            assert task in TASKS and axis in load_task(task).ood_axes, (task, axis)


def _check(task: str, axis: str, seeds: tuple[int, ...]) -> None:
    changes = _changes(task, axis, seeds)
    mean = float(np.mean(changes))
    per_seed = ", ".join(f"{c:.2f}" for c in changes)
    reason = _invisible_reason(task, axis)
    if reason is not None:
        assert mean <= INVISIBLE_MAX, (
            f"{task} {axis} is listed as invisible at reset ({reason}) but changes the image by {mean:.2f} "
            f"grey levels (seeds: {per_seed}): move it to the checked axes"
        )
        return
    assert mean >= MIN_CHANGE[axis], (
        f"{task}: OOD {axis} changes the fast {CAMERA} by {mean:.2f} grey levels on average "
        f"(seeds {seeds}: {per_seed}), below {MIN_CHANGE[axis]}"
    )


@pytest.mark.parametrize(("task", "axis"), _cases(), ids=lambda v: str(v))
def test_ood_axis_visibly_changes_the_fast_head_camera(task, axis):
    _check(task, axis, SEEDS)


def _lighting_fast_vs_quality(task: str, seeds: tuple[int, ...]) -> None:
    fast = float(np.mean(_changes(task, "lighting", seeds, "fast")))
    quality = float(np.mean(_changes(task, "lighting", seeds, "quality")))
    assert quality / ORDER_OF_MAGNITUDE <= fast <= quality * ORDER_OF_MAGNITUDE, (
        f"{task}: OOD lighting changes fast images by {fast:.2f} grey levels but quality ones by {quality:.2f}"
    )


def test_lighting_changes_fast_about_as_much_as_quality():
    _lighting_fast_vs_quality(LIGHTING_TASK, SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize(("task", "axis"), _cases(), ids=lambda v: str(v))
def test_ood_axis_visibly_changes_the_fast_head_camera_many_seeds(task, axis):
    _check(task, axis, SLOW_SEEDS)


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_lighting_changes_fast_about_as_much_as_quality_every_task(task):
    _lighting_fast_vs_quality(task, SLOW_SEEDS)
