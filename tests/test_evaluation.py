"""The evaluation runner against real parts: worker processes, a real SQLite store, policies loaded
from a file (the in-process adapter), real MuJoCo episodes, and a real ``kill -9``."""

from __future__ import annotations

import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import made_up_record

from wallbench.errors import ConfigError
from wallbench.evaluation.policies import resolve
from wallbench.evaluation.protocol import MAX_CHUNK, MAX_SUBTASK_CHARS, PolicyFault, check_chunk
from wallbench.evaluation.records import EpisodeRecord, Latency, load_records
from wallbench.evaluation.runner import EvalConfig, jobs_for, make_config, run_jobs
from wallbench.evaluation.stats import bootstrap_mean, paired, summarize, wilson
from wallbench.evaluation.store import ResultsStore
from wallbench.seeding import episode_seed

POLICIES = Path(__file__).parent / "eval_policies.py"
TASK = "InstructionPickPlace"  # short episodes (220 steps at most)
KEYS = ("task", "split", "episode_index", "seed", "progress", "success", "steps", "stages", "failure", "instruction")


def _store(tmp_path: Path, name: str = "results.db") -> ResultsStore:
    return ResultsStore(f"sqlite:///{tmp_path / name}")


def _records(store: ResultsStore, run_id: str) -> list[EpisodeRecord]:
    return load_records(store, run_id)


def _same(records):
    return [{k: getattr(r, k) for k in KEYS} for r in records]


_record = made_up_record


# ----------------------------------------------------------------------------- protocol
def test_chunks_are_checked():
    assert check_chunk(np.zeros(20), 20).shape == (1, 20)
    assert check_chunk(np.zeros((8, 20)), 20).shape == (8, 20)
    assert check_chunk(np.zeros((MAX_CHUNK, 20), dtype=np.int64), 20).dtype == np.float64  # integers are numbers
    refused = [
        (np.zeros(19), "bad_shape", "expected"),
        (np.zeros((0, 20)), "bad_shape", "expected"),
        (np.zeros((MAX_CHUNK + 1, 20)), "bad_shape", f"at most {MAX_CHUNK}"),
        ("go", "bad_action", "text"),
        (np.array(["0.1"] * 20), "bad_action", "text"),
        (np.ones(20, dtype=bool), "bad_action", "booleans"),
        (np.ones(20, dtype=complex), "bad_action", "complex numbers"),
        ([None] * 20, "bad_action", "objects"),
        ({"action": 1}, "bad_action", "objects"),
    ]
    for bad, kind, says in refused:
        with pytest.raises(PolicyFault, match=says) as err:
            check_chunk(bad, 20)
        assert err.value.kind == kind
    chunk = np.zeros((3, 20))
    chunk[2, 5] = np.inf
    with pytest.raises(PolicyFault, match="non_finite: act\\(\\) returned inf at chunk step 2, index 5"):
        check_chunk(chunk, 20)


def test_policy_specs_are_checked():
    assert resolve("expert").control_mode == "ee_pose"
    spec = resolve(f"{POLICIES}:Still")
    assert spec.control_mode == "ee_delta" and spec.obs_mode == "state" and len(spec.hash) == 64
    # the built-in references share one module, and so may a user's classes: the class is in the hash
    assert len({resolve(name).hash for name in ("expert", "random_choice", "zero", "zero_joint")}) == 4
    assert resolve(f"{POLICIES}:Still").hash != resolve(f"{POLICIES}:Chunked").hash
    for bad, message in [
        ("nonsense", "a policy spec is one of: expert, random_choice"),
        (f"{POLICIES}:Missing", "has no class 'Missing'"),
        (f"{POLICIES}:NotAPolicy", "has no reset()"),
        ("no_such_module_xyz:Policy", "cannot be imported"),
        ("/no/such/file.py:Policy", "no file"),
    ]:
        with pytest.raises(ConfigError, match=message):
            resolve(bad)


