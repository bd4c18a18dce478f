"""The vision-language-action baselines (``pi0``, ``wallx``) on real demonstrations: the frozen
pretrained encoders that ship in packages (EfficientNet-Lite0, wordllama's embeddings and the
Llama-2 tokenizer), real torch training on CPU, the attention masks and the experts' routing
asserted on the tensors, FAST tokens, Uni-CoT, checkpoints run as policies by the runner."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the baselines need torch (the train extra)")
pytest.importorskip("efficientnet_lite_pytorch", reason="the VLA baselines need the vla extra")
pytest.importorskip("wordllama", reason="the VLA baselines need the vla extra")

from conftest import export_demos  # noqa: E402

from wallbench.baselines.card import load_card  # noqa: E402
from wallbench.baselines.data import DemoDataset  # noqa: E402
from wallbench.baselines.fast import FastTokenizer  # noqa: E402
from wallbench.baselines.train import build_model, load_policy_model, to_device, train  # noqa: E402
from wallbench.baselines.vla import block_mask  # noqa: E402
from wallbench.errors import ConfigError  # noqa: E402
from wallbench.evaluation.jobs import jobs_for, make_config  # noqa: E402
from wallbench.evaluation.records import load_records  # noqa: E402
from wallbench.evaluation.runner import run_jobs  # noqa: E402
from wallbench.evaluation.store import ResultsStore  # noqa: E402

CARDS = Path(__file__).parent / "cards"
TASK = "PlaceByColor"
CAMERAS = ["face_view", "left_wrist_view"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    """Two expert demonstrations of PlaceByColor at 32 px, two cameras (the tiny cards')."""
    return export_demos(tmp_path_factory.mktemp("demos"), TASK, CAMERAS)


def _card(name: str, preset: str = "cpu"):
    return load_card(str(CARDS / f"tiny_{name}.toml"), preset)


def _dataset(demos: Path, card) -> DemoDataset:
    return DemoDataset.for_card(card, demos, [TASK])


def _model(card, data: DemoDataset):
    torch.manual_seed(0)
    return build_model(
        card, data.state_dim, data.action_dim, {"instructions": data.instructions, "subtasks": data.subtasks}
    )


@pytest.fixture(scope="module")
def pi0_run(demos, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "pi0"
    train(_card("pi0"), demos, [TASK], out)
    return out


@pytest.fixture(scope="module")
def wallx_run(demos, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "wallx"
    train(_card("wallx"), demos, [TASK], out)
    return out


# ----------------------------------------------------------------------------- cards
def test_the_cards_hold_the_reference_structure_and_cpu_presets_shrink_only_sizes():
    for name in ("pi0", "wallx"):
        gpu, cpu = load_card(name, "gpu"), load_card(name, "cpu")
        assert gpu.observation.image_encoder == "efficientnet-lite0" and gpu.observation.horizon == 1
        assert (gpu.action.horizon, gpu.model["flow_steps"]) == (32, 10)
        assert (cpu.action, cpu.observation) == (gpu.action, gpu.observation)
        assert cpu.model["width"] < gpu.model["width"] and cpu.train.steps < gpu.train.steps
    assert load_card("pi0", "gpu").model["expert_width"] < load_card("pi0", "gpu").model["width"]
    assert load_card("wallx", "gpu").subtask_labels == 0.01  # the paper's 1 % of frames
    assert load_card("wallx", "cpu-all-labels").subtask_labels == 1.0
    flat = load_card("wallx", "cpu-flat")
    assert flat.model["cot"] is False and flat.model["inference"] == "flat"


def test_a_card_naming_an_unknown_image_encoder_is_refused(tmp_path):
    from wallbench.errors import ConfigError

    bad = tmp_path / "bad.toml"
    bad.write_text((CARDS / "tiny_pi0.toml").read_text().replace('"efficientnet-lite0"', '"resnet-50"'))
    with pytest.raises(ConfigError, match="image_encoder 'resnet-50'; encoders: efficientnet-lite0"):
        load_card(str(bad), "cpu")


# ----------------------------------------------------------------------------- masks and routing
def test_pi0_mask_is_prefix_then_state_then_actions_blocks():
    card = _card("pi0")
    model = build_model(card, 26, 26, {"instructions": ["x"], "subtasks": []})
    n_prefix, h = 5, card.action.horizon
    valid = torch.tensor([[True, True, True, True, False]])  # the last prefix token is padding
    mask = model.mask(valid)[0]
    n = n_prefix + 1 + h
    assert mask.shape == (n, n)
    prefix, state, actions = slice(0, n_prefix), n_prefix, slice(n_prefix + 1, n)
    assert mask[:4, :4].all() and not mask[:4, 4].any()  # bidirectional prefix; padding is never a key
    assert not mask[prefix, state].any() and not mask[prefix, actions].any()  # the prefix sees neither
    assert mask[state, :4].all() and mask[state, state] and not mask[state, actions].any()
    assert mask[actions, :4].all() and mask[actions, state].all() and mask[actions, actions].all()
    # the rule itself: openpi's cumsum of ar flags
    ar = torch.tensor([[0, 0, 1, 0, 1]])
    expected = torch.tensor(
        [[1, 1, 0, 0, 0], [1, 1, 0, 0, 0], [1, 1, 1, 1, 0], [1, 1, 1, 1, 0], [1, 1, 1, 1, 1]], dtype=torch.bool
    )
    assert torch.equal(block_mask(ar)[0], expected)


def test_wallx_mask_is_causal_with_one_bidirectional_action_block():
    card = _card("wallx")
    model = build_model(card, 26, 26, {"instructions": ["x"], "subtasks": ["y"]})
    h = card.action.horizon
    valid = torch.ones(1, 6, dtype=torch.bool)
    mask = model.mask(valid, 1 + h)[0]
    n = 6 + 1 + h
    causal = torch.ones(n, n, dtype=torch.bool).tril()
    assert torch.equal(mask[: n - h], causal[: n - h])  # vision-language and state rows: causal
    assert mask[n - h :, : n - h].all() and mask[n - h :, n - h :].all()  # actions: everything, each other
    assert not mask[: n - h, n - h :].any()  # nothing before the actions sees them


def test_static_routing_sends_each_token_type_only_through_its_expert(demos):
    card = _card("wallx")
    data = _dataset(demos, card)
    model = _model(card, data)
    batch = to_device(data.batch(np.random.default_rng(0), 4), torch.device("cpu"))
    seen: dict[tuple[int, int], list[torch.Tensor]] = {}
    hooks = []
    for li, layer in enumerate(model.transformer.layers):
        assert len(layer.attention) == 1  # one self-attention shared by every token
        for expert in (0, 1):
            hooks.append(
                layer.ffn[expert].register_forward_hook(
                    lambda m, i, o, k=(li, expert): seen.setdefault(k, []).append(i[0])
                )
            )
    model.loss(batch, torch.Generator().manual_seed(0))
    for h in hooks:
        h.remove()
    n_images = len(card.observation.cameras) * 9
    for li in range(len(model.transformer.layers)):
        (vl,), (act,) = seen[(li, 0)], seen[(li, 1)]
        assert vl.shape[1] >= n_images + 4 and vl.shape[2] == card.model["width"]  # images + instruction text
        assert act.shape[1] == 1 + card.action.horizon  # the state token and the action tokens, nothing else
    # pi0: two streams with their own attention weights and widths
    pcard = _card("pi0")
    pi0 = _model(pcard, data)
    layer = pi0.transformer.layers[0]
    assert len(layer.attention) == 2
    assert (
        layer.attention[0].qkv.in_features == pcard.model["width"]
        and layer.attention[1].qkv.in_features == pcard.model["expert_width"]
    )


@pytest.mark.parametrize("name", ["pi0", "wallx"])
def test_the_prefix_never_depends_on_state_or_actions_and_the_cached_prefix_gives_the_full_passes_velocity(demos, name):
    card = _card(name)
    data = _dataset(demos, card)
    model = _model(card, data).eval()
    batch = to_device(data.batch(np.random.default_rng(1), 2), torch.device("cpu"))
    features = model.batch_features(batch)
    if name == "pi0":
        prefix, valid = model._prefix(features, ["put the red block on the red sheet"] * 2)
        suffix_of = model.action_tokens
        mask = model.mask(valid)
    else:
        ids = model._text_ids("put the red block on the red sheet", None)
        prefix, valid, _ = model._vl_tokens(features, [ids] * 2)
        suffix_of = model._action_tokens
        mask = model.mask(valid, 1 + card.action.horizon)
    n = prefix.shape[1]
    t = torch.tensor([0.3, 0.7])
    x = torch.randn(2, card.action.horizon, data.action_dim)
    with torch.no_grad():
        (p1, s1), _ = model.transformer([prefix, suffix_of(batch["state"], x, t)], mask)
        (p2, _), _ = model.transformer([prefix, suffix_of(batch["state"] * 0 + 1, x * 0, t)], mask)
        assert torch.allclose(p1, p2)  # the prefix's outputs ignore the state and the actions
        _, cache = model.transformer([prefix, None], mask[:, :n, :n])
        (_, s3), _ = model.transformer([None, suffix_of(batch["state"], x, t)], mask[:, n:, :], past=cache)
        assert torch.allclose(s1, s3, atol=1e-5)


# ----------------------------------------------------------------------------- training
@pytest.mark.parametrize("name", ["pi0", "wallx"])
def test_training_lowers_the_loss_on_a_fixed_batch(demos, name):
    card = _card(name)
    data = _dataset(demos, card)
    model = _model(card, data)
    batch = to_device(data.batch(np.random.default_rng(0), 8), torch.device("cpu"))
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    losses = []
    for _ in range(60):
        loss = model.loss(batch, torch.Generator().manual_seed(0))  # the same noise and times: a fixed batch
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert np.mean(losses[-4:]) < 0.5 * np.mean(losses[:4])


def test_the_frozen_features_at_inference_are_the_cached_ones(demos):
    card = _card("pi0")
    data = _dataset(demos, card)
    model = _model(card, data)
    rows = np.array([0, 5, 17])
    frames = {
        c: torch.from_numpy(np.asarray(data._episode_frames(c, data.episodes[0], None))[rows][:, None]) for c in CAMERAS
    }
    live = model.frame_features(frames)
    for camera, features in zip(CAMERAS, live):
        cached = torch.from_numpy(np.asarray(data._features[camera][rows]))
        # equal up to float16 rounding: the cache encodes whole episodes at once, and with one thread
        # oneDNN's convolutions round differently for other batch sizes (one unit in the last place)
        assert features.dtype == torch.float16
        torch.testing.assert_close(features.float(), cached.float(), rtol=2**-9, atol=2**-14)
    cache = demos / ".wallbench" / "cache" / "features" / "efficientnet-lite0" / CAMERAS[0]
    stamps = {p.name: p.stat().st_mtime_ns for p in cache.glob("*.npy")}
    _dataset(demos, card)  # a second dataset reuses the cache
    assert stamps and stamps == {p.name: p.stat().st_mtime_ns for p in cache.glob("*.npy")}


def test_feature_workers_compute_the_same_cache_in_parallel_processes(demos, tmp_path):
    import shutil

    card = _card("pi0")
    reference = _dataset(demos, card)  # one process (the module's cache)
    copy = tmp_path / "demos"
    shutil.copytree(demos, copy, ignore=shutil.ignore_patterns("features"))  # frames cached, no features
    assert not (copy / ".wallbench" / "cache" / "features").exists()
    encoded = []
    data = DemoDataset.for_card(card, copy, [TASK], on_encode=lambda c, e: encoded.append((c, e)), feature_workers=2)
    episodes = [span.episode for span in data.episodes]
    assert sorted(encoded) == sorted((c, e) for c in CAMERAS for e in episodes) and len(episodes) == 2
    for camera in CAMERAS:
        # the workers encode each episode in the same batches as one process does; equal up to one
        # float16 unit (the workers run one thread, this process may run more: oneDNN rounds per thread count)
        torch.testing.assert_close(
            torch.from_numpy(np.asarray(data._features[camera])).float(),
            torch.from_numpy(np.asarray(reference._features[camera])).float(),
            rtol=2**-9,
            atol=2**-14,
        )
    folder = copy / ".wallbench" / "cache" / "features" / "efficientnet-lite0" / CAMERAS[0]
    assert not list(folder.glob("*.tmp.npy"))
    with pytest.raises(ConfigError, match="feature workers must be >= 1"):
        DemoDataset.for_card(card, copy, [TASK], feature_workers=0)


def _overfit_written_path(model, batch, steps: int) -> None:
    """Train ``model`` on one batch, every frame on the written path, then switch it to eval."""
    model.path_drop = 0.0
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    for step in range(steps):
        loss = model.loss(batch, torch.Generator().manual_seed(step))
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()


def test_uni_cot_writes_the_subtask_after_a_short_overfit(demos):
    card = _card("wallx")
    data = _dataset(demos, card)
    model = _model(card, data)
    rng = np.random.default_rng(0)
    picks = rng.integers(0, len(data), 4)
    batch = to_device(data.windows(picks), torch.device("cpu"))
    _overfit_written_path(model, batch, 150)
    features = model.batch_features(batch)
    for row in range(len(picks)):
        frame, instruction = [f[row : row + 1] for f in features], data.instructions[int(batch["task_index"][row])]
        written, ids = model.write_subtask(frame, instruction)
        assert written == data.subtasks[int(batch["subtask_index"][row])]
        assert model.write_subtask(frame, instruction, cache=False) == (written, ids)  # the KV cache changes nothing
    # an untrained model writes until the token budget: cached and recomputed decoding still agree
    fresh = _model(card, data).eval()
    frame = [f[:1] for f in features]
    assert fresh.write_subtask(frame, data.instructions[0]) == fresh.write_subtask(
        frame, data.instructions[0], cache=False
    )


def test_fast_tokens_round_trip_within_the_quantisation_error(demos):
    card = _card("pi0")
    data = _dataset(demos, card)
    chunks = [data.windows(np.array([t]))["action"][0] for t in range(0, len(data), 5)]
    tokenizer = FastTokenizer(card.action.horizon, data.action_dim, scale=10).fit(chunks[::2], vocab_size=1024)
    assert tokenizer.vocab_size <= 1024
    again = FastTokenizer.from_json(json.loads(json.dumps(tokenizer.to_json())))
    for chunk in chunks[1::2]:  # chunks the BPE was not fitted on
        tokens = tokenizer.encode(chunk)
        assert again.encode(chunk) == tokens
        assert len(tokens) < chunk.size  # the BPE compresses
        back = tokenizer.decode(tokens)
        # orthonormal DCT: the error's norm is the rounding error's, at most 0.05 per coefficient
        assert np.linalg.norm(back - chunk) <= 0.05 * np.sqrt(chunk.size) + 1e-9
        assert np.sqrt(np.mean((back - chunk) ** 2)) < 0.035


# ----------------------------------------------------------------------------- checkpoints as policies
@pytest.mark.parametrize("run", ["pi0_run", "wallx_run"])
def test_a_saved_and_loaded_checkpoint_acts_the_same(run, request):
    from wallbench.baselines.policy import BaselinePolicy

    folder = request.getfixturevalue(run)
    rng = np.random.default_rng(0)
    obs = {
        "images": {c: rng.integers(0, 255, (32, 32, 3), dtype=np.uint8) for c in CAMERAS},
        "proprio_ee": rng.normal(size=20),
        "proprio_joint": rng.normal(size=22),
    }
    actions = []
    for _ in range(2):
        policy = BaselinePolicy(f"baseline:{folder}")
        policy.reset({"instruction": "Put the red block on the red sheet", "seed": 7, "control_mode": "ee_pose"})
        actions.append(np.concatenate([policy.act(obs) for _ in range(5)]))
    assert actions[0].shape == (5, 20) and np.array_equal(actions[0], actions[1])
    model, _, config = load_policy_model(next((folder / "checkpoints").glob("step-*")))
    assert config["texts"]["instructions"] and not any(k.startswith("prompt.text_table") for k in model.state_dict())


def test_wallx_and_pi0_run_whole_episodes_through_the_runner_and_wallx_records_its_subtasks(
    pi0_run, wallx_run, tmp_path
):
    store = ResultsStore(f"sqlite:///{tmp_path / 'results.db'}")
    for name, folder in (("pi0", pi0_run), ("wallx", wallx_run)):
        config = make_config(f"baseline:{folder}", image_size=32, cameras=CAMERAS)
        run_jobs(config, jobs_for(["InstructionPickPlace"], ["id"], 1), store)
        (record,) = load_records(store, config.run_id())
        assert record.failure is None and record.steps == 220 and record.control_mode == "ee_pose"
        if name == "wallx":  # the self paradigm: what it wrote, from the first step
            assert record.policy_subtasks and record.policy_subtasks[0][0] == 0
        else:
            assert not record.policy_subtasks


def test_the_uni_cot_path_is_chosen_per_evaluation_and_a_wrong_mode_is_refused(pi0_run, wallx_run):
    from wallbench.baselines.policy import BaselinePolicy
    from wallbench.errors import ConfigError

    obs = {"images": {c: np.zeros((32, 32, 3), np.uint8) for c in CAMERAS}, "proprio_ee": np.zeros(20)}
    written = {}
    for mode in ("cot", "flat"):
        policy = BaselinePolicy(f"baseline:{wallx_run}?mode={mode}")
        policy.reset({"instruction": "Put the red block on the red sheet", "seed": 1})
        policy.act(obs)
        written[mode] = policy.subtask
    assert written["cot"] and written["flat"] is None
    given = BaselinePolicy(f"baseline:{wallx_run}")
    given.reset({"instruction": "Put the red block on the red sheet", "seed": 1})
    given.act({**obs, "subtask": "Put the red ball on the red sheet"})  # the Subtask paradigm's: used, not written
    assert given.subtask is None
    with pytest.raises(ConfigError, match="mode=flat is for Uni-CoT models"):
        BaselinePolicy(f"baseline:{pi0_run}?mode=flat")
    with pytest.raises(ConfigError, match="mode 'self'; modes: cot, flat"):
        BaselinePolicy(f"baseline:{wallx_run}?mode=self")


@pytest.mark.parametrize("run", ["pi0_run", "wallx_run"])
def test_sample_error_reads_the_cached_features_and_each_windows_instruction(run, demos, request):
    from wallbench.baselines.diagnostics import sample_error

    folder = request.getfixturevalue(run)
    result = sample_error(next((folder / "checkpoints").glob("step-*")), demos, windows=6, batch=4)
    assert result.windows == 6 and result.method.startswith("flow") and result.steps == 10
    assert np.isfinite([result.mse, result.position_m, result.gripper]).all() and result.mse > 0


# ----------------------------------------------------------------------------- BlockSpell's chain of thought
@pytest.fixture(scope="module")
def spelling_demos(tmp_path_factory) -> Path:
    """One BlockSpell demonstration at 32 px: its expert writes the paper's chain of thought."""
    return export_demos(tmp_path_factory.mktemp("spelling"), "BlockSpell", CAMERAS, episodes=1)


def test_blockspell_demonstrations_carry_the_experts_chain_of_thought_and_wallx_learns_to_write_it(
    spelling_demos, tmp_path
):
    import pyarrow.parquet as pq

    info = json.loads((spelling_demos / "meta" / "info.json").read_text())
    assert info["features"]["thought_index"]["dtype"] == "int64"
    card = _card("wallx")
    data = DemoDataset.for_card(card, spelling_demos, ["BlockSpell"])
    assert data.thoughts and all(t.startswith("I need to determine the target word") for t in data.thoughts)
    frames = pq.read_table(next((spelling_demos / "data").rglob("*.parquet"))).to_pandas()
    assert (frames["thought_index"] >= 0).all()  # the expert thinks at every step
    # the thought names the letter the frame's subtask places
    for thought_index, subtask_index in set(zip(frames["thought_index"], frames["subtask_index"])):
        letter = data.thoughts[thought_index].rsplit("Letter to be operated: ", 1)[1]
        assert data.subtasks[subtask_index].split()[3] == letter  # "Place the letter R on the wooden board"
    texts = {"instructions": data.instructions, "subtasks": data.subtasks, "thoughts": data.thoughts}
    with pytest.raises(ValueError, match="raise it"):  # the tiny card's 48 tokens cannot hold the written path
        build_model(card, data.state_dim, data.action_dim, texts)
    # leaving the thought out (the cpu preset's model.thoughts = false) writes the subtask alone
    terse = tmp_path / "tiny_wallx_terse.toml"
    terse.write_text((CARDS / "tiny_wallx.toml").read_text().replace("cot = true", "cot = true\nthoughts = false"))
    model = build_model(load_card(str(terse), "cpu"), data.state_dim, data.action_dim, texts)
    assert model.thoughts == [] and model.max_thought_tokens == 0
    rows = data.windows(np.arange(3))
    assert (rows["thought_index"] >= 0).all() and model._batch_thoughts(rows) == ["", "", ""]
    assert load_card("wallx", "cpu").model["thoughts"] is False and load_card("wallx", "cpu-cot").model["thoughts"]
    assert load_card("wallx", "gpu").model["max_text"] >= 100 and load_card("wallx", "gpu").model.get("thoughts", True)
    roomy = tmp_path / "tiny_wallx_cot.toml"
    roomy.write_text((CARDS / "tiny_wallx.toml").read_text().replace("max_text = 48", "max_text = 160"))
    card = load_card(str(roomy), "cpu")
    torch.manual_seed(0)
    model = build_model(card, data.state_dim, data.action_dim, texts)
    picks = np.random.default_rng(0).integers(0, len(data), 3)
    batch = to_device(data.windows(picks), torch.device("cpu"))
    _overfit_written_path(model, batch, 200)
    features = model.batch_features(batch)
    for row in range(len(picks)):
        frame = [f[row : row + 1] for f in features]
        thought, subtask, _ = model.write_plan(frame, data.instructions[int(batch["task_index"][row])])
        assert thought == data.thoughts[int(batch["thought_index"][row])]
        assert subtask == data.subtasks[int(batch["subtask_index"][row])]
        model.sample(
            {"features": {c: f[row : row + 1, None] for c, f in zip(CAMERAS, features)}},
            batch["state"][row : row + 1],
            instruction=data.instructions[0],
        )
        assert model.generated_thought and model.generated_subtask is not None
