"""The VQA answer format, scorer and report on small hand-built datasets: real PNG images and masks
written here, every truth written out by hand."""

from __future__ import annotations

import base64
import io
import json
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from rich.console import Console

from wallbench.errors import ConfigError
from wallbench.vqa.answers import format_box, format_point, normalise_choice, parse_box, parse_point
from wallbench.vqa.dataset import QUESTION_TYPES, Question
from wallbench.vqa.grammar import parse_subtask
from wallbench.vqa.report import print_table, write_html, write_json
from wallbench.vqa.score import (
    MAIN_METRIC,
    METRICS,
    box_iou,
    caption_mentions,
    score_answers,
    score_question,
)

W, H = 64, 48
BOX = [20, 10, 29, 19]  # inclusive: 10 x 10 pixels
"""The object: a square in the mask, its truth box."""


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """A dataset folder with one head image (grey, the object drawn blue) and its object mask."""
    (tmp_path / "images").mkdir()
    (tmp_path / "masks").mkdir()
    image = np.full((H, W, 3), 128, np.uint8)
    mask = np.zeros((H, W), np.uint8)
    x1, y1, x2, y2 = BOX
    image[y1 : y2 + 1, x1 : x2 + 1] = (30, 60, 200)
    mask[y1 : y2 + 1, x1 : x2 + 1] = 255
    mask[y1, x1] = 0  # a hidden corner: the mask is the visible pixels, not the box
    Image.fromarray(image).save(tmp_path / "images" / "f0_head.png")
    Image.fromarray(mask).save(tmp_path / "masks" / "f0_head_cup.png")
    return tmp_path


def make_q(
    id: str, type: str, truth: dict, task: str = "PickPlaceCup", split: str = "id", prompt: str = "?"
) -> Question:
    return Question(
        id=id,
        task=task,
        task_version=1,
        split=split,
        episode=0,
        seed=7,
        step=10,
        type=type,
        camera="head",
        images={"head": "images/f0_head.png"},
        prompt=prompt,
        truth=truth,
    )


def grounding(id: str, type: str, **kw) -> Question:
    truth = {"object": "cup_white", "box": BOX, "mask": "masks/f0_head_cup.png", "visible_fraction": 0.9}
    return make_q(id, type, truth, **kw)


CAPTION_TRUTH = {
    "objects": [
        {
            "pool": "cup_red",
            "category": "cup",
            "name": "cup",
            "color": "red",
            "material": "ceramic",
            "state": ["inverted"],
            "visible_fraction": 0.8,
        },
        {
            "pool": "plate_blue",
            "category": "plate",
            "name": "plate",
            "color": "blue",
            "material": "ceramic",
            "state": [],
            "visible_fraction": 0.6,
        },
        {
            "pool": "sponge_y",
            "category": "sponge",
            "name": "sponge",
            "color": "yellow",
            "material": "foam",
            "state": [],
            "visible_fraction": 0.1,
        },
    ],
    "scene": ["cup", "plate", "sponge", "bowl"],  # the bowl is in play but hidden from this camera
    "held": {"left": None, "right": None},
    "subtask": "turn the cup upright",
}


def caption(answer: str | None, **truth_changes) -> dict:
    q = make_q("cap", "caption", {**CAPTION_TRUTH, **truth_changes})
    return dict(score_question(q, answer, Path(".")).metrics)


# ---------------------------------------------------------------- answer format


def test_box_and_point_round_trip_and_tolerant_parsing():
    assert format_box([20, 10, 29.6, 19.4]) == "<box>[20,10,30,19]</box>"
    assert format_point(3.5, 7) == "<point>[4,7]</point>"
    assert parse_box(format_box(BOX)) == (20.0, 10.0, 29.0, 19.0)
    assert parse_box("Here: <BOX> ( 1.5 , 2,30 40 ) </box> and <box>[0,0,1,1]</box>") == (1.5, 2.0, 30.0, 40.0)
    assert parse_box("<box>[30,2,10,40]</box>") is None  # x2 < x1
    assert parse_box("<box>[1,2,3]</box>") is None
    assert parse_box("the cup is at 1,2,3,4") is None
    assert parse_point("<point>( 12.25,  7 )</point>") == (12.25, 7.0)
    assert parse_point("<point>[1,2]</point><point>[5,6]</point>") == (1.0, 2.0)
    assert parse_point("<point>[a,b]</point>") is None


