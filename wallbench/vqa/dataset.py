"""The VQA dataset on disk: one folder, JSONL + PNG images, loadable by Hugging Face ``datasets``.

::

    DIR/
      dataset.json          version, seed, tasks and their versions, splits, counts, image size
      questions.jsonl       one :class:`Question` per line (also ``metadata.jsonl``'s rows)
      metadata.jsonl        the same rows with ``file_name`` (the head image): an ``imagefolder``
      images/TASK/SPLIT/E_STEP_CAMERA.png   every camera of every sampled frame
      masks/TASK/SPLIT/E_STEP_CAMERA_OBJECT.png   grounding truth: the object's visible pixels

``datasets.load_dataset("imagefolder", data_dir=DIR)`` loads it (tests/test_vqa.py).

Coordinates: pixels of the image the question names (``camera``), x to the right and y down from
the top-left corner, integers; a box is ``[x1, y1, x2, y2]`` with x2, y2 inclusive.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError

DATASET_VERSION = 1
"""Bumped whenever questions, prompts or truths change for the same seed and task versions."""

GROUNDING_VISIBLE_MIN = 0.3
"""Grounding asks only for objects at least this fraction visible (visible pixels over the pixels
the object covers with nothing in front of it)."""
CAPTION_VISIBLE_MIN = 0.25
"""A caption's recall counts the objects at least this fraction visible; less visible ones may be
named without penalty and without credit."""

QUESTION_TYPES: dict[str, str] = {
    "grounding_point": "object_grounding",
    "grounding_box": "object_grounding",
    "caption": "scene_captioning",
    "planning": "action_planning",
    "progress": "progress",
    "spatial": "spatial",
    "counting": "counting",
}
"""Question type -> the stream it belongs to (the paper's Table 2: the first three)."""


@dataclass(frozen=True)
class Question:
    """One question about one frame, with its truth.

    ``truth`` by type (every coordinate in pixels of ``camera``'s image):

    * ``grounding_point`` / ``grounding_box``: ``object`` (pool name), ``box`` [x1, y1, x2, y2],
      ``mask`` (path of the visible-pixel mask PNG, relative to the dataset), ``visible_fraction``;
    * ``caption``: ``objects`` (those visible in ``camera``: each ``pool``, ``category``, ``name``,
      ``color``, ``material``, ``state`` (a list of words: ``upright``, ``inverted``, ``lying``,
      ``held``, ``in:POOL``, ``on:POOL``), ``text`` (what is printed on it: a block's character,
      a sheet's colour word, a card's word; or None), ``visible_fraction``), ``scene`` (the category of every
      object in play, visible or not: naming a hidden one is no hallucination), ``held``
      (side -> pool name or None), ``subtask``;
    * ``planning``: ``subtask`` (the expert's next subtask), ``slots`` (verb, object, target),
      ``acceptable`` (every subtask that is as right, each with its slots);
    * ``progress``, ``spatial``, ``counting``: ``answer`` (a string: yes/no, left/right, a
      description, a number) and ``choices`` where the question offers them.
    """

    id: str
    task: str
    task_version: int
    split: str
    episode: int
    seed: int
    step: int
    type: str
    camera: str
    images: Mapping[str, str]
    """Camera -> image path (relative to the dataset); ``camera`` is the one the question is about."""
    prompt: str
    truth: Mapping[str, Any]
    flags: Mapping[str, bool] = field(default_factory=dict)
    """Frame conditions: ``occluded`` (an object of the question is partly hidden), ``arm_occludes``
    (the robot hides part of it), ``mid_grasp`` (a gripper holds an object)."""

    @property
    def stream(self) -> str:
        return QUESTION_TYPES[self.type]

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_json(row: Mapping[str, Any]) -> Question:
        try:
            q = Question(**{k: row[k] for k in Question.__dataclass_fields__ if k in row})
        except TypeError as exc:
            raise ConfigError(
                f"not a VQA question row ({exc}); fields: {', '.join(Question.__dataclass_fields__)}"
            ) from None
        if q.type not in QUESTION_TYPES:
            raise ConfigError(f"question {q.id}: unknown type {q.type!r}; types: {', '.join(QUESTION_TYPES)}")
        return q


def write_questions(path: Path, questions: Iterable[Question]) -> int:
    n = 0
    with open(path, "w") as f:
        for q in questions:
            f.write(json.dumps(q.to_json(), sort_keys=True) + "\n")
            n += 1
    return n


def read_questions(root: Path) -> list[Question]:
    """Every question of the dataset folder ``root`` (its ``questions.jsonl``)."""
    path = Path(root) / "questions.jsonl"
    if not path.is_file():
        raise ConfigError(f"{root} is not a VQA dataset: no questions.jsonl (write one with `wallbench vqa generate`)")
    out = []
    for i, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            out.append(Question.from_json(json.loads(line)))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{path}:{i}: not JSON ({exc})") from None
    return out


def read_manifest(root: Path) -> dict[str, Any]:
    path = Path(root) / "dataset.json"
    if not path.is_file():
        raise ConfigError(f"{root} is not a VQA dataset: no dataset.json")
    return json.loads(path.read_text())


def iter_answers(path: Path) -> Iterator[tuple[str, str]]:
    """(question id, answer text) from an answers JSONL file (rows ``{"id": ..., "answer": ...}``)."""
    for i, line in enumerate(Path(path).read_text().splitlines(), 1):
        if line.strip():
            row = json.loads(line)
            if "id" not in row or "answer" not in row:
                raise ConfigError(f"{path}:{i}: an answer row needs 'id' and 'answer'")
            yield str(row["id"]), str(row["answer"])