# ----------------------------------------------------------------------------- seed streams
def test_training_seeds_never_repeat_evaluation_seeds():
    """The eval stream keeps the documented formula (so stored results stay comparable); the train
    stream, which demonstrations use, draws other initial states."""
    assert episode_seed("PickPlaceCup", "id", 0) == 502372575  # SHA-256("wallbench/PickPlaceCup/id/0")[:4]
    for task in ("PickPlaceCup", "PlaceByColor"):
        for split in ("id", "ood"):
            evaluation = {episode_seed(task, split, i) for i in range(500)}
            training = {episode_seed(task, split, i, stream="train") for i in range(500)}
            assert not evaluation & training
    assert jobs_for([TASK], ["id"], 2, stream="train")[1].seed == episode_seed(TASK, "id", 1, stream="train")
    with pytest.raises(ValueError, match="unknown seed stream 'test'; streams: eval, train"):
        episode_seed(TASK, "id", 0, stream="test")


# ----------------------------------------------------------------------------- records and store
def test_expert_records_everything_a_result_needs(tmp_path):
    store = _store(tmp_path)
    config = make_config("expert")
    jobs = jobs_for([TASK], ["id"], 2)
    assert run_jobs(config, jobs, store, workers=1) == 2
    records = _records(store, config.run_id())
    assert [r.episode_index for r in records] == [0, 1]
    for r in records:
        assert r.seed == episode_seed(TASK, "id", r.episode_index)
        assert r.success and r.progress == 1.0 and r.failure is None
        assert r.policy == "expert" and len(r.policy_hash) == 64 and len(r.asset_hash) == 64
        assert [s["name"] for s in r.stages] == ["grasped", "in_container"]
        assert all(s["reached_step"] is not None for s in r.stages)
        assert r.instruction and r.rubric_subtasks and r.policy_subtasks
        assert r.latency_ms.calls == r.steps and r.latency_ms.p95 >= r.latency_ms.p50
        assert r.first_touch["correct"] is True
        assert set(r.versions) == {"wallbench", "mujoco", "numpy"}
    # The store is plain SQLite: one row per episode, queryable without wallbench.
    with sqlite3.connect(tmp_path / "results.db") as db:
        rows = db.execute("select task, split, episode_index, success from episodes order by episode_index").fetchall()
    assert rows == [(TASK, "id", 0, 1), (TASK, "id", 1, 1)]


def test_rerunning_resumes_and_gives_the_same_results(tmp_path):
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:Still")
    assert run_jobs(config, jobs_for([TASK], ["id"], 2), store) == 2
    first = _same(_records(store, config.run_id()))
    resumed = []
    assert run_jobs(config, jobs_for([TASK], ["id"], 4), store, on_resume=resumed.append) == 2  # only the new ones
    assert run_jobs(config, jobs_for([TASK], ["id"], 4), store, on_resume=resumed.append) == 0
    assert resumed == [2, 4]  # told before anything runs, also when nothing is left to run
    records = _records(store, config.run_id())
    assert _same(records)[:2] == first and len(records) == 4
    other = _store(tmp_path, "fresh.db")
    run_jobs(config, jobs_for([TASK], ["id"], 4), other, workers=2)
    assert _same(_records(other, config.run_id())) == _same(records)


def test_chunks_are_executed_and_replanned(tmp_path):
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:Chunked", replan=3)
    run_jobs(config, jobs_for([TASK], ["id"], 1), store)
    (record,) = _records(store, config.run_id())
    assert record.steps == 220 and record.latency_ms.calls == math.ceil(220 / 3)
    assert record.policy_subtasks[0] == (0, "chunk 1") and record.replan == 3


# ----------------------------------------------------------------------------- faults
def test_faulty_policies_fail_their_episodes_and_the_run_goes_on(tmp_path):
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:Faulty")
    n = 12
    assert run_jobs(config, jobs_for([TASK], ["id"], n), store, workers=2) == n
    records = _records(store, config.run_id())
    assert len(records) == n
    expected = {0: None, 1: "raised: RuntimeError: policy blew up", 2: "non_finite", 3: "bad_shape"}
    kinds = set()
    for r in records:
        want = expected[r.seed % 4]
        kinds.add(r.seed % 4)
        if want is None:
            assert r.failure is None and r.steps == 220
        else:
            assert r.failure.startswith(want) and not r.success and r.steps == 4, r.failure
    assert kinds == {0, 1, 2, 3}, "the seeds should cover every fault"


