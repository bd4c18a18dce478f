"""What BlockSpell's blocks can spell: the answers of its cards, the groups of listed answers the
blocks are drawn for, and how well a policy that does not read the card can do.

The blocks never give the answer away (:func:`draw_table`): they are drawn for a *group* of listed
answers of the card's kind (other pictures' names, other number words or numbers), every one of
which they can spell, and the card's answer is one of the group, uniformly at random. A policy
that does not read the card can do no better than guess within the group: :func:`card_blind_accuracy`
measures what the best card-blind strategies score::

    python -m wallbench.tasks.spelling 2000
"""

from __future__ import annotations

import re
import string
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from wallbench.assets.pictograms import NUMBER_WORDS
from wallbench.engine.spec import TaskSpec

_SUM = re.compile(r"^(\d+)([+\-x])(\d+)$")


def evaluate(expression: str) -> int:
    """The value of a card's sum: ``A+B``, ``A-B`` or ``AxB`` (non-negative integers)."""
    match = _SUM.match(expression)
    if match is None:
        raise ValueError(f"sum {expression!r} is not A+B, A-B or AxB")
    a, op, b = int(match[1]), match[2], int(match[3])
    return a + b if op == "+" else a - b if op == "-" else a * b


def answer_of(kind: str, prompt: str) -> str:
    """What must be spelled for a card: ``picture`` -> the word; ``word_sum`` -> the result as
    an upper-case number word (2+3 -> FIVE); ``digit_sum`` -> its digits (7+5 -> 12)."""
    if kind == "picture":
        return prompt
    value = evaluate(prompt)
    return NUMBER_WORDS[value] if kind == "word_sum" else str(value)


LISTS = {"picture": "pictures", "word_sum": "word_sums", "digit_sum": "digit_sums"}
"""A prompt kind's list in the card's ``axes.words``."""


def listed_answers(kind: str, prompts: Iterable[str]) -> tuple[str, ...]:
    """The distinct answers of a list of prompts of one kind, in the list's order (a card-blind
    policy's candidates: it knows the public lists, not which prompt the card shows)."""
    return tuple(dict.fromkeys(answer_of(kind, p) for p in prompts))


def formable(chars: Iterable[str], answers: Iterable[str]) -> tuple[str, ...]:
    """The answers that blocks showing ``chars`` (a multiset: one block each) can spell."""
    have = Counter(chars)
    return tuple(a for a in answers if not Counter(a) - have)


@dataclass(frozen=True)
class Table:
    """What :func:`draw_table` lays out: the card's prompt and answer, and the blocks."""

    prompt: str
    answer: str
    chars: tuple[str, ...]
    """The blocks' characters, one per block, shuffled."""
    candidates: tuple[str, ...]
    """The group of listed answers the blocks were drawn for (the answer among them); the blocks
    can spell every one, and maybe more listed answers besides."""


def _alphabet(kind: str) -> str:
    return string.digits if kind == "digit_sum" else string.ascii_uppercase


@lru_cache(maxsize=64)
def _counts(kind: str, answers: tuple[str, ...]) -> np.ndarray:
    """Per answer, how many blocks of each of the alphabet's characters it takes to spell."""
    alphabet = _alphabet(kind)
    return np.array([[a.count(c) for c in alphabet] for a in answers], dtype=np.int64)


def _grow_group(
    rng: np.random.Generator, counts: np.ndarray, n_blocks: int, first: int, partner: np.ndarray
) -> list[int]:
    """A group of answers around ``first`` that ``n_blocks`` blocks can all spell: answers are
    added one at a time, each time one of those that need the fewest extra blocks (at random among
    them, in proportion to ``partner``), for as long as one fits."""
    members, need = [first], counts[first].copy()
    free = np.ones(len(counts), dtype=bool)
    free[first] = False
    while True:
        size = np.maximum(need, counts).sum(axis=1)
        fits = free & (size <= n_blocks)
        if not fits.any():
            return members
        cheapest = np.flatnonzero(fits & (size == size[fits].min()))
        odds = partner[cheapest] / partner[cheapest].sum()
        pick = int(cheapest[int(rng.choice(len(cheapest), p=odds))])
        members.append(pick)
        free[pick] = False
        need = np.maximum(need, counts[pick])


