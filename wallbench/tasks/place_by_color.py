"""PlaceByColor hooks: colours, the two conditions (coloured / printed-word sheets), layouts, expert."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wallbench.engine.episode import (
    Episode,
    Pose,
    pick_objects,
    pick_surface_looks,
    place_disks,
    yaw_pose,
)
from wallbench.engine.spec import TaskSpec
from wallbench.errors import CardError
from wallbench.skills import ExpertContext, ScriptedExpert, Skill, pick, place, top_down_rotation
from wallbench.skills.motion import bring_within_reach, go_rest, retreat_up
from wallbench.tasks import SampleContext
from wallbench.tasks.distractors import check_distractors, pick_distractors, place_distractors

N_BALLS, N_SHEETS = 3, 4
EXTRA_ENTITIES = tuple(f"target_{i}" for i in range(N_BALLS))
"""``target_i``: the sheet whose colour matches ball ``i`` (bound per episode)."""


@dataclass(frozen=True)
class Params:
    p_word: float
    ball_region_x: tuple[float, float]
    ball_region_y: tuple[float, float]
    ball_gap: float


def check_spec(spec: TaskSpec) -> None:
    for split in ("id", "ood"):
        value = spec.axes["colors"].value(split == "ood")
        if len(value) < N_SHEETS:
            raise CardError(spec.path, f"axes.colors.{split}", f"needs at least {N_SHEETS} colours, got {len(value)}")
    check_distractors(spec)


def extra_looks(spec: TaskSpec) -> dict[str, list[str]]:
    colours = spec.axes["colors"].every_value()
    looks: dict[str, list[str]] = {}
    for role in (f"ball_{i}" for i in range(N_BALLS)):
        for obj in spec.role_candidates(role):
            looks[obj] = [f"yarn:{c}" for c in colours]
    for role in (f"sheet_{i}" for i in range(N_SHEETS)):
        for obj in spec.role_candidates(role):
            looks[obj] = [f"color:{c}" for c in colours] + [f"word:{c}" for c in colours]
    return looks


def _sheet_layout(ctx: SampleContext, half_diag: float) -> list[tuple[float, float, float]]:
    rng, layout = ctx.rng, ctx.variant.value(ctx.spec, "layout")
    cx, cy = ctx.spec.scene.table.center
    yaw_lim = math.radians(float(layout["yaw_deg"]))
    if layout["style"] == "row":
        jitter = float(layout["jitter"])
        return [
            (
                cx + float(layout["x"]) + float(rng.uniform(-jitter, jitter)),
                cy + float(y) + float(rng.uniform(-jitter, jitter)),
                float(rng.uniform(-yaw_lim, yaw_lim)),
            )
            for y in layout["y"]
        ]
    x_lo, x_hi = (float(v) for v in layout["x"])
    y_lo, y_hi = (float(v) for v in layout["y"])
    region = (cx + x_lo, cx + x_hi, cy + y_lo, cy + y_hi)
    xy = place_disks(rng, [region] * N_SHEETS, [half_diag] * N_SHEETS, min_gap=-0.02, restarts=49)
    return [(x, y, float(rng.uniform(-yaw_lim, yaw_lim))) for x, y in xy]


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng, p = ctx.spec, ctx.rng, ctx.params
    bindings = pick_objects(spec, ctx.variant, rng)
    palette = list(ctx.variant.value(spec, "colors"))
    sheet_colours = [palette[i] for i in rng.permutation(len(palette))[:N_SHEETS]]
    ball_colours = [sheet_colours[i] for i in rng.permutation(N_SHEETS)[:N_BALLS]]
    word = bool(rng.random() < p.p_word)
    top = ctx.layout.table_top_z
    sheet = ctx.layout.objects[bindings["sheet_0"]].geometry
    ball = ctx.layout.objects[bindings["ball_0"]].geometry
    poses: dict[str, Pose] = {}
    looks = pick_surface_looks(spec, ctx.variant, rng)
    for i, (x, y, yaw) in enumerate(_sheet_layout(ctx, math.hypot(*sheet.footprint))):
        obj = bindings[f"sheet_{i}"]
        poses[obj] = yaw_pose(x, y, top, yaw)
        looks[obj] = f"{'word' if word else 'color'}:{sheet_colours[i]}"
    cx, cy = spec.scene.table.center
    region = (cx + p.ball_region_x[0], cx + p.ball_region_x[1], cy + p.ball_region_y[0], cy + p.ball_region_y[1])
    ball_xy = place_disks(rng, [region] * N_BALLS, [ball.footprint[0]] * N_BALLS, min_gap=p.ball_gap)
    words = {}
    for i, (x, y) in enumerate(ball_xy):
        obj = bindings[f"ball_{i}"]
        poses[obj] = yaw_pose(x, y, top + ball.half_height, float(rng.uniform(-math.pi, math.pi)))
        looks[obj] = f"yarn:{ball_colours[i]}"
        bindings[f"target_{i}"] = bindings[f"sheet_{sheet_colours.index(ball_colours[i])}"]
        words[f"ball_{i}"] = ball_colours[i]
    sheet_xy = [poses[bindings[f"sheet_{i}"]].pos[:2] for i in range(N_SHEETS)]
    taken = [(x, y, math.hypot(*sheet.footprint)) for x, y in sheet_xy]
    taken += [(x, y, ball.footprint[0]) for x, y in ball_xy]
    distractors = place_distractors(ctx, pick_distractors(ctx), taken)  # props at the far edge
    poses.update(distractors)
    details = {
        "condition": "word" if word else "color",
        "sheet_colors": sheet_colours,
        "ball_colors": ball_colours,
        "distractors": list(distractors),
    }
    return ctx.episode(bindings, poses, looks, words=words, details=details)


# ----------------------------------------------------------------------------- expert
class Expert(ScriptedExpert):
    """Take the balls one by one, nearest the robot's centre line first; shift the base sideways
    when a ball or its sheet is out of comfortable reach; place each ball on its sheet's centre."""

    def plan(self, ctx: ExpertContext) -> Skill:
        words = self.env.episode.words
        todo = list(range(N_BALLS))
        for _ in range(3 * N_BALLS):
            todo = [i for i in todo if not self.env.rubric.states[i].reached]
            if not todo:
                break
            i = min(todo, key=lambda k: abs(ctx.to_robot(ctx.entity_pos(f"ball_{k}"))[1]))
            colour = words[f"ball_{i}"]
            ctx.subtask = f"Place the {colour} yarn ball on the {colour} paper"
            yield from self._move_ball(ctx, f"ball_{i}", f"target_{i}")
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield

    def _move_ball(self, ctx: ExpertContext, ball: str, sheet: str) -> Skill:
        side = "left" if ctx.to_robot(ctx.entity_pos(ball))[1] > 0 else "right"
        yield from bring_within_reach(ctx, side, ctx.entity_pos(ball))
        centre = ctx.to_robot(ctx.entity_pos(ball))
        if not (yield from pick(ctx, side, ball, centre, top_down_rotation(math.pi / 2), lift=0.08)):
            yield from go_rest(ctx, side)
            return False
        yield from bring_within_reach(ctx, side, ctx.entity_pos(sheet))
        sheet_pos = ctx.to_robot(ctx.entity_pos(sheet))
        goal = sheet_pos + np.array([0.0, 0.0, ctx.geometry(sheet).top + ctx.geometry(ball).half_height])
        ok = yield from place(ctx, side, ball, goal, top_down_rotation(math.pi / 2), carry_height=0.06, clearance=0.006)
        yield from retreat_up(ctx, side, 0.04)
        yield from go_rest(ctx, side)
        return ok
