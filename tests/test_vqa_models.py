"""Who answers the VQA questions (wallbench.vqa.models) and the OpenAI-compatible server in front
of them (wallbench.vqa.server), on a small dataset written by hand: real PNG images and masks, the
real ``openai`` client on loopback."""

from __future__ import annotations

import base64
import io
import json
import sys
import textwrap
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from wallbench.errors import ConfigError
from wallbench.vqa.answers import parse_box, parse_point
from wallbench.vqa.dataset import Question, read_questions, write_questions
from wallbench.vqa.models import (
    PROMPT_VERSION,
    SYSTEM_PROMPT,
    BlindModel,
    ModuleModel,
    OpenAIModel,
    OracleModel,
    VQAModel,
    VQARequest,
    answer_all,
    load_model,
    question_images,
)
from wallbench.vqa.server import parse_chat_request, serve_vqa

openai = pytest.importorskip("openai")

H, W = 48, 64
CAMERAS = ("face_view", "left_wrist", "right_wrist")


def _png(path: Path, array: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(array).save(path)


def _l_mask() -> np.ndarray:
    """An L-shaped mask whose centroid lies outside it: the oracle's point must still be inside."""
    mask = np.zeros((H, W), dtype=np.uint8)
    mask[10:40, 10:14] = 255  # the upright
    mask[36:40, 10:50] = 255  # the foot
    return mask


def _q(qid: str, frame: int, qtype: str, prompt: str, truth: dict[str, Any], camera: str = "face_view") -> Question:
    images = {c: f"images/T/id/{frame}_0_{c}.png" for c in CAMERAS}
    return Question(
        id=qid, task="T", task_version=1, split="id", episode=frame, seed=frame, step=0, type=qtype,
        camera=camera, images=images, prompt=prompt, truth=truth,
    )  # fmt: skip


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """Three frames of three cameras each, 17 questions of all seven types."""
    rng = np.random.default_rng(0)
    root = tmp_path / "vqa"
    for frame in range(3):
        for camera in CAMERAS:
            _png(root / f"images/T/id/{frame}_0_{camera}.png", rng.integers(0, 256, (H, W, 3), dtype=np.uint8))
    _png(root / "masks/T/id/0_0_face_view_cup.png", _l_mask())
    square = np.zeros((H, W), dtype=np.uint8)
    square[5:15, 30:45] = 255
    _png(root / "masks/T/id/1_0_face_view_cup.png", square)

    def grounding(box: list[int], mask: str = "m", visible: float = 1.0) -> dict[str, Any]:
        return {"object": "cup_red", "box": box, "mask": mask, "visible_fraction": visible}

    def thing(pool: str, category: str, color: str, state: str, visible: float) -> dict[str, Any]:
        return {"pool": pool, "category": category, "name": category, "color": color, "material": "m",
                "state": [state], "visible_fraction": visible}  # fmt: skip

    def plan(subtask: str) -> dict[str, Any]:
        return {"subtask": subtask, "slots": {}, "acceptable": []}

    cup = thing("cup_red", "cup", "red", "inverted", 1.0)
    plate = thing("plate_1", "plate", "look", "upright", 0.8)  # a look's colour is not named
    sock = thing("sock_blue", "socks", "blue", "held", 0.5)
    masks = "masks/T/id/0_0_face_view_cup.png", "masks/T/id/1_0_face_view_cup.png"
    box, point, caption, nxt = "Give the bounding box of the red cup.", "Point at the red cup.", "Describe it.", "Next?"
    count = "How many cups are there?"
    questions = [
        # the same prompt on three frames: only the image tells them apart
        _q("box0", 0, "grounding_box", box, grounding([10, 10, 49, 39])),
        _q("box1", 1, "grounding_box", box, grounding([30, 5, 44, 14])),
        _q("box2", 2, "grounding_box", box, grounding([0, 0, 20, 20], visible=0.9)),
        _q("pt0", 0, "grounding_point", point, grounding([10, 10, 49, 39], masks[0])),
        _q("pt1", 1, "grounding_point", point, grounding([30, 5, 44, 14], masks[1])),
        _q("cap0", 0, "caption", caption, {
            "objects": [cup, plate, sock], "scene": ["cup", "plate", "socks"],
            "held": {"left": "sock_blue", "right": "can_red"}, "subtask": "Put the red cup on the plate",
        }),
        _q("cap1", 1, "caption", caption, {
            "objects": [plate], "scene": ["plate"], "held": {"left": None, "right": None},
            "subtask": "Put the plate on the board",
        }),
        _q("plan0", 0, "planning", nxt, plan("Put the red cup on the plate")),
        _q("plan1", 1, "planning", nxt, plan("Put the red cup on the plate")),
        _q("plan2", 2, "planning", nxt, plan("Place the sock into the basket")),
        _q("prog0", 0, "progress", "Is the cup on the plate?", {"answer": "no", "choices": ["yes", "no"]}),
        _q("spat0", 1, "spatial", "Is the cup left or right of the plate?", {"answer": "left"}, camera="left_wrist"),
        _q("near0", 0, "spatial", "Which is nearer: the cup or the plate?",
           {"answer": "plate", "choices": ["cup", "plate"], "relation": "nearer"}),
        _q("near1", 2, "spatial", "Which is nearer: the sock or the can?",
           {"answer": "can", "choices": ["sock", "can"], "relation": "nearer"}),
        _q("cnt0", 0, "counting", count, {"answer": "2"}),
        _q("cnt1", 1, "counting", count, {"answer": "2"}),
        _q("cnt2", 2, "counting", count, {"answer": "3"}),
    ]  # fmt: skip
    write_questions(root / "questions.jsonl", questions)
    (root / "dataset.json").write_text(json.dumps({"version": 1, "seed": 0, "tasks": {"T": 1}, "counts": {"T": 17}}))
    return root


def _mask(root: Path, q: Question) -> np.ndarray:
    return np.asarray(Image.open(root / q.truth["mask"]).convert("L")) > 0


def _check_oracle_answer(root: Path, q: Question, answer: str) -> None:
    if q.type == "grounding_box":
        assert parse_box(answer) == tuple(float(v) for v in q.truth["box"]), (q.id, answer)
    elif q.type == "grounding_point":
        point = parse_point(answer)
        assert point is not None, answer
        x, y = int(point[0]), int(point[1])
        assert _mask(root, q)[y, x], f"{q.id}: {answer} is outside the mask"
    elif q.type == "planning":
        assert answer == q.truth["subtask"]
    elif q.type == "caption":
        assert f"The robot is doing: {q.truth['subtask']}." in answer
    else:
        assert answer == q.truth["answer"]


# ----------------------------------------------------------------------------- oracle
def test_the_oracle_answers_every_question_with_its_truth(root: Path):
    oracle = OracleModel(root)
    assert isinstance(oracle, VQAModel)
    questions = read_questions(root)
    for q in questions:
        _check_oracle_answer(root, q, oracle.answer(VQARequest(q.prompt, question_images(root, q), q.id)))
    by_id = {q.id: q for q in questions}
    # the L's centroid is outside it; the answer is the mask pixel nearest the centroid
    ys, xs = np.nonzero(_mask(root, by_id["pt0"]))
    assert not _mask(root, by_id["pt0"])[round(ys.mean()), round(xs.mean())]
    x, y = parse_point(oracle.answer(VQARequest("", question_images(root, by_id["pt0"]), "pt0")))
    best = np.min((xs - xs.mean()) ** 2 + (ys - ys.mean()) ** 2)
    assert (x - xs.mean()) ** 2 + (y - ys.mean()) ** 2 == pytest.approx(best)
    assert oracle.answer(VQARequest("", question_images(root, by_id["pt1"]), "pt1")) == "<point>[37,9]</point>"


def test_the_oracle_caption_names_every_object_state_and_held_object(root: Path):
    cap0, cap1 = (q for q in read_questions(root) if q.type == "caption")
    oracle = OracleModel(root)
    text = oracle.answer(VQARequest(cap0.prompt, question_images(root, cap0), cap0.id))
    assert text == (
        "I see a red cup, a plate and a blue socks. The cup is upside down. The robot is holding the socks. "
        "The robot is holding the can. The robot is doing: Put the red cup on the plate."
    )
    text = oracle.answer(VQARequest(cap1.prompt, question_images(root, cap1), cap1.id))
    assert text == "I see a plate. The robot is doing: Put the plate on the board."


def test_the_oracle_finds_a_question_by_prompt_and_image_without_its_id(root: Path):
    oracle = OracleModel(root)
    questions = read_questions(root)
    for q in questions:
        images = question_images(root, q)
        assert oracle.find(VQARequest(q.prompt, images)) is oracle.find(VQARequest(q.prompt, images, q.id))
        assert oracle.find(VQARequest(q.prompt, images)).id == q.id
    box1 = next(q for q in questions if q.id == "box1")
    assert oracle.answer(VQARequest(box1.prompt, question_images(root, box1))) == "<box>[30,5,44,14]</box>"
    # the right prompt on a frame it was not asked about, an unknown prompt, an unknown id
    images = question_images(root, next(q for q in questions if q.id == "spat0"))
    with pytest.raises(ConfigError, match="none is about this image"):
        oracle.answer(VQARequest(box1.prompt, images))
    with pytest.raises(ConfigError, match="no question .* has the prompt 'What colour is the sky\\?'"):
        oracle.answer(VQARequest("What colour is the sky?", images))
    with pytest.raises(ConfigError, match="question 'nope' is not in the dataset"):
        oracle.answer(VQARequest(box1.prompt, images, "nope"))


def test_question_images_put_the_question_camera_first(root: Path):
    spat = next(q for q in read_questions(root) if q.id == "spat0")
    images = question_images(root, spat)
    assert len(images) == 3 and all(im.shape == (H, W, 3) and im.dtype == np.uint8 for im in images)
    expected = [np.asarray(Image.open(root / spat.images[c])) for c in ("left_wrist", "face_view", "right_wrist")]
    for got, want in zip(images, expected):
        np.testing.assert_array_equal(got, want)


def test_a_request_needs_rgb_uint8_images():
    with pytest.raises(ConfigError, match="at least one image"):
        VQARequest("q", ())
    with pytest.raises(ConfigError, match="image 1: expected an HxWx3 uint8 array, got shape \\(4, 4\\)"):
        VQARequest("q", (np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.uint8)))
    with pytest.raises(ConfigError, match="float32"):
        VQARequest("q", (np.zeros((4, 4, 3), np.float32),))


