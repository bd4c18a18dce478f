"""The embodied VQA benchmark on real generated data: the generator's truth against the simulator's
segmentation, determinism and resuming, loading with Hugging Face ``datasets``, and the oracle and
blind models scored end to end (the scorer's and the models' own cases: test_vqa_score.py,
test_vqa_models.py)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from wallbench.engine.spec import load_task
from wallbench.errors import ConfigError
from wallbench.registry import task_table
from wallbench.vqa import catalog
from wallbench.vqa.dataset import GROUNDING_VISIBLE_MIN, QUESTION_TYPES, read_questions
from wallbench.vqa.generate import GenerateConfig, generate
from wallbench.vqa.grammar import parse_subtask, slots_match

SMALL = GenerateConfig(
    tasks=("PickPlaceCup", "PickUpWaste", "PlaceByColor"), splits=("id", "ood"), frames=4, image_size=128
)


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("vqa") / "small"
    generate(SMALL, root)
    return root


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and "parts" not in p.parts
    }


def test_every_pool_object_of_every_card_is_catalogued():
    cats = catalog.categories()
    for row in task_table():
        spec = load_task(row["task"])
        for name in spec.objects:
            info = catalog.object_info(name)
            assert info.category in cats, (row["task"], name)


def test_every_stage_subtask_parses_into_the_grammar():
    for row in task_table():
        spec = load_task(row["task"])
        for stage in spec.rubric:
            slots = parse_subtask(stage.subtask.replace("{", "").replace("}", ""))
            assert slots.verb is not None and slots.object, (row["task"], stage.subtask, slots)


def test_grounding_truth_is_the_visible_segmentation(small):
    questions = read_questions(small)
    grounding = [q for q in questions if q.stream == "object_grounding"]
    assert grounding
    for q in grounding:
        mask = np.array(Image.open(small / q.truth["mask"])) > 0
        image = np.array(Image.open(small / q.images[q.camera]))
        assert mask.shape == image.shape[:2] == (128, 128)
        ys, xs = np.nonzero(mask)
        assert q.truth["box"] == [xs.min(), ys.min(), xs.max(), ys.max()]
        assert q.truth["visible_fraction"] >= GROUNDING_VISIBLE_MIN
        assert q.truth["description"] in q.prompt


def test_question_types_frames_and_flags(small):
    questions = read_questions(small)
    manifest = json.loads((small / "dataset.json").read_text())
    assert manifest["counts"]["frames"] == 3 * 2 * 4
    assert {q.type for q in questions} == set(QUESTION_TYPES)
    # frames mid-grasp, with the arm covering objects, and heavy occlusions are there and flagged
    assert any(q.flags["mid_grasp"] for q in questions)
    assert any(q.flags["arm_occludes"] for q in questions)
    heavy = [q for q in questions if q.flags["heavy_occlusion"]]
    assert heavy
    for q in heavy:
        if q.type == "caption":
            assert any(0 < o["visible_fraction"] <= 0.5 for o in q.truth["objects"])
    for q in questions:
        if q.type == "caption":
            held = {v for v in q.truth["held"].values() if v}
            for o in q.truth["objects"]:
                assert ("held" in o["state"]) == (o["pool"] in held)
        if q.type == "planning":
            subtasks = [a["subtask"] for a in q.truth["acceptable"]]
            assert q.truth["subtask"] == subtasks[0]
            assert all(
                slots_match(parse_subtask(a["subtask"]), parse_subtask(a["subtask"]))["verb"]
                for a in q.truth["acceptable"]
            )


def test_generation_is_deterministic_and_resumes(small, tmp_path):
    again = tmp_path / "again"
    config = GenerateConfig(tasks=("PickPlaceCup",), splits=("id",), frames=4, image_size=128)
    generate(config, again)
    first = {k: v for k, v in _digest(small).items() if "PickPlaceCup/id/" in k}
    second = {k: v for k, v in _digest(again).items() if "PickPlaceCup/id/" in k}
    assert first == second and first
    rows = [line for line in (small / "questions.jsonl").read_text().splitlines() if '"PickPlaceCup/id/' in line]
    assert (again / "questions.jsonl").read_text().splitlines() == rows
    # an interrupted run: the episode's part is gone; generating again redoes only it, identically
    (again / "parts" / "PickPlaceCup" / "id" / "0000.jsonl").unlink()
    shutil.rmtree(again / "images")
    generate(config, again)
    assert {k: v for k, v in _digest(again).items() if "PickPlaceCup/id/" in k} == first
    # other settings into the same folder are refused, and nothing there is lost
    with pytest.raises(ConfigError, match="other settings"):
        generate(GenerateConfig(tasks=("PickPlaceCup",), splits=("id",), frames=4, image_size=96), again)
    assert (again / "questions.jsonl").read_text().splitlines() == rows


def test_loads_with_hugging_face_datasets(small):
    datasets = pytest.importorskip("datasets")
    ds = datasets.load_dataset("json", data_files=str(small / "questions.jsonl"), split="train")
    questions = read_questions(small)
    assert len(ds) == len(questions)
    assert sorted(ds.unique("type")) == sorted({q.type for q in questions})
    with_images = ds.map(lambda row: {"image": str(small / row["image"])}).cast_column("image", datasets.Image())
    first = with_images[0]["image"]
    assert first.size == (128, 128)


def _scores(root: Path, spec: str, out: Path) -> dict[str, float]:
    from wallbench.vqa.dataset import iter_answers
    from wallbench.vqa.models import answer_all, load_model
    from wallbench.vqa.score import score_answers

    questions = read_questions(root)
    answer_all(load_model(spec, root), questions, root, out)
    report = score_answers(questions, dict(iter_answers(out)), root, resamples=200)
    return {t.type: t.main.mean for t in report.types}


def test_the_oracle_scores_every_type_and_the_blind_model_far_below(small, tmp_path):
    oracle = _scores(small, "oracle", tmp_path / "oracle.jsonl")
    assert set(oracle) == set(QUESTION_TYPES)
    assert all(v >= 0.99 for v in oracle.values()), oracle
    blind = _scores(small, "blind", tmp_path / "blind.jsonl")
    assert blind["grounding_box"] < 0.5 and blind["caption"] < 0.7 and blind["planning"] < 0.9, blind
    assert sum(blind.values()) / len(blind) < 0.6 * sum(oracle.values()) / len(oracle)


def test_cli_run_writes_the_report_and_serve_vqa_answers_the_openai_client(small, tmp_path):
    import threading

    pytest.importorskip("openai")
    from typer.testing import CliRunner

    from wallbench.cli import app
    from wallbench.vqa.models import OpenAIModel, OracleModel, answer_all
    from wallbench.vqa.server import serve_vqa

    result = CliRunner().invoke(app, ["vqa", "run", "oracle", "--data", str(small), "--out", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert {t["type"] for t in report["types"]} == set(QUESTION_TYPES)
    assert "data:image/png;base64," in (tmp_path / "run" / "report.html").read_text()
    bad = CliRunner().invoke(app, ["vqa", "run", "nonsense", "--data", str(small), "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "openai:URL#MODEL" in bad.output

    # the oracle behind the OpenAI-compatible server, asked by the official client: the same answers
    server = serve_vqa(OracleModel(small), "127.0.0.1", 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        questions = read_questions(small)[:12]
        remote = OpenAIModel(server.url, "oracle")
        answer_all(remote, questions, small, tmp_path / "remote.jsonl")
        answer_all(OracleModel(small), questions, small, tmp_path / "local.jsonl")
    finally:
        server.shutdown()
        server.server_close()

    def answers(name: str) -> dict[str, str]:
        rows = [json.loads(line) for line in (tmp_path / name).read_text().splitlines()]
        return {r["id"]: r["answer"] for r in rows}

    assert answers("remote.jsonl") == answers("local.jsonl") and len(answers("local.jsonl")) == 12