def test_normalise_choice():
    assert normalise_choice("Yes, it has.", "yes_no") == "yes"
    assert normalise_choice("I'd say no; yes later", "yes_no") == "no"
    assert normalise_choice("eyes", "yes_no") is None  # whole words only
    assert normalise_choice("To the RIGHT of the plate", "left_right") == "right"
    assert normalise_choice("There are three cups", "number") == 3
    assert normalise_choice("12 of them", "number") == 12
    assert normalise_choice("zero", "number") == 0
    assert normalise_choice("many", "number") is None
    assert normalise_choice("  The Red cup. ", "choice") == "red cup"
    assert normalise_choice("an apple!", "choice") == "apple"
    with pytest.raises(ConfigError, match="unknown answer kind"):
        normalise_choice("x", "colour")


def test_every_question_type_has_metrics():
    assert set(METRICS) == set(QUESTION_TYPES)
    assert all(MAIN_METRIC[t] == METRICS[t][0] for t in METRICS)


# ---------------------------------------------------------------- grounding


def test_box_iou_and_scores(root: Path):
    assert box_iou(BOX, BOX) == 1.0
    q = grounding("b", "grounding_box")
    right = score_question(q, f"It is here: {format_box(BOX)}", root)
    assert right.metrics == {"accuracy": 1.0, "iou": 1.0} and not right.invalid
    shifted = score_question(q, format_box([25, 10, 34, 19]), root)  # half its width to the right
    assert shifted.metrics["iou"] == pytest.approx(50 / 150)
    assert shifted.metrics["accuracy"] == 0.0 and not shifted.invalid
    close = score_question(q, format_box([21, 11, 30, 20]), root)
    assert close.metrics["accuracy"] == 1.0 and 0.5 < close.metrics["iou"] < 1.0
    for bad in ("a cup", "<box>[40,10,20,19]</box>", format_box([50, 30, 64, 47]), format_box([-3, 0, 5, 5])):
        s = score_question(q, bad, root)
        assert s.invalid and s.metrics == {"accuracy": 0.0, "iou": 0.0}, bad


def test_point_in_mask(root: Path):
    q = grounding("p", "grounding_point")
    assert score_question(q, format_point(25, 15), root).metrics["accuracy"] == 1.0
    assert score_question(q, "<point>[28.7, 18.6]</point>", root).metrics["accuracy"] == 1.0  # pixel (29, 19)
    assert score_question(q, "<point>[29.6, 15]</point>", root).metrics["accuracy"] == 0.0  # pixel 30: off the object
    inside_box_off_mask = score_question(q, format_point(20, 10), root)  # the hidden corner
    assert inside_box_off_mask.metrics["accuracy"] == 0.0 and not inside_box_off_mask.invalid
    miss = score_question(q, format_point(5, 5), root)
    assert miss.metrics["accuracy"] == 0.0 and not miss.invalid
    for bad in (format_point(W, 5), format_point(5, -1), "the cup, top left", "<point>[5]</point>"):
        s = score_question(q, bad, root)
        assert s.invalid and s.metrics["accuracy"] == 0.0, bad


def test_mask_of_another_size_is_a_config_error(root: Path):
    Image.fromarray(np.zeros((10, 10), np.uint8)).save(root / "masks" / "small.png")
    q = make_q("p", "grounding_point", {"object": "cup", "box": BOX, "mask": "masks/small.png"})
    with pytest.raises(ConfigError, match="must match"):
        score_question(q, format_point(1, 1), root)
    q = make_q("p", "grounding_point", {"object": "cup", "box": BOX, "mask": "masks/absent.png"})
    with pytest.raises(ConfigError, match="does not exist"):
        score_question(q, format_point(1, 1), root)


# ---------------------------------------------------------------- captions


