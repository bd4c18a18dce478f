"""Who answers the VQA questions: one protocol, :class:`VQAModel`, and the ways ``--model`` names
one (:func:`load_model`):

=============================  ==========================================================
spec                           model
=============================  ==========================================================
``oracle``                     the dataset's own truth, formatted as an answer (a ceiling;
                               needs the dataset folder)
``blind``                      the most common answer of each question type, image unseen (an
                               optimistic floor; needs the dataset folder)
``package.module:Class``       a class from an importable module, constructed with no arguments,
                               with ``answer(request) -> str``
``openai:URL#MODEL``           an OpenAI-compatible chat-completions server (vLLM, SGLang, the
                               OpenAI API, :mod:`wallbench.vqa.server`); the key is
                               ``OPENAI_API_KEY`` (``EMPTY`` when unset)
``baseline:PATH``              a ``wallx`` checkpoint trained with its curriculum (embodied VQA
                               included; needs torch and the vla extra)
=============================  ==========================================================

A model sees a :class:`VQARequest`: the prompt and the frame's camera images, the question's own
camera first. Its answer is free text in the format :data:`SYSTEM_PROMPT` documents (points and
boxes in pixels of the first image). :func:`answer_all` asks a model every question of a dataset
and appends the answers to a JSONL file, resumably.

Models are called from several threads at once by :func:`answer_all` with ``workers > 1`` and by
the server: the ones here are safe to; a ``module:Class`` model must be too, or be run with one
worker.
"""

from __future__ import annotations

import base64
import hashlib
import importlib
import io
import json
import os
import re
import statistics
import time
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import FIRST_EXCEPTION, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from PIL import Image

from wallbench.errors import ConfigError
from wallbench.vqa.answers import format_box, format_point
from wallbench.vqa.catalog import object_info
from wallbench.vqa.dataset import Question, read_questions

PROMPT_VERSION = 1
"""Bumped whenever :data:`SYSTEM_PROMPT` or the way a request is put to a model changes; every
answer row records it."""

SYSTEM_PROMPT = """\
You are the vision of a robot. You see one or more camera images of the robot's workspace taken at \
the same moment: the first image is the camera the question is about, any others are the robot's \
other cameras. Answer the question about the first image, in the format the question asks for:

- A point: <point>[x,y]</point>, in pixels of the first image, x to the right and y down from its \
top-left corner, integers. Example: <point>[312,140]</point>
- A box: <box>[x1,y1,x2,y2]</box>, its top-left and bottom-right corners (inclusive) in the same \
pixels. Example: <box>[280,96,355,188]</box>
- Yes or no, left or right, or a count: the short answer alone (yes, no, left, right, a number). \
When the question lists choices, answer with one of them as written.
- A description of the scene: name every object you see with its colour, say which are upside \
down or held by the robot, and what the robot is doing.
- The robot's next subtask: one sentence in the form "Verb the object on/into the target", for \
example "Put the red cup on the blue plate." or "Place the sock into the basket."

Answer with nothing but the answer."""
"""The fixed system prompt: it documents the answer format (:data:`PROMPT_VERSION` is its version)."""


@dataclass(frozen=True, eq=False)
class VQARequest:
    """One question put to a model. ``eq=False``: requests hold arrays and compare by identity."""

    prompt: str
    images: tuple[np.ndarray, ...]
    """HxWx3 uint8 images: the first is the camera the question is about, the others the frame's
    remaining cameras."""
    question_id: str | None = None
    """The question's id when the model runs in-process; absent over the wire."""

    def __post_init__(self) -> None:
        if not self.images:
            raise ConfigError("a VQA request needs at least one image: the camera the question is about, first")
        for i, image in enumerate(self.images):
            if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
                shape = getattr(image, "shape", None)
                dtype = getattr(image, "dtype", type(image).__name__)
                raise ConfigError(f"VQA request image {i}: expected an HxWx3 uint8 array, got shape {shape} {dtype}")


@runtime_checkable
class VQAModel(Protocol):
    """What answers VQA questions: a ``name`` (recorded with every answer) and ``answer``."""

    name: str

    def answer(self, request: VQARequest) -> str: ...


