"""Initial-state samplers never fail: every seed of every task and split gives a valid episode.

Sampling alone (no physics) costs well under a millisecond for most tasks, so the slow run sweeps
thousands of evaluation seeds per task and split; the default run a few hundred. A BlockSpell sample
costs about 0.2 s (the default run's 300 seeds take a minute), so its slow sweep stops at 1000 seeds;
the slow sweep starts where the default one stops, since ``--runslow`` runs both.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import TASKS
from wallbench.engine.episode import place_disks
from wallbench.seeding import episode_seed

SEEDS_FAST = 300
SEEDS_SLOW = 3000
#: Tasks whose reset is slow enough that 3000 seeds would take most of a CI run.
SEEDS_SLOW_BY_TASK = {"BlockSpell": 1000}

#: Evaluation indices whose reset raised RuntimeError in the disk sampler before it fell back to a grid.
ONCE_CRASHED = [
    ("PickUpWaste", "id", 305),
    ("PickUpWaste", "id", 329),
    ("PickUpWaste", "ood", 350),
    ("PickUpWaste", "ood", 551),
    ("PlaceByColor", "ood", 301),
]


def _sweep(env_cache, task: str, split: str, count: int, start: int = 0) -> None:
    env = env_cache(task, split=split, obs_mode="state", cameras=())
    failures = []
    for index in range(start, count):
        seed = episode_seed(task, split, index)
        try:
            episode = env.sample_episode(seed)
        except Exception as exc:  # noqa: BLE001 - every failure is reported, with its seed
            failures.append(f"index {index} (seed {seed}): {type(exc).__name__}: {exc}")
            continue
        assert episode.poses, f"index {index}: an episode with no objects"
    assert not failures, f"{len(failures)} of {count - start} seeds failed, e.g. " + "; ".join(failures[:3])


@pytest.mark.parametrize("split", ["id", "ood"])
@pytest.mark.parametrize("task", TASKS)
def test_every_seed_samples_an_episode(env_cache, task, split):
    _sweep(env_cache, task, split, SEEDS_FAST)


@pytest.mark.slow
@pytest.mark.parametrize("split", ["id", "ood"])
@pytest.mark.parametrize("task", TASKS)
def test_thousands_of_seeds_sample_an_episode(env_cache, task, split):
    _sweep(env_cache, task, split, SEEDS_SLOW_BY_TASK.get(task, SEEDS_SLOW), start=SEEDS_FAST)


@pytest.mark.parametrize("task, split, index", ONCE_CRASHED)
def test_seeds_that_once_crashed_reset(env_cache, task, split, index):
    env = env_cache(task, split=split, obs_mode="state", cameras=())
    _, info = env.reset(seed=episode_seed(task, split, index))
    assert info["progress"] == 0.0


def test_place_disks_falls_back_to_a_grid_and_keeps_disks_apart():
    """A region that holds four disks only when packed well: rejection sampling with five tries a
    disk fails on about half of these seeds; the fallback places them all, apart and in the region."""
    region = (0.0, 0.30, 0.0, 0.30)
    radii = [0.07] * 4
    for seed in range(50):
        xy = place_disks(np.random.default_rng(seed), [region] * 4, radii, min_gap=0.0, tries=5)
        pts = np.asarray(xy)
        assert np.all((pts >= 0.0) & (pts <= 0.30))
        dist = np.linalg.norm(pts[:, None] - pts[None], axis=-1)[np.triu_indices(4, 1)]
        assert np.all(dist >= 0.14 - 1e-9)


def test_place_disks_says_when_a_layout_has_no_room():
    with pytest.raises(RuntimeError, match="too crowded"):
        place_disks(np.random.default_rng(0), [(0.0, 0.1, 0.0, 0.1)] * 3, [0.2] * 3, min_gap=0.0)


def test_place_disks_is_a_function_of_the_seed():
    region = (0.0, 0.30, 0.0, 0.30)
    a = place_disks(np.random.default_rng(7), [region] * 4, [0.07] * 4, min_gap=0.0, tries=5)
    b = place_disks(np.random.default_rng(7), [region] * 4, [0.07] * 4, min_gap=0.0, tries=5)
    assert a == b


@pytest.mark.parametrize("split", ["id", "ood"])
def test_set_tables_fallback_row_is_clear(env_cache, split):
    """SetTable redraws an overlapping cutlery row up to 200 times (about 1 draw in 25 overlaps),
    then lays it straight: that fallback must itself be valid next to the plates of any episode."""
    from wallbench.tasks import set_table

    env = env_cache("SetTable", split=split, obs_mode="state", cameras=())
    layout = env.variant.value(env.spec_task, "layout")
    scattered = layout["style"] == "scattered"
    slots = list(layout["cutlery_y"]) if not scattered else list(np.linspace(*layout["cutlery_y"], 4))
    for index in range(40):
        ctx = env.sample_context(episode_seed("SetTable", split, index))
        episode = env.hooks.sample(ctx)
        plates = [
            (
                np.asarray(episode.poses[episode.bindings[r]].pos[:2]),
                env.sim.layout.objects[episode.bindings[r]].geometry.footprint[0],
            )
            for r in ("plate_a", "plate_b")
        ]
        row = set_table.straight_row(ctx, episode.bindings, slots, layout)
        assert set_table._clear(ctx, row, plates), f"index {index}"