def test_caption_recall_precision_and_hallucination():
    good = caption("A red cup lies upside down next to a blue plate.")
    assert good["recall"] == 1.0 and good["precision"] == 1.0 and good["f1"] == 1.0
    assert good["chair_i"] == 0.0 and good["chair_s"] == 0.0
    # the sponge is barely visible: naming it is no hallucination, leaving it out costs no recall
    assert caption("A red cup upside down, a blue plate and a sponge.")["chair_s"] == 0.0

    absent = caption("A red cup upside down beside a banana.")
    assert absent["chair_s"] == 1.0 and absent["chair_i"] == pytest.approx(0.5)
    assert absent["precision"] == pytest.approx(0.5) and absent["recall"] == pytest.approx(0.5)

    hidden = caption("A mug and a bowl.")  # the bowl is in play (scene), only hidden from this camera
    assert hidden["chair_s"] == 0.0 and hidden["recall"] == pytest.approx(0.5)


def test_caption_framing_words_and_colour_adjectives_are_not_objects():
    assert [c for _, _, c in caption_mentions("In this image, an orange cup sits on top of the plate.")] == [
        ("cup", "jug"),
        ("plate",),
    ]
    m = caption("In this image, a red cup is on top of the plate. It is upside down.")
    assert m["chair_s"] == 0.0 and m["recall"] == 1.0


def test_caption_colours():
    assert caption("A red cup and a blue plate.")["color_accuracy"] == 1.0
    assert caption("A green cup and a blue plate.")["color_accuracy"] == 0.5
    assert caption("An orange cup.")["color_accuracy"] == 0.0
    assert caption("A cup and a plate.")["color_accuracy"] is None  # no colour stated
    # a colour belongs to the mention right after it, not to one further on
    assert caption("A blue plate, cup.")["color_accuracy"] == 1.0
    grey = {**CAPTION_TRUTH["objects"][0], "color": "grey"}
    assert caption("A gray cup.", objects=[grey])["color_accuracy"] == 1.0  # aliases folded


def test_caption_state_and_held():
    assert caption("The red cup is upside down.")["state_accuracy"] == 1.0
    assert caption("The red cup stands on the table. It is inverted.")["state_accuracy"] == 0.0  # other sentence
    assert caption("A blue plate.")["state_accuracy"] is None  # the cup is not mentioned
    upright = {**CAPTION_TRUTH["objects"][0], "state": ["upright"]}
    assert caption("The cup is upside-down.", objects=[upright])["state_accuracy"] == 0.0
    assert caption("The cup is upright.", objects=[upright])["state_accuracy"] == 1.0

    held = {"left": "cup_red", "right": None}
    assert caption("The robot is holding a red cup.", held=held)["held_accuracy"] == 1.0
    assert caption("A red cup above a plate.", held=held)["held_accuracy"] == 0.0
    assert caption("The robot is holding a plate.", held=held)["held_accuracy"] == 0.0
    assert caption("A red cup.")["held_accuracy"] is None


def test_missing_caption_scores_zero_without_chair():
    m = caption(None)
    assert m["f1"] == 0.0 and m["recall"] == 0.0
    assert m["chair_i"] is None and m["chair_s"] is None and m["color_accuracy"] is None


# ---------------------------------------------------------------- planning


def planning_q() -> Question:
    truth_text = "Put the red cup on the blue plate"
    alt = "Put the red cup in the bowl"
    return make_q(
        "plan",
        "planning",
        {
            "subtask": truth_text,
            "slots": asdict(parse_subtask(truth_text)),
            "acceptable": [{"subtask": alt, "slots": asdict(parse_subtask(alt))}],
        },
    )