# ----------------------------------------------------------------------------- blind
def test_blind_gives_every_question_of_a_type_the_dataset_prior(root: Path):
    blind = BlindModel(root)
    questions = {q.id: q for q in read_questions(root)}
    ask = lambda qid, **kw: blind.answer(VQARequest(questions[qid].prompt, question_images(root, questions[qid]), **kw))  # noqa: E731
    # two different images of the same type get the same answer, with or without the id
    assert (
        ask("box0", question_id="box0") == ask("box1", question_id="box1") == ask("box2") == "<box>[10,5,44,20]</box>"
    )
    assert ask("pt0") == ask("pt1") == "<point>[33,17]</point>"  # the median of centres (29.5, 24.5), (37, 9.5)
    assert ask("cnt0") == ask("cnt2") == "2"
    assert ask("plan2") == "Put the red cup on the plate"
    assert ask("cap0") == ask("cap1") == "a plate"
    assert ask("prog0") == "no" and ask("spat0") == "left"
    # a "which is nearer" question is answered with one of its own two objects (here the second,
    # right in both), not with the left/right questions' "left"
    assert blind.nearer_choice == 1 and ask("near0") == "plate" and ask("near1", question_id="near1") == "can"
    # it looks at no image: noise gets the same answer
    noise = (np.random.default_rng(1).integers(0, 256, (H, W, 3), dtype=np.uint8),)
    assert blind.answer(VQARequest(questions["cnt1"].prompt, noise)) == "2"
    with pytest.raises(ConfigError, match="blind: no question .* has the prompt"):
        blind.answer(VQARequest("Why?", noise))


