"""The leaderboard table as data: ranked rows, their columns, and how each number is written.

``wallbench leaderboard show`` and the static site both draw from :func:`board_rows` and
:func:`row_json`, so the terminal, the page and ``--json`` never disagree. Numbers are written as
per cent of progress (``53 % ±13``: the mean and the half-width of its 95 % interval) and the
comparison with the row above in percentage points (``+4.1 [−2, +10] p=0.21``).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from wallbench.leaderboard.board import rank
from wallbench.leaderboard.compare import Paired, paired
from wallbench.leaderboard.entry import OVERALL_SPLITS, Entry, Score

MINUS = "\u2212"
FIRST = "—"
OTHER_ROUND = "other round"
NO_PAIRS = "no shared episodes"


@dataclass(frozen=True)
class Column:
    """One (task, split) column of progress."""

    task: str
    split: str

    @property
    def label(self) -> str:
        return f"{self.task} {self.split.upper() if self.split in OVERALL_SPLITS else self.split}"


@dataclass(frozen=True)
class Row:
    """One ranked entry and its comparison with the row above: ``vs_above`` is the paired
    difference when there is one, else None and ``note`` says why (first row, other round, no
    shared episodes)."""

    rank: int
    entry: Entry
    vs_above: Paired | None
    note: str


def board_rows(entries: Iterable[Entry], resamples: int = 10_000) -> list[Row]:
    """The entries ranked (:func:`~wallbench.leaderboard.board.rank`), each compared with the one above."""
    ranked = rank(entries)
    rows = []
    for i, entry in enumerate(ranked):
        above = ranked[i - 1] if i else None
        if above is None:
            rows.append(Row(i + 1, entry, None, FIRST))
        elif above.round != entry.round:
            rows.append(Row(i + 1, entry, None, OTHER_ROUND))
        else:
            result = paired(entry, above, resamples)
            rows.append(Row(i + 1, entry, result, "" if result else NO_PAIRS))
    return rows


def split_order(split: str) -> tuple[int, str]:
    """``id``, then ``ood``, then the per-axis splits by name."""
    return (0, "") if split == "id" else (1, "") if split == "ood" else (2, split)


def columns(entries: Sequence[Entry], splits: Sequence[str] | None = OVERALL_SPLITS) -> list[Column]:
    """The (task, split) columns any entry has a score for: tasks in manifest order (first seen),
    splits ``id``, ``ood``, then the per-axis ones; only ``splits`` (None: every split)."""
    tasks: dict[str, None] = {}
    for entry in entries:
        tasks.update(dict.fromkeys(entry.manifest.tasks))
    present = {(s.task, s.split) for e in entries for s in e.scores}
    all_splits = sorted({split for _, split in present}, key=split_order)
    return [
        Column(task, split)
        for task in tasks
        for split in all_splits
        if (task, split) in present and (splits is None or split in splits)
    ]


# ----------------------------------------------------------------------------- writing numbers
def pct(fraction: float) -> str:
    return f"{100 * fraction:.0f}"


def signed(points: float, digits: int = 0) -> str:
    """``+4``, ``−2``, ``0``: a signed number of percentage points with a true minus sign."""
    text = f"{points:+.{digits}f}"
    if float(text) == 0:
        text = f"{0:.{digits}f}"
    return text.replace("-", MINUS)


def fmt_score(score: Score | None) -> str:
    """``53 % ±13``: mean progress and the half-width of its 95 % interval, in per cent."""
    if score is None:
        return FIRST
    lo, hi = score.progress_ci
    return f"{pct(score.progress)} % ±{pct((hi - lo) / 2)}"


def fmt_interval(score: Score) -> str:
    """``[40, 66]``: the 95 % interval of mean progress, in per cent."""
    return f"[{pct(score.progress_ci[0])}, {pct(score.progress_ci[1])}]"


def fmt_p(p: float) -> str:
    return "p<0.001" if p < 0.001 else f"p={p:.2g}"


def fmt_paired(row: Row) -> str:
    """``+4.1 [−2, +10] p=0.21`` (percentage points), or the note saying why there is none."""
    if row.vs_above is None:
        return row.note
    d = row.vs_above
    return f"{signed(100 * d.mean, 1)} [{signed(100 * d.ci[0])}, {signed(100 * d.ci[1])}] {fmt_p(d.p_value)}"


# ----------------------------------------------------------------------------- as JSON
def row_json(row: Row) -> dict[str, Any]:
    """A row as ``--json`` prints it and the site embeds it (fractions, not per cent)."""
    e = row.entry
    vs = row.vs_above
    return {
        "rank": row.rank,
        "round": e.round,
        "code": e.code,
        "revealed": e.revealed,
        "name": e.name,
        "label": e.label,
        "privileged": e.privileged,
        "overall": e.overall,
        "scores": [
            {
                "task": s.task,
                "split": s.split,
                "episodes": s.episodes,
                "progress": s.progress,
                "progress_ci": list(s.progress_ci),
            }
            for s in e.scores
        ],
        "vs_above": None
        if vs is None
        else {
            "pairs": vs.pairs,
            "mean": vs.mean,
            "ci": list(vs.ci),
            "wins": vs.wins,
            "losses": vs.losses,
            "p_value": vs.p_value,
        },
        "vs_above_note": row.note,
    }