def test_planning_slots():
    q = planning_q()
    exact = score_question(q, "Put the red cup on the blue plate.", Path("."))
    assert exact.metrics == {"exact": 1.0, "verb": 1.0, "object": 1.0, "target": 1.0}
    alternative = score_question(q, "Place the red mug into the bowl", Path("."))  # mug = cup
    assert alternative.metrics["exact"] == 1.0 and alternative.detail["closest"] == "Put the red cup in the bowl"
    verb_only = score_question(q, "Put the yellow sponge in the basket", Path("."))
    assert verb_only.metrics == {"exact": 0.0, "verb": 1.0, "object": 0.0, "target": 0.0}
    target_wrong = score_question(q, "Put the red cup on the sponge", Path("."))
    assert target_wrong.metrics == {"exact": 0.0, "verb": 1.0, "object": 1.0, "target": 0.0}
    nonsense = score_question(q, "The weather is nice", Path("."))
    assert nonsense.invalid and nonsense.metrics["exact"] == 0.0 and nonsense.metrics["verb"] == 0.0


# ---------------------------------------------------------------- short answers


def test_yes_no_left_right_numbers_and_choices():
    root = Path(".")
    prog = make_q("pr", "progress", {"answer": "yes"})
    assert score_question(prog, "Yes, the cup is on the plate.", root).metrics["accuracy"] == 1.0
    assert score_question(prog, "No.", root).metrics["accuracy"] == 0.0
    maybe = score_question(prog, "Hard to tell", root)
    assert maybe.invalid and maybe.metrics["accuracy"] == 0.0

    side = make_q("sp", "spatial", {"answer": "left", "choices": ["left", "right"]})
    assert score_question(side, "It is on the left side.", root).metrics["accuracy"] == 1.0
    assert score_question(side, "right", root).metrics["accuracy"] == 0.0

    which = make_q("sp2", "spatial", {"answer": "the red cup", "choices": ["the red cup", "the blue cup", "plate"]})
    assert score_question(which, "The red cup.", root).metrics["accuracy"] == 1.0
    assert score_question(which, "I think it is the red cup", root).metrics["accuracy"] == 1.0
    assert score_question(which, "blue cup", root).metrics["accuracy"] == 0.0
    assert score_question(which, "a green bowl", root).invalid

    count = make_q("c", "counting", {"answer": "3"})
    assert score_question(count, "three", root).metrics["accuracy"] == 1.0
    assert score_question(count, "There are 3 cups.", root).metrics["accuracy"] == 1.0
    assert score_question(count, "Four.", root).metrics["accuracy"] == 0.0
    assert score_question(count, "several", root).invalid


# ---------------------------------------------------------------- aggregates, report


def dataset() -> tuple[list[Question], dict[str, str]]:
    qs = [grounding(f"b{i}", "grounding_box", task="PickPlaceCup" if i < 4 else "SortWaste") for i in range(6)]
    qs += [grounding(f"p{i}", "grounding_point", split="ood") for i in range(3)]
    qs += [make_q("yn0", "progress", {"answer": "yes"}), make_q("yn1", "progress", {"answer": "no"})]
    qs += [make_q("cap0", "caption", CAPTION_TRUTH), planning_q()]
    answers = {
        "b0": format_box(BOX),
        "b1": format_box([25, 10, 34, 19]),
        "b2": "no idea",
        "b4": format_box(BOX),
        "b5": format_box([21, 10, 29, 19]),
        "p0": format_point(25, 15),
        "p1": "<script>alert('x')</script>",
        "p2": format_point(2, 2),
        "yn0": "yes",
        "yn1": "yes",
        "cap0": "A red cup upside down next to a banana.",
        "plan": "Put the red cup on the blue plate",
        "stray": "an answer to no question",
    }  # b3: missing
    return qs, answers


