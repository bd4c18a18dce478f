"""BlockSpell and InstructionPickPlace: answers are inferred, instructions reach the policy, the
rubric counts only the instructed choices and the order, first touches are recorded, and the
cards' pictures and letters show at 224 px. Real MuJoCo, real rendering, real cards."""

from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import put_object
from test_render import project

from wallbench.assets.textures import parse_look
from wallbench.engine.predicates import PREDICATES, target_point
from wallbench.engine.spec import find_card, load_task
from wallbench.env import WallbenchEnv
from wallbench.errors import CardError
from wallbench.evaluation.rollout import make_env, run_episode
from wallbench.registry import task_table
from wallbench.seeding import episode_seed
from wallbench.tasks.block_spell import N_SLOTS, thought
from wallbench.tasks.spelling import answer_of, evaluate, formable, listed_answers

LISTS = {"picture": "pictures", "word_sum": "word_sums", "digit_sum": "digit_sums"}


# ----------------------------------------------------------------------------- BlockSpell: the answer
@pytest.mark.parametrize(
    "kind, prompt, answer",
    [
        ("word_sum", "2+3", "FIVE"),
        ("word_sum", "9-4", "FIVE"),
        ("word_sum", "3x3", "NINE"),
        ("word_sum", "8-8", "ZERO"),
        ("digit_sum", "7+5", "12"),
        ("digit_sum", "30-14", "16"),
        ("picture", "APPLE", "APPLE"),
    ],
)
def test_answers_of_cards(kind, prompt, answer):
    assert answer_of(kind, prompt) == answer


def test_bad_sum_is_an_error():
    with pytest.raises(ValueError, match="A\\+B, A-B or AxB"):
        evaluate("2*3")


def test_thought_has_the_papers_format():
    assert thought("FIVE", 1, "letter") == (
        "I need to determine the target word and the current letter to be operated. "
        "Target word: FIVE Letter sequence: [F, I, V, E] Existing letters: [F] Letter to be operated: I"
    )
    assert thought("FIVE", 0, "letter").endswith("Existing letters: [] Letter to be operated: F")
    assert thought("FIVE", 4, "letter").endswith("Existing letters: [F, I, V, E] Letter to be operated: None")


@pytest.mark.parametrize("split", ["id", "ood"])
def test_block_spell_episodes_hide_the_answer_and_lay_out_its_blocks(split, env_cache):
    env = env_cache("BlockSpell", split=split, obs_mode="state")
    spec = env.spec_task
    words = spec.axes["words"].value(split == "ood")
    kinds = set()
    for seed in range(30):
        obs, info = env.reset(seed=seed)
        ep = env.episode
        d = ep.details
        kinds.add(d["prompt_kind"])
        answer = d["answer"]
        assert (
            d["prompt"]
            in words[{"picture": "pictures", "word_sum": "word_sums", "digit_sum": "digit_sums"}[d["prompt_kind"]]]
        )
        # The answer must be inferred from the card: it is in no text the policy gets.
        for text in (obs["instruction"], info["instruction"]):  # as a word: LOCK is in "blocks"
            assert not re.search(rf"\b{answer}\b", text, re.IGNORECASE) and d["prompt"] not in text
        assert ep.words["kind_word"] == ("number" if d["prompt_kind"] == "digit_sum" else "letter")
        shown = d["block_chars"]
        lo, hi = spec.params.blocks
        assert lo <= len(shown) <= hi and set(shown) == set(ep.groups["blocks"])
        for k in range(N_SLOTS):
            members = ep.groups[f"need_{k}"]
            if k < len(answer):
                assert members and all(shown[r] == answer[k] for r in members)
                assert {r for r, c in shown.items() if c == answer[k]} == set(members)
            else:
                assert members == ()
        # The blocks spell several listed answers of the card's kind, the card's among them (the
        # card is needed: tests/test_block_spell_shortcut.py); the answer's characters may repeat.
        answers = listed_answers(d["prompt_kind"], words[LISTS[d["prompt_kind"]]])
        assert answer in d["candidates"] and set(d["candidates"]) <= set(formable(shown.values(), answers))
        assert len(d["candidates"]) >= 5
        # Which block role shows the first character is not fixed (no shortcut in the state vector).
        assert ep.looks[ep.bindings["card"]] in (f"picture:{d['prompt']}", f"sum:{d['prompt']}")
        stages = info["stages"]
        assert [s["applicable"] for s in stages] == [k < len(answer) for k in range(N_SLOTS)]
    assert kinds == {"picture", "word_sum", "digit_sum"}