@lru_cache(maxsize=64)
def _group_weights(kind: str, answers: tuple[str, ...], n_blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """How often each answer starts a group, and how readily a group takes it in, so that every
    answer is the card's about equally often (left alone, answers that fit many groups, short
    ones of common letters, would be the answer up to twice as often as others, and some others
    half as often). A deterministic function of the list, fitted on groups drawn from a fixed seed
    of its own (not the episode's): 24 per answer, four rounds of multiplicative updates."""
    counts = _counts(kind, answers)
    rng = np.random.default_rng(0)
    n = len(answers)
    first, partner = np.full(n, 1.0 / n), np.ones(n)
    for round_ in range(4):
        share = np.zeros((n, n))  # share[i, j]: the chance that j is the answer when i starts the group
        for i in range(n):
            for _ in range(24):
                members = _grow_group(rng, counts, n_blocks, i, partner)
                share[i, members] += 1.0 / (24 * len(members))
        first = np.full(n, 1.0 / n)
        for _ in range(200):
            first *= np.sqrt((1.0 / n) / np.maximum(first @ share, 1e-12))
            first /= first.sum()
        if round_ < 3:
            partner *= np.clip((1.0 / n) / np.maximum(first @ share, 1e-12), 0.2, 5.0) ** 0.7
    first.flags.writeable = partner.flags.writeable = False  # shared by every caller (cached)
    return first, partner


def draw_table(rng: np.random.Generator, kind: str, prompts: Sequence[str], n_blocks: int) -> Table:
    """The card's prompt and the blocks on the table, for a card of ``kind`` drawn from ``prompts``.

    A group of listed answers that ``n_blocks`` blocks can all spell is drawn first (grown from
    one answer; a character takes as many blocks as the member that uses it most); the card's
    answer is one of the group, uniformly, and its prompt one of those with that answer. The
    blocks are the fewest that spell every member, plus random characters of the alphabet up to
    ``n_blocks``.
    Whatever the group, the answer is equally likely to be any of its members, so no card-blind
    policy is right more often than ``1 / len(candidates)`` on average."""
    answers = listed_answers(kind, prompts)
    counts = _counts(kind, answers)
    first_weights, partner = _group_weights(kind, answers, n_blocks)
    first = int(rng.choice(len(answers), p=first_weights))
    members = _grow_group(rng, counts, n_blocks, first, partner)
    answer = answers[members[int(rng.integers(len(members)))]]
    options = [p for p in prompts if answer_of(kind, p) == answer]
    prompt = options[int(rng.integers(len(options)))]
    alphabet = _alphabet(kind)
    need = np.max(counts[members], axis=0)
    chars = [c for c, k in zip(alphabet, need) for _ in range(int(k))]
    chars += [alphabet[int(i)] for i in rng.integers(len(alphabet), size=n_blocks - len(chars))]
    chars = [chars[int(i)] for i in rng.permutation(len(chars))]
    candidates = tuple(answers[i] for i in sorted(members))
    return Table(prompt=prompt, answer=answer, chars=tuple(chars), candidates=candidates)


CARD_BLIND = ("uniform", "longest", "most_distinct", "frequent", "calibrated")
"""Card-blind strategies :func:`card_blind_accuracy` scores; each picks among the listed answers
the blocks can spell: ``uniform`` any, at random; ``longest`` one using the most blocks;
``most_distinct`` one with the most different characters; ``frequent`` the one that was most often
the answer in training episodes; ``calibrated`` the one most often the answer when the blocks
could spell it, in training episodes (what a card-blind policy trained on the split would learn).
Ties are broken at random (scored as the expected accuracy)."""


def card_blind_accuracy(
    spec: TaskSpec, split: str, kind: str, episodes: int = 400, train: int = 2000, seed: int = 0
) -> dict[str, float]:
    """How often a policy that sees the blocks but not the card spells the right answer, per
    :data:`CARD_BLIND` strategy, over ``episodes`` tables of ``kind`` cards drawn as the split's
    episodes draw them (``train`` more, on other seeds, fit ``frequent`` and ``calibrated``).
    Also ``bound``: the mean of ``1 / len(candidates)``, which no card-blind strategy beats on
    average; and ``formable``: how many listed answers the blocks can spell, on average."""
    prompts = spec.axes["words"].value(split == "ood")[LISTS[kind]]
    answers = listed_answers(kind, prompts)
    lo, hi = spec.params.blocks

    def tables(start: int, count: int) -> list[Table]:
        out = []
        for i in range(start, start + count):
            rng = np.random.default_rng([seed, i])
            out.append(draw_table(rng, kind, prompts, int(rng.integers(lo, hi + 1))))
        return out

    fitting, scored = tables(0, train), tables(train, episodes)
    was_answer, could_spell = Counter(t.answer for t in fitting), Counter()
    for t in fitting:
        could_spell.update(formable(t.chars, answers))
    calibrated = {a: (was_answer[a] + 1) / (could_spell[a] + 2) for a in answers}
    scores = {
        "uniform": lambda a: 0.0,
        "longest": lambda a: float(len(a)),
        "most_distinct": lambda a: float(len(set(a))),
        "frequent": lambda a: float(was_answer[a]),
        "calibrated": lambda a: calibrated[a],
    }
    result = {}
    for name in CARD_BLIND:
        score, right = scores[name], 0.0
        for t in scored:
            options = formable(t.chars, answers)
            best = max(score(a) for a in options)
            picks = [a for a in options if score(a) == best]
            right += (t.answer in picks) / len(picks)
        result[name] = right / len(scored)
    result["bound"] = float(np.mean([1.0 / len(t.candidates) for t in scored]))
    result["formable"] = float(np.mean([len(formable(t.chars, answers)) for t in scored]))
    return result


def _main() -> None:  # python -m wallbench.tasks.spelling [episodes]
    import sys

    from wallbench.engine.spec import load_task

    spec = load_task("BlockSpell")
    episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    print(f"{'split':6}{'kind':11}" + "".join(f"{n:>15}" for n in (*CARD_BLIND, "bound", "formable")))
    for split in ("id", "ood"):
        for kind in LISTS:
            acc = card_blind_accuracy(spec, split, kind, episodes=episodes)
            cells = [f"{100 * acc[n]:14.1f}%" for n in (*CARD_BLIND, "bound")] + [f"{acc['formable']:15.2f}"]
            print(f"{split:6}{kind:11}" + "".join(cells))


if __name__ == "__main__":
    _main()
