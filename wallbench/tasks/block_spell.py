"""BlockSpell hooks: the card's prompt and its answer, the blocks and the board, the expert.

The answer to a card is inferred, never given: a picture card's answer is the object's name; a sum
card's is its result, spelled as a number word with letter blocks (``word_sums``) or in digits
with number blocks (``digit_sums``). Block ``need_k`` groups hold every block in play showing the
answer's ``k``-th character (interchangeable, e.g. both Es of THREE).

The blocks never give the answer away: they are drawn for a group of listed answers the card's
could be, the card's answer at random among them (:mod:`wallbench.tasks.spelling`, which also
measures what card-blind strategies score).
"""

from __future__ import annotations

import math
import string
from dataclasses import dataclass

import numpy as np

from wallbench.assets.pictograms import NUMBER_WORDS, PICTOGRAMS
from wallbench.engine.episode import Episode, Pose, pick_surface_looks, place_disks, yaw_pose
from wallbench.engine.spec import TaskSpec
from wallbench.errors import CardError
from wallbench.geometry import wrap_angle
from wallbench.skills import ExpertContext, ScriptedExpert, Skill, pick, place, top_down_rotation
from wallbench.skills.motion import bring_within_reach, go_rest, retreat_up
from wallbench.tasks import SampleContext
from wallbench.tasks.spelling import LISTS, answer_of, draw_table

N_BLOCKS, N_SLOTS = 14, 5
GROUPS = ("blocks",) + tuple(f"need_{k}" for k in range(N_SLOTS))
"""``blocks``: every block in play; ``need_k``: those showing the answer's ``k``-th character."""


@dataclass(frozen=True)
class Params:
    p_picture: float
    p_digits: float
    blocks: tuple[int, int]
    block_gap: float


def check_spec(spec: TaskSpec) -> None:
    p = spec.params
    lo, hi = p.blocks
    if not 1 <= lo <= hi <= N_BLOCKS:
        raise CardError(spec.path, "params.blocks", f"must be a range within 1..{N_BLOCKS}, got {p.blocks}")
    missing = [f"block_{i}" for i in range(N_BLOCKS) if f"block_{i}" not in spec.axes["objects"].id]
    if missing:
        raise CardError(spec.path, "axes.objects.id", f"needs the block roles {missing}")
    for split in ("id", "ood"):
        words = spec.axes["words"].value(split == "ood")
        where = f"axes.words.{split}"
        for key in ("pictures", "word_sums", "digit_sums"):
            if key not in words:
                raise CardError(spec.path, where, f"needs a {key!r} list")
        if not words["pictures"] or not (words["word_sums"] or words["digit_sums"]):
            raise CardError(spec.path, where, "needs pictures and at least one kind of sums")
        for word in words["pictures"]:
            if word not in PICTOGRAMS:
                raise CardError(
                    spec.path, f"{where}.pictures", f"no pictogram for {word!r}; known: {sorted(PICTOGRAMS)}"
                )
        for key, kind in (("pictures", "picture"), ("word_sums", "word_sum"), ("digit_sums", "digit_sum")):
            for prompt in words[key]:
                try:
                    answer = answer_of(kind, prompt)
                except (ValueError, KeyError):
                    raise CardError(
                        spec.path,
                        f"{where}.{key}",
                        f"{prompt!r}: needs A+B, A-B or AxB with a result in 0..{max(NUMBER_WORDS)}",
                    ) from None
                if not 1 <= len(answer) <= N_SLOTS:
                    raise CardError(spec.path, f"{where}.{key}", f"{prompt!r} -> {answer!r}: 1 to {N_SLOTS} characters")
                if lo < len(answer) + 1:  # the answer's blocks and at least one other
                    raise CardError(spec.path, "params.blocks", f"at least {lo} blocks: too few for {answer!r} + 1")
        for style in spec.axes["styles"].value(split == "ood"):
            from wallbench.assets.textures import BLOCK_STYLES

            if style not in BLOCK_STYLES:
                raise CardError(spec.path, f"axes.styles.{split}", f"unknown style {style!r}; {sorted(BLOCK_STYLES)}")