def test_first_character_block_role_varies(env_cache):
    env = env_cache("BlockSpell", split="id", obs_mode="state")
    roles = set()
    for seed in range(12):
        env.reset(seed=seed)
        roles |= set(env.episode.groups["need_0"])
    assert len(roles) > 3


def _settle_block(env, role: str, world_xy, z: float) -> None:
    """A block at rest at a point, square with the board."""
    board = env.sim.body_mat(env.sim.entity("board"))
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(board).ravel())
    put_object(env, role, (world_xy[0], world_xy[1], z), quat=quat)


def _slot(env, k: int) -> np.ndarray:
    return target_point(env.sim, f"board.slot_{k}")()


def _hold_still(env, steps: int) -> dict:
    zero = np.zeros(env.action_space.shape)
    info = {}
    for _ in range(steps):
        _, _, _, _, info = env.step(zero)
    return info


def test_letters_count_only_in_order_and_on_their_slots():
    env = WallbenchEnv("BlockSpell", obs_mode="state", control_mode="ee_delta")
    seed = next(s for s in range(50) if len(_answer(env, s)) >= 3)
    env.reset(seed=seed)
    answer = env.episode.details["answer"]
    size = env.sim.entity("block_0").geometry.height
    top = env.sim.layout.table_top_z + env.sim.entity("board").geometry.height + size / 2
    first, second = env.episode.groups["need_0"][0], env.episode.groups["need_1"][0]
    # The second character on its slot earns nothing while the first is missing...
    _settle_block(env, second, _slot(env, 1), top + 0.002)
    info = _hold_still(env, 20)
    assert info["progress"] == 0.0 and not info["stages"][1]["reached"]
    # ...a wrong block on the first slot earns nothing either...
    wrong = next(r for r, c in env.episode.details["block_chars"].items() if c not in answer)
    _settle_block(env, wrong, _slot(env, 0), top + 0.002)
    info = _hold_still(env, 20)
    assert info["progress"] == 0.0
    # ...the right one there earns the first, and then the second (already in place) counts.
    _settle_block(env, wrong, (0.45, 0.5), env.sim.layout.table_top_z + size / 2 + 0.002)
    _settle_block(env, first, _slot(env, 0), top + 0.002)
    info = _hold_still(env, 30)
    assert info["stages"][0]["reached"] and info["stages"][1]["reached"]
    assert info["stages"][0]["reached_step"] <= info["stages"][1]["reached_step"]
    assert info["progress"] == pytest.approx(2 / len(answer))
    env.close()


def _answer(env, seed: int) -> str:
    env.reset(seed=seed)
    return env.episode.details["answer"]


def test_expert_emits_the_chain_of_thought_at_every_letter():
    env = make_env("BlockSpell", "id")
    result = run_episode(env, "expert", episode_seed("BlockSpell", "id", 0))
    answer = env.episode.details["answer"]
    assert result.success
    texts = [text for _, text in result.policy_thoughts]
    # One thought per letter, in order (the episode ends on success, before any closing thought).
    assert texts[: len(answer)] == [thought(answer, k, env.episode.words["kind_word"]) for k in range(len(answer))]
    subtasks = [text for _, text in result.policy_subtasks]
    kind = env.episode.words["kind_word"]
    expected = [f"Place the {kind} {c} on the wooden board" for c in answer]
    expected = [t for i, t in enumerate(expected) if i == 0 or t != expected[i - 1]]  # 11: one change, not two
    assert subtasks == expected
    assert result.first_touch["correct"] is True
    assert result.first_touch["category"] == kind
    env.close()


# ----------------------------------------------------------------------------- InstructionPickPlace
def test_instruction_pick_place_is_zero_shot():
    assert load_task("InstructionPickPlace").zero_shot
    row = next(r for r in task_table() if r["task"] == "InstructionPickPlace")
    assert row["zero_shot"]
    assert not load_task("BlockSpell").zero_shot