def test_aggregates_and_intervals(root: Path):
    qs, answers = dataset()
    report = score_answers(qs, answers, root, resamples=500, seed=3)
    assert len(report.questions) == len(qs) and report.extra_answers == 1

    cup = report.group("grounding_box", "PickPlaceCup", "id")
    assert (cup.n, cup.invalid, cup.missing) == (4, 1, 1)
    assert cup.metrics["accuracy"].mean == pytest.approx(0.25) and cup.metrics["accuracy"].n == 4
    lo, hi = cup.metrics["accuracy"].ci95
    assert 0.0 <= lo <= 0.25 <= hi <= 1.0 and lo < hi
    waste = report.group("grounding_box", "SortWaste", "id")
    assert waste.metrics["accuracy"].mean == 1.0 and waste.metrics["accuracy"].ci95 == (1.0, 1.0)

    boxes = report.group("grounding_box")
    assert (boxes.n, boxes.invalid, boxes.missing) == (6, 1, 1) and boxes.task is None
    assert boxes.metrics["accuracy"].mean == pytest.approx(3 / 6)
    assert boxes.metrics["iou"].mean == pytest.approx((1 + 1 / 3 + 0 + 0 + 1 + 0.9) / 6)

    points = report.group("grounding_point", "PickPlaceCup", "ood")
    assert (points.n, points.invalid) == (3, 1) and points.main.mean == pytest.approx(1 / 3)
    assert report.group("progress").main.mean == 0.5
    cap = report.group("caption")
    assert cap.metrics["chair_s"].mean == 1.0 and cap.metrics["state_accuracy"].mean == 1.0
    assert report.group("planning").main_metric == "exact" and report.group("planning").main.mean == 1.0

    with pytest.raises(ConfigError):
        report.group("counting")
    # seeded: the same answers give the same intervals
    again = score_answers(qs, answers, root, resamples=500, seed=3)
    assert again.to_json() == report.to_json()

    data = json.loads(json.dumps(report.to_json()))
    assert data["main_metrics"]["caption"] == "f1" and data["extra_answers"] == 1
    assert {(g["type"], g["task"], g["split"]) for g in data["groups"]} >= {("grounding_box", "SortWaste", "id")}
    assert [g["type"] for g in data["types"]] == ["grounding_point", "grounding_box", "caption", "planning", "progress"]
    box_row = next(g for g in data["types"] if g["type"] == "grounding_box")
    assert set(box_row["metrics"]) == {"accuracy", "iou"}
    assert set(box_row["metrics"]["iou"]) == {"mean", "ci95", "n"} and len(box_row["metrics"]["iou"]["ci95"]) == 2
    missing = next(q for q in data["questions"] if q["id"] == "b3")
    assert missing["missing"] and missing["metrics"] == {"accuracy": 0.0, "iou": 0.0}


def test_duplicate_ids_and_bad_resamples(root: Path):
    q = grounding("b", "grounding_box")
    with pytest.raises(ConfigError, match="twice"):
        score_answers([q, q], {}, root)
    with pytest.raises(ConfigError, match="resamples"):
        score_answers([q], {}, root, resamples=0)


def test_table_json_and_html(root: Path, tmp_path: Path):
    qs, answers = dataset()
    report = score_answers(qs, answers, root, resamples=200)
    console = Console(record=True, width=200)
    print_table(report, console)
    text = console.export_text()
    assert "grounding_box" in text and "SortWaste" in text and "accuracy" in text and "exact" in text

    out = write_json(report, tmp_path / "out" / "scores.json")
    assert json.loads(out.read_text()) == json.loads(json.dumps(report.to_json()))

    page = write_html(report, qs, answers, root, tmp_path / "out" / "report.html", examples_per_type=2)
    doc = page.read_text()
    assert "<script>" not in doc and "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt;" in doc
    assert not re.search(r"(src|href)=['\"]?(https?:)?//", doc)  # self-contained
    images = re.findall(r"src='data:image/png;base64,([A-Za-z0-9+/=]+)'", doc)
    assert len(images) == 2 + 2 + 1 + 1 + 2  # per type up to 2 examples: box, point, caption, planning, progress

    # the second box example (b1, shifted right by 5 px): the truth in green, the answer in red
    frame = np.asarray(Image.open(io.BytesIO(base64.b64decode(images[3]))).convert("RGB"))
    assert frame.shape == (H, W, 3)
    red = (frame[..., 0] > 200) & (frame[..., 1] < 60)
    green = (frame[..., 1] > 200) & (frame[..., 0] < 60)
    assert red[10, 25:35].all() and red[10:20, 34].all()  # the answer box's top and right edges
    assert green[10, 20:25].all() and green[10:20, 20].all()  # the truth box's top and left edges
    assert not red[21:, :].any() and not green[21:, :].any()  # nothing drawn elsewhere
    assert frame[40, 5].tolist() == [128, 128, 128]