# ----------------------------------------------------------------------------- images and formats
def read_image(path: Path) -> np.ndarray:
    """An image file as an HxWx3 uint8 array."""
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except FileNotFoundError:
        raise ConfigError(f"image {path} is missing from the VQA dataset") from None
    except OSError as exc:
        raise ConfigError(f"image {path} is not readable ({exc})") from None


def question_cameras(question: Question) -> list[str]:
    """The order a request carries ``question``'s images in: its ``camera`` first, then the frame's
    other cameras sorted."""
    if question.camera not in question.images:
        raise ConfigError(
            f"question {question.id}: its camera {question.camera!r} has no image "
            f"(cameras: {', '.join(question.images)})"
        )
    return [question.camera, *sorted(c for c in question.images if c != question.camera)]


def question_images(root: Path, question: Question) -> tuple[np.ndarray, ...]:
    """The frame's images of ``question`` from the dataset at ``root``, in :func:`question_cameras` order."""
    return tuple(read_image(Path(root) / question.images[c]) for c in question_cameras(question))


def image_digest(image: np.ndarray) -> str:
    """SHA-256 of an image's pixel bytes (HxWx3 uint8, row-major): the same for a PNG and its decoding."""
    return hashlib.sha256(np.ascontiguousarray(image, dtype=np.uint8).tobytes()).hexdigest()


