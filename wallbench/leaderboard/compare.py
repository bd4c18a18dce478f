"""Is an entry really ahead of the one ranked below it? Paired differences on shared episodes.

Two entries of one round ran the same episodes: (task, split, index) names one sealed seed, the
same initial state for both. So the fair comparison is per episode: the difference of their
progress on each episode both have, over the splits the overall score is made of (``id`` and
``ood``). Its mean, a 95 % paired bootstrap interval (the pairs resampled), and a two-sided exact
sign test (ties dropped) say how sure the order is. Entries of different rounds ran different
seeds and are not compared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wallbench.errors import ConfigError
from wallbench.evaluation.stats import bootstrap_mean
from wallbench.leaderboard.entry import OVERALL_SPLITS, Entry


@dataclass(frozen=True)
class Paired:
    """``entry`` minus ``other`` over ``pairs`` shared episodes: the mean progress difference and
    its 95 % bootstrap interval (fractions, -1..1), how many pairs each side won, and the exact
    sign test's two-sided p-value."""

    pairs: int
    mean: float
    ci: tuple[float, float]
    wins: int
    losses: int
    p_value: float


def sign_test(wins: int, losses: int) -> float:
    """Two-sided exact sign test: the chance, were either side equally likely to win each
    non-tied pair, of a split at least as uneven as ``wins`` to ``losses``. 1.0 for no pairs."""
    n = wins + losses
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(wins, losses) + 1))
    return min(1.0, 2 * tail / 2**n)


def paired(entry: Entry, other: Entry, resamples: int = 10_000) -> Paired | None:
    """``entry`` against ``other`` on their shared ``id``/``ood`` episodes; None when they share
    none. Entries of different rounds are not comparable: a :class:`ConfigError`."""
    if entry.round != other.round:
        raise ConfigError(f"{entry.key} and {other.key} are of different rounds: their episodes differ, no pairs")
    mine = {e.key: e.progress for e in entry.episodes if e.split in OVERALL_SPLITS}
    theirs = {e.key: e.progress for e in other.episodes if e.split in OVERALL_SPLITS}
    shared = sorted(set(mine) & set(theirs))
    if not shared:
        return None
    diffs = [mine[k] - theirs[k] for k in shared]
    wins, losses = sum(d > 0 for d in diffs), sum(d < 0 for d in diffs)
    return Paired(
        pairs=len(diffs),
        mean=sum(diffs) / len(diffs),
        ci=bootstrap_mean(diffs, resamples),
        wins=wins,
        losses=losses,
        p_value=sign_test(wins, losses),
    )
