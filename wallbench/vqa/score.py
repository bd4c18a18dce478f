"""Answers against the truth, with no language-model judge: every metric is a rule over the
answer text and the truth the generator stored (:class:`~wallbench.vqa.dataset.Question`).

Per question type (:data:`METRICS`, the first one the type's main metric):

* ``grounding_point``: ``accuracy`` (the point's pixel lies on the object's visible-pixel mask);
* ``grounding_box``: ``accuracy`` (IoU >= :data:`IOU_MIN` with the truth box) and ``iou``;
* ``caption``: ``f1`` (of recall and precision), ``recall`` (the objects at least
  :data:`~wallbench.vqa.dataset.CAPTION_VISIBLE_MIN` visible that the caption names),
  ``precision`` (the mentions that name an object in play, visible or not), ``chair_i`` (the
  hallucinated mentions: naming nothing in play; lower is better), ``chair_s`` (1 when the
  caption has a hallucinated mention; lower is better), ``color_accuracy``, ``state_accuracy``
  (upright / upside down), ``held_accuracy`` (what a gripper holds);
* ``planning``: ``exact`` (verb, object and target of the truth or of an acceptable subtask) and
  the per-slot ``verb``, ``object``, ``target`` of the closest acceptable subtask;
* ``progress``, ``spatial``, ``counting``: ``accuracy``.

A metric is None for a question where it does not apply (a caption that states no colour has
no ``color_accuracy``); aggregates average over the questions where it applies (a caption's
CHAIR_i is averaged per caption, not pooled over mentions). An answer that cannot be read (no
``<point>`` tag, a point or box outside the image, no yes/no, a planning answer with no known
verb) scores 0 and is counted ``invalid``. A question with no answer scores 0 on every metric an
empty answer would get a value for and is counted ``missing``; its CHAIR metrics stay None (it
made no claims), so a model cannot lower its hallucination rate by not answering without also
losing recall.

Coordinates are pixels of the question's image (:mod:`wallbench.vqa.answers`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from wallbench.errors import ConfigError
from wallbench.evaluation.stats import bootstrap_mean
from wallbench.vqa import catalog
from wallbench.vqa.answers import normalise_choice, parse_box, parse_point, to_pixel
from wallbench.vqa.dataset import CAPTION_VISIBLE_MIN, Question
from wallbench.vqa.grammar import Slots, parse_subtask, slots_match

REPORT_VERSION = 1
IOU_MIN = 0.5
"""A box answer is right when its IoU with the truth box is at least this."""

METRICS: dict[str, tuple[str, ...]] = {
    "grounding_point": ("accuracy",),
    "grounding_box": ("accuracy", "iou"),
    "caption": ("f1", "recall", "precision", "chair_i", "chair_s", "color_accuracy", "state_accuracy", "held_accuracy"),
    "planning": ("exact", "verb", "object", "target"),
    "progress": ("accuracy",),
    "spatial": ("accuracy",),
    "counting": ("accuracy",),
}
"""Question type -> its metrics (each 0..1 per question, or None where it does not apply); the
first is the type's main metric."""
MAIN_METRIC: dict[str, str] = {t: names[0] for t, names in METRICS.items()}
LOWER_IS_BETTER = frozenset({"chair_i", "chair_s"})

COLOR_WINDOW = 3
"""A colour word counts for a mention when it is among the words this close before it."""
FRAMING = re.compile(
    r"\b(?:in|from|of|within|on)\s+(?:the|this)\s+(?:image|picture|photo|frame|scene|view)\b"
    r"|(?:^|[.!?\n])\s*(?:the|this)\s+(?:image|photo|frame)\b"
    r"|\btop\s+of\b|\b(?:at|from|on|near|to|in)\s+the\s+top\b|\btop(?:-|\s)(?:left|right|half|edge)\b"
)
"""Phrases about the picture itself, not the scene ("in this image", "on top of", "top left"):
catalogue synonyms inside them (image -> card, top -> shirt) are not object mentions."""
_INVERTED = re.compile(r"\bupside[\s-]+down\b|\binverted\b")
_HOLDING = re.compile(r"\b(?:hold|holds|holding|held|grasp|grasps|grasping|grasped)\b")
_COLOR = re.compile(r"\b(" + "|".join(re.escape(w) for w in catalog.COLOR_WORDS) + r")\b")
_CLAUSE_END = re.compile(r"[.,;:!?\n]")
_SENTENCE = re.compile(r"[^.!?\n]+")


