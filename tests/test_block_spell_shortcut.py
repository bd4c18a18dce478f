"""BlockSpell's card is needed: the blocks on the table can spell several listed answers, and a
policy that does not read the card is right in at most 20 % of episodes of each prompt kind and
split, whichever card-blind strategy it follows (`python -m wallbench.tasks.spelling` prints the
table the card quotes). Sampling only, no physics."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from wallbench.engine.spec import load_task
from wallbench.seeding import episode_seed
from wallbench.tasks import SampleContext
from wallbench.tasks.spelling import (
    CARD_BLIND,
    LISTS,
    answer_of,
    card_blind_accuracy,
    draw_table,
    formable,
    listed_answers,
)

SPLITS = ("id", "ood")
MAX_CARD_BLIND = 0.20


@pytest.fixture(scope="module")
def spec():
    return load_task("BlockSpell")


def _prompts(spec, split: str, kind: str) -> list[str]:
    return spec.axes["words"].value(split == "ood")[LISTS[kind]]


@pytest.mark.parametrize("kind", list(LISTS))
@pytest.mark.parametrize("split", SPLITS)
def test_card_blind_policies_are_near_chance(spec, split, kind):
    acc = card_blind_accuracy(spec, split, kind, episodes=1000, train=2000)
    for name in (*CARD_BLIND, "bound"):
        assert acc[name] <= MAX_CARD_BLIND, (split, kind, name, acc)
    # Several listed answers can be spelled from the blocks, not just the card's.
    assert acc["formable"] >= 5, (split, kind, acc)


def test_formable_counts_repeated_characters():
    assert formable("THREXYZ", ["THREE", "TREE", "THE", "HEX"]) == ("THE", "HEX")
    assert formable("THREEX", ["THREE", "TREE", "THE", "HEX"]) == ("THREE", "TREE", "THE", "HEX")
    assert formable(["1", "2"], ["12", "21", "11"]) == ("12", "21")


@pytest.mark.parametrize("kind", list(LISTS))
@pytest.mark.parametrize("split", SPLITS)
def test_tables_spell_every_candidate_and_the_answer_is_one_of_them(spec, split, kind):
    prompts = _prompts(spec, split, kind)
    answers = listed_answers(kind, prompts)
    lo, hi = spec.params.blocks
    for i in range(200):
        rng = np.random.default_rng(i)
        n_blocks = int(rng.integers(lo, hi + 1))
        table = draw_table(rng, kind, prompts, n_blocks)
        assert len(table.chars) == n_blocks
        assert table.prompt in prompts and answer_of(kind, table.prompt) == table.answer
        assert table.answer in table.candidates and set(table.candidates) <= set(answers)
        assert len(table.candidates) >= 5, table
        can_spell = formable(table.chars, answers)
        assert set(table.candidates) <= set(can_spell)
        alphabet = "0123456789" if kind == "digit_sum" else "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
        assert all(c in alphabet for c in table.chars)


def test_draw_table_is_a_function_of_the_rng(spec):
    prompts = _prompts(spec, "id", "picture")
    a = draw_table(np.random.default_rng(5), "picture", prompts, 14)
    b = draw_table(np.random.default_rng(5), "picture", prompts, 14)
    assert a == b
    others = {draw_table(np.random.default_rng(s), "picture", prompts, 14) for s in range(20)}
    assert len(others) == 20


@pytest.mark.parametrize("kind", list(LISTS))
@pytest.mark.parametrize("split", SPLITS)
def test_every_listed_answer_is_the_card_about_equally_often(spec, split, kind):
    prompts = _prompts(spec, split, kind)
    answers = listed_answers(kind, prompts)
    draws = 3000
    seen = Counter(draw_table(np.random.default_rng([1, i]), kind, prompts, 14).answer for i in range(draws))
    share = np.array([seen[a] for a in answers]) * len(answers) / draws
    assert share.min() >= 0.33 and share.max() <= 2.5, dict(zip(answers, share.round(2)))


@pytest.mark.parametrize("split", SPLITS)
def test_episodes_lay_out_the_tables_blocks(spec, split, env_cache):
    """The task's sampler puts one block per character of the table on the board's side of the
    table, and its need groups hold every block showing the answer's characters (repeats too)."""
    env = env_cache("BlockSpell", split=split, obs_mode="state", cameras=())
    words = env.variant.value(env.spec_task, "words")
    kinds = Counter()
    for index in range(60):
        seed = episode_seed("BlockSpell", split, index)
        ctx = SampleContext(
            spec=env.spec_task,
            variant=env.variant,
            rng=np.random.default_rng(seed),
            seed=seed,
            layout=env.sim.layout,
            embodiment=env.sim.embodiment.map,
        )
        ep = env.hooks.sample(ctx)
        d = ep.details
        kinds[d["prompt_kind"]] += 1
        answers = listed_answers(d["prompt_kind"], words[LISTS[d["prompt_kind"]]])
        chars = list(d["block_chars"].values())
        assert d["answer"] in d["candidates"] and set(d["candidates"]) <= set(formable(chars, answers))
        assert len(formable(chars, answers)) >= 5
        for k, c in enumerate(d["answer"]):
            members = ep.groups[f"need_{k}"]
            assert {r for r, shown in d["block_chars"].items() if shown == c} == set(members)
            assert len(members) >= d["answer"].count(c)
    assert set(kinds) == set(LISTS)