def test_a_hanging_policy_times_out_and_its_worker_is_replaced(tmp_path):
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:HangsOnOddSeeds", deadline_s=0.5)
    n = 4
    start = time.perf_counter()
    assert run_jobs(config, jobs_for([TASK], ["id"], n), store, workers=1) == n
    assert time.perf_counter() - start < 60, "a hung act() must not hold the run"
    records = _records(store, config.run_id())
    hung = [r for r in records if r.seed % 2 == 1]
    fine = [r for r in records if r.seed % 2 == 0]
    assert hung and fine
    assert all(r.failure_kind == "deadline" and r.failure.startswith("deadline: ") and r.steps == 0 for r in hung)
    assert all(r.failure is None and r.steps == 220 for r in fine)


def test_an_act_holding_the_gil_past_the_deadline_is_stopped_and_recorded_as_deadline(tmp_path):
    """act() blocks in C with the GIL held (ctypes.PyDLL): no thread of its worker can run, so the
    worker's supervisor stops it from outside, a few seconds after the deadline at most."""
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:HoldsTheGIL", deadline_s=1.0)
    (job,) = [j for j in jobs_for([TASK], ["id"], 4) if j.seed % 2 == 1][:1]
    start = time.perf_counter()
    assert run_jobs(config, [job], store) == 1
    took = time.perf_counter() - start
    (record,) = _records(store, config.run_id())
    assert record.failure_kind == "deadline" and record.steps == 2 and not record.success, record.failure
    assert took < 20, f"{took:.1f} s for a 1 s deadline (worker start included)"
    assert summarize([record])[0]["failures"]["deadline"]["count"] == 1


def test_kill_minus_9_then_the_same_command_completes_with_identical_results(tmp_path):
    db = tmp_path / "killed.db"
    cmd = [sys.executable, "-m", "wallbench.cli", "eval", "--policy", "expert", "--tasks", TASK]
    cmd += ["--splits", "id", "--episodes", "8", "--workers", "1", "--store", f"sqlite:///{db}", "--json"]
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 240
    done = 0
    while time.time() < deadline and proc.poll() is None:
        time.sleep(0.3)
        if db.exists():
            try:
                with sqlite3.connect(db) as conn:
                    done = conn.execute("select count(*) from episodes").fetchone()[0]
            except sqlite3.OperationalError:
                continue
            if done >= 2:
                break
    assert proc.poll() is None, "the run ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # the runner and its worker, mid-run
    proc.wait()
    with sqlite3.connect(db) as conn:
        partial = conn.execute("select count(*) from episodes").fetchone()[0]
    assert 2 <= partial < 8
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, timeout=300)
    config = make_config("expert")
    resumed = _records(ResultsStore(f"sqlite:///{db}"), config.run_id())
    fresh = _store(tmp_path, "fresh.db")
    run_jobs(config, jobs_for([TASK], ["id"], 8), fresh)
    assert len(resumed) == 8
    assert _same(resumed) == _same(_records(fresh, config.run_id()))


# ----------------------------------------------------------------------------- statistics
def test_wilson_interval_known_values():
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    assert wilson(0, 10)[0] == 0.0 and wilson(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)
    assert wilson(10, 10)[1] == pytest.approx(1.0) and wilson(0, 0) == (0.0, 1.0)


def test_bootstrap_interval_brackets_the_mean_and_is_reproducible():
    values = np.random.default_rng(3).uniform(0, 1, 40)
    lo, hi = bootstrap_mean(values)
    assert lo < values.mean() < hi and hi - lo < 0.25
    assert bootstrap_mean(values) == (lo, hi)
    assert bootstrap_mean([1.0] * 5) == (1.0, 1.0)