@dataclass(frozen=True)
class QuestionScore:
    """One question's score: its metrics (:data:`METRICS` of its type), whether the answer was
    unreadable (``invalid``) or absent (``missing``), and what the scorer read (``detail``: the
    parsed point or box, a caption's mentions and hallucinations, a plan's slots)."""

    id: str
    task: str
    split: str
    type: str
    metrics: Mapping[str, float | None]
    invalid: bool = False
    missing: bool = False
    detail: Mapping[str, Any] = field(default_factory=dict)

    @property
    def main(self) -> float | None:
        """The type's main metric (:data:`MAIN_METRIC`)."""
        return self.metrics[MAIN_METRIC[self.type]]

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "task": self.task,
            "split": self.split,
            "type": self.type,
            "metrics": dict(self.metrics),
            "invalid": self.invalid,
            "missing": self.missing,
            "detail": _jsonable(self.detail),
        }


@dataclass(frozen=True)
class MetricSummary:
    """A metric over a group of questions: its mean, the 95 % percentile-bootstrap interval of the
    mean (:func:`~wallbench.evaluation.stats.bootstrap_mean`), and how many questions it applies
    to; mean and interval are None when it applies to none."""

    mean: float | None
    ci95: tuple[float, float] | None
    n: int

    def to_json(self) -> dict[str, Any]:
        return {"mean": self.mean, "ci95": list(self.ci95) if self.ci95 is not None else None, "n": self.n}


@dataclass(frozen=True)
class GroupScore:
    """The questions of one type, of one task and split (``task``/``split`` None: every task and
    split): ``n`` questions, of which ``invalid`` had an unreadable answer and ``missing`` none."""

    type: str
    task: str | None
    split: str | None
    n: int
    invalid: int
    missing: int
    metrics: Mapping[str, MetricSummary]

    @property
    def main_metric(self) -> str:
        return MAIN_METRIC[self.type]

    @property
    def main(self) -> MetricSummary:
        return self.metrics[self.main_metric]

    def to_json(self) -> dict[str, Any]:
        return {
            "type": self.type,
            "task": self.task,
            "split": self.split,
            "n": self.n,
            "invalid": self.invalid,
            "missing": self.missing,
            "main_metric": self.main_metric,
            "metrics": {k: v.to_json() for k, v in self.metrics.items()},
        }


@dataclass(frozen=True)
class ScoreReport:
    """Every question's score and the aggregates: ``groups`` per (task, split, type), ``types``
    per type over every task and split. ``extra_answers``: answers whose id no question has."""

    questions: tuple[QuestionScore, ...]
    groups: tuple[GroupScore, ...]
    types: tuple[GroupScore, ...]
    extra_answers: int
    resamples: int
    seed: int

    def group(self, type: str, task: str | None = None, split: str | None = None) -> GroupScore:
        """The aggregate of one type (and task and split; both None: the type overall)."""
        pool = self.types if task is None and split is None else self.groups
        for g in pool:
            if g.type == type and g.task == task and g.split == split:
                return g
        raise ConfigError(f"the report has no {type} questions for task={task!r} split={split!r}")

    def to_json(self) -> dict[str, Any]:
        return {
            "version": REPORT_VERSION,
            "resamples": self.resamples,
            "seed": self.seed,
            "n_questions": len(self.questions),
            "extra_answers": self.extra_answers,
            "main_metrics": dict(MAIN_METRIC),
            "groups": [g.to_json() for g in self.groups],
            "types": [g.to_json() for g in self.types],
            "questions": [q.to_json() for q in self.questions],
        }


# ---------------------------------------------------------------- helpers


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.integer, np.floating, np.bool_)):
        return value.item()
    return value