def extra_looks(spec: TaskSpec) -> dict[str, list[str]]:
    styles = spec.axes["styles"].every_value()
    chars = string.ascii_uppercase + string.digits
    looks = {}
    for i in range(N_BLOCKS):
        for obj in spec.role_candidates(f"block_{i}"):
            looks[obj] = [f"block:{s}/{c}" for s in styles for c in chars]
    cards = []
    for value in (spec.axes["words"].id, spec.axes["words"].ood or {}):
        cards += [f"picture:{w}" for w in value.get("pictures", ())]
        cards += [f"sum:{e}" for key in ("word_sums", "digit_sums") for e in value.get(key, ())]
    for obj in spec.role_candidates("card"):
        looks[obj] = list(dict.fromkeys(cards))
    return looks


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng, p = ctx.spec, ctx.rng, ctx.params
    words = ctx.variant.value(spec, "words")
    # The prompt: a picture, or a sum answered as a word or in digits.
    sums = [k for k in ("word_sum", "digit_sum") if words[k + "s"]]
    if rng.random() < p.p_picture:
        kind = "picture"
    elif len(sums) == 2:
        kind = "digit_sum" if rng.random() < p.p_digits else "word_sum"
    else:
        kind = sums[0]
    n_blocks = int(rng.integers(p.blocks[0], p.blocks[1] + 1))
    table = draw_table(rng, kind, words[LISTS[kind]], n_blocks)
    prompt, answer, chars = table.prompt, table.answer, table.chars  # block_i shows chars[i]
    styles = ctx.variant.value(spec, "styles")
    style = styles[int(rng.integers(len(styles)))]

    bindings = {f"block_{i}": spec.axes["objects"].id[f"block_{i}"][0] for i in range(N_BLOCKS)}
    for role in ("board", "card", "occluder"):
        options = ctx.variant.value(spec, "objects")[role]
        bindings[role] = options[int(rng.integers(len(options)))]
    layout = ctx.variant.value(spec, "layout")
    cx, cy = spec.scene.table.center
    top = ctx.layout.table_top_z
    looks = pick_surface_looks(spec, ctx.variant, rng)
    poses: dict[str, Pose] = {}

    board_geo = ctx.layout.objects[bindings["board"]].geometry
    board_yaw = math.radians(float(rng.uniform(-1, 1) * layout["board_yaw_deg"]))
    board_xy = (cx + float(layout["board_x"]), cy + float(rng.uniform(*layout["board_y"])))
    poses[bindings["board"]] = yaw_pose(*board_xy, top + board_geo.half_height, board_yaw)
    card_xy = (cx + float(layout["card_x"]), cy + float(rng.uniform(*layout["card_y"])))
    poses[bindings["card"]] = yaw_pose(*card_xy, top, float(rng.uniform(-0.05, 0.05)))
    looks[bindings["card"]] = f"picture:{prompt}" if kind == "picture" else f"sum:{prompt}"
    card_geo = ctx.layout.objects[bindings["card"]].geometry
    taken = [(card_xy[0], card_xy[1], math.hypot(*card_geo.footprint))]
    # The board, as a row of disks along it: blocks keep clear of it (they may lie beyond its ends).
    half_w, half_l = board_geo.footprint
    for t in np.linspace(-half_l + half_w / 2, half_l - half_w / 2, 11):
        taken.append((board_xy[0] - math.sin(board_yaw) * t, board_xy[1] + math.cos(board_yaw) * t, half_w * 1.1))

    occluded = bool(ctx.variant.value(spec, "occlusion")["occluder"])
    if occluded:  # a carton beyond one end of the board, between the head camera and the blocks behind it
        carton = ctx.layout.objects[bindings["occluder"]].geometry
        side = 1.0 if rng.random() < 0.5 else -1.0
        board_end = board_geo.footprint[1]  # half the board's length
        oy = board_xy[1] + side * (board_end + carton.footprint[1] + float(rng.uniform(0.05, 0.08)))
        ox = board_xy[0] + float(rng.uniform(0.02, 0.05))
        poses[bindings["occluder"]] = yaw_pose(ox, oy, top + carton.half_height, float(rng.uniform(-0.1, 0.1)))
        taken.append((ox, oy, math.hypot(*carton.footprint) + 0.01))

    block_geo = ctx.layout.objects[bindings["block_0"]].geometry
    half_diag = math.hypot(*block_geo.footprint)
    region = (
        cx + layout["block_x"][0],
        cx + layout["block_x"][1],
        cy + layout["block_y"][0],
        cy + layout["block_y"][1],
    )
    xy = place_disks(
        rng, [region] * len(chars), [half_diag] * len(chars), min_gap=p.block_gap, taken=taken, restarts=50
    )
    yaw_lim = math.radians(float(layout["block_yaw_deg"]))
    shown: dict[str, str] = {}
    for i, (x, y) in enumerate(xy):  # block roles show the characters in a shuffled order
        role = f"block_{i}"
        obj = bindings[role]
        char = chars[i]
        shown[role] = char
        poses[obj] = yaw_pose(x, y, top + block_geo.half_height, float(rng.uniform(-yaw_lim, yaw_lim)))
        looks[obj] = f"block:{style}/{char}"
    in_play = [f"block_{i}" for i in range(len(chars))]
    groups = {"blocks": tuple(in_play)}
    for k in range(N_SLOTS):
        groups[f"need_{k}"] = tuple(r for r in in_play if k < len(answer) and shown[r] == answer[k])
    kind_word = "number" if kind == "digit_sum" else "letter"
    words_out = {"kind_word": kind_word, **{f"char_{k}": c for k, c in enumerate(answer)}}
    details = {
        "prompt_kind": kind,
        "prompt": prompt,
        "answer": answer,
        "block_chars": {r: shown[r] for r in in_play},
        "candidates": list(table.candidates),
        "block_style": style,
        "occluded": occluded,
    }
    return ctx.episode(
        bindings,
        poses,
        looks,
        words=words_out,
        details=details,
        groups=groups,
    )