def test_summary_per_task_and_split():
    records = [
        _record(index=i, progress=p, success=p == 1.0, latency_ms=Latency(1, 2.0, 2.0, 2.0, 2.0))
        for i, p in enumerate((1.0, 1.0, 0.5, 0.0))
    ]
    records.append(_record(split="ood", kind="raised"))
    rows = summarize(records)
    assert [(r["task"], r["split"], r["episodes"]) for r in rows] == [("T", "id", 4), ("T", "ood", 1)]
    assert rows[0]["mean_progress"] == 0.625 and rows[0]["success_rate"] == 0.5
    assert rows[0]["success_ci95"] == wilson(2, 4) and rows[0]["mean_latency_ms"] == 2.0
    assert rows[1]["failed"] == 1 and rows[1]["mean_latency_ms"] is None
    example = {"task": "T", "split": "ood", "episode_index": 0, "reason": "raised: made up"}
    assert rows[1]["failures"] == {"raised": {"count": 1, "example": example}}


def test_first_n_episodes_are_recorded_as_mp4(tmp_path):
    import imageio.v3 as iio

    store = _store(tmp_path)
    config = make_config("expert")
    jobs = jobs_for([TASK], ["id"], 2, video_dir=str(tmp_path / "videos"), videos=1)
    run_jobs(config, jobs, store)
    first, second = _records(store, config.run_id())
    assert first.video and second.video is None
    frames = iio.imread(first.video, index=None)
    assert frames.shape[0] == first.steps + 1 and frames.shape[-1] == 3 and frames.std() > 10
    assert sorted(p.name for p in (tmp_path / "videos").iterdir()) == [f"{TASK}_id_0000.mp4"]


def test_paired_comparison_on_identical_seeds():
    def rec(i, p):
        return _record(index=i, progress=p, success=p == 1.0)

    a = [rec(i, 0.5) for i in range(6)]
    b = [rec(i, 1.0 if i < 4 else 0.5) for i in range(6)] + [rec(9, 1.0)]  # episode 9 has no pair
    (row,) = paired(a, b)
    assert row["pairs"] == 6 and row["b_better"] == 4 and row["a_better"] == 0
    assert row["progress_diff"] == pytest.approx(2 / 6) and row["success_diff"] == pytest.approx(4 / 6)
    lo, hi = row["progress_diff_ci95"]
    assert 0 < lo < row["progress_diff"] < hi <= 0.5


def test_ray_backend_gives_the_local_backends_results(tmp_path):
    """A real local Ray runtime (started here, 2 CPUs), the same seeds: identical records."""
    ray = pytest.importorskip("ray", reason="the ray extra is not installed")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        config = make_config(f"{POLICIES}:Faulty")
        jobs = jobs_for([TASK], ["id", "ood"], 3)
        on_ray, local = _store(tmp_path, "ray.db"), _store(tmp_path, "local.db")
        assert run_jobs(config, jobs, on_ray, workers=2, backend="ray") == 6
        run_jobs(config, jobs, local, workers=2)
        assert _same(_records(on_ray, config.run_id())) == _same(_records(local, config.run_id()))
        assert any(r.failure for r in _records(on_ray, config.run_id()))  # faults cross the backend too
        assert run_jobs(config, jobs, on_ray, workers=2, backend="ray") == 0  # and it resumes
    finally:
        ray.shutdown()