def _truth(q: Question, key: str) -> Any:
    if key not in q.truth:
        raise ConfigError(
            f"question {q.id} ({q.type}): its truth has no {key!r} (keys: {', '.join(q.truth) or 'none'})"
        )
    return q.truth[key]


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    """IoU of two inclusive pixel boxes [x1, y1, x2, y2] (width x2 - x1 + 1)."""
    iw = min(a[2], b[2]) - max(a[0], b[0]) + 1
    ih = min(a[3], b[3]) - max(a[1], b[1]) + 1
    inter = max(0.0, iw) * max(0.0, ih)
    area = lambda r: max(0.0, r[2] - r[0] + 1) * max(0.0, r[3] - r[1] + 1)  # noqa: E731
    union = area(a) + area(b) - inter
    return float(inter / union) if union > 0 else 0.0


def load_mask(root: Path, q: Question) -> np.ndarray:
    """The question's visible-pixel mask (``truth["mask"]`` under ``root``): bool, (H, W), True on
    the object's pixels (any nonzero channel, alpha aside)."""
    path = Path(root) / str(_truth(q, "mask"))
    if not path.is_file():
        raise ConfigError(f"question {q.id}: its mask {path} does not exist")
    with Image.open(path) as img:
        mode = img.mode
        arr = np.asarray(img)
    if arr.ndim == 3:
        if mode in ("LA", "RGBA", "PA"):
            arr = arr[..., :-1]
        return arr.any(axis=-1)
    return arr != 0


def image_path(root: Path, q: Question) -> Path:
    """The image the question is about (``images[camera]`` under ``root``)."""
    if q.camera not in q.images:
        raise ConfigError(f"question {q.id}: camera {q.camera!r} has no image (cameras: {', '.join(q.images)})")
    return Path(root) / q.images[q.camera]


def _frame_size(root: Path, q: Question, mask: np.ndarray | None = None) -> tuple[int, int]:
    """(width, height) of the question's image in pixels; the mask's when the image is absent."""
    path = Path(root) / q.images[q.camera] if q.camera in q.images else None
    size = None
    if path is not None and path.is_file():
        with Image.open(path) as img:
            size = img.size
    if mask is not None:
        mask_size = (mask.shape[1], mask.shape[0])
        if size is not None and size != mask_size:
            raise ConfigError(
                f"question {q.id}: mask {q.truth.get('mask')} is {mask_size[0]}x{mask_size[1]} but image "
                f"{path} is {size[0]}x{size[1]}; they must match"
            )
        return mask_size
    if size is None:
        if "mask" in q.truth:
            return _frame_size(root, q, load_mask(root, q))
        raise ConfigError(f"question {q.id}: neither its image nor a mask exists, so its size is unknown")
    return size


# ---------------------------------------------------------------- grounding

_Scored = tuple[dict[str, float | None], bool, dict[str, Any]]


def _score_point(q: Question, answer: str, root: Path) -> _Scored:
    mask = load_mask(root, q)
    w, h = _frame_size(root, q, mask)
    p = parse_point(answer)
    if p is None:
        return {"accuracy": 0.0}, True, {"reason": "no <point>[x,y]</point> in the answer"}
    px, py = to_pixel(p[0]), to_pixel(p[1])
    detail: dict[str, Any] = {"point": list(p), "pixel": [px, py]}
    if not (0 <= px < w and 0 <= py < h):
        return {"accuracy": 0.0}, True, {**detail, "reason": f"point outside the {w}x{h} image"}
    return {"accuracy": float(bool(mask[py, px]))}, False, detail


def _score_box(q: Question, answer: str, root: Path) -> _Scored:
    truth = [float(v) for v in _truth(q, "box")]
    if len(truth) != 4:
        raise ConfigError(f"question {q.id}: truth box {truth} is not [x1, y1, x2, y2]")
    w, h = _frame_size(root, q)
    b = parse_box(answer)
    if b is None:
        return {"accuracy": 0.0, "iou": 0.0}, True, {"reason": "no readable <box>[x1,y1,x2,y2]</box> in the answer"}
    detail: dict[str, Any] = {"box": list(b)}
    x1, y1, x2, y2 = (to_pixel(v) for v in b)
    if x1 < 0 or y1 < 0 or x2 > w - 1 or y2 > h - 1:
        return {"accuracy": 0.0, "iou": 0.0}, True, {**detail, "reason": f"box outside the {w}x{h} image"}
    iou = box_iou(b, truth)
    return {"accuracy": float(iou >= IOU_MIN), "iou": iou}, False, {**detail, "iou": iou}


