"""WALL-OSS's curriculum in the ``wallx`` baseline, on real demonstrations and a real embodied-VQA
training set from the VQA generator: the stages (what each one trains and freezes, asserted on
the checkpoints' tensors), the FAST and VQA next-token objectives, the interleaving ratios, the
refusals, and a trained checkpoint answering VQA requests as ``serve-vqa`` hands them over."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="the baselines need torch (the train extra)")
pytest.importorskip("efficientnet_lite_pytorch", reason="the VLA baselines need the vla extra")
pytest.importorskip("wordllama", reason="the VLA baselines need the vla extra")

from conftest import export_demos  # noqa: E402

from wallbench.baselines import checkpoint as ckpt  # noqa: E402
from wallbench.baselines.card import load_card  # noqa: E402
from wallbench.baselines.data import DemoDataset  # noqa: E402
from wallbench.baselines.fast import FastTokenizer  # noqa: E402
from wallbench.baselines.train import _vqa_batch, build_model, to_device, train  # noqa: E402
from wallbench.errors import ConfigError  # noqa: E402
from wallbench.vqa.models import BaselineVQAModel, VQARequest, load_model  # noqa: E402
from wallbench.vqa.training import VQATrainingSet  # noqa: E402

CARD = Path(__file__).parent / "cards" / "tiny_wallx_curriculum.toml"
TASK = "PlaceByColor"
CAMERAS = ["face_view", "left_wrist_view", "right_wrist_view"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    """Two expert demonstrations of PlaceByColor at 32 px, the three cameras the VQA frames have."""
    return export_demos(tmp_path_factory.mktemp("demos"), TASK, CAMERAS)


def _generate(root: Path, stream: str) -> Path:
    from wallbench.vqa.generate import GenerateConfig, generate

    generate(GenerateConfig((TASK,), ("id",), frames=8, seed=0, image_size=64, seed_stream=stream), root)
    return root


@pytest.fixture(scope="module")
def vqa(tmp_path_factory) -> Path:
    """An embodied-VQA training set: the generator's questions on two demonstration scenes."""
    return _generate(tmp_path_factory.mktemp("vqa") / "train", "train")


