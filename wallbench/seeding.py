"""Episode seeds as a documented function of (task, split, episode index) and a seed stream.

    eval stream:  seed = first 4 bytes (little endian) of SHA-256("wallbench/<task>/<split>/<index>")
    other stream: seed = first 4 bytes (little endian) of SHA-256("wallbench/<stream>/<task>/<split>/<index>")

so every tool (expert check, evaluation, benchmarks) draws the same initial states for the same
episode index, in any process and with any number of workers. Evaluation uses the ``eval``
stream; demonstrations (``wallbench demos export``, the training data of the baselines) use the
``train`` stream, so a policy trained on them is never scored on the initial states it learnt from. The
embodied VQA benchmark's frames come from the ``vqa`` stream (its training scenes, where a model
is trained on VQA, from ``train``).
"""

from __future__ import annotations

import hashlib

SEED_STREAMS = ("eval", "train", "vqa")


def episode_seed(task: str, split: str, index: int, stream: str = "eval") -> int:
    if index < 0:
        raise ValueError(f"episode index must be >= 0, got {index}")
    if stream not in SEED_STREAMS:
        raise ValueError(f"unknown seed stream {stream!r}; streams: {', '.join(SEED_STREAMS)}")
    key = f"wallbench/{task}/{split}/{index}" if stream == "eval" else f"wallbench/{stream}/{task}/{split}/{index}"
    digest = hashlib.sha256(key.encode()).digest()
    return int.from_bytes(digest[:4], "little")


def episode_seeds(task: str, split: str, count: int, start: int = 0, stream: str = "eval") -> list[int]:
    return [episode_seed(task, split, i, stream) for i in range(start, start + count)]