def encode_png(image: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def _mask_point(path: Path) -> tuple[int, int]:
    """The mask pixel nearest the mask's centroid (inside the object even when it is not convex)."""
    try:
        with Image.open(path) as im:
            mask = np.asarray(im.convert("L")) > 0
    except FileNotFoundError:
        raise ConfigError(f"mask {path} is missing from the VQA dataset") from None
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        raise ConfigError(f"mask {path} is empty: a grounding question needs the object's visible pixels")
    cx, cy = xs.mean(), ys.mean()
    i = int(np.argmin((xs - cx) ** 2 + (ys - cy) ** 2))
    return int(xs[i]), int(ys[i])


# ----------------------------------------------------------------------------- oracle and blind
def _object_phrase(obj: Mapping[str, Any]) -> str:
    color = str(obj.get("color") or "")
    words = f"{color} {obj['category']}" if color and color != "look" else str(obj["category"])
    return ("an " if words[0] in "aeiou" else "a ") + words


def _join(phrases: Sequence[str]) -> str:
    return phrases[0] if len(phrases) == 1 else ", ".join(phrases[:-1]) + " and " + phrases[-1]


def oracle_caption(truth: Mapping[str, Any]) -> str:
    """A caption that says everything a caption truth holds: every visible object as "a {color}
    {category}", which are upside down, which the robot holds, and its subtask."""
    objects = list(truth.get("objects", []))
    sentences = [f"I see {_join([_object_phrase(o) for o in objects])}." if objects else "I see no objects."]
    for o in objects:
        if "inverted" in o.get("state", []):
            sentences.append(f"The {o['category']} is upside down.")
    by_pool = {o.get("pool"): o for o in objects}
    held = [o["pool"] for o in objects if "held" in o.get("state", [])]
    held += [p for p in (truth.get("held") or {}).values() if p and p not in held]
    for pool in held:
        if pool in by_pool:
            category = by_pool[pool]["category"]
        else:  # held but not visible in this camera
            category = object_info(pool).category
        sentences.append(f"The robot is holding the {category}.")
    if truth.get("subtask"):
        sentences.append(f"The robot is doing: {truth['subtask']}.")
    return " ".join(sentences)


def _prompt_key(prompt: str) -> str:
    return prompt.strip()


class OracleModel:
    """Answers from the truth of the dataset at ``root``: what a perfect model would say (the
    benchmark's ceiling, and the check that the scorer gives the truth full marks).

    A request is matched to its question by ``question_id``, else by its prompt and the SHA-256 of
    its first image's pixels, so the oracle works behind :mod:`wallbench.vqa.server` too."""

    name = "oracle"

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.questions = read_questions(self.root)
        self._by_id = {q.id: q for q in self.questions}
        self._by_prompt: dict[str, list[Question]] = {}
        for q in self.questions:
            self._by_prompt.setdefault(_prompt_key(q.prompt), []).append(q)
        self._digests: dict[str, str] = {}  # question id -> its first image's digest, when first needed

    def find(self, request: VQARequest) -> Question:
        """The question ``request`` asks (ConfigError when the dataset has none such)."""
        if request.question_id is not None:
            if request.question_id not in self._by_id:
                raise ConfigError(f"oracle: question {request.question_id!r} is not in the dataset at {self.root}")
            return self._by_id[request.question_id]
        candidates = self._by_prompt.get(_prompt_key(request.prompt), [])
        if not candidates:
            raise ConfigError(f"oracle: no question of the dataset at {self.root} has the prompt {request.prompt!r}")
        digest = image_digest(request.images[0])
        for q in candidates:
            if q.id not in self._digests:
                self._digests[q.id] = image_digest(read_image(self.root / q.images[q.camera]))
            if self._digests[q.id] == digest:
                return q
        raise ConfigError(
            f"oracle: {len(candidates)} question(s) have the prompt {request.prompt!r}, but none is about this image "
            "(the first image must be the question's camera, its pixels unchanged: send PNG, not JPEG)"
        )

    def answer(self, request: VQARequest) -> str:
        return self.reference(self.find(request))

    def reference(self, q: Question) -> str:
        """The answer a perfect model gives to ``q`` (a question of this dataset), in the answer format."""
        truth = q.truth
        if q.type == "grounding_box":
            return format_box(truth["box"])
        if q.type == "grounding_point":
            return format_point(*_mask_point(self.root / truth["mask"]))
        if q.type == "caption":
            return oracle_caption(truth)
        if q.type == "planning":
            return str(truth["subtask"])
        return str(truth["answer"])


def _most_common(values: Iterable[str]) -> str:
    """The most frequent value; ties go to the smallest, so the answer does not depend on row order."""
    counts = Counter(values)
    return min(counts, key=lambda v: (-counts[v], v))


class BlindModel:
    """Answers without looking at the image: for each question type the most common answer over
    the dataset at ``root`` (categorical types: the most frequent truth answer; ``grounding_box``:
    the median truth box; ``grounding_point``: the median of the truth boxes' centres;
    ``caption``: "a {category}" for the most frequent truth category; ``planning``: the most
    frequent truth subtask). Questions that read differently get their own prior: a spatial
    question is either "left or right?" (the most frequent side) or "which is nearer: a or b?"
    (the one of the two named objects, first or second, that is right more often), so the blind
    model answers in the form the question asks for, as any model reading the question would.

    It knows the answer distribution of the very questions it is scored on, which no real blind
    model does: its score is an optimistic floor, the most a model gets from the question text and
    the dataset's priors alone. The type of a request comes from its ``question_id``, else from its
    prompt (never from its images)."""

    name = "blind"

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        questions = read_questions(self.root)
        by_form: dict[str, list[Question]] = {}
        for q in questions:
            by_form.setdefault(_form(q), []).append(q)
        self.answers: dict[str, str] = {f: self._prior(f, qs) for f, qs in by_form.items() if f != _NEARER}
        """Question form (its type, or ``spatial:RELATION``) -> the one answer given to every
        question of that form; "nearer" questions get ``nearer_choice`` instead."""
        nearer = by_form.get(_NEARER, [])
        firsts = sum(q.truth["answer"] == q.truth["choices"][0] for q in nearer)
        self.nearer_choice = 0 if 2 * firsts >= len(nearer) else 1
        """Which of a "nearer" question's two named objects (0: the first) the model answers."""
        self._by_id = {q.id: self._answer(q) for q in questions}
        prompt_answers: dict[str, Counter[str]] = {}
        for q in questions:
            prompt_answers.setdefault(_prompt_key(q.prompt), Counter())[self._by_id[q.id]] += 1
        self._by_prompt = {p: _most_common(c.elements()) for p, c in prompt_answers.items()}

    def _answer(self, q: Question) -> str:
        form = _form(q)
        if form == _NEARER:
            return str(q.truth["choices"][self.nearer_choice])
        return self.answers[form]

    @staticmethod
    def _prior(form: str, questions: list[Question]) -> str:
        qtype = form.split(":")[0]
        if qtype in ("grounding_box", "grounding_point"):
            boxes = np.array([[float(v) for v in q.truth["box"]] for q in questions])
            median = [statistics.median(boxes[:, i]) for i in range(4)]
            if qtype == "grounding_box":
                return format_box(median)
            centres = (boxes[:, 0:2] + boxes[:, 2:4]) / 2
            return format_point(statistics.median(centres[:, 0]), statistics.median(centres[:, 1]))
        if qtype == "caption":
            categories = [o["category"] for q in questions for o in q.truth.get("objects", [])]
            return f"a {_most_common(categories)}" if categories else ""
        if qtype == "planning":
            return _most_common(str(q.truth["subtask"]) for q in questions)
        return _most_common(str(q.truth["answer"]) for q in questions)

    def answer(self, request: VQARequest) -> str:
        if request.question_id is not None:
            answer = self._by_id.get(request.question_id)
            if answer is None:
                raise ConfigError(f"blind: question {request.question_id!r} is not in the dataset at {self.root}")
            return answer
        answer = self._by_prompt.get(_prompt_key(request.prompt))
        if answer is None:
            raise ConfigError(f"blind: no question of the dataset at {self.root} has the prompt {request.prompt!r}")
        return answer


_NEARER = "spatial:nearer"


def _form(q: Question) -> str:
    """What a question asks for, read from its kind: its type, and a spatial question's relation
    (a "left or right?" question and a "which is nearer?" one want different answers)."""
    if q.type == "spatial":
        return f"spatial:{q.truth.get('relation', 'left_right')}"
    return q.type


# ----------------------------------------------------------------------------- module:Class
_MODULE_SPEC = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


class ModuleModel:
    """A model class from an importable module, ``package.module:Class``: constructed with no
    arguments; the object needs ``answer(request) -> str``. Its ``name`` is the object's own
    ``name`` when it has a string one, else the spec."""

    def __init__(self, spec: str) -> None:
        if not _MODULE_SPEC.match(spec):
            raise ConfigError(f"VQA model {spec!r}: expected package.module:Class")
        target, _, class_name = spec.partition(":")
        try:
            module = importlib.import_module(target)
        except ImportError as exc:
            raise ConfigError(f"VQA model {spec!r}: module {target!r} cannot be imported ({exc})") from None
        cls = getattr(module, class_name, None)
        if not isinstance(cls, type):
            raise ConfigError(f"VQA model {spec!r}: module {target!r} has no class {class_name!r}")
        if not callable(getattr(cls, "answer", None)):
            raise ConfigError(
                f"VQA model {spec!r}: class {class_name} has no answer() (the protocol: answer(request) -> str)"
            )
        try:
            self.model = cls()
        except TypeError as exc:
            raise ConfigError(
                f"VQA model {spec!r}: {class_name}() must be constructible with no arguments ({exc})"
            ) from None
        own = getattr(self.model, "name", None)
        self.name: str = own if isinstance(own, str) and own else spec
        self.spec = spec

    def answer(self, request: VQARequest) -> str:
        reply = self.model.answer(request)
        if not isinstance(reply, str):
            raise TypeError(f"VQA model {self.spec}: answer() returned {type(reply).__name__}, not str")
        return reply


# ----------------------------------------------------------------------------- OpenAI-compatible servers
def _data_uri(image: np.ndarray) -> str:
    return "data:image/png;base64," + base64.b64encode(encode_png(image)).decode("ascii")


class OpenAIModel:
    """A model behind an OpenAI-compatible ``/v1/chat/completions`` endpoint, asked with the
    official ``openai`` client: the :data:`SYSTEM_PROMPT`, then one user message holding the
    images (PNG ``data:`` URIs, the question's camera first) and the prompt; temperature 0, at
    most ``max_tokens`` tokens. Connection errors and 5xx answers are retried ``retries`` times,
    ``backoff`` seconds apart, doubling; any other error is raised as the client raises it. The
    API key is ``OPENAI_API_KEY``, ``EMPTY`` when unset (what vLLM and SGLang accept)."""

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        timeout: float = 120.0,
        retries: int = 2,
        backoff: float = 1.0,
        max_tokens: int = 256,
    ) -> None:
        try:
            import openai
        except ImportError:
            raise ConfigError(
                "VQA model openai:URL#MODEL needs the openai package: pip install 'openai>=1.0'"
            ) from None
        if retries < 0:
            raise ConfigError(f"retries must be 0 or more, got {retries}")
        self._openai = openai
        self.base_url = base_url
        self.model = model
        self.name = f"openai:{base_url}#{model}"
        self.retries = retries
        self.backoff = backoff
        self.max_tokens = max_tokens
        self.client = openai.OpenAI(
            base_url=base_url, api_key=os.environ.get("OPENAI_API_KEY", "EMPTY"), timeout=timeout, max_retries=0
        )

    def messages(self, request: VQARequest) -> list[dict[str, Any]]:
        """The chat messages ``request`` is sent as."""
        parts: list[dict[str, Any]] = [
            {"type": "image_url", "image_url": {"url": _data_uri(im)}} for im in request.images
        ]
        parts.append({"type": "text", "text": request.prompt})
        return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": parts}]

    def answer(self, request: VQARequest) -> str:
        openai = self._openai
        messages = self.messages(request)
        for attempt in range(self.retries + 1):
            try:
                reply = self.client.chat.completions.create(
                    model=self.model,
                    messages=messages,  # type: ignore[arg-type]
                    temperature=0,
                    max_tokens=self.max_tokens,
                )
            except (openai.APIConnectionError, openai.InternalServerError):
                if attempt == self.retries:
                    raise
                time.sleep(self.backoff * 2**attempt)
                continue
            return (reply.choices[0].message.content if reply.choices else None) or ""
        raise AssertionError("unreachable")