# ---------------------------------------------------------------- captions


def caption_mentions(text: str) -> list[tuple[int, int, tuple[str, ...]]]:
    """The object mentions of a caption (:func:`~wallbench.vqa.catalog.find_mentions`), less those
    inside :data:`FRAMING` phrases and colour words used as adjectives ("an orange cup": orange is
    the cup's colour, not a fruit)."""
    lower = text.lower()
    framing = [m.span() for m in FRAMING.finditer(lower)]
    raw = [m for m in catalog.find_mentions(text) if not any(s <= m[0] and m[1] <= e for s, e in framing)]
    out = []
    for i, (start, end, cats) in enumerate(raw):
        nxt = raw[i + 1] if i + 1 < len(raw) else None
        if nxt is not None and _COLOR.fullmatch(lower[start:end]) and re.fullmatch(r"[\s-]*", lower[end : nxt[0]]):
            continue
        out.append((start, end, cats))
    return out


def _fold(color: str | None) -> str | None:
    if not color:
        return None
    c = str(color).lower().strip()
    return catalog.COLOR_ALIASES.get(c, c)


def _stated_color(lower: str, start: int, floor: int) -> str | None:
    """The colour word among the :data:`COLOR_WINDOW` words before ``start`` (not before ``floor``:
    the previous mention's end, and no further back than the clause)."""
    clause = max((m.end() for m in _CLAUSE_END.finditer(lower, 0, start)), default=0)
    lo = max(floor, clause)
    words = list(re.finditer(r"[a-z]+", lower[lo:start]))
    if not words:
        return None
    window = lower[lo + words[-min(COLOR_WINDOW, len(words))].start() : start]
    found = list(_COLOR.finditer(window))
    return _fold(found[-1].group(1)) if found else None


def _states(obj: Mapping[str, Any]) -> set[str]:
    state = obj.get("state") or []
    return set(state.split()) if isinstance(state, str) else {str(s) for s in state}


def _score_caption(q: Question, answer: str, root: Path) -> _Scored:
    objects: list[Mapping[str, Any]] = list(_truth(q, "objects"))
    scene = {str(c) for c in q.truth.get("scene", [])}
    lower = answer.lower()
    mentions = caption_mentions(answer)
    named: set[str] = set().union(*(set(c) for _, _, c in mentions)) if mentions else set()
    in_play = {str(o["category"]) for o in objects} | scene

    countable = [o for o in objects if float(o.get("visible_fraction", 1.0)) >= CAPTION_VISIBLE_MIN]
    recalled = [o for o in countable if o["category"] in named]
    recall = len(recalled) / len(countable) if countable else None
    hallucinated = [(s, e) for s, e, cats in mentions if not set(cats) & in_play]
    precision = (len(mentions) - len(hallucinated)) / len(mentions) if mentions else None
    chair_i = len(hallucinated) / len(mentions) if mentions else None
    chair_s = float(bool(hallucinated))
    if recall is None:
        f1 = precision
    elif precision is None or recall + precision == 0:
        f1 = 0.0
    else:
        f1 = 2 * recall * precision / (recall + precision)

    # colours: a colour word just before a mention against the colours of the objects it may mean
    stated = correct = 0
    colors: list[dict[str, Any]] = []
    floor = 0
    for start, end, cats in mentions:
        # a sheet printed with a colour word may be called by that colour ("the red paper")
        named_as = [c for o in objects if o["category"] in cats for c in (o.get("color"), o.get("text"))]
        truth_colors = {_fold(c) for c in named_as} - {None, "look"}
        said = _stated_color(lower, start, floor)
        floor = end
        if truth_colors and said is not None:
            stated += 1
            correct += said in truth_colors
            colors.append(
                {
                    "mention": answer[start:end],
                    "said": said,
                    "truth": sorted(truth_colors),
                    "correct": said in truth_colors,
                }
            )
    color_accuracy = correct / stated if stated else None

    # upright / upside down, per category the caption names
    sentences = [(m.start(), m.end()) for m in _SENTENCE.finditer(lower)]
    states: dict[str, bool] = {}
    for o in objects:
        st = _states(o)
        if st & {"upright", "inverted"}:
            states[o["category"]] = states.get(o["category"], False) or "inverted" in st
    state_hits = []
    for cat, inverted in sorted(states.items()):
        spans = [s for s, _, cats in mentions if cat in cats]
        if not spans:
            continue
        said_inverted = any(
            _INVERTED.search(lower, a, b) is not None for a, b in sentences if any(a <= s < b for s in spans)
        )
        state_hits.append(float(said_inverted == inverted))
    state_accuracy = float(np.mean(state_hits)) if state_hits else None

    # what a gripper holds
    held_pools = [p for p in (q.truth.get("held") or {}).values() if p]
    held_hits = []
    for pool in held_pools:
        cat = next((o["category"] for o in objects if o.get("pool") == pool), None)
        cat = cat if cat is not None else catalog.object_info(pool).category
        held_hits.append(float(_HOLDING.search(lower) is not None and cat in named))
    held_accuracy = float(np.mean(held_hits)) if held_hits else None

    metrics = {
        "f1": f1,
        "recall": recall,
        "precision": precision,
        "chair_i": chair_i,
        "chair_s": chair_s,
        "color_accuracy": color_accuracy,
        "state_accuracy": state_accuracy,
        "held_accuracy": held_accuracy,
    }
    detail = {
        "mentions": [answer[s:e] for s, e, _ in mentions],
        "hallucinated": [answer[s:e] for s, e in hallucinated],
        "missed": sorted({str(o["category"]) for o in countable} - named),
        "colors": colors,
    }
    return metrics, False, detail