@pytest.fixture(scope="module")
def run(demos, vqa, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "wallx"
    train(load_card(str(CARD), "cpu"), demos, [TASK], out, vqa=_questions(vqa))
    return out


def _questions(root: Path) -> VQATrainingSet:
    return VQATrainingSet(root, "efficientnet-lite0", 32, CAMERAS)


def _parts(model):
    """Parameter names of the vision-language side and of the action branch."""
    vl = {id(p) for p in model.vision_language_parameters()}
    names = dict(model.named_parameters())
    return {n for n, p in names.items() if id(p) in vl}, {n for n, p in names.items() if id(p) not in vl}


def test_the_stages_train_and_freeze_what_the_paper_says(run):
    """Inspiration changes only the vision-language side, Integration 1 only the action branch,
    the joint stage both; the log names each step's stage."""
    card = load_card(str(CARD), "cpu")
    config = ckpt.load_config(ckpt.latest(run))
    model = build_model(card, int(config["state_dim"]), int(config["action_dim"]), config["texts"], config["fast"])
    vl, action = _parts(model)
    assert any(n.startswith("prompt.") for n in vl) and "cot_head.weight" in vl and "fast_embed.weight" in vl
    assert "transformer.layers.0.attention.0.qkv.weight" in vl and "transformer.layers.0.ffn.0.0.weight" in vl
    assert "transformer.layers.0.ffn.1.0.weight" in action and "action_out.weight" in action

    def weights(step: int) -> dict[str, torch.Tensor]:
        tensors, _ = ckpt.load_train_state(ckpt.step_dir(run, step))
        return {k.removeprefix("model."): v for k, v in tensors.items() if k.startswith("model.")}

    after_inspiration, after_integration1, after_joint = weights(4), weights(8), weights(12)

    def changed(a, b, names):
        return {n for n in names if not torch.equal(a[n], b[n])}

    assert changed(after_inspiration, after_integration1, vl) == set()  # Integration 1: the VL side frozen
    assert changed(after_inspiration, after_integration1, action) == action
    assert changed(after_integration1, after_joint, vl) and changed(after_integration1, after_joint, action)
    stages = [json.loads(line)["stage"] for line in (run / "log.jsonl").read_text().splitlines()]
    assert stages == ["inspiration", "inspiration", "integration1", "integration1", "joint", "joint"]


def test_inspiration_leaves_the_action_branch_untouched(demos, vqa, tmp_path):
    """No flow loss in the Inspiration stage: the action branch keeps its initial weights."""
    card = load_card(str(CARD), "cpu")
    out = tmp_path / "run"
    train(card, demos, [TASK], out, steps=4, vqa=_questions(vqa))  # the Inspiration stage only
    config = ckpt.load_config(ckpt.latest(out))
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(card.train.seed)
        fresh = build_model(card, int(config["state_dim"]), int(config["action_dim"]), config["texts"], config["fast"])
    vl, action = _parts(fresh)
    tensors, _ = ckpt.load_train_state(ckpt.step_dir(out, 4))
    trained = {k.removeprefix("model."): v for k, v in tensors.items() if k.startswith("model.")}
    initial = dict(fresh.named_parameters())
    assert all(torch.equal(trained[n], initial[n].detach()) for n in action)
    assert any(not torch.equal(trained[n], initial[n].detach()) for n in vl)


def test_the_fast_and_vqa_objectives_fall_and_the_model_answers_a_question_it_overfit(demos, vqa):
    card = load_card(str(CARD), "cpu")
    data = DemoDataset.for_card(card, demos, [TASK])
    questions = _questions(vqa)
    fast = FastTokenizer(card.action.horizon, data.action_dim).fit(
        data.action_chunks(np.random.default_rng(0), 256), 256
    )
    texts = {"instructions": data.instructions, "subtasks": data.subtasks, "answers": sorted(set(questions.answers))}
    torch.manual_seed(0)
    model = build_model(card, data.state_dim, data.action_dim, texts, fast.to_json())
    batch = to_device(data.windows(np.random.default_rng(0).integers(0, len(data), 4)), torch.device("cpu"))
    # two short-answer questions (no long captions), overfit
    short = [i for i in range(len(questions)) if questions.types[i] in ("counting", "spatial_lr", "progress")][:2]
    assert short, "the generator drew no short-answer question on these scenes"
    asked = questions.batch(np.array(short))
    asked["features"] = [torch.from_numpy(f) for f in asked["features"]]
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    first = last = None
    for step in range(150):
        gen = torch.Generator().manual_seed(step)
        fast_loss, vqa_loss = model.fast_loss(batch, gen), model.vqa_loss(asked)
        if first is None:
            first = (float(fast_loss.detach()), float(vqa_loss.detach()))
        last = (float(fast_loss.detach()), float(vqa_loss.detach()))
        opt.zero_grad()
        (fast_loss + vqa_loss).backward()
        opt.step()
    assert last[0] < 0.5 * first[0] and last[1] < 0.1 * first[1]
    model.eval()
    for row, index in enumerate(short):
        assert (
            model.answer([f[row : row + 1] for f in asked["features"]], questions.prompts[index])
            == questions.answers[index]
        )


def test_the_joint_stage_interleaves_vqa_at_the_cards_ratios(vqa):
    """On average one non-planning question per vqa_every action samples and one planning question
    per vqa_every_subtask (the paper's 1:15 and 1:100); a batch of them in the Inspiration stage."""
    card = load_card("wallx", "cpu-curriculum")
    assert (card.train.vqa_every, card.train.vqa_every_subtask) == (15, 100)
    questions = VQATrainingSet(vqa, card.observation.image_encoder, card.observation.image_size, CAMERAS)
    assert questions.planning.any() and not questions.planning.all()
    rng = np.random.default_rng(0)
    others, planning = [], []
    for _ in range(600):
        prompts = _vqa_batch(questions, card, "joint", rng, torch.device("cpu"))["prompts"]
        asks_subtask = ["What should the robot do next?" in p for p in prompts]
        others.append(asks_subtask.count(False))
        planning.append(asks_subtask.count(True))
    assert abs(np.mean(others) - 32 / 15) < 0.25 and abs(np.mean(planning) - 32 / 100) < 0.1
    assert len(_vqa_batch(questions, card, "inspiration", rng, torch.device("cpu"))["prompts"]) == 32
    assert len(_vqa_batch(questions, card, "integration1", rng, torch.device("cpu"))["prompts"]) == 0


def test_a_trained_checkpoint_answers_vqa_requests_as_serve_vqa_hands_them_over(run, vqa, demos, tmp_path):
    questions = _questions(vqa)
    model = load_model(f"baseline:{run}", None)
    assert isinstance(model, BaselineVQAModel) and model.name == f"baseline:{run}"
    images = questions.request_images(0)
    reply = model.answer(VQARequest(questions.prompts[0], images))
    assert isinstance(reply, str)
    # the request's images go through the same resize and encoder as the training set's cache
    from wallbench.baselines.backbone import encoder_of
    from wallbench.baselines.data import resize_frame

    cached = questions.batch(np.array([0]))["features"]
    encoder = encoder_of("efficientnet-lite0")
    for image, feature in zip(images, cached):
        assert np.array_equal(encoder(torch.from_numpy(np.array(resize_frame(image, 32))[None])).numpy(), feature)
    with pytest.raises(ConfigError, match="reads 3 images per question"):
        model.answer(VQARequest(questions.prompts[0], images[:1]))
    plain = tmp_path / "plain"  # a wallx run without VQA cannot answer
    train(load_card(str(CARD.with_name("tiny_wallx.toml")), "cpu"), demos, [TASK], plain, steps=1)
    with pytest.raises(ConfigError, match="not trained on embodied VQA"):
        load_model(f"baseline:{plain}", None)


def test_the_curriculum_is_refused_without_a_training_vqa_set_or_on_another_model(demos, tmp_path):
    card = load_card(str(CARD), "cpu")
    with pytest.raises(ConfigError, match="pass --vqa DIR"):
        train(card, demos, [TASK], tmp_path / "a")
    benchmark = _generate(tmp_path / "benchmark", "vqa")
    with pytest.raises(ConfigError, match="void the benchmark"):
        _questions(benchmark)
    text = CARD.read_text().replace('module = "wallbench.baselines.wallx"', 'module = "wallbench.baselines.pi0"')
    other = tmp_path / "pi0_curriculum.toml"
    other.write_text(text)
    with pytest.raises(ConfigError, match="only the wallx model trains with it"):
        load_card(str(other), "cpu")
    half = tmp_path / "half.toml"  # the curriculum's training without its model parts (or the reverse)
    half.write_text(CARD.read_text().replace("inspiration = true", "inspiration = false"))
    with pytest.raises(ConfigError, match="set both or neither"):
        load_card(str(half), "cpu")
    short = tmp_path / "short.toml"
    short.write_text(CARD.read_text().replace("steps = 12\n", "steps = 8\n"))
    with pytest.raises(ConfigError, match="must leave steps"):
        load_card(str(short), "cpu")