class BaselineVQAModel:
    """A ``wallx`` checkpoint trained with embodied VQA as a VQA model: ``--model baseline:PATH``
    in ``wallbench vqa answer`` / ``vqa run`` / ``serve-vqa`` (PATH: a training folder or one of
    its checkpoints). The request's images fill the camera slots in their order (the question's
    camera first), resized to the card's image size and encoded as in training; the answer is
    greedy over the head's vocabulary (the training answers' token ids)."""

    def __init__(self, spec: str) -> None:
        try:
            from wallbench.baselines.checkpoint import resolve_checkpoint
            from wallbench.baselines.train import load_policy_model
        except ImportError as exc:
            raise ConfigError(
                f"VQA model {spec!r} needs torch and the vla extra (pip install 'wallbench[vla]'): {exc}"
            ) from None
        path = spec.removeprefix("baseline:")
        self.model, self.card, _ = load_policy_model(resolve_checkpoint(path))
        if not callable(getattr(self.model, "answer", None)) or not getattr(self.model, "answers", None):
            raise ConfigError(
                f"VQA model {spec!r}: this {self.card.id} checkpoint was not trained on embodied VQA "
                "(a wallx curriculum preset with --vqa trains one)"
            )
        self.name = spec

    def answer(self, request: VQARequest) -> str:
        import torch

        from wallbench.baselines.backbone import encoder_of
        from wallbench.baselines.data import resize_frame

        slots = len(self.card.observation.cameras)
        if len(request.images) != slots:
            raise ConfigError(
                f"{self.name} reads {slots} images per question (the question's camera first, then the frame's "
                f"other cameras), got {len(request.images)}"
            )
        encoder = encoder_of(self.card.observation.image_encoder)
        size = self.card.observation.image_size
        features = [encoder(torch.from_numpy(np.array(resize_frame(image, size))[None])) for image in request.images]
        return str(self.model.answer(features, request.prompt))


