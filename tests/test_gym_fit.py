"""wallbench as other Gymnasium code uses it: vector envs (sync and async, whose shared memory
used to blank the instruction), the ``flat`` observation mode plain RL libraries take as is
(stable-baselines3's ``check_env`` and a PPO straight from ``gym.make``), Gymnasium's own
wrappers (``RecordVideo``, ``FlattenObservation``), ``wallbench eval`` in flat mode, and the
offscreen rendering backend ``import wallbench`` picks on a headless machine."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

from wallbench.registry import task_table

TASK = "InstructionPickPlace"
GYM_ID = next(row["gym_id"] for row in task_table() if row["task"] == TASK)
SEEDS = [0, 1]  # two different instructions
SMALL = {"image_size": 32}


def _assert_same(batched, singles, index):
    """Entry ``index`` of a batched dict observation equals the single env's observation."""
    single = singles[index]
    assert set(batched) == set(single)
    for key, value in single.items():
        if key == "images":
            for cam, image in value.items():
                assert np.array_equal(batched["images"][cam][index], image), (key, cam)
        elif key == "instruction":
            assert batched["instruction"][index] == value
        else:
            assert np.array_equal(batched[key][index], value), key


def _compare_vector_env_with_single_envs(mode, vector_kwargs):
    """Same seeds and actions: every entry of the batch (instruction and images included) is what
    a single env gives, after the reset and over three steps."""
    kwargs = dict(obs_mode="rgb+state+privileged", control_mode="ee_delta", **SMALL)
    vec = gym.make_vec(GYM_ID, num_envs=len(SEEDS), vectorization_mode=mode, vector_kwargs=vector_kwargs, **kwargs)
    singles = [gym.make(GYM_ID, **kwargs) for _ in SEEDS]
    try:
        obs, info = vec.reset(seed=SEEDS)
        expected = [env.reset(seed=s)[0] for env, s in zip(singles, SEEDS)]
        assert len(set(o["instruction"] for o in expected)) == 2  # the check can tell them apart
        assert isinstance(obs["instruction"], tuple) and len(obs["instruction"]) == 2
        for i in range(len(SEEDS)):
            _assert_same(obs, expected, i)
            assert info["instruction"][i] == expected[i]["instruction"]
        rng = np.random.default_rng(0)
        for _ in range(3):
            actions = rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32) * 0.01
            obs, reward, _, _, info = vec.step(actions)
            expected = []
            for env, action, r in zip(singles, actions, reward):
                o, single_reward, *_ = env.step(action)
                expected.append(o)
                assert single_reward == pytest.approx(r)
            for i in range(len(SEEDS)):
                _assert_same(obs, expected, i)
    finally:
        vec.close()
        for env in singles:
            env.close()


@pytest.mark.parametrize(
    "mode, vector_kwargs",
    [
        ("sync", None),
        ("async", {"context": "forkserver"}),  # shared memory (the default): the instruction used to read blank
        ("async", {"context": "forkserver", "shared_memory": False}),
    ],
    ids=["sync", "async", "async-no-shared-memory"],
)
def test_vector_envs_match_single_envs_instruction_and_images_included(mode, vector_kwargs):
    """In this process, which has rendered before, the async workers start by forkserver (a forked
    child cannot render: see the test below)."""
    _compare_vector_env_with_single_envs(mode, vector_kwargs)


