"""The stable-baselines3 adapter, for real: a PPO trained for a few hundred steps on a state-mode
task (through the FlatState wrapper the adapter feeds), saved to a zip, and evaluated by the
runner only when the pickle trust flag is given; and one trained straight on the env's flat
observation mode, evaluated with ``?obs=flat``. Skipped where stable-baselines3 (and torch) are
not installed; CI installs them."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from wallbench.errors import ConfigError
from wallbench.evaluation.runner import jobs_for, make_config, run_jobs
from wallbench.evaluation.sb3 import FLAT_KEYS, FlatState
from wallbench.evaluation.store import ResultsStore
from wallbench.registry import task_table

sb3 = pytest.importorskip(
    "stable_baselines3", reason="stable-baselines3 is not installed (pip install stable-baselines3)"
)
TASK = "InstructionPickPlace"
GYM_ID = next(row["gym_id"] for row in task_table() if row["task"] == TASK)


@pytest.fixture(scope="module")
def ppo_zip(tmp_path_factory):
    env = FlatState(gym.make(GYM_ID, obs_mode="state", control_mode="ee_delta"))
    model = sb3.PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=256)
    path = tmp_path_factory.mktemp("sb3") / "ppo.zip"
    model.save(path)
    env.close()
    return path


@pytest.mark.parametrize("obs_mode", ["state", "state+privileged"])
def test_flat_state_matches_the_state_observation(obs_mode):
    env = gym.make(GYM_ID, obs_mode=obs_mode, control_mode="ee_delta")
    wrapped = FlatState(env)
    flat, _ = wrapped.reset(seed=1)
    raw, _ = env.reset(seed=1)
    assert flat.shape == wrapped.observation_space.shape and flat.dtype == np.float32
    assert FLAT_KEYS == ("proprio_ee", "proprio_joint", "privileged")  # every array entry of a state observation
    parts = [raw["proprio_ee"], raw["proprio_joint"]] + ([raw["privileged"]] if obs_mode != "state" else [])
    assert ("privileged" in raw) == (obs_mode != "state")
    assert np.array_equal(flat, np.concatenate(parts).astype(np.float32))
    env.close()


def test_a_model_on_object_poses_is_named_so_and_marked_privileged(ppo_zip):
    """The fixture's model reads proprioception only: asked for object poses too it refuses with a
    clear error; a spec's obs=state+privileged makes the run privileged."""
    from wallbench.evaluation.policies import is_privileged
    from wallbench.evaluation.sb3 import SB3Policy

    config = make_config(f"sb3:ppo:{ppo_zip}?control=ee_delta&obs=state+privileged", trust_pickles=True)
    assert config.obs_mode == "state+privileged" and is_privileged(config.policy, config.obs_mode)
    assert not is_privileged(f"sb3:ppo:{ppo_zip}?control=ee_delta", "state")
    env = gym.make(GYM_ID, obs_mode="state+privileged", control_mode="ee_delta")
    obs, _ = env.reset(seed=0)
    policy = SB3Policy(f"sb3:ppo:{ppo_zip}?control=ee_delta&obs=state+privileged", trust_pickles=True)
    with pytest.raises(ConfigError, match="reads 42 numbers"):
        policy.act(obs)
    with pytest.raises(ConfigError, match="flat-state models see one of"):
        make_config(f"sb3:ppo:{ppo_zip}?control=ee_delta&obs=rgb", trust_pickles=True)
    env.close()


def test_sb3_zip_needs_the_trust_flag(ppo_zip):
    with pytest.raises(ConfigError, match="contain pickles"):
        make_config(f"sb3:ppo:{ppo_zip}?control=ee_delta")
    with pytest.raises(ConfigError, match="expected sb3:ALGO"):
        make_config(f"sb3:nope:{ppo_zip}", trust_pickles=True)


def test_trained_ppo_is_evaluated_through_the_adapter(ppo_zip, tmp_path):
    store = ResultsStore(f"sqlite:///{tmp_path / 'sb3.db'}")
    config = make_config(f"sb3:ppo:{ppo_zip}?control=ee_delta", trust_pickles=True)
    assert config.control_mode == "ee_delta" and config.obs_mode == "state" and len(config.policy_hash) == 64
    assert run_jobs(config, jobs_for([TASK], ["id"], 2), store, workers=2) == 2
    records = store.records(config.run_id())
    assert all(r["failure"] is None and r["steps"] > 0 for r in records), [r["failure"] for r in records]
    assert all(0.0 <= r["progress"] <= 1.0 for r in records)


def test_the_adapter_acts_as_the_model_predicts(ppo_zip):
    from wallbench.evaluation.sb3 import SB3Policy

    env = gym.make(GYM_ID, obs_mode="state", control_mode="ee_delta")
    wrapped = FlatState(env)
    policy = SB3Policy(f"sb3:ppo:{ppo_zip}?control=ee_delta", trust_pickles=True)
    policy.reset({"action_dim": 20, "control_mode": "ee_delta"})
    model = sb3.PPO.load(str(ppo_zip), device="cpu")
    obs, _ = env.reset(seed=4)
    for _ in range(5):
        expected, _ = model.predict(wrapped.observation(obs), deterministic=True)
        ours = policy.act(obs)
        assert ours.shape == (20,) and np.allclose(ours, expected)
        obs, *_ = env.step(ours)
    assert not np.allclose(ours, 0.0)  # a trained model, not a still one
    env.close()


@pytest.fixture(scope="module")
def flat_ppo_zip(tmp_path_factory):
    """A PPO trained straight on ``gym.make(..., obs_mode="flat")``, no wrapper."""
    env = gym.make(GYM_ID, obs_mode="flat", control_mode="ee_delta")
    model = sb3.PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=128)
    path = tmp_path_factory.mktemp("sb3") / "ppo_flat.zip"
    model.save(path)
    env.close()
    return path


def test_a_model_trained_on_flat_observations_is_evaluated_with_obs_flat(flat_ppo_zip, tmp_path):
    """``?obs=flat`` runs the env in flat mode (privileged); ``?obs=state+privileged`` feeds the same
    numbers through :class:`FlatState`, so both act alike."""
    from wallbench.evaluation.policies import is_privileged
    from wallbench.evaluation.sb3 import SB3Policy

    config = make_config(f"sb3:ppo:{flat_ppo_zip}?control=ee_delta&obs=flat", trust_pickles=True)
    assert config.obs_mode == "flat" and is_privileged(config.policy, config.obs_mode)
    flat_env = gym.make(GYM_ID, obs_mode="flat", control_mode="ee_delta")
    dict_env = gym.make(GYM_ID, obs_mode="state+privileged", control_mode="ee_delta")
    on_flat = SB3Policy(f"sb3:ppo:{flat_ppo_zip}?control=ee_delta&obs=flat", trust_pickles=True)
    on_dict = SB3Policy(f"sb3:ppo:{flat_ppo_zip}?control=ee_delta&obs=state+privileged", trust_pickles=True)
    flat, _ = flat_env.reset(seed=2)
    raw, _ = dict_env.reset(seed=2)
    for _ in range(3):
        action = on_flat.act(flat)
        assert np.array_equal(action, on_dict.act(raw))
        flat, *_ = flat_env.step(action)
        raw, *_ = dict_env.step(action)
    flat_env.close()
    dict_env.close()
    store = ResultsStore(f"sqlite:///{tmp_path / 'flat.db'}")
    assert run_jobs(config, jobs_for([TASK], ["id"], 1), store, workers=1) == 1
    (record,) = store.records(config.run_id())
    assert record["failure"] is None and record["obs_mode"] == "flat" and record["privileged"]
