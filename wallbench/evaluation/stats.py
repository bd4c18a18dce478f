"""Statistics of a run: per task and split, mean progress with a 95 % bootstrap interval and
success with a Wilson score interval; failures counted apart, by kind.

Failed episodes stay in the means with the progress they had reached (and no success): leaving
them out would let a policy that breaks things score higher. They are counted apart so nobody
reads a mean without knowing what is in it: ``policy_failures`` (the policy raised, returned a
bad chunk, missed its deadline, its server dropped, its worker died) and ``physics_failures``
(the simulation became unstable: :mod:`wallbench.sim.stability`), never added together.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from wallbench.evaluation.records import PHYSICS, EpisodeRecord, failure_side

Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a success rate (0..1); (0, 1) for no episodes."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def bootstrap_mean(values: Sequence[float], resamples: int = 10_000, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap 95 % interval of the mean (seeded: the same values give the same interval)."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 0:
        return 0.0, 1.0
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


def failures_by_kind(records: Iterable[EpisodeRecord]) -> dict[str, dict[str, Any]]:
    """Failed episodes by :data:`~wallbench.evaluation.records.FAILURE_KINDS` kind: how many, and
    one example (the first by task, split and index) with its reason."""
    out: dict[str, dict[str, Any]] = {}
    for r in sorted(records, key=lambda r: r.key):
        if r.failure_kind is None:
            continue
        entry = out.setdefault(
            r.failure_kind,
            {
                "count": 0,
                "example": {"task": r.task, "split": r.split, "episode_index": r.episode_index, "reason": r.failure},
            },
        )
        entry["count"] += 1
    return dict(sorted(out.items()))


def summarize(records: Iterable[EpisodeRecord]) -> list[dict[str, Any]]:
    """One row per (task, split). ``failed`` episodes are in the means (see the module docstring)."""
    groups: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.task, r.split), []).append(r)
    rows = []
    for (task, split), items in sorted(groups.items()):
        progress = [r.progress for r in items]
        wins = sum(r.success for r in items)
        latencies = [r.latency_ms.mean for r in items if r.latency_ms.mean is not None]
        rows.append(
            {
                "task": task,
                "split": split,
                "episodes": len(items),
                "mean_progress": float(np.mean(progress)),
                "progress_ci95": bootstrap_mean(progress),
                "success_rate": wins / len(items),
                "success_ci95": wilson(wins, len(items)),
                "failed": sum(r.failed for r in items),
                "policy_failures": sum(failure_side(r.failure_kind) == "policy" for r in items),
                "physics_failures": sum(failure_side(r.failure_kind) == PHYSICS for r in items),
                "failures": failures_by_kind(items),
                "privileged": any(r.privileged for r in items),
                "mean_latency_ms": float(np.mean(latencies)) if latencies else None,
            }
        )
    return rows


def paired(a: Iterable[EpisodeRecord], b: Iterable[EpisodeRecord], resamples: int = 10_000) -> list[dict[str, Any]]:
    """Paired differences (``b`` minus ``a``) per (task, split) over the episodes both runs have
    on identical seeds: mean progress and success-rate differences with 95 % bootstrap intervals
    (resampling the pairs), and how many pairs each side wins."""
    key = lambda r: (*r.key, r.seed)  # noqa: E731
    left = {key(r): r for r in a}
    right = {key(r): r for r in b}
    groups: dict[tuple[str, str], list[tuple[EpisodeRecord, EpisodeRecord]]] = {}
    for k in sorted(set(left) & set(right)):
        groups.setdefault(k[:2], []).append((left[k], right[k]))
    rows = []
    for (task, split), pairs in sorted(groups.items()):
        dp = [y.progress - x.progress for x, y in pairs]
        ds = [float(y.success) - float(x.success) for x, y in pairs]
        rows.append(
            {
                "task": task,
                "split": split,
                "pairs": len(pairs),
                "progress_diff": float(np.mean(dp)),
                "progress_diff_ci95": bootstrap_mean(dp, resamples),
                "success_diff": float(np.mean(ds)),
                "success_diff_ci95": bootstrap_mean(ds, resamples),
                "b_better": sum(d > 0 for d in dp),
                "a_better": sum(d < 0 for d in dp),
            }
        )
    return rows
