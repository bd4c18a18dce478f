"""Physics instabilities end the episode as a ``physics`` failure (wallbench.sim.stability).

Each test injects a real instability into real MuJoCo: a gravity so large that accelerations
exceed MuJoCo's bound (``mjWARN_BADQACC``: MuJoCo then resets the whole simulation, as it did under
a flailing policy in TidyBedroom), a NaN velocity, or an object pressed into the table through
contacts made too soft to push it out."""

from __future__ import annotations

import numpy as np
import pytest

from wallbench.env import WallbenchEnv
from wallbench.errors import ConfigError
from wallbench.evaluation.jobs import Job, make_config
from wallbench.evaluation.loop import make_env, run_episode
from wallbench.evaluation.policies import instantiate
from wallbench.evaluation.stats import summarize
from wallbench.sim.stability import MAX_PENETRATION_M, MAX_PENETRATION_STEPS

TASK = "PickPlaceCup"
HOLD = np.r_[np.zeros(6), 1.0, np.zeros(6), 1.0, np.zeros(6)]  # ee_delta: hold still, grippers open


def _env() -> WallbenchEnv:
    # A private env: these tests break its model.
    return WallbenchEnv(TASK, obs_mode="state", control_mode="ee_delta")


def test_a_bad_acceleration_ends_the_episode_as_physics():
    env = _env()
    env.reset(seed=1)  # at reset every body is awake (resting ones sleep later and are not integrated)
    env.sim.model.opt.gravity[:] = (0.0, 0.0, -1e11)  # qacc beyond MuJoCo's 1e10 bound
    obs, reward, terminated, truncated, info = env.step(HOLD)
    assert info["physics_failure"].startswith("physics: MuJoCo warned of bad acceleration")
    assert truncated and not terminated and reward == 0.0 and not info["success"]
    assert info["step"] == 1
    with pytest.raises(ConfigError, match="physics failure"):
        env.step(HOLD)
    env.sim.model.opt.gravity[:] = (0.0, 0.0, -9.81)
    _, info = env.reset(seed=1)  # a reset starts clean
    _, _, _, truncated, info = env.step(HOLD)
    assert "physics_failure" not in info and not truncated
    env.close()


def test_a_nan_velocity_ends_the_episode_as_physics():
    env = _env()
    env.reset(seed=2)
    cup = env.sim.entity("cup")
    env.sim.data.qvel[cup.dof_adr] = np.nan
    *_, truncated, info = env.step(HOLD)
    assert truncated and "bad" in info["physics_failure"]
    env.close()


def test_a_contact_sunk_deep_for_several_steps_ends_the_episode():
    env = _env()
    env.reset(seed=3)
    cup = env.sim.entity("cup")
    m, d = env.sim.model, env.sim.data
    m.geom_solref[cup.geom_ids] = (5.0, 1.0)  # contacts 2500x softer than the default: no push-back
    d.qpos[cup.qpos_adr + 2] -= 0.06  # 6 cm into the table top: it sinks on through it
    deep = []  # per step: is the deepest contact over the limit?
    for _ in range(40):
        *_, truncated, info = env.step(HOLD)
        deep.append(max((-c.dist for c in d.contact[: d.ncon]), default=0.0) > MAX_PENETRATION_M)
        if truncated:
            break
    assert info.get("physics_failure", "").startswith("physics: a contact"), info.get("physics_failure")
    assert "cm deep" in info["physics_failure"]
    # it ends on the MAX_PENETRATION_STEPS-th step in a row over the limit, not before
    assert deep[-MAX_PENETRATION_STEPS:] == [True] * MAX_PENETRATION_STEPS
    assert len(deep) == MAX_PENETRATION_STEPS or not deep[-MAX_PENETRATION_STEPS - 1]
    env.close()


def test_firm_contacts_and_impacts_are_no_instability():
    """The experts' own episodes never trip the monitor (checked over many more seeds by the
    expert check); here, a cup dropped from 30 cm onto the table with the default contacts: the
    impact's deepest contact stays under the limit."""
    env = _env()
    env.reset(seed=4)
    cup = env.sim.entity("cup")
    env.sim.data.qpos[cup.qpos_adr + 2] += 0.30
    deepest = 0.0
    for _ in range(40):
        *_, truncated, info = env.step(HOLD)
        assert "physics_failure" not in info and not truncated
        d = env.sim.data
        deepest = max(deepest, float(-d.contact.dist[: d.ncon].min()) if d.ncon else 0.0)
    assert 0.0 < deepest < MAX_PENETRATION_M, deepest
    env.close()


def test_the_runner_records_physics_failures_apart_from_policy_failures():
    config = make_config("zero")
    env = make_env(config, TASK, "id")
    policy = instantiate("zero")
    env.sim.model.opt.gravity[:] = (0.0, 0.0, -1e11)
    broken = run_episode(env, policy, Job(TASK, "id", 0), config=config)
    env.sim.model.opt.gravity[:] = (0.0, 0.0, -9.81)
    fine = run_episode(env, policy, Job(TASK, "id", 1), config=config)
    assert broken.failure_kind == "physics" and broken.failure.startswith("physics:")
    assert broken.steps == 1 and not broken.success
    assert fine.failure is None and fine.steps == env.spec_task.max_episode_steps
    (row,) = summarize([broken, fine])
    assert row["physics_failures"] == 1 and row["policy_failures"] == 0 and row["failed"] == 1
    assert row["episodes"] == 2  # in the means, with the progress reached before it: counted, not hidden