def test_async_vector_env_with_every_default_matches_single_envs():
    """``gym.make_vec(id, num_envs=2, vectorization_mode="async")`` as a user writes it, in a fresh
    interpreter (fork, on Linux, and shared memory)."""
    code = f"""
        import sys
        sys.path.insert(0, {os.path.dirname(__file__)!r})
        from test_gym_fit import _compare_vector_env_with_single_envs
        _compare_vector_env_with_single_envs("async", None)
        print("same")
        """
    out = _python(code, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    assert out.returncode == 0 and out.stdout.strip() == "same", out.stdout + out.stderr


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
@pytest.mark.filterwarnings("ignore:.*ERROR. (Traceback|Raising the last exception|Received the following error)")
def test_a_child_forked_after_rendering_refuses_to_render_instead_of_hanging():
    from wallbench.errors import ConfigError

    env = gym.make(GYM_ID, obs_mode="rgb", **SMALL)
    env.reset(seed=0)  # this process renders
    vec = gym.make_vec(
        GYM_ID, num_envs=1, vectorization_mode="async", vector_kwargs={"context": "fork"}, obs_mode="rgb", **SMALL
    )
    try:
        with pytest.raises(ConfigError, match="forked from one that had already rendered"):
            vec.reset(seed=[0])
    finally:
        vec.close()
        env.close()


def test_async_instructions_without_copy_are_read_live():
    """With ``copy=False`` the vector env hands out its shared buffer: the instructions in it follow
    the episodes (and copying them gives plain strings)."""
    import copy

    vec = gym.make_vec(GYM_ID, num_envs=2, vectorization_mode="async", vector_kwargs={"copy": False}, obs_mode="state")
    single = gym.make(GYM_ID, obs_mode="state")
    try:
        obs, _ = vec.reset(seed=SEEDS)
        first = copy.deepcopy(obs["instruction"])
        assert first == tuple(single.reset(seed=s)[0]["instruction"] for s in SEEDS)
        assert type(first) is tuple and all(type(t) is str for t in first)
        obs, _ = vec.reset(seed=[2, 3])
        assert list(obs["instruction"]) == [single.reset(seed=s)[0]["instruction"] for s in (2, 3)]
    finally:
        vec.close()
        single.close()


# ----------------------------------------------------------------------------- obs_mode="flat"
def test_flat_is_proprioception_then_object_poses_and_the_instruction_is_in_info():
    from wallbench.env import OBS_MODES, obs_mode_sees
    from wallbench.evaluation.policies import is_privileged
    from wallbench.evaluation.sb3 import FlatState

    assert "flat" in OBS_MODES and obs_mode_sees("flat") == (False, True)
    assert is_privileged("zero", "flat") and not is_privileged("zero", "state")
    flat_env = gym.make(GYM_ID, obs_mode="flat", control_mode="ee_delta")
    dict_env = gym.make(GYM_ID, obs_mode="state+privileged", control_mode="ee_delta")
    space = flat_env.observation_space
    assert isinstance(space, gym.spaces.Box) and space.dtype == np.float32
    assert space.shape == (len(flat_env.unwrapped.flat_layout),)
    assert flat_env.unwrapped.flat_layout[0].startswith("proprio_ee.")
    assert flat_env.unwrapped.flat_layout[-7:] == flat_env.unwrapped.privileged_layout[-7:]
    flat, info = flat_env.reset(seed=3)
    raw, _ = dict_env.reset(seed=3)
    assert flat.dtype == np.float32 and flat in space
    layout = np.concatenate([raw["proprio_ee"], raw["proprio_joint"], raw["privileged"]]).astype(np.float32)
    assert np.array_equal(flat, layout)
    assert np.array_equal(FlatState(dict_env).observation(raw), flat)  # the wrapper's layout is the mode's
    assert FlatState(flat_env).observation_space == space  # and on a flat env it changes nothing
    assert info["instruction"] == raw["instruction"]
    action = np.full(flat_env.action_space.shape, 0.01, np.float32)
    flat, _, _, _, info = flat_env.step(action)
    raw, _, _, _, _ = dict_env.step(action)
    assert np.array_equal(
        flat, np.concatenate([raw["proprio_ee"], raw["proprio_joint"], raw["privileged"]]).astype(np.float32)
    )
    assert info["instruction"] == raw["instruction"]
    flat_env.close()
    dict_env.close()


def test_sb3_check_env_passes_and_ppo_trains_straight_from_gym_make():
    sb3 = pytest.importorskip(
        "stable_baselines3", reason="stable-baselines3 is not installed (pip install 'wallbench[sb3]')"
    )
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(GYM_ID, obs_mode="flat", control_mode="ee_delta")
    with pytest.warns(UserWarning, match="symmetric and normalized Box action space"):
        check_env(env)  # raises on anything wrong; warns only that the actions are not in [-1, 1]
    model = sb3.PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == env.action_space.shape
    env.close()


# ----------------------------------------------------------------------------- Gymnasium's wrappers
def test_flatten_observation_on_flat_and_on_dict_modes():
    """On ``flat`` it changes nothing. On a dict mode it works too, but the instruction becomes 512
    character codes (padded with the charset size) and images their pixels: use ``flat``, or drop
    the instruction first (``FilterObservation``)."""
    from gymnasium.wrappers import FilterObservation, FlattenObservation

    flat_env = gym.make(GYM_ID, obs_mode="flat")
    wrapped = FlattenObservation(flat_env)
    assert wrapped.observation_space.shape == flat_env.observation_space.shape
    obs, _ = wrapped.reset(seed=1)
    assert np.array_equal(obs, flat_env.unwrapped._observation())
    state = gym.make(GYM_ID, obs_mode="state")
    flattened = FlattenObservation(state)
    assert flattened.observation_space.shape == (20 + 22 + 512,)
    obs, _ = flattened.reset(seed=1)
    # keys in sorted order: the instruction's 512 character codes come first (float64 now, like the rest)
    text = gym.spaces.unflatten(state.observation_space["instruction"], obs[:512].astype(np.int32))
    assert text == state.unwrapped.episode.instruction
    filtered = FlattenObservation(
        FilterObservation(gym.make(GYM_ID, obs_mode="state"), ["proprio_ee", "proprio_joint"])
    )
    assert filtered.observation_space.shape == (42,)
    for env in (wrapped, flattened, filtered):
        env.close()


def test_record_video_writes_an_mp4(tmp_path):
    pytest.importorskip("moviepy", reason="RecordVideo needs moviepy (pip install 'wallbench[video]')")
    import imageio.v2 as imageio
    from gymnasium.wrappers import RecordVideo

    env = gym.make(GYM_ID, obs_mode="flat", control_mode="ee_delta", render_mode="rgb_array", **SMALL)
    env = RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda episode: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(4):
        env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
    frames = imageio.mimread(str(videos[0]), memtest=False)
    assert len(frames) == 5 and frames[0].shape == (32, 48, 3)  # reset + 4 steps; the head view and the wrists


# ----------------------------------------------------------------------------- wallbench eval
FLAT_POLICY = """
import numpy as np


class FlatStill:
    control_mode = "ee_delta"

    def reset(self, episode_info):
        assert episode_info["obs_mode"] == "flat"
        self.dim = episode_info["action_dim"]

    def act(self, observation):
        assert isinstance(observation, np.ndarray) and observation.dtype == np.float32, type(observation)
        assert observation.ndim == 1 and observation.size > 42
        return np.zeros(self.dim)
"""


def test_wallbench_eval_runs_an_in_process_policy_on_flat_observations(tmp_path):
    policy = tmp_path / "flat_policy.py"
    policy.write_text(FLAT_POLICY)
    store = f"sqlite:///{tmp_path / 'flat.db'}"
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), COLUMNS="200")
    out = subprocess.run(
        [sys.executable, "-m", "wallbench.cli", "eval", "--policy", f"{policy}:FlatStill", "--obs-mode", "flat"]
        + ["--tasks", TASK, "--splits", "id", "--episodes", "1", "--store", store, "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    from wallbench.evaluation.store import ResultsStore

    results = ResultsStore(store)
    records = [r for run in results.runs() for r in results.records(run.run_id)]
    assert len(records) == 1
    assert records[0]["failure"] is None and records[0]["obs_mode"] == "flat" and records[0]["privileged"]


# ----------------------------------------------------------------------------- headless rendering
def _python(code: str, **env_changes: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    env.update({k: v for k, v in env_changes.items() if v is not None})
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, env=env, timeout=120
    )


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the offscreen default is for Linux")
def test_import_wallbench_picks_offscreen_rendering_on_a_headless_machine():
    """The README's snippet, with MUJOCO_GL unset and no display: images render."""
    out = _python(
        f"""
        import os, sys
        import gymnasium as gym
        import wallbench
        assert "mujoco" not in sys.modules or os.environ["MUJOCO_GL"]
        env = gym.make("{GYM_ID}", obs_mode="rgb", image_size=32)
        obs, info = env.reset(seed=3)
        print(os.environ["MUJOCO_GL"], obs["images"]["face_view"].shape, obs["images"]["face_view"].max() > 0)
        """
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["egl", "(32,", "32,", "3)", "True"]


def test_import_wallbench_leaves_a_chosen_backend_and_a_display_alone():
    code = "import os, wallbench; print(os.environ.get('MUJOCO_GL', '-'))"
    assert _python(code, MUJOCO_GL="osmesa").stdout.strip() == "osmesa"
    assert _python(code, DISPLAY=":0").stdout.strip() == "-"
    assert _python(code, WAYLAND_DISPLAY="wayland-0").stdout.strip() == "-"


def test_flat_runs_record_videos_and_refuse_paradigms_that_need_a_subtask_key(tmp_path):
    import imageio.v3 as iio

    from wallbench.evaluation.jobs import jobs_for, make_config
    from wallbench.evaluation.records import load_records
    from wallbench.evaluation.runner import run_jobs
    from wallbench.evaluation.store import ResultsStore

    policy = tmp_path / "flat_policy.py"
    policy.write_text(
        "import numpy as np\n"
        "class Hold:\n"
        "    control_mode = 'ee_delta'\n"
        "    obs_mode = 'flat'\n"
        "    def reset(self, info):\n"
        "        self.dim = info['action_dim']\n"
        "    def act(self, obs):\n"
        "        assert obs.ndim == 1 and obs.dtype == np.float32\n"
        "        return np.zeros(self.dim)\n"
    )
    config = make_config(f"{policy}:Hold", image_size=32)
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    jobs = jobs_for(["InstructionPickPlace"], ["id"], 1, video_dir=str(tmp_path / "videos"), videos=1)
    assert run_jobs(config, jobs, store) == 1
    (record,) = load_records(store, config.run_id())
    assert record.failure is None and record.privileged and not record.recording_errors
    assert iio.imread(record.video, index=None).shape[0] == record.steps + 1
    with pytest.raises(ValueError, match="oracle paradigm gives the policy observation\\['subtask'\\]"):
        make_config(f"{policy}:Hold", instructions="oracle")