# ----------------------------------------------------------------------------- module:Class and specs
@pytest.fixture
def model_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    name = f"vqa_test_models_{abs(hash(tmp_path)) % 10**8}"
    (tmp_path / "mods").mkdir()
    (tmp_path / "mods" / f"{name}.py").write_text(
        textwrap.dedent(
            """
            class Echo:
                name = "echo"
                def answer(self, request):
                    return f"{request.prompt} {len(request.images)}"

            class Nameless:
                def answer(self, request):
                    return "yes"

            class NoAnswer:
                pass

            class NeedsArgs:
                def __init__(self, weights):
                    pass
                def answer(self, request):
                    return ""

            class NotText:
                def answer(self, request):
                    return 3

            not_a_class = 5
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path / "mods"))
    yield name
    sys.modules.pop(name, None)


def test_module_models_load_and_answer(model_module: str, root: Path):
    request = VQARequest("How many?", (np.zeros((2, 2, 3), np.uint8),) * 2)
    echo = load_model(f"{model_module}:Echo", root)
    assert isinstance(echo, ModuleModel) and echo.name == "echo"
    assert echo.answer(request) == "How many? 2"
    nameless = load_model(f"{model_module}:Nameless", None)
    assert nameless.name == f"{model_module}:Nameless" and nameless.answer(request) == "yes"
    with pytest.raises(TypeError, match="returned int, not str"):
        load_model(f"{model_module}:NotText", None).answer(request)


@pytest.mark.parametrize(
    "cls, message",
    [
        ("NoAnswer", "class NoAnswer has no answer\\(\\)"),
        ("NeedsArgs", "NeedsArgs\\(\\) must be constructible with no arguments"),
        ("Missing", "has no class 'Missing'"),
        ("not_a_class", "has no class 'not_a_class'"),
    ],
)
def test_module_model_errors_say_what_is_wrong(model_module: str, cls: str, message: str):
    with pytest.raises(ConfigError, match=message):
        load_model(f"{model_module}:{cls}", None)


def test_load_model_errors_list_the_allowed_forms(root: Path):
    assert isinstance(load_model("oracle", root), OracleModel)
    assert isinstance(load_model("blind", root), BlindModel)
    with pytest.raises(ConfigError, match="'oracle' answers from the dataset's truth: give the dataset folder"):
        load_model("oracle", None)
    with pytest.raises(ConfigError, match="'blind' answers from the dataset's truth"):
        load_model("blind", None)
    for bad in ("gpt4", "", "http://host/v1", "a:b:c"):
        with pytest.raises(
            ConfigError, match="one of: oracle, blind, package.module:Class, openai:URL#MODEL, baseline:PATH"
        ):
            load_model(bad, root)
    with pytest.raises(ConfigError, match="module 'no_such_module_xyz' cannot be imported"):
        load_model("no_such_module_xyz:Model", root)
    for bad in ("openai:http://127.0.0.1:1/v1", "openai:http://127.0.0.1:1/v1#", "openai:localhost:8000#m"):
        with pytest.raises(ConfigError, match="expected openai:URL#MODEL"):
            load_model(bad, root)
    model = load_model("openai:http://127.0.0.1:1/v1#Qwen/Qwen2.5-VL", root)
    assert isinstance(model, OpenAIModel) and model.model == "Qwen/Qwen2.5-VL"
    assert model.name == "openai:http://127.0.0.1:1/v1#Qwen/Qwen2.5-VL"
    with pytest.raises(ConfigError, match="not a VQA dataset"):
        load_model("oracle", root / "missing")


# ----------------------------------------------------------------------------- answer_all
class Counting:
    """The oracle, counting what it is asked."""

    def __init__(self, root: Path) -> None:
        self.oracle = OracleModel(root)
        self.name = "oracle"
        self.asked: list[str] = []
        self._lock = threading.Lock()

    def answer(self, request: VQARequest) -> str:
        with self._lock:
            self.asked.append(request.question_id or "")
        return self.oracle.answer(request)


def _rows(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_answer_all_writes_every_answer_once_and_resumes(root: Path, tmp_path: Path):
    questions = read_questions(root)
    out = tmp_path / "answers" / "oracle.jsonl"
    model = Counting(root)
    assert answer_all(model, questions, root, out) == len(questions)
    rows = _rows(out)
    assert [r["id"] for r in rows] == [q.id for q in questions]
    assert all(r["model"] == "oracle" and r["prompt_version"] == PROMPT_VERSION for r in rows)
    for q, r in zip(questions, rows):
        _check_oracle_answer(root, q, r["answer"])
    model.asked.clear()
    assert answer_all(model, questions, root, out) == 0 and model.asked == []
    # a run cut off mid-write: its last line half there; that question is asked again, only it
    text = out.read_text()
    out.write_text(text[: text.rstrip("\n").rfind("\n") + 1] + text.rstrip("\n").rsplit("\n", 1)[1][:20])
    assert answer_all(model, questions, root, out) == 1
    assert model.asked == [questions[-1].id]
    assert sorted(r["id"] for r in _rows(out)) == sorted(q.id for q in questions)
    assert _rows(out) == rows  # the rewritten last row is the same


def test_answer_all_with_threads_and_its_refusals(root: Path, tmp_path: Path):
    questions = read_questions(root)
    out = tmp_path / "threads.jsonl"
    model = Counting(root)
    assert answer_all(model, questions, root, out, workers=4) == len(questions)
    rows = {r["id"]: r["answer"] for r in _rows(out)}
    assert sorted(model.asked) == sorted(rows) == sorted(q.id for q in questions)
    oracle = OracleModel(root)
    for q in questions:
        assert rows[q.id] == oracle.answer(VQARequest(q.prompt, question_images(root, q), q.id))
    with pytest.raises(ConfigError, match="workers must be at least 1"):
        answer_all(model, questions, root, out, workers=0)
    with pytest.raises(
        ConfigError, match="holds answers of model 'oracle'.*write 'blind''s answers .* to another file"
    ):
        answer_all(BlindModel(root), questions, root, out)
    (tmp_path / "broken.jsonl").write_text('{"id": "box0"}\nnot json\n')
    with pytest.raises(ConfigError, match="broken.jsonl:2: not an answer row"):
        answer_all(model, questions, root, tmp_path / "broken.jsonl")


def test_answer_all_keeps_the_answers_before_a_model_error(root: Path, tmp_path: Path):
    class FailsOnCaptions(Counting):
        def answer(self, request: VQARequest) -> str:
            if request.question_id == "cap0":
                raise RuntimeError("the model fell over")
            return super().answer(request)

    questions = read_questions(root)
    out = tmp_path / "partial.jsonl"
    with pytest.raises(RuntimeError, match="fell over"):
        answer_all(FailsOnCaptions(root), questions, root, out)
    assert [r["id"] for r in _rows(out)] == ["box0", "box1", "box2", "pt0", "pt1"]
    model = Counting(root)
    assert answer_all(model, questions, root, out) == len(questions) - 5
    assert model.asked == [q.id for q in questions[5:]]


# ----------------------------------------------------------------------------- the server, with the real openai client
@pytest.fixture
def served(root: Path) -> Iterator[Any]:
    server = serve_vqa(OracleModel(root), port=0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield server
    server.shutdown()
    server.server_close()
    thread.join(5)


def test_openai_model_behind_the_server_gives_the_oracle_answers(root: Path, served: Any, tmp_path: Path):
    assert served.port > 0 and served.url == f"http://127.0.0.1:{served.port}/v1"
    remote = load_model(f"openai:{served.url}#oracle", None)
    assert isinstance(remote, OpenAIModel)
    questions = read_questions(root)
    oracle = OracleModel(root)
    # no question id goes over the wire: the server's oracle finds each question by prompt and image
    for q in questions:
        images = question_images(root, q)
        assert remote.answer(VQARequest(q.prompt, images)) == oracle.answer(VQARequest(q.prompt, images, q.id)), q.id
    out = tmp_path / "remote.jsonl"
    assert answer_all(remote, questions, root, out, workers=3) == len(questions)
    rows = {r["id"]: r for r in _rows(out)}
    for q in questions:
        assert rows[q.id]["model"] == f"openai:{served.url}#oracle"
        _check_oracle_answer(root, q, rows[q.id]["answer"])


def test_the_server_speaks_the_openai_format(served: Any, root: Path):
    client = openai.OpenAI(base_url=served.url, api_key="EMPTY", max_retries=0)
    assert [m.id for m in client.models.list()] == ["oracle"]
    with urllib.request.urlopen(f"http://127.0.0.1:{served.port}/healthz", timeout=5) as reply:
        assert (reply.status, reply.read()) == (200, b"OK\n")
    q = next(q for q in read_questions(root) if q.id == "cnt2")
    message = OpenAIModel(served.url, "anything").messages(VQARequest(q.prompt, question_images(root, q)))
    assert message[0] == {"role": "system", "content": SYSTEM_PROMPT}
    assert [p["type"] for p in message[1]["content"]] == ["image_url"] * 3 + ["text"]
    reply = client.chat.completions.create(model="anything", messages=message, temperature=0, max_tokens=256)
    assert reply.object == "chat.completion" and reply.id.startswith("chatcmpl-") and reply.model == "oracle"
    assert reply.choices[0].message.role == "assistant" and reply.choices[0].message.content == "3"
    assert reply.choices[0].finish_reason == "stop" and reply.choices[0].index == 0
    assert reply.usage.prompt_tokens == len(q.prompt.split()) and reply.usage.completion_tokens == 1
    assert reply.usage.total_tokens == reply.usage.prompt_tokens + 1


def _data_uri(array: np.ndarray, fmt: str) -> str:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format=fmt)
    return f"data:image/{fmt.lower()};base64," + base64.b64encode(buf.getvalue()).decode()


def test_bad_requests_get_openai_style_errors(served: Any):
    client = openai.OpenAI(base_url=served.url, api_key="EMPTY", max_retries=0)
    image = {"type": "image_url", "image_url": {"url": _data_uri(np.zeros((8, 8, 3), np.uint8), "PNG")}}
    cases = [
        ([{"role": "system", "content": "You see."}], {}, "no user message"),
        ([{"role": "user", "content": [{"type": "image_url", "image_url": {"url": "https://example.com/a.png"}}]}], {},
         "remote image URLs \\(https\\) are not fetched"),
        ([{"role": "user", "content": [image, {"type": "text", "text": "Point."}]}], {"stream": True},
         "streaming is not supported"),
        ([{"role": "user", "content": "How many cups are there?"}], {}, "no image"),
        ([{"role": "user", "content": [{"type": "image_url", "image_url": {"url": "data:image/png;base64,!!"}}]}], {},
         "not valid base64"),
        ([{"role": "user", "content": [{"type": "input_audio", "input_audio": {}}]}], {}, "unsupported content part"),
    ]  # fmt: skip
    for messages, extra, message in cases:
        with pytest.raises(openai.BadRequestError, match=message) as err:
            client.chat.completions.create(model="m", messages=messages, **extra)
        assert err.value.status_code == 400
        assert err.value.body["type"] == "invalid_request_error"
    # the oracle's own refusal (a prompt it does not know) is a 500 with its message
    with pytest.raises(openai.InternalServerError, match="ConfigError: oracle: no question .* has the prompt 'Point.'"):
        client.chat.completions.create(
            model="m", messages=[{"role": "user", "content": [image, {"type": "text", "text": "Point."}]}]
        )
    # raw HTTP: a body that is no JSON, an unknown path
    base = f"http://127.0.0.1:{served.port}"
    for url, data, status, message in [
        (f"{base}/v1/chat/completions", b"{not json", 400, "not JSON"),
        (f"{base}/v1/completions", b"{}", 404, "no such endpoint: POST /v1/completions"),
        (f"{base}/v2/models", None, 404, "no such endpoint: GET /v2/models"),
    ]:
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(urllib.request.Request(url, data=data), timeout=5)
        assert err.value.code == status
        body = json.loads(err.value.read())
        assert body["error"]["type"] == "invalid_request_error" and message in body["error"]["message"]


def test_the_server_reads_jpeg_and_text_parts_in_order():
    rng = np.random.default_rng(2)
    a, b = rng.integers(0, 256, (16, 24, 3), dtype=np.uint8), rng.integers(0, 256, (10, 12, 3), dtype=np.uint8)
    body = {
        "model": "m",
        "messages": [
            {"role": "system", "content": "ignored"},
            {"role": "user", "content": "an earlier question"},
            {"role": "assistant", "content": "an earlier answer"},
            {"role": "user", "content": [
                {"type": "text", "text": "First line."},
                {"type": "image_url", "image_url": {"url": _data_uri(a, "PNG")}},
                {"type": "image_url", "image_url": {"url": _data_uri(b, "JPEG")}},
                {"type": "text", "text": "Second line."},
            ]},
        ],
    }  # fmt: skip
    request, model = parse_chat_request(json.dumps(body).encode())
    assert model == "m" and request.prompt == "First line.\nSecond line." and request.question_id is None
    np.testing.assert_array_equal(request.images[0], a)  # PNG: exact
    assert request.images[1].shape == (10, 12, 3) and request.images[1].dtype == np.uint8  # JPEG: lossy


def test_a_model_error_reaches_the_openai_client_as_a_500(root: Path):
    class Broken:
        name = "broken"

        def answer(self, request: VQARequest) -> str:
            raise RuntimeError(f"weights missing at {root}/weights.safetensors")

    server = serve_vqa(Broken(), port=0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        remote = OpenAIModel(server.url, "broken", retries=1, backoff=0.01)
        with pytest.raises(
            openai.InternalServerError, match="the model raised RuntimeError: weights missing at .../weights"
        ):
            remote.answer(VQARequest("q", (np.zeros((4, 4, 3), np.uint8),)))
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)
    with pytest.raises(ConfigError, match="serve_vqa needs a VQA model"):
        serve_vqa(object(), port=0)  # type: ignore[arg-type]


def test_openai_model_retries_a_server_that_is_not_there():
    remote = OpenAIModel("http://127.0.0.1:9/v1", "m", retries=2, backoff=0.01, timeout=2)
    with pytest.raises(openai.APIConnectionError):
        remote.answer(VQARequest("q", (np.zeros((4, 4, 3), np.uint8),)))