def test_oracle_paradigm_gives_the_policy_the_current_subtask(tmp_path, monkeypatch):
    from tests.eval_policies import REPLAY_ENV
    from wallbench.evaluation.rollout import make_env
    from wallbench.tasks import hooks_for

    env = make_env(TASK, "id", "expert")  # the expert's actions on episode 0, for the replaying policy
    env.reset(seed=jobs_for([TASK], ["id"], 1)[0].seed)
    expert = hooks_for(env.spec_task).expert(env)
    expert.reset()
    actions, done = [], False
    while not done:
        actions.append(expert.act())
        _, _, terminated, truncated, _ = env.step(actions[-1])
        done = terminated or truncated
    np.save(tmp_path / "actions.npy", np.asarray(actions))
    monkeypatch.setenv(REPLAY_ENV, str(tmp_path / "actions.npy"))
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:ReplayEchoingOracle", instructions="oracle")
    run_jobs(config, jobs_for([TASK], ["id"], 1), store)
    (record,) = _records(store, config.run_id())
    assert record.failure is None and record.success and record.instructions == "oracle"
    # the policy saw each subtask from the very step the rubric moved on to it
    assert len(record.rubric_subtasks) >= 2
    assert record.policy_subtasks == record.rubric_subtasks
    assert record.policy_subtasks[0][1].startswith("Pick up the ")
    assert not record.privileged
    with pytest.raises(ValueError, match="paradigms: flat, oracle, llm, self"):
        make_config("zero", instructions="gpt")


def test_a_user_policy_never_gets_the_simulator(tmp_path):
    """The scripted expert renamed as a user policy once went through at full success, stored as a
    vision policy. Now it is never bound to the env: it fails, and nothing is marked privileged
    that was not; the built-in expert's records say privileged."""
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:MyVisionPolicy")
    run_jobs(config, jobs_for([TASK], ["id"], 1), store)
    (record,) = _records(store, config.run_id())
    assert not record.success and "bind_env was called" not in (record.failure or "")
    assert record.failure.startswith("raised: RuntimeError: the scripted expert reads the simulator"), record.failure
    assert record.obs_mode == "rgb" and record.privileged is False
    expert = make_config("expert")
    run_jobs(expert, jobs_for([TASK], ["id"], 1), store)
    (record,) = _records(store, expert.run_id())
    assert record.success and record.privileged is True


def test_a_policy_asking_for_privileged_state_is_marked_privileged(tmp_path):
    from wallbench.evaluation.stats import summarize

    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:Still", obs_mode="rgb+state+privileged")
    assert config.obs_mode == "state"  # the class says what it sees ...
    config = make_config(f"{POLICIES}:SeesPrivileged")
    run_jobs(config, jobs_for([TASK], ["id"], 1), store)
    (record,) = _records(store, config.run_id())
    assert record.failure is None and record.privileged is True
    assert summarize([record])[0]["privileged"] is True


def test_self_checks(tmp_path):
    from wallbench.evaluation.checks import diversity_check, instruction_check, reference_checks

    good = [_record(index=i, initial_state=h) for i, h in enumerate("abc")]
    assert diversity_check(good).ok
    repeated = diversity_check(good + [_record(index=3, initial_state="a")])
    assert not repeated.ok and "T/id" in repeated.detail
    assert instruction_check(make_config("zero")).ok
    blind = EvalConfig("ws://h:1?map=images.face_view:observation/image", "hash", "ee_pose", "rgb")
    assert not instruction_check(blind).ok
    store = _store(tmp_path)
    checks = reference_checks(jobs_for([TASK], ["id"], 2), store, workers=2, per_split=1)
    assert [(c.name, c.ok) for c in checks] == [("expert reference", True), ("zero reference", True)]


def test_an_overlong_subtask_is_cut_and_counted(tmp_path):
    store = _store(tmp_path)
    config = make_config(f"{POLICIES}:TalksTooMuch")
    run_jobs(config, jobs_for([TASK], ["id"], 1), store)
    (record,) = _records(store, config.run_id())
    assert record.failure is None
    assert [len(text) for _, text in record.policy_subtasks] == [MAX_SUBTASK_CHARS]
    assert record.policy_subtasks_cut == record.latency_ms.calls  # every call said too much


# ----------------------------------------------------------------------------- OOD axes
OOD_TASK = "PickPlaceCup"  # OOD axes: objects, textures, lighting, camera, instruction