# ---------------------------------------------------------------- planning


def _slots(q: Question, value: Any) -> Slots:
    if isinstance(value, Slots):
        return value
    if isinstance(value, Mapping):
        return Slots(value.get("verb"), value.get("object"), value.get("target"))
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == 3:
        return Slots(*value)
    raise ConfigError(f"question {q.id}: slots {value!r} are neither {{verb, object, target}} nor a 3-list")


def _score_planning(q: Question, answer: str, root: Path) -> _Scored:
    candidates = [(str(q.truth.get("subtask", "")), _slots(q, _truth(q, "slots")))]
    for entry in q.truth.get("acceptable", []):
        candidates.append((str(entry.get("subtask", "")), _slots(q, entry["slots"])))
    said = parse_subtask(answer)
    matches = [slots_match(slots, said) for _, slots in candidates]
    best = max(range(len(matches)), key=lambda i: (sum(matches[i].values()), -i))
    metrics: dict[str, float | None] = {"exact": float(any(all(m.values()) for m in matches))}
    metrics.update({k: float(v) for k, v in matches[best].items()})
    detail = {"slots": asdict(said), "closest": candidates[best][0]}
    return metrics, said.verb is None, detail


# ---------------------------------------------------------------- short answers


def _truth_choice(q: Question, kind: str) -> str | int:
    value = normalise_choice(str(_truth(q, "answer")), kind)
    if value is None:
        raise ConfigError(f"question {q.id} ({q.type}): truth answer {q.truth['answer']!r} is not a {kind} answer")
    return value


def pick_choice(answer: str, choices: Iterable[str]) -> str | None:
    """The offered choice an answer gives (normalised, :func:`normalise_choice` ``choice``): the
    answer itself when it is one, else the one choice the answer contains as a phrase (a choice
    inside another one found, "cup" in "red cup", does not count); None when none or several."""
    options = [c for c in (normalise_choice(str(c), "choice") for c in choices) if isinstance(c, str)]
    said = normalise_choice(answer, "choice")
    if said in options:
        return str(said)
    lower = re.sub(r"\s+", " ", answer.lower())
    found = {c for c in options if re.search(rf"(?<![a-z0-9]){re.escape(c)}(?![a-z0-9])", lower)}
    found = {c for c in found if not any(c != o and c in o for o in found)}
    return found.pop() if len(found) == 1 else None