# ----------------------------------------------------------------------------- specs
MODEL_FORMS = ("oracle", "blind", "package.module:Class", "openai:URL#MODEL", "baseline:PATH")


def _usage() -> str:
    return "a VQA model spec is one of: " + ", ".join(MODEL_FORMS)


def parse_openai_spec(spec: str) -> tuple[str, str]:
    """``openai:http://host:8000/v1#Qwen/Qwen2.5-VL-7B-Instruct`` -> (base URL, model name)."""
    url, sep, model = spec[len("openai:") :].rpartition("#")
    if not sep or not model or not url.startswith(("http://", "https://")):
        raise ConfigError(
            f"VQA model {spec!r}: expected openai:URL#MODEL, e.g. openai:http://127.0.0.1:8000/v1#my-model"
        )
    return url, model


def load_model(spec: str, root: Path | None) -> VQAModel:
    """The model ``spec`` names (:data:`MODEL_FORMS`); ``oracle`` and ``blind`` read the dataset at
    ``root``."""
    if spec in ("oracle", "blind"):
        if root is None:
            raise ConfigError(f"VQA model {spec!r} answers from the dataset's truth: give the dataset folder")
        return OracleModel(root) if spec == "oracle" else BlindModel(root)
    if spec.startswith("openai:"):
        return OpenAIModel(*parse_openai_spec(spec))
    if spec.startswith("baseline:"):  # a wallx checkpoint trained on embodied VQA
        return BaselineVQAModel(spec)
    if _MODULE_SPEC.match(spec):
        return ModuleModel(spec)
    raise ConfigError(f"VQA model {spec!r}: {_usage()}")