def _initial_state(info) -> str:
    """What a record's ``initial_state`` is: the hash of the reset's ``info["episode"]``."""
    import hashlib
    import json

    return hashlib.sha256(json.dumps(info["episode"], sort_keys=True).encode()).hexdigest()


def test_a_run_varying_only_some_ood_axes_is_its_own_run_of_those_episodes(tmp_path):
    import gymnasium as gym

    from wallbench.engine.spec import load_task
    from wallbench.evaluation.loop import make_env

    store = _store(tmp_path)
    every, lighting = make_config("zero"), make_config("zero", ood_axes=("lighting",))
    assert lighting.ood_axes == ("lighting",) and every.ood_axes == ()
    assert lighting.run_id() != every.run_id()
    jobs = jobs_for([OOD_TASK], ["ood"], 2)
    assert run_jobs(every, jobs, store) == 2
    assert run_jobs(lighting, jobs, store) == 2
    configs = {run.run_id: run.config for run in store.runs()}
    assert configs[lighting.run_id()]["ood_axes"] == ["lighting"]  # recorded: 'wallbench runs show' prints it
    assert "ood_axes" not in configs[every.run_id()]
    by_key = {r.key: r for r in _records(store, every.run_id())}
    env = gym.make(load_task(OOD_TASK).gym_id, split="ood", ood_axes=["lighting"], obs_mode="state")
    try:
        records = _records(store, lighting.run_id())
        assert len(records) == 2
        for r in records:
            assert r.seed == by_key[r.key].seed
            assert r.initial_state != by_key[r.key].initial_state  # not the all-axes OOD episode ...
            _, info = env.reset(seed=r.seed)
            assert info["ood_axes"] == ["lighting"]
            assert r.initial_state == _initial_state(info)  # ... but the env's with those axes, same seed
    finally:
        env.close()
    # the envs the workers make: the ood split varies lighting only, the id split ignores ood_axes
    assert make_env(lighting, OOD_TASK, "ood").variant.ood_axes == {"lighting"}
    assert make_env(lighting, OOD_TASK, "id").variant == make_env(every, OOD_TASK, "id").variant
    assert make_env(every, OOD_TASK, "ood").variant.ood_axes == set(load_task(OOD_TASK).ood_axes)


def test_an_empty_ood_axes_leaves_the_recorded_config_and_run_id_as_before():
    config = make_config("zero")
    before = {  # EvalConfig.public()'s keys before ood_axes existed: their hash is every stored run's id
        "policy",
        "policy_hash",
        "control_mode",
        "obs_mode",
        "replan",
        "deadline_s",
        "image_size",
        "cameras",
        "trust_pickles",
        "instructions",
        "planner_url",
        "planner_model",
        "plan_every",
        "harness",
    }
    assert set(config.public()) == before
    assert make_config("zero", ood_axes=()).run_id() == config.run_id()
    both = make_config("zero", ood_axes=("lighting", "camera", "lighting"))
    assert both.ood_axes == ("camera", "lighting") and both.public()["ood_axes"] == ("camera", "lighting")
    assert both.run_id() == make_config("zero", ood_axes=("camera", "lighting")).run_id() != config.run_id()
    with pytest.raises(ValueError, match="unknown OOD axis 'weather'; OOD axes: objects, colors, .*instruction"):
        make_config("zero", ood_axes=("weather",))


def test_eval_refuses_an_unknown_ood_axis_and_ood_axes_without_the_ood_split(tmp_path):
    def wallbench_eval(*args: str) -> tuple[int, str]:
        cmd = [sys.executable, "-m", "wallbench.cli", "eval", "--policy", "zero", "--tasks", OOD_TASK, "--episodes"]
        cmd += ["1", "--store", f"sqlite:///{tmp_path / 'cli.db'}", *args]
        env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), COLUMNS="250")
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
        return out.returncode, " ".join(out.stderr.replace("│", " ").split())  # the usage box, as one line

    code, err = wallbench_eval("--splits", "ood", "--ood-axes", "lighting,weather")
    assert code == 2, err
    assert "OOD axis 'weather' is not defined" in err
    assert "its OOD axes are: objects, textures, lighting, camera, instruction" in err
    code, err = wallbench_eval("--splits", "id", "--ood-axes", "lighting")
    assert code == 2, err
    assert "--splits id has no ood split" in err and "add ood to --splits" in err
    assert not (tmp_path / "cli.db").exists()  # refused before anything ran


