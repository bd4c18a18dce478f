"""Rubric semantics: bounded, monotonic progress; totals equal their parts; hold times and latching."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from conftest import GYM_IDS, TASKS, put_object

from wallbench.env import WallbenchEnv
from wallbench.evaluation.rollout import run_episode


def _expected_progress(stages):
    total = sum(s["weight"] for s in stages if s["applicable"])
    return 1.0 if total == 0 else sum(s["weight"] for s in stages if s["applicable"] and s["reached"]) / total


@pytest.mark.parametrize("task", TASKS)
def test_progress_bounded_monotonic_and_equal_to_stage_records(task, env_cache):
    env = env_cache(task, split="id", control_mode="ee_pose", obs_mode="state")
    seen = []

    def on_step(env, obs, info, expert):
        assert 0.0 <= info["progress"] <= 1.0
        assert info["progress"] == pytest.approx(_expected_progress(info["stages"]))
        if seen:
            assert info["progress"] >= seen[-1], "progress went backwards"
        seen.append(info["progress"])

    result = run_episode(env, "expert", seed=11, on_step=on_step)
    assert result.success and seen[-1] == 1.0
    # Reached stages record when; the step of the last one is the episode's last step.
    reached = [s["reached_step"] for s in result.stages if s["applicable"]]
    assert all(step is not None for step in reached) and max(reached) == result.steps


@pytest.mark.parametrize("task", TASKS)
def test_rewards_sum_to_final_progress(task, env_cache):
    env = env_cache(task, split="id", control_mode="ee_pose", obs_mode="state")
    from wallbench.tasks import hooks_for

    env.reset(seed=4)
    expert = hooks_for(env.spec_task).expert(env)
    expert.reset()
    total = 0.0
    for _ in range(env.spec_task.max_episode_steps):
        _, reward, terminated, _, info = env.step(expert.act())
        total += reward
        if terminated:
            break
    assert total == pytest.approx(info["progress"])


def _cup_on_centred_plate(env: WallbenchEnv) -> None:
    centre = env.sim.anchors["table_center"]
    plate, cup = env.sim.entity("plate").geometry, env.sim.entity("cup").geometry
    put_object(env, "plate", centre + [0, 0, plate.half_height])
    put_object(env, "cup", centre + [0, 0, 2 * plate.half_height + cup.half_height + 0.0005], yaw=-math.pi / 2)


def test_hold_steps_and_latching_on_real_state():
    env = WallbenchEnv("PickPlaceCup", obs_mode="state")
    # A seed where the cup starts inverted and the plate misplaced: every stage applicable.
    seed = next(
        s
        for s in range(100)
        if (lambda d: d["cup_inverted"] and d["plate_misplaced"])(env.reset(seed=s)[1]["episode"]["details"])
    )
    env.reset(seed=seed)
    rubric = env.rubric
    assert all(s.applicable for s in rubric.states)
    _cup_on_centred_plate(env)
    hold = {spec.name: spec.hold_steps for spec in rubric.specs}
    for step in range(1, max(hold.values()) + 1):
        rubric.update(step)
        for spec, state in zip(rubric.specs, rubric.states):
            assert state.holds, spec.name
            assert state.reached == (step >= hold[spec.name]), (spec.name, step)
    assert rubric.progress == 1.0 and rubric.success
    assert all(s.reached_step == hold[s.name] for s in rubric.states)
    # Knock the cup off: the stages stay reached (latched) but success needs the end state.
    put_object(env, "cup", env.sim.anchors["table_center"] + [0.0, 0.25, env.sim.entity("cup").geometry.half_height])
    rubric.update(50)
    assert rubric.progress == 1.0
    assert not rubric.success
    assert not rubric.states[-1].holds and rubric.states[-1].reached


def test_a_glitch_shorter_than_the_hold_time_earns_nothing():
    env = WallbenchEnv("PickPlaceCup", obs_mode="state")
    seed = next(s for s in range(100) if env.reset(seed=s)[1]["episode"]["details"]["plate_misplaced"])
    env.reset(seed=seed)
    plate = env.sim.entity("plate")
    start = env.sim.data.qpos[plate.qpos_adr : plate.qpos_adr + 3].copy()
    rubric = env.rubric
    stage = [s.name for s in rubric.specs].index("plate_centered")
    centre = env.sim.anchors["table_center"] + [0, 0, plate.geometry.half_height]
    assert rubric.states[stage].applicable and rubric.specs[stage].hold_steps > 2
    for step in range(1, 30):
        put_object(env, "plate", centre if step % 3 else start)  # centred for two steps at a time, never longer
        rubric.update(step)
        assert rubric.states[stage].streak <= 2
    assert not rubric.states[stage].reached
    for step in range(30, 30 + rubric.specs[stage].hold_steps):
        put_object(env, "plate", centre)
        rubric.update(step)
    assert rubric.states[stage].reached


def test_stage_true_at_reset_is_not_applicable():
    env = WallbenchEnv("PickPlaceCup", obs_mode="state")
    for seed in range(30):
        _, info = env.reset(seed=seed)
        details = info["episode"]["details"]
        stages = {s["name"]: s for s in info["stages"]}
        assert stages["cup_upright"]["applicable"] == details["cup_inverted"]
        assert stages["plate_centered"]["applicable"] == details["plate_misplaced"]
        assert stages["cup_on_plate"]["applicable"]
        assert info["progress"] == 0.0


@pytest.mark.parametrize("gym_id", GYM_IDS)
def test_zero_policy_runs_to_the_step_limit(gym_id):
    """Episodes neither end at step 1 nor run past the card's limit."""
    env = gym.make(gym_id, obs_mode="state", control_mode="ee_delta")
    env.reset(seed=2)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(20))
        steps += 1
    assert truncated and not terminated
    assert steps == env.spec.max_episode_steps
    assert info["progress"] == 0.0
    env.close()