@pytest.mark.parametrize("split", ["id", "ood"])
def test_instruction_names_the_target_and_the_goal(split, env_cache):
    env = env_cache("InstructionPickPlace", split=split, obs_mode="state")
    spec = env.spec_task
    described = set()
    for seed in range(24):
        obs, info = env.reset(seed=seed)
        ep = env.episode
        target, goal = ep.bindings["target"], ep.bindings["goal"]
        assert target == ep.bindings[ep.details["target_role"]] and goal == ep.bindings[ep.details["goal_role"]]
        phrase, container = ep.words["object"], ep.words["container"]
        assert phrase in spec.params.phrases[target]
        assert phrase in obs["instruction"] and container in obs["instruction"]
        assert obs["instruction"] == info["instruction"]
        templates = spec.axes["instruction"].value(split == "ood")
        assert obs["instruction"] in {t.format(object=phrase, container=container) for t in templates}
        # The phrase singles the target out among the objects on the table.
        others = [ep.bindings[r] for r in ("item_0", "item_1", "item_2", "item_3") if ep.bindings[r] != target]
        assert all(phrase not in spec.params.phrases[o] for o in others)
        assert len(set(ep.details["container_names"].values())) == 3
        described.add(ep.details["described"])
        assert ep.words["object_set"] == ("novel" if split == "ood" else "seen")
    assert described == {True, False}


def test_novel_objects_are_in_no_other_task():
    spec = load_task("InstructionPickPlace")
    novel = {o for role, objs in spec.axes["objects"].ood.items() if role.startswith("item") for o in objs}
    seen = {o for role, objs in spec.axes["objects"].id.items() if role.startswith("item") for o in objs}
    assert novel and not novel & seen
    for row in task_table():
        if row["task"] != "InstructionPickPlace":
            assert not novel & set(load_task(row["task"]).objects), row["task"]


def test_a_wrong_object_in_the_goal_earns_nothing_nor_an_ungrasped_right_one():
    """The wrong object at rest in the goal earns nothing; so does the right one set there without
    ever being grasped (a push leaves it so): the container stage follows the grasp. The expert
    tests show the right object picked and placed earning both stages."""
    env = WallbenchEnv("InstructionPickPlace", obs_mode="state", control_mode="ee_delta")
    env.reset(seed=3)
    ep = env.episode
    goal = env.sim.entity("goal")
    wrong = next(r for r in ("item_0", "item_1", "item_2", "item_3") if ep.bindings[r] != ep.bindings["target"])
    for role in (wrong, "target"):
        handle = env.sim.entity(role)
        above = env.sim.body_pos(goal) + np.array([0.0, 0.0, handle.geometry.half_height + 0.01])
        put_object(env, role, above, quat=env.sim.data.qpos[handle.qpos_adr + 3 : handle.qpos_adr + 7].copy())
        info = _hold_still(env, 40)
        inside = PREDICATES["inside"].bind(env.sim, {"object": role, "container": "goal", "margin": 0.0})
        assert inside(), f"set-up: {role} lies in the goal"
        assert info["progress"] == 0.0, (role, info["stages"])
    assert not info["stages"][1]["reached"] and not info["success"]
    env.close()


def test_first_touch_records_the_wrong_pick_of_the_random_choice_control():
    env = make_env("InstructionPickPlace", "id", "random_choice")
    seen = {True: 0, False: 0}
    for index in range(8):
        result = run_episode(env, "random_choice", episode_seed("InstructionPickPlace", "id", index))
        touch = result.first_touch
        if touch["touched"] is not None:
            assert touch["correct"] == (touch["object"] == env.episode.bindings["target"])
            seen[touch["correct"]] += 1
    assert seen[False] > 0
    env.close()


@pytest.mark.parametrize("task", ["BlockSpell", "InstructionPickPlace"])
def test_random_choice_scores_clearly_below_the_expert(task):
    expert, control = make_env(task, "id", "expert"), make_env(task, "id", "random_choice")
    seeds = [episode_seed(task, "id", i) for i in range(4)]
    e = [run_episode(expert, "expert", s).progress for s in seeds]
    c = [run_episode(control, "random_choice", s).progress for s in seeds]
    assert np.mean(e) == 1.0 and np.mean(c) < 0.5, (e, c)


def test_random_choice_needs_a_task_with_instructed_choices():
    from wallbench.errors import SetupError

    env = make_env("PickPlaceCup", "id", "expert")
    with pytest.raises(SetupError, match="no instructed choices"):
        run_episode(env, "random_choice", 0)