# ----------------------------------------------------------------------------- noise-injected demonstrations
class _Trace:
    """A recorder: the actions it is told of and the measured hand positions it observes."""

    def __init__(self):
        self.actions, self.hands = [], []

    def act(self, t, action):
        self.actions.append(np.array(action, dtype=np.float64))

    def observe(self, t, obs, images, info):
        self.hands.append(np.concatenate([obs["proprio_ee"][0:3], obs["proprio_ee"][7:10]]))


def test_action_noise_moves_the_hands_and_recorders_get_the_policys_own_actions():
    """DART-style demonstrations: the env executes the policy's ee_pose targets plus a correlated
    offset on the hand positions; recorders (the dataset capture among them) get the policy's own
    actions, so an expert's recorded labels are its corrections. Holding a pose shows it plainly."""
    from wallbench.evaluation.loop import make_env, run_episode
    from wallbench.evaluation.policies import instantiate

    policy = f"{POLICIES}:HoldsItsFirstPose"
    traces = {}
    for noise in (0.0, 0.01):
        config = make_config(policy, action_noise_m=noise)
        env, trace = make_env(config, TASK, "id"), _Trace()
        record = run_episode(
            env, instantiate(policy), jobs_for([TASK], ["id"], 1)[0], config=config, observers=[trace], max_steps=80
        )
        assert record.recording_errors == () and len(trace.actions) == 80
        traces[noise] = trace
        env.close()
    for trace in traces.values():  # what was recorded: the policy's actions, all alike
        assert all(np.array_equal(a, trace.actions[0]) for a in trace.actions)
    still, shaken = (np.stack(traces[n].hands[20:]).std(0).max() for n in (0.0, 0.01))
    assert still < 0.001 and 0.003 < shaken < 0.03
    assert make_config(policy, action_noise_m=0.01).run_id() != make_config(policy).run_id()
    assert "action_noise_m" not in make_config(policy).public()
    with pytest.raises(ValueError, match="between 0 and 0.05 m, got 0.2"):
        make_config(policy, action_noise_m=0.2)
    with pytest.raises(ValueError, match="perturbs ee_pose position targets; zero acts in ee_delta"):
        make_config("zero", action_noise_m=0.01)
    with pytest.raises(ValueError, match="perturbs ee_pose position targets; zero_joint acts in joint_pos"):
        make_config("zero_joint", action_noise_m=0.01)


def test_action_noise_is_a_seeded_correlated_offset_of_the_hand_positions_only():
    from types import SimpleNamespace

    import gymnasium as gym

    from wallbench.evaluation.loop import NOISE_CORRELATION, _action_noise

    env = gym.make("wallbench/PickPlaceCup-v2", obs_mode="state")
    base = SimpleNamespace(controller=env.unwrapped.controller)
    env.close()
    action = np.zeros(20, np.float32)
    one, again = _action_noise(base, 7, 0.01), _action_noise(base, 7, 0.01)
    offsets = np.stack([one(action) for _ in range(4000)]).astype(np.float64)
    np.testing.assert_array_equal(offsets[:50], np.stack([again(action) for _ in range(50)]))
    moved = np.flatnonzero(offsets.std(0) > 0)
    assert moved.tolist() == [0, 1, 2, 7, 8, 9]  # the left and right hand position targets
    assert offsets[:, moved].std() == pytest.approx(0.01, rel=0.25)
    lag1 = np.mean([np.corrcoef(offsets[:-1, i], offsets[1:, i])[0, 1] for i in moved])
    assert lag1 == pytest.approx(NOISE_CORRELATION, abs=0.03)
    assert _action_noise(base, 7, 0.0)(action) is action