# ----------------------------------------------------------------------------- expert
def thought(answer: str, placed: int, kind_word: str) -> str:
    """The paper's chain-of-thought line for the next character (Figure 6's format)."""
    letters = ", ".join(answer)
    existing = ", ".join(answer[:placed])
    current = answer[placed] if placed < len(answer) else "None"
    return (
        "I need to determine the target word and the current letter to be operated. "
        f"Target word: {answer} Letter sequence: [{letters}] Existing letters: [{existing}] "
        f"Letter to be operated: {current}"
    )


class Expert(ScriptedExpert):
    """Spell the answer left to right: for each character, take the nearest free block showing it
    (top-down, fingers across two faces), carry it over the board and set it down on its slot,
    turned square with the board so the character reads upright."""

    CHOOSES_FROM_INSTRUCTION = True

    def plan(self, ctx: ExpertContext) -> Skill:
        ep = self.env.episode
        answer, kind_word = ep.details["answer"], ep.words["kind_word"]
        if self.random_choice is not None:
            yield from self._spell_at_random(ctx, len(answer), kind_word)
            return
        states = self.env.rubric.states
        for _ in range(3 * len(answer)):
            placed = next((k for k in range(len(answer)) if not states[k].reached), len(answer))
            ctx.thought = thought(answer, placed, kind_word)
            if placed == len(answer):
                break
            ctx.subtask = f"Place the {kind_word} {answer[placed]} on the wooden board"
            block = self._free_block(ctx, placed)
            if block is None:
                break
            yield from self._move_block(ctx, block, f"board.slot_{placed}")
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield

    def _spell_at_random(self, ctx: ExpertContext, length: int, kind_word: str) -> Skill:
        """The control policy: as many blocks as the answer has characters, each drawn at random
        from those not yet moved, set down slot by slot with the expert's motions."""
        rng = self.random_choice
        assert rng is not None
        left = list(self.env.episode.groups["blocks"])
        for k in range(length):
            ctx.subtask = f"Place a {kind_word} block on the wooden board"
            block = left.pop(int(rng.integers(len(left))))
            yield from self._move_block(ctx, block, f"board.slot_{k}")
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield

    def _free_block(self, ctx: ExpertContext, k: int) -> str | None:
        """A block showing the ``k``-th character and not already spelling an earlier slot."""
        ep = self.env.episode
        used = set()
        for j in range(k):
            slot = ctx.entity_pos(f"board.slot_{j}")
            for role in ep.groups[f"need_{j}"]:
                if np.linalg.norm(ctx.entity_pos(role)[:2] - slot[:2]) < 0.03:
                    used.add(role)
        free = [r for r in ep.groups[f"need_{k}"] if r not in used]
        if not free:
            return None
        slot = ctx.entity_pos(f"board.slot_{k}")
        return min(free, key=lambda r: float(np.linalg.norm(ctx.entity_pos(r)[:2] - slot[:2])))

    @staticmethod
    def _grasp_yaws(ctx: ExpertContext, block: str) -> tuple[float, float]:
        """Finger yaws (robot frame) to take ``block`` and to set it down: the fingers close on the
        faces along the block's x axis and end along the board's x axis, across the row (open
        fingers along the row would knock the neighbours), so the block ends square with the
        board, its character upright. Of the two ways round, the one nearer the wrist's rest."""
        face = ctx.to_robot_mat(ctx.entity_mat(block))[:, 0]
        yaw = math.atan2(face[1], face[0])
        board_x = ctx.to_robot_mat(ctx.entity_mat("board"))[:, 0]
        turn = wrap_angle(math.atan2(board_x[1], board_x[0]) - yaw)
        options = []
        for psi0 in (yaw, yaw + math.pi):
            psi0 = math.pi / 2 + wrap_angle(psi0 - math.pi / 2)
            options.append((max(abs(psi0 - math.pi / 2), abs(psi0 + turn - math.pi / 2)), psi0, psi0 + turn))
        _, psi0, psi1 = min(options)
        return psi0, psi1

    def _move_block(self, ctx: ExpertContext, block: str, slot_name: str) -> Skill:
        side = "left" if ctx.to_robot(ctx.entity_pos(block))[1] > 0 else "right"
        yield from bring_within_reach(ctx, side, ctx.entity_pos(block))
        centre = ctx.to_robot(ctx.entity_pos(block))
        psi0, psi1 = self._grasp_yaws(ctx, block)
        # Over the carton, if there is one: approach from higher up and carry higher.
        high = self.env.episode.details["occluded"]
        approach, lift = (0.22, 0.20) if high else (0.10, 0.08)
        if not (yield from pick(ctx, side, block, centre, top_down_rotation(psi0), approach=approach, lift=lift)):
            yield from go_rest(ctx, side)
            return False
        yield from bring_within_reach(ctx, side, ctx.entity_pos(slot_name))
        geo = ctx.geometry(block)
        goal = ctx.to_robot(ctx.entity_pos(slot_name)) + np.array([0.0, 0.0, geo.half_height])
        # Carried clear over the blocks already spelled (a block's height and then some).
        carry = geo.height + 0.03
        ok = yield from place(
            ctx, side, block, goal, top_down_rotation(psi1), carry_height=carry, clearance=0.004, retreat=0.05
        )
        yield from retreat_up(ctx, side, 0.04)
        yield from go_rest(ctx, side)
        return ok
