"""Seeding: same seed -> bit-identical episodes; different seeds differ; OOD differs along its axes."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TASKS

from wallbench.engine.spec import load_task
from wallbench.env import WallbenchEnv


def _state(env: WallbenchEnv) -> np.ndarray:
    d = env.sim.data
    return np.concatenate([d.qpos, d.qvel, d.ctrl, d.mocap_pos.ravel(), d.mocap_quat.ravel()])


def _rollout(env: WallbenchEnv, seed: int, steps: int = 50):
    obs, _ = env.reset(seed=seed)
    actions = np.random.default_rng(7).uniform(
        env.action_space.low, env.action_space.high, size=(steps, env.action_space.shape[0])
    )
    # Random targets a small way from the start pose keep the episode physical but busy.
    start = obs["proprio_joint"]
    trace = [(obs, _state(env))]
    for a in actions:
        obs, *_ = env.step(start + 0.15 * (a - start))
        trace.append((obs, _state(env)))
    return trace


@pytest.mark.parametrize("task", TASKS)
def test_same_seed_is_bit_identical_over_50_steps(task):
    env_a = WallbenchEnv(task, obs_mode="rgb+state+privileged", control_mode="joint_pos", image_size=48)
    env_b = WallbenchEnv(task, obs_mode="rgb+state+privileged", control_mode="joint_pos", image_size=48)
    # env_a runs another episode first: nothing of it may leak into the next one.
    _rollout(env_a, seed=99, steps=10)
    for (obs_a, state_a), (obs_b, state_b) in zip(_rollout(env_a, 5), _rollout(env_b, 5)):
        assert np.array_equal(state_a, state_b)
        for key in ("proprio_ee", "proprio_joint", "privileged"):
            assert np.array_equal(obs_a[key], obs_b[key]), key
        for cam, img in obs_a["images"].items():
            assert np.array_equal(img, obs_b["images"][cam]), cam
        assert obs_a["instruction"] == obs_b["instruction"]
    env_a.close()
    env_b.close()


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("split", ["id", "ood"])
def test_different_seeds_give_different_initial_states(task, split, env_cache):
    env = env_cache(task, split=split, obs_mode="state+privileged")
    starts = [env.reset(seed=s)[0]["privileged"] for s in range(8)]
    for i in range(len(starts)):
        for j in range(i + 1, len(starts)):
            assert not np.allclose(starts[i], starts[j]), (i, j)


def _episodes(env: WallbenchEnv, n: int = 12):
    return [env.reset(seed=s)[1]["episode"] for s in range(n)]


@pytest.mark.parametrize("task", TASKS)
def test_ood_differs_along_every_axis_it_claims(task, env_cache):
    spec = load_task(task)
    ood_env = env_cache(task, split="ood", obs_mode="state")
    id_env = env_cache(task, split="id", obs_mode="state")
    ood, idd = _episodes(ood_env), _episodes(id_env)
    axes = spec.ood_axes
    assert set(axes) == set(ood_env.variant.ood_axes)
    for axis in axes:
        if axis == "objects":
            values = spec.axes["objects"]
            for ep in ood:
                assert all(ep["bindings"][role] in values.ood[role] for role in values.ood)
            for ep in idd:
                assert all(ep["bindings"][role] in values.id[role] for role in values.id)
        elif axis == "textures":
            tex = spec.axes["textures"]
            for ep in ood:
                assert all(ep["looks"][s] in tex.ood[s] for s in tex.ood)
            for ep in idd:
                assert all(ep["looks"][s] in tex.id[s] for s in tex.id)
        elif axis == "lighting":
            az = {
                round(np.degrees(np.arctan2(-ep["lighting"]["key_dir"][1], -ep["lighting"]["key_dir"][0])))
                for ep in ood
            }
            lo, hi = spec.axes["lighting"].id["azimuth_deg"]
            assert any(a < lo - 1 or a > hi + 1 for a in az), "OOD light never leaves the ID azimuth range"
        elif axis == "camera":
            assert all(not any(ep["camera_offset"]) for ep in idd)
            assert all(any(ep["camera_offset"]) for ep in ood)
        elif axis == "instruction":
            for eps, templates in ((ood, spec.axes["instruction"].ood), (idd, spec.axes["instruction"].id)):
                for ep in eps:  # one of the split's templates, filled with the episode's words
                    assert ep["instruction"] in {t.format(**ep["words"]) for t in templates}, ep["instruction"]
        elif axis == "colors":
            used_ood = {c for ep in ood for c in ep["details"]["sheet_colors"]}
            used_id = {c for ep in idd for c in ep["details"]["sheet_colors"]}
            assert used_ood <= set(spec.axes["colors"].ood) and used_id <= set(spec.axes["colors"].id)
            assert not used_ood & used_id
        elif axis == "layout":  # the layout axis alone moves something on the same seeds (per task: test_tasks)
            alone = WallbenchEnv(task, split="ood", ood_axes=("layout",), obs_mode="state")
            moved = [a != b for a, b in zip(_episodes(alone), idd)]
            alone.close()
            assert all(moved), f"layout OOD left seeds {[s for s, m in enumerate(moved) if not m]} as in ID"
        elif axis == "words":  # BlockSpell: the cards' words and sums
            lists = ("pictures", "word_sums", "digit_sums")
            for eps, value in ((ood, spec.axes["words"].ood), (idd, spec.axes["words"].id)):
                allowed = {w for key in lists for w in value[key]}
                assert {ep["details"]["prompt"] for ep in eps} <= allowed
            assert not {ep["details"]["prompt"] for ep in ood} & {ep["details"]["prompt"] for ep in idd}
        elif axis == "styles":  # BlockSpell: the blocks' look
            used_ood = {ep["details"]["block_style"] for ep in ood}
            used_id = {ep["details"]["block_style"] for ep in idd}
            assert used_ood <= set(spec.axes["styles"].ood) and used_id <= set(spec.axes["styles"].id)
            assert used_ood and not used_ood & used_id
        elif axis == "occlusion":  # BlockSpell: a carton hides some blocks from the head camera
            assert all(ep["details"]["occluded"] for ep in ood) and not any(ep["details"]["occluded"] for ep in idd)
        else:  # pragma: no cover - a new axis needs a check here
            pytest.fail(f"no test for OOD axis {axis!r}")


@pytest.mark.parametrize("task", TASKS)
def test_single_ood_axis_changes_only_that_axis(task):
    base = WallbenchEnv(task, split="id", obs_mode="state")
    light = WallbenchEnv(task, split="ood", ood_axes=("lighting",), obs_mode="state")
    for seed in range(4):
        a, b = base.reset(seed=seed)[1]["episode"], light.reset(seed=seed)[1]["episode"]
        assert a["lighting"] != b["lighting"]
        for key in ("bindings", "looks", "camera_offset", "instruction"):
            assert a[key] == b[key], key
    assert light.variant.ood_axes == frozenset({"lighting"})
