"""The training stack and the Diffusion Policy baseline, on real demonstrations: a LeRobotDataset
exported from real MuJoCo expert episodes, real torch training on CPU, real safetensors
checkpoints, and the checkpoint run as a policy by the evaluation runner."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the baselines need torch (the train extra)")
pytest.importorskip("safetensors", reason="the baselines need safetensors (the train extra)")

from conftest import export_demos  # noqa: E402

from wallbench.baselines import checkpoint as ckpt  # noqa: E402
from wallbench.baselines.card import load_card  # noqa: E402
from wallbench.baselines.data import (  # noqa: E402
    STATE_MIN_HALF_SPAN,
    DemoDataset,
    decode_video,
    ee_from_model,
    ee_to_model,
    rot6d_to_rpy,
    rpy_to_rot6d,
)
from wallbench.baselines.rows import ConcatenatedRows, rows_of  # noqa: E402
from wallbench.baselines.train import lr_factor, train  # noqa: E402
from wallbench.errors import ConfigError  # noqa: E402
from wallbench.evaluation.jobs import jobs_for, make_config  # noqa: E402
from wallbench.evaluation.policies import instantiate, resolve, serve_refusal  # noqa: E402
from wallbench.evaluation.records import load_records  # noqa: E402
from wallbench.evaluation.runner import run_jobs  # noqa: E402
from wallbench.evaluation.store import ResultsStore  # noqa: E402
from wallbench.geometry import rpy_to_mat  # noqa: E402

TINY_CARD = str(Path(__file__).parent / "cards" / "tiny_dp.toml")
TASK = "PlaceByColor"
CAMERAS = ["face_view", "left_wrist_view"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    """Two expert demonstrations of PlaceByColor at 32 px, two cameras (the tiny card's)."""
    return export_demos(tmp_path_factory.mktemp("demos"), TASK, CAMERAS)


@pytest.fixture(scope="module")
def trained(demos, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "tiny"
    train(load_card(TINY_CARD, "cpu"), demos, [TASK], out)
    return out


# ----------------------------------------------------------------------------- cards
def test_the_gpu_preset_is_the_reference_diffusion_policy_and_cpu_says_what_it_shrinks():
    gpu, cpu = load_card("dp", "gpu"), load_card("dp", "cpu")
    assert (gpu.observation.horizon, gpu.action.horizon, gpu.action.steps) == (2, 16, 8)
    assert (gpu.observation.image_size, gpu.observation.crop) == (84, 76)
    assert gpu.diffusion["train_steps"] == 100 and gpu.diffusion["schedule"] == "squaredcos_cap_v2"
    assert gpu.diffusion["prediction"] == "epsilon" and gpu.diffusion["clip_sample"] is True
    assert gpu.diffusion["inference"] == "ddim" and 8 <= gpu.diffusion["inference_steps"] <= 16
    assert gpu.model["down_dims"] == [256, 512, 1024] and gpu.model["kernel_size"] == 5 and gpu.model["groups"] == 8
    assert gpu.model["encoder_blocks"] == [2, 2, 2, 2] and gpu.model["encoder_width"] == 64
    t = gpu.train
    assert (t.batch_size, t.lr, t.weight_decay, t.warmup_steps, t.ema_power) == (64, 1e-4, 1e-6, 500, 0.75)
    assert gpu.episodes["PickPlaceCup"] == 500 and gpu.episodes["BlockSpell"] == 1600
    assert gpu.observation.cameras == ("face_view", "left_wrist_view", "right_wrist_view")
    assert gpu.action.control_mode == "ee_pose" and cpu.action.control_mode == "ee_pose"
    # the cpu preset changes sizes, steps and the prediction target, not the horizons or the schedule
    assert cpu.observation.image_size < gpu.observation.image_size and cpu.train.steps < gpu.train.steps
    assert (cpu.observation.horizon, cpu.action.horizon, cpu.action.steps) == (2, 16, 8)
    assert cpu.diffusion["schedule"] == gpu.diffusion["schedule"] and cpu.diffusion["prediction"] == "sample"
    # cpu-images is the cpu preset (it extends it) without the proprioceptive state
    images = load_card("dp", "cpu-images")
    assert images.observation.state == () and cpu.observation.state == ("proprio_ee",)
    assert dataclasses.replace(images, observation=cpu.observation, preset="cpu") == cpu
    # cpu-images-long extends cpu-images (a chain): only the step budget and checkpointing differ
    long = load_card("dp", "cpu-images-long")
    assert long.train.steps > images.train.steps and long.observation == images.observation
    assert dataclasses.replace(long, train=images.train, preset="cpu-images") == images


def test_a_preset_may_only_override_keys_the_card_has(tmp_path):
    text = Path(TINY_CARD).read_text().replace("[presets.cpu]", '[presets.cpu]\n"model.dropout" = 0.1')
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match="model.dropout.*does not have"):
        load_card(str(bad), "cpu")
    with pytest.raises(ConfigError, match="no preset 'tpu'; presets: cpu, gpu"):
        load_card(TINY_CARD, "tpu")
    looped = tmp_path / "looped.toml"
    looped.write_text(Path(TINY_CARD).read_text().replace("[presets.cpu]", '[presets.cpu]\nextends = "cpu"'))
    with pytest.raises(ConfigError, match="extends 'cpu', which is not another preset"):
        load_card(str(looped), "cpu")
    cycle = tmp_path / "cycle.toml"
    cycle.write_text(
        Path(TINY_CARD).read_text().replace("[presets.cpu]", '[presets.cpu]\nextends = "b"')
        + '\n[presets.b]\nextends = "cpu"\n'
    )
    with pytest.raises(ConfigError, match=r"in a loop \(cpu -> b -> cpu\)"):
        load_card(str(cycle), "cpu")
    with pytest.raises(ConfigError, match="unknown baseline 'nope'; baselines: dp"):
        load_card("nope", "cpu")


# ----------------------------------------------------------------------------- data
def test_rotations_become_6d_and_come_back():
    rng = np.random.default_rng(0)
    rpy = rng.uniform([-3.1, -1.5, -3.1], [3.1, 1.5, 3.1], (200, 3))
    six = rpy_to_rot6d(rpy)
    for angles, columns in zip(rpy[:5], six[:5]):
        mat = rpy_to_mat(angles)
        np.testing.assert_allclose(columns, np.concatenate([mat[:, 0], mat[:, 1]]), atol=1e-12)
    np.testing.assert_allclose(rot6d_to_rpy(six), rpy, atol=1e-9)
    # any network output maps to a rotation: a scaled, skewed pair still gives the same angles
    skewed = np.concatenate([2 * six[:, :3], 0.5 * six[:, 3:] + 0.3 * six[:, :3]], axis=1)
    np.testing.assert_allclose(rot6d_to_rpy(skewed), rpy, atol=1e-9)
    ee = rng.uniform(-1, 1, (10, 20))
    ee[:, 3:6], ee[:, 10:13] = rpy[:10], rpy[10:20]
    assert ee_to_model(ee).shape == (10, 26)
    np.testing.assert_allclose(ee_from_model(ee_to_model(ee)), ee, atol=1e-9)


def test_windows_pad_at_episode_edges_and_are_normalised_from_the_dataset_stats(demos):
    calls = []
    data = DemoDataset(demos, [TASK], CAMERAS, ["proprio_ee"], 32, 2, 8, on_decode=lambda c, e: calls.append((c, e)))
    assert sorted(calls) == [(c, e) for c in CAMERAS for e in (0, 1)]  # decoded once per camera and episode
    again = []
    DemoDataset(demos, [TASK], CAMERAS, ["proprio_ee"], 32, 2, 8, on_decode=lambda c, e: again.append(c))
    assert again == []  # the cache is reused
    assert data.counts == {TASK: 2} and data.state_dim == 26 and data.action_dim == 26
    assert np.abs(data._action).max() <= 1.0 + 1e-5 and np.abs(data._state).max() <= 1.0 + 1e-5
    # a state number the demonstrations barely move (the head pan, the torso lift) is not divided by
    # its jitter: a few millimetres off it in closed loop stays a small input, not hundreds
    state_scale = data.normalizers["state"].scale
    assert state_scale.min() >= STATE_MIN_HALF_SPAN
    head_pan, torso = 20, 22  # model-space indices of ee_pose's 14 and 16 (after the two 6-D rotations)
    raw = data.stats["observation.state"]
    assert raw["max"][14] - raw["min"][14] < 1e-3 and raw["max"][16] - raw["min"][16] < 1e-3
    assert state_scale[head_pan] == state_scale[torso] == STATE_MIN_HALF_SPAN
    # the first frame of an episode repeats its observation; the last one repeats its action
    first, last = data.episodes[0], data.episodes[0].length - 1
    batch = data.windows(np.array([0, last]))
    np.testing.assert_array_equal(batch["images"]["face_view"][0, 0], batch["images"]["face_view"][0, 1])
    np.testing.assert_array_equal(batch["state"][0, 0], batch["state"][0, 1])
    assert np.all(batch["action"][1] == batch["action"][1, 0])
    assert first.length > 8
    # the cache holds the video's frames at the training size
    video = demos / "videos" / "observation.images.face_view" / "chunk-000" / "file-000.mp4"
    np.testing.assert_array_equal(decode_video(video, 32)[5], data._frames["face_view"][5])
    # the episodes stay memory-mapped: the dataset holds the cache files, not a copy of them in RAM
    frames = data._frames["face_view"]
    assert isinstance(frames, ConcatenatedRows) and all(isinstance(p, np.memmap) for p in frames._parts)
    np.testing.assert_array_equal(np.asarray(frames)[data.episodes[0].length + 3], frames[data.episodes[0].length + 3])


def test_concatenated_rows_index_like_one_concatenated_array():
    rng = np.random.default_rng(0)
    parts = [rng.integers(0, 255, (n, 2, 3), dtype=np.uint8) for n in (5, 1, 7)]
    rows, whole = ConcatenatedRows(parts), np.concatenate(parts)
    assert rows.shape == whole.shape == (13, 2, 3) and len(rows) == 13 and rows.dtype == np.uint8
    index = rng.integers(-13, 13, (4, 6))  # a batch of observation windows, negative rows included
    np.testing.assert_array_equal(rows[index], whole[index])
    np.testing.assert_array_equal(rows[5], whole[5])  # the one-row episode
    np.testing.assert_array_equal(rows[np.array([], np.int64)], whole[np.array([], np.int64)])
    pooled = rows_of([rows, parts[0]])  # several datasets' caches, each several episodes: one flat index
    assert isinstance(pooled, ConcatenatedRows)
    assert [id(p) for p in pooled._parts] == [id(p) for p in [*parts, parts[0]]]
    np.testing.assert_array_equal(pooled[np.arange(18)], np.concatenate([whole, parts[0]]))
    assert rows_of([parts[1]]) is parts[1]
    with pytest.raises(ValueError, match="without copying"):
        np.asarray(rows, copy=False)
    with pytest.raises(IndexError, match="out of range for 13 rows"):
        rows[np.array([13])]
    with pytest.raises(TypeError, match="integer indices"):
        rows[np.array([0.5])]
    with pytest.raises(ValueError, match=r"part 1 has rows \(2, 4\) uint8; part 0 has \(2, 3\) uint8"):
        ConcatenatedRows([parts[0], np.zeros((2, 2, 4), np.uint8)])


def test_a_demonstration_replays_from_its_seed_and_its_frames_are_what_the_env_renders(demos):
    """What a policy trained on the dataset meets at evaluation: the env at a demonstration's seed
    starts in the dataset's state, the recorded actions reproduce every later state and the
    episode's success, and the cached frames differ from live renders only by the video codec."""
    import gymnasium as gym
    import pyarrow.parquet as pq

    data = DemoDataset(demos, [TASK], CAMERAS, [], 32, 2, 8)
    (episodes,) = (demos / "meta" / "episodes").glob("chunk-*/file-*.parquet")
    (frames,) = (demos / "data").glob("chunk-*/file-*.parquet")
    table = pq.read_table(frames, columns=["index", "observation.state", "action"])
    order = np.argsort(table.column("index").to_numpy())
    states = np.stack(table.column("observation.state").to_numpy(zero_copy_only=False))[order]
    actions = np.stack(table.column("action").to_numpy(zero_copy_only=False))[order]
    env = gym.make(f"wallbench/{TASK}-v3", image_size=32, cameras=CAMERAS)
    try:
        episode = pq.read_table(episodes).to_pylist()[0]
        start, length = episode["dataset_from_index"], episode["length"]
        obs, _ = env.reset(seed=episode["wallbench/seed"])
        for camera in CAMERAS:
            codec = np.abs(data._frames[camera][start].astype(float) - obs["images"][camera].astype(float)).mean()
            assert codec < 4.0, f"{camera}: the cached first frame is {codec:.1f} grey levels off the render"
        for t in range(length):
            measured = np.concatenate([obs["proprio_ee"], obs["proprio_joint"]])
            np.testing.assert_allclose(measured, states[start + t], atol=1e-5, err_msg=f"step {t}")
            obs, _, terminated, truncated, info = env.step(actions[start + t].astype(np.float32))
        assert info["success"] is episode["wallbench/success"] is True
    finally:
        env.close()


def test_a_dataset_without_the_cards_camera_or_task_is_refused_by_name(demos):
    with pytest.raises(ConfigError, match="no camera 'right_wrist_view'; it has face_view, left_wrist_view"):
        DemoDataset(demos, [TASK], ["right_wrist_view"], [], 32, 2, 8)
    with pytest.raises(ConfigError, match="no demonstrations of SetTable; it has PlaceByColor"):
        DemoDataset(demos, ["SetTable"], CAMERAS, [], 32, 2, 8)


def test_a_dataset_with_other_actions_or_no_episodes_is_refused(demos, tmp_path):
    import shutil

    import pyarrow.parquet as pq

    copy = tmp_path / "copy"
    shutil.copytree(demos, copy, ignore=shutil.ignore_patterns(".wallbench"))
    info_path = copy / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    wrong = json.loads(json.dumps(info))
    wrong["features"]["action"]["shape"] = [14]
    info_path.write_text(json.dumps(wrong))
    with pytest.raises(
        ConfigError, match=r"actions have shape \[14\]; the baselines train on ee_pose actions of shape \[20\]"
    ):
        DemoDataset(copy, [TASK], CAMERAS, [], 32, 2, 8)
    wrong = json.loads(json.dumps(info))
    wrong["wallbench"]["control_mode"] = "joint_pos"
    info_path.write_text(json.dumps(wrong))
    with pytest.raises(ConfigError, match="actions are in 'joint_pos'; the baselines train on ee_pose"):
        DemoDataset(copy, [TASK], CAMERAS, [], 32, 2, 8)
    info_path.write_text(json.dumps(info))
    (episodes,) = (copy / "meta" / "episodes").glob("chunk-*/file-*.parquet")
    pq.write_table(pq.read_table(episodes).slice(0, 0), episodes)
    with pytest.raises(ConfigError, match="holds no episodes"):
        DemoDataset(copy, [TASK], CAMERAS, [], 32, 2, 8)
    with pytest.raises(ConfigError, match="not a LeRobotDataset folder"):
        DemoDataset(tmp_path, [TASK], CAMERAS, [], 32, 2, 8)


def test_several_datasets_pool_their_episodes_strings_and_ranges(demos, tmp_path):
    """Demonstrations and takeover demonstrations train together: the episodes are pooled, no window
    crosses from one dataset into the next, and the normalisation spans both datasets' ranges."""
    import shutil

    from wallbench.baselines.data import merged_stats

    copy = tmp_path / "copy"
    shutil.copytree(demos, copy, ignore=shutil.ignore_patterns(".wallbench"))
    one = DemoDataset(demos, [TASK], CAMERAS, ["proprio_ee"], 32, 2, 8)
    both = DemoDataset([demos, copy], [TASK], CAMERAS, ["proprio_ee"], 32, 2, 8)
    assert len(both) == 2 * len(one) and both.counts == {TASK: 4} and both.roots == (demos, copy)
    assert both.instructions == one.instructions and both.subtasks == one.subtasks
    n = len(one)
    first, again = one.windows(np.array([0, n - 1])), both.windows(np.array([n, 2 * n - 1]))
    for key in ("state", "action", "task_index", "subtask_index"):
        np.testing.assert_array_equal(first[key], again[key])
    for camera in CAMERAS:  # the copy's frames were decoded into its own cache
        np.testing.assert_array_equal(first["images"][camera], again["images"][camera])
    assert (copy / ".wallbench" / "cache" / "32px" / CAMERAS[0]).is_dir()
    stats = [
        {"action": {"min": [0.0, -1.0], "max": [1.0, 0.0]}, "observation.state": {"min": [0.0], "max": [0.0]}},
        {"action": {"min": [-2.0, -0.5], "max": [0.5, 3.0]}, "observation.state": {"min": [-1.0], "max": [0.5]}},
    ]
    merged = merged_stats(stats)
    assert merged["action"] == {"min": [-2.0, -1.0], "max": [1.0, 3.0]}
    assert merged["observation.state"] == {"min": [-1.0], "max": [0.5]}
    with pytest.raises(ConfigError, match="a dataset is given twice"):
        DemoDataset([demos, demos], [TASK], CAMERAS, [], 32, 2, 8)
    info_path = copy / "meta" / "info.json"
    original = info_path.read_text()
    info = json.loads(original)
    info["features"]["thought_index"] = {"dtype": "int64", "shape": [1], "names": None}
    info_path.write_text(json.dumps(info))
    with pytest.raises(ConfigError, match="has a chain of thought .* has none"):
        DemoDataset([demos, copy], [TASK], CAMERAS, [], 32, 2, 8)
    info_path.write_text(original)
    import pyarrow as pa
    import pyarrow.parquet as pq

    other = tmp_path / "other"  # a dataset of another task only: named, it must not be silently ignored
    shutil.copytree(copy, other)
    (episodes,) = (other / "meta" / "episodes").glob("chunk-*/file-*.parquet")
    table = pq.read_table(episodes)
    column = table.schema.get_field_index("wallbench/task")
    pq.write_table(table.set_column(column, "wallbench/task", pa.array(["SetTable"] * len(table))), episodes)
    with pytest.raises(ConfigError, match=f"other has no demonstrations of {TASK}"):
        DemoDataset([demos, other], [TASK], CAMERAS, [], 32, 2, 8)
    out = tmp_path / "pooled"
    train(load_card(TINY_CARD, "cpu"), [demos, copy], [TASK], out, steps=2)
    saved = ckpt.load_config(ckpt.latest(out))
    assert saved["episodes"] == {TASK: 4} and saved["datasets"] == [str(demos), str(copy)]


# ----------------------------------------------------------------------------- training
def test_training_lowers_the_loss_on_a_fixed_batch(demos):
    """The same batch, noise and diffusion times every step: the loss must fall to under half where it started."""
    from wallbench.baselines.train import build_model, to_device

    card = load_card(TINY_CARD, "cpu")
    data = DemoDataset(demos, [TASK], CAMERAS, card.observation.state, 32, 2, card.action.horizon)
    batch = to_device(data.batch(np.random.default_rng(0), 8), torch.device("cpu"))
    torch.manual_seed(0)
    model = build_model(card, data.state_dim, data.action_dim)
    opt = torch.optim.AdamW(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(60):
        loss = model.loss(batch, torch.Generator().manual_seed(1))
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[-1] < 0.5 * losses[0], losses[::10]


def test_the_learning_rate_warms_up_then_decays_to_zero():
    assert lr_factor(0, 10, 100) == pytest.approx(0.1) and lr_factor(9, 10, 100) == pytest.approx(1.0)
    assert lr_factor(55, 10, 100) == pytest.approx(0.5) and lr_factor(100, 10, 100) == pytest.approx(0.0)


def test_same_seed_same_weights_and_resume_continues_bit_for_bit(demos, trained, tmp_path):
    card = load_card(TINY_CARD, "cpu")
    again = tmp_path / "again"
    train(card, demos, [TASK], again)
    final = ckpt.latest(trained)
    assert final is not None and final.name == "step-0000006"
    a, b = ckpt.load_weights(final), ckpt.load_weights(ckpt.latest(again))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    # interrupted after the checkpoint at step 3: resuming gives the uninterrupted run's state
    import shutil

    shutil.rmtree(again / "checkpoints" / "step-0000006")
    with pytest.raises(ConfigError, match="pass --resume"):
        train(card, demos, [TASK], again)
    train(card, demos, [TASK], again, resume=True)
    (ta, sa), (tb, sb) = ckpt.load_train_state(final), ckpt.load_train_state(ckpt.latest(again))
    assert ta.keys() == tb.keys() and all(torch.equal(ta[k], tb[k]) for k in ta)
    assert sa == sb
    steps = [json.loads(line)["step"] for line in (again / "log.jsonl").read_text().splitlines()]
    assert steps == [2, 4, 6]  # the resumed run's log has each step once


def test_a_run_folder_holds_safetensors_json_a_loss_curve_and_no_pickles(trained):
    files = sorted(p.relative_to(trained).as_posix() for p in trained.rglob("*") if p.is_file())
    assert {"log.jsonl", "loss.png", "train.json"} <= set(files)
    for name in files:
        assert name.endswith((".safetensors", ".json", ".jsonl", ".png")), name
    summary = json.loads((trained / "train.json").read_text())
    assert summary["step"] == 6 and summary["median_samples_per_s"] > 0 and summary["peak_rss_mb"] > 0
    config = ckpt.load_config(ckpt.latest(trained))
    assert config["card"]["id"] == "tiny_dp" and config["episodes"] == {TASK: 2} and config["state_dim"] == 42 + 6


def test_resuming_with_another_card_is_refused(demos, trained, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(trained, copy)
    other = tmp_path / "other.toml"
    other.write_text(Path(TINY_CARD).read_text().replace("batch_size = 4", "batch_size = 8"))
    with pytest.raises(ConfigError, match="trained with another card"):
        train(load_card(str(other), "cpu"), demos, [TASK], copy, steps=9, resume=True)


# ----------------------------------------------------------------------------- the checkpoint as a policy
def test_a_checkpoint_is_a_policy_whose_reset_clears_its_history_and_queue(trained):
    spec = resolve(f"baseline:{trained}")
    assert (spec.control_mode, spec.obs_mode) == ("ee_pose", "rgb") and len(spec.hash) == 64
    assert serve_refusal(f"baseline:{trained}") is None
    policy = instantiate(f"baseline:{trained}")
    import gymnasium as gym

    env = gym.make(f"wallbench/{TASK}-v3", image_size=32, cameras=CAMERAS)
    obs, info = env.reset(seed=3)
    episode = {"task": TASK, "seed": 3, "control_mode": "ee_pose", "action_dim": 20}
    policy.reset(episode)
    first = [policy.act(obs) for _ in range(5)]
    assert all(a.shape == (1, 20) and np.all(np.isfinite(a)) for a in first)
    assert len(policy.history) == 2 and len(policy.queue) == 4 - 1  # steps = 4: one chunk, one refill
    policy.reset(episode)
    assert len(policy.history) == 0 and len(policy.queue) == 0
    np.testing.assert_array_equal(policy.act(obs), first[0])  # same episode seed, same samples
    env.close()
    with pytest.raises(ConfigError, match="unknown option 'steps'; options: device"):
        resolve(f"baseline:{trained}?steps=3")
    with pytest.raises(ConfigError, match="neither a baseline checkpoint"):
        resolve(f"baseline:{trained.parent}")


def test_a_saved_and_loaded_checkpoint_samples_the_same_actions(demos, trained, tmp_path):
    from wallbench.baselines.train import load_policy_model, to_device

    final = ckpt.latest(trained)
    model, card, config = load_policy_model(final)
    copy = ckpt.save(tmp_path / "copy", config["step"], config, model.state_dict(), {}, {})
    again, _, _ = load_policy_model(copy)
    data = DemoDataset(demos, [TASK], CAMERAS, card.observation.state, 32, 2, card.action.horizon)
    window = to_device(data.windows(np.array([0, 17, 40])), torch.device("cpu"))
    with torch.no_grad():
        first = model.sample(window["images"], window["state"], torch.Generator().manual_seed(5))
        second = again.sample(window["images"], window["state"], torch.Generator().manual_seed(5))
        other = again.sample(window["images"], window["state"], torch.Generator().manual_seed(6))
    assert first.shape == (3, card.action.horizon, data.action_dim)
    assert torch.equal(first, second) and not torch.equal(first, other)


def test_a_baseline_checkpoint_runs_whole_episodes_through_the_runner(trained, tmp_path):
    store = ResultsStore(f"sqlite:///{tmp_path / 'results.db'}")
    config = make_config(f"baseline:{trained}", image_size=32, cameras=CAMERAS)
    run_jobs(config, jobs_for(["InstructionPickPlace"], ["id"], 1), store)
    (record,) = load_records(store, config.run_id())
    assert record.failure is None and record.steps == 220 and record.control_mode == "ee_pose"


# ----------------------------------------------------------------------------- the commands
def _wallbench(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wallbench.cli", *args], capture_output=True, text=True, cwd=cwd)


def test_train_and_sample_error_commands(demos, trained, tmp_path):
    done = _wallbench(
        "train",
        "--policy",
        TINY_CARD,
        "--data",
        str(demos),
        "--tasks",
        TASK,
        "--out",
        "run",
        "--steps",
        "2",
        "--json",
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["step"] == 2 and (tmp_path / "run" / "checkpoints" / "step-0000002").is_dir()
    bad = _wallbench(
        "train", "--policy", "dp", "--preset", "tpu", "--data", str(demos), "--tasks", TASK, "--out", "x", cwd=tmp_path
    )
    assert bad.returncode == 2 and "no preset 'tpu'" in bad.stderr
    bad = _wallbench(
        "train", "--policy", TINY_CARD, "--data", str(tmp_path), "--tasks", TASK, "--out", "y", cwd=tmp_path
    )
    assert bad.returncode == 2 and "not a LeRobotDataset folder" in bad.stderr
    err = _wallbench(
        "sample-error",
        "--policy",
        f"baseline:{trained}",
        "--data",
        str(demos),
        "--windows",
        "8",
        "--json",
        cwd=tmp_path,
    )
    assert err.returncode == 0, err.stderr
    result = json.loads(err.stdout)
    assert result["windows"] == 8 and result["position_m"] > 0 and result["method"] == "ddim" and result["steps"] == 4


def test_a_baseline_checkpoint_served_over_the_openpi_protocol_runs_an_episode(trained, tmp_path):
    """``wallbench serve-policy baseline:…`` in its own process; the runner talks to it over a real websocket."""
    from tests.test_policy_server import Server

    server = Server(f"baseline:{trained}")
    try:
        store = ResultsStore(f"sqlite:///{tmp_path / 'served.db'}")
        config = make_config(server.uri, image_size=32, cameras=CAMERAS)
        assert (config.control_mode, config.obs_mode) == ("ee_pose", "rgb")  # from the server's metadata
        run_jobs(config, jobs_for(["InstructionPickPlace"], ["id"], 1), store)
        (record,) = load_records(store, config.run_id())
        assert record.failure is None and record.steps == 220
    finally:
        server.stop()
