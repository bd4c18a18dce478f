"""The scripted experts solve the tasks (a few seeds here; `wallbench expert-check` runs 50 per split)."""

from __future__ import annotations

import pytest
from conftest import TASKS

from wallbench.evaluation.rollout import make_env, run_episode
from wallbench.seeding import episode_seed

FAST_SEEDS = 3


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("split", ["id", "ood"])
def test_expert_solves_a_few_seeds(task, split):
    env = make_env(task, split, "expert")
    for index in range(FAST_SEEDS):
        result = run_episode(env, "expert", episode_seed(task, split, index))
        assert result.success, (task, split, index, result.stages)
        assert result.progress == 1.0
        assert result.steps < env.spec_task.max_episode_steps
        assert result.policy_subtasks and all(text for _, text in result.policy_subtasks)
    env.close()


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("policy", ["zero_delta", "zero_joint"])
def test_zero_action_policy_makes_no_progress(task, policy):
    env = make_env(task, "id", policy)
    for index in range(2):
        result = run_episode(env, policy, episode_seed(task, "id", index))
        assert not result.success and result.progress == 0.0, result.stages
    env.close()


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("split", ["id", "ood"])
def test_expert_success_rate_over_10_seeds(task, split):
    env = make_env(task, split, "expert")
    results = [run_episode(env, "expert", episode_seed(task, split, i)) for i in range(3, 13)]
    rate = sum(r.success for r in results) / len(results)
    assert rate >= (0.95 if split == "id" else 0.90), [r.seed for r in results if not r.success]
    env.close()
