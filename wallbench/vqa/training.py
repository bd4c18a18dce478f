"""Embodied VQA as training data: the questions a ``wallx`` curriculum trains on (the WALL-OSS
Inspiration stage's VQA objective and the VQA samples its joint stage interleaves with the
actions). A checkpoint so trained answers VQA as :class:`wallbench.vqa.models.BaselineVQAModel`.

The questions come from the VQA benchmark's own generator (``wallbench vqa generate
--seed-stream train``): frames of expert episodes started from the *demonstrations'* initial
states, never the benchmark's (a dataset generated on the ``vqa`` stream is refused: training on
it would void the VQA benchmark). Each question's target is the reference answer a perfect model
gives (:meth:`wallbench.vqa.models.OracleModel.reference`, the benchmark's answer format).

Images go through the same frozen encoder as the demonstrations' frames, after the same resize
to the card's image size, one image at a time as a request's are; their features are cached once
per dataset under ``VQA/.wallbench/cache/features/<encoder>/<size>px/``. A question's images
fill the model's camera slots in the order a VQA request carries them (the question's camera
first, then the others sorted: :func:`wallbench.vqa.models.question_cameras`), so that a model
trained here answers requests from ``serve-vqa`` the way it was trained.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wallbench.baselines.data import resize_frame
from wallbench.errors import ConfigError
from wallbench.vqa.dataset import read_manifest, read_questions
from wallbench.vqa.models import OracleModel, question_cameras, question_images

PLANNING = "planning"
"""The question type that asks for the current subtask: the paper's "subtask" VQA samples."""


class VQATrainingSet:
    """Questions, reference answers and image features of a VQA dataset generated on the training
    stream (the :class:`wallbench.baselines.train.QuestionSet` the trainer reads). ``cameras``: the
    model's camera slots (their count must match the dataset's)."""

    def __init__(
        self,
        root: str | Path,
        encoder: str,
        image_size: int,
        cameras: Sequence[str],
        on_encode: Callable[[int, int], Any] | None = None,
    ) -> None:
        self.root = Path(root)
        if not (self.root / "dataset.json").is_file():
            raise ConfigError(
                f"--vqa {self.root}: not a VQA dataset (no dataset.json); write one with "
                "wallbench vqa generate --seed-stream train"
            )
        manifest = read_manifest(self.root)
        stream = manifest.get("seed_stream", "vqa")
        if stream != "train":
            raise ConfigError(
                f"--vqa {self.root}: generated on the {stream!r} seed stream, the VQA benchmark's own scenes; "
                "training on it would void the benchmark. Generate a training set with --seed-stream train"
            )
        questions = read_questions(self.root)
        if not questions:
            raise ConfigError(f"--vqa {self.root} holds no questions")
        have = len(questions[0].images)
        if have != len(cameras):
            raise ConfigError(
                f"--vqa {self.root}: its frames have {have} cameras, the model reads {len(cameras)} "
                f"({', '.join(cameras)})"
            )
        oracle = OracleModel(self.root)
        self.prompts = [q.prompt for q in questions]
        self.answers = [oracle.reference(q) for q in questions]
        self.types = [q.type for q in questions]
        self.planning = np.array([t == PLANNING for t in self.types])
        self.encoder, self.image_size = encoder, image_size
        paths = [[q.images[c] for c in question_cameras(q)] for q in questions]
        images = sorted({p for row in paths for p in row})
        index = {p: i for i, p in enumerate(images)}
        self._slots = np.array([[index[p] for p in row] for row in paths], dtype=np.int64)  # (Q, cameras)
        self._features = self._feature_cache(images, on_encode)
        self._questions = questions

    def __len__(self) -> int:
        return len(self.prompts)

    def _feature_cache(self, images: list[str], on_encode: Callable[[int, int], Any] | None) -> NDArray[np.float16]:
        """``(images, 9, 1280)`` features of every image of the dataset, computed once."""
        folder = self.root / ".wallbench" / "cache" / "features" / self.encoder / f"{self.image_size}px"
        array, listing = folder / "features.npy", folder / "images.json"
        if array.is_file() and listing.is_file() and json.loads(listing.read_text()) == images:
            return np.load(array, mmap_mode="r")
        import torch

        from wallbench.baselines.backbone import encoder_of
        from wallbench.vqa.models import read_image

        net = encoder_of(self.encoder)
        parts = []
        for done, path in enumerate(images, 1):  # one at a time, as a VQA request's images: the same numbers
            frame = np.array(resize_frame(read_image(self.root / path), self.image_size))
            parts.append(net(torch.from_numpy(frame[None])).numpy())
            if on_encode is not None:
                on_encode(done, len(images))
        out = np.concatenate(parts)
        folder.mkdir(parents=True, exist_ok=True)
        tmp = array.with_name(f"features.{os.getpid()}.tmp.npy")
        np.save(tmp, out)
        os.replace(tmp, array)
        listing.write_text(json.dumps(images))
        return out

    def draw(self, rng: np.random.Generator, count: int, planning: bool | None = None) -> NDArray[np.int64]:
        """``count`` question indices drawn with replacement: among the planning (subtask) questions
        (``planning=True``), the others (``False``), or all (``None``); none when that kind is absent."""
        pool = np.arange(len(self)) if planning is None else np.flatnonzero(self.planning == planning)
        if count <= 0 or len(pool) == 0:
            return np.zeros(0, dtype=np.int64)
        return rng.choice(pool, size=count)

    def batch(self, indices: NDArray[np.int64]) -> dict[str, Any]:
        """The questions ``indices``: ``features`` (one ``(B, 9, 1280)`` float16 array per camera
        slot), ``prompts`` and ``answers`` (strings)."""
        slots = self._slots[indices]
        return {
            "features": [np.asarray(self._features[slots[:, s]]) for s in range(slots.shape[1])],
            "prompts": [self.prompts[i] for i in indices],
            "answers": [self.answers[i] for i in indices],
        }

    def request_images(self, index: int) -> tuple[NDArray[np.uint8], ...]:
        """Question ``index``'s images as a VQA request carries them (tests and diagnostics)."""
        return question_images(self.root, self._questions[index])