# ----------------------------------------------------------------------------- legibility at 224 px
def test_card_and_block_faces_are_legible_at_224():
    env = WallbenchEnv("BlockSpell", obs_mode="rgb", cameras=("face_view",), image_size=224)
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        img = obs["images"]["face_view"].astype(int)
        row, col = project(env, "face_view", env.sim.body_pos(env.sim.entity("card")))
        card = img[max(row - 8, 0) : row + 8, max(col - 10, 0) : col + 10]
        assert card.size and card.std() > 20, ("card region is blank", seed, card.std())
        paper = np.all(card > 170, axis=2).mean()
        drawn = np.any(np.abs(card - card.mean(axis=(0, 1))) > 40, axis=2).mean()
        assert paper > 0.1 and drawn > 0.05, (seed, paper, drawn)
        # A block's character shows: printing another character on it changes its pixels.
        style, shown = env.episode.details["block_style"], env.episode.details["block_chars"]
        changed = 0
        for role in env.episode.groups["blocks"][:4]:
            handle = env.sim.entity(role)
            slot = env.sim.layout.slots[handle.name]
            other = (
                ("8" if shown[role] != "8" else "1") if shown[role].isdigit() else ("W" if shown[role] != "W" else "O")
            )
            before = env.sim.model.geom_matid[slot.geom_ids].copy()
            env.sim.model.geom_matid[slot.geom_ids] = slot.materials[f"block:{style}/{other}"]
            swapped = env.rig.render(env.sim.data)["face_view"].astype(int)
            env.sim.model.geom_matid[slot.geom_ids] = before
            r, c = project(env, "face_view", env.sim.body_pos(handle))
            window = (slice(max(r - 5, 0), r + 5), slice(max(c - 5, 0), c + 5))
            changed += np.abs(swapped[window] - img[window]).mean() > 8
        assert changed >= 2, ("block characters do not show at 224 px", seed, changed)
    env.close()


def test_block_and_card_looks_are_checked():
    assert parse_look("block:natural/F").image is not None
    assert parse_look("picture:APPLE").image is not None
    assert parse_look("sum:2+3").image is not None
    for bad, message in [
        ("block:plaid/F", "unknown block style"),
        ("block:natural/FF", "one character"),
        ("picture:UNICORN", "no pictogram"),
        ("sum:2*3", "digits and"),
    ]:
        with pytest.raises(ValueError, match=message):
            parse_look(bad)


# ----------------------------------------------------------------------------- bad card input
def _edited(tmp_path: Path, task: str, old: str, new: str) -> Path:
    text = find_card(task).read_text()
    assert old in text, f"test fixture out of date: {old!r} is not in the {task} card"
    path = tmp_path / f"{task}.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "task, old, new, key, message",
    [
        ("BlockSpell", '"APPLE", ', '"UNICORN", ', "axes.words.id.pictures", "no pictogram for 'UNICORN'"),
        ("BlockSpell", '"1+1", ', '"1*1", ', "axes.words.id.word_sums", "needs A+B, A-B or AxB"),
        ("BlockSpell", '"7+5", ', '"50x50x", ', "axes.words.id.digit_sums", "needs A+B, A-B or AxB"),
        ("BlockSpell", '"1+1", ', '"9x9", ', "axes.words.id.word_sums", "needs A+B, A-B or AxB"),
        ("BlockSpell", 'id = ["natural", "cream"]', 'id = ["natural", "tartan"]', "axes.styles.id", "unknown style"),
        ("BlockSpell", 'after = ["letter_0"]', 'after = ["letter_3"]', "rubric[1].after", "no earlier stage"),
        ("BlockSpell", 'instructed = "need_0"', 'instructed = "need_9"', "first_touch.instructed", "names 'need_9'"),
        (
            "BlockSpell",
            'at = "board.slot_0"',
            'at = "board.slot_7"',
            "rubric[0].conditions[0].at",
            "no role, entity, anchor or object point",
        ),
        (
            "InstructionPickPlace",
            'lemon = ["lemon", "yellow oval fruit"',
            'lemon = ["lemon", "yellow curved fruit"',
            "params.phrases",
            "are shared",
        ),
        ("InstructionPickPlace", 'box = "cardboard box"\n', "", "params.container_names.box", "needs a name"),
    ],
)
def test_bad_reasoning_cards_are_clear_errors(tmp_path, task, old, new, key, message):
    path = _edited(tmp_path, task, old, new)
    with pytest.raises(CardError) as err:
        load_task(path)
    assert f"[{key}]" in str(err.value) and message in str(err.value), str(err.value)