# ----------------------------------------------------------------------------- answering a dataset
def _answered_ids(out: Path, model_name: str) -> set[str]:
    """Ids already answered in ``out``; a last line without its newline (a write cut short) is
    removed from the file, so its question is asked again."""
    if not out.exists():
        return set()
    data = out.read_bytes()
    if data and not data.endswith(b"\n"):
        keep = data.rfind(b"\n") + 1
        with open(out, "r+b") as f:
            f.truncate(keep)
        data = data[:keep]
    done = set()
    for i, line in enumerate(data.decode().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ConfigError(
                f"{out}:{i}: not an answer row ({exc}); remove the line or write to another file"
            ) from None
        if not isinstance(row, dict) or "id" not in row:
            raise ConfigError(f"{out}:{i}: an answer row needs an 'id'")
        if row.get("model", model_name) != model_name or row.get("prompt_version", PROMPT_VERSION) != PROMPT_VERSION:
            raise ConfigError(
                f"{out}:{i}: holds answers of model {row.get('model')!r} (prompt version {row.get('prompt_version')}); "
                f"write {model_name!r}'s answers (prompt version {PROMPT_VERSION}) to another file"
            )
        done.add(str(row["id"]))
    return done


def answer_all(model: VQAModel, questions: Iterable[Question], root: Path, out: Path, workers: int = 1) -> int:
    """Ask ``model`` every question (its images read from the dataset at ``root``) and append one
    row ``{"id", "answer", "model", "prompt_version"}`` per answer to the JSONL file ``out``,
    each written as soon as it is known. Resumable: questions already answered in ``out`` are
    skipped (a half-written last line is dropped and asked again); ``out`` must hold only this
    model's answers under the current :data:`PROMPT_VERSION`. ``workers > 1`` asks that many
    questions at once, from threads. A model error stops the run (the answers so far are kept) and
    is raised. Returns how many questions were answered by this call."""
    if workers < 1:
        raise ConfigError(f"workers must be at least 1, got {workers}")
    out = Path(out)
    root = Path(root)
    done = _answered_ids(out, model.name)
    todo: list[Question] = []
    for q in questions:
        if q.id not in done:
            done.add(q.id)  # a repeated id is asked once
            todo.append(q)
    if not todo:
        return 0
    out.parent.mkdir(parents=True, exist_ok=True)

    def ask(q: Question) -> str:
        reply = model.answer(VQARequest(q.prompt, question_images(root, q), q.id))
        if not isinstance(reply, str):
            raise TypeError(f"model {model.name}: answer() returned {type(reply).__name__} for {q.id}, not str")
        return reply

    n = 0
    with open(out, "a") as f:

        def write(q: Question, reply: str) -> None:
            nonlocal n
            row = {"id": q.id, "answer": reply, "model": model.name, "prompt_version": PROMPT_VERSION}
            f.write(json.dumps(row) + "\n")
            f.flush()
            n += 1

        if workers == 1:
            for q in todo:
                write(q, ask(q))
            return n
        with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="vqa-answer") as pool:
            pending: dict[Future[str], Question] = {pool.submit(ask, q): q for q in todo}
            error: BaseException | None = None
            while pending:
                finished, _ = wait(pending, return_when=FIRST_EXCEPTION)
                for future in finished:
                    q = pending.pop(future)
                    if future.cancelled():
                        continue
                    if future.exception() is None:
                        write(q, future.result())
                    elif error is None:
                        error = future.exception()
                if error is not None:  # ask nothing more; keep what the questions in flight answer
                    for future in pending:
                        future.cancel()
            if error is not None:
                raise error
    return n