def _score_short(q: Question, answer: str, root: Path) -> _Scored:
    if q.type == "progress":
        truth = _truth_choice(q, "yes_no")
        said = normalise_choice(answer, "yes_no")
    elif q.type == "counting":
        truth = _truth_choice(q, "number")
        said = normalise_choice(answer, "number")
    else:
        truth = _truth_choice(q, "choice")
        if truth in ("left", "right"):
            said = normalise_choice(answer, "left_right")
        elif q.truth.get("choices"):
            said = pick_choice(answer, q.truth["choices"])
        else:
            said = normalise_choice(answer, "choice")
    return {"accuracy": float(said is not None and said == truth)}, said is None, {"read": said, "truth": truth}


_SCORERS = {
    "grounding_point": _score_point,
    "grounding_box": _score_box,
    "caption": _score_caption,
    "planning": _score_planning,
    "progress": _score_short,
    "spatial": _score_short,
    "counting": _score_short,
}


# ---------------------------------------------------------------- public API


def score_question(q: Question, answer: str | None, root: Path) -> QuestionScore:
    """One question's score (:class:`QuestionScore`); ``answer`` None: missing (see the module
    docstring). ``root``: the dataset folder the truth's mask and image paths are relative to."""
    if q.type not in _SCORERS:
        raise ConfigError(f"question {q.id}: no scorer for type {q.type!r}; types: {', '.join(_SCORERS)}")
    root = Path(root)
    if answer is None:
        if q.type == "caption":
            metrics, _, _ = _score_caption(q, "", root)
            metrics.update(chair_i=None, chair_s=None, f1=0.0)
        else:
            metrics = {m: 0.0 for m in METRICS[q.type]}
        return QuestionScore(q.id, q.task, q.split, q.type, metrics, invalid=False, missing=True)
    metrics, invalid, detail = _SCORERS[q.type](q, str(answer), root)
    return QuestionScore(q.id, q.task, q.split, q.type, metrics, invalid=invalid, missing=False, detail=detail)


def _summarise(
    type: str, task: str | None, split: str | None, scores: Sequence[QuestionScore], resamples: int, seed: int
) -> GroupScore:
    metrics = {}
    for name in METRICS[type]:
        values = [s.metrics[name] for s in scores if s.metrics.get(name) is not None]
        if values:
            lo, hi = bootstrap_mean(values, resamples, seed)
            metrics[name] = MetricSummary(float(np.mean(values)), (lo, hi), len(values))
        else:
            metrics[name] = MetricSummary(None, None, 0)
    return GroupScore(
        type=type,
        task=task,
        split=split,
        n=len(scores),
        invalid=sum(s.invalid for s in scores),
        missing=sum(s.missing for s in scores),
        metrics=metrics,
    )


def score_answers(
    questions: Iterable[Question], answers: Mapping[str, str], root: Path, resamples: int = 2000, seed: int = 0
) -> ScoreReport:
    """Every question scored against ``answers`` (question id -> answer text; a question without
    one is missing), aggregated per (task, split, type) and per type, each metric with its 95 %
    bootstrap interval (``resamples`` resamples, seeded by ``seed``)."""
    if resamples < 1:
        raise ConfigError(f"resamples must be at least 1, not {resamples}")
    questions = list(questions)
    seen: set[str] = set()
    for q in questions:
        if q.id in seen:
            raise ConfigError(f"question id {q.id!r} occurs twice; ids must be unique")
        seen.add(q.id)
    scores = tuple(score_question(q, answers.get(q.id), root) for q in questions)
    by_group: dict[tuple[str, str, str], list[QuestionScore]] = {}
    by_type: dict[str, list[QuestionScore]] = {}
    for s in scores:
        by_group.setdefault((s.task, s.split, s.type), []).append(s)
        by_type.setdefault(s.type, []).append(s)
    order = {t: i for i, t in enumerate(METRICS)}
    groups = tuple(
        _summarise(t, task, split, items, resamples, seed)
        for (task, split, t), items in sorted(by_group.items(), key=lambda kv: (order[kv[0][2]], kv[0][0], kv[0][1]))
    )
    types = tuple(_summarise(t, None, None, by_type[t], resamples, seed) for t in METRICS if t in by_type)
    return ScoreReport(
        questions=scores,
        groups=groups,
        types=types,
        extra_answers=len(set(answers) - seen),
        resamples=resamples,
        seed=seed,
    )
