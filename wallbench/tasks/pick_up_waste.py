"""PickUpWaste hooks: scattered waste of several shapes, a distractor that is no waste, the bin's
spot, and the expert."""

from __future__ import annotations

import math
from dataclasses import dataclass

from wallbench.assets.meshes import mesh_model
from wallbench.assets.objects.base import Geometry
from wallbench.engine.episode import Episode, Pose, lying_pose, pick_objects, pick_surface_looks, place_disks, yaw_pose
from wallbench.engine.spec import ObjectSpec, TaskSpec
from wallbench.skills import ExpertContext, ScriptedExpert, Skill, next_to_collect, pick, top_down_rotation
from wallbench.skills.manipulation import drop_into, top_down_grasp
from wallbench.skills.motion import bring_within_reach, go_rest, move_base
from wallbench.tasks import SampleContext
from wallbench.tasks.distractors import check_distractors, pick_distractors, place_distractors

N_PIECES = 4
ARM = "right"  # the bin stands at the table's right end: the right hand carries everything


@dataclass(frozen=True)
class Params:
    waste_region_x: tuple[float, float]
    waste_region_y: tuple[float, float]
    waste_gap: float
    p_lying: float
    start_jitter: float


def check_spec(spec: TaskSpec) -> None:
    check_distractors(spec)


def label(obj: ObjectSpec, geometry: Geometry) -> str:
    """What a piece of waste is called in subtask texts: a mesh by its model's category, a
    primitive by its shape."""
    if obj.kind == "mesh":
        return mesh_model(obj.params.model).category
    if obj.kind == "ball":
        return "crumpled paper"
    if obj.kind == "cylinder":
        return "bottle" if geometry.height > 0.15 else "can"
    return "carton"


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng, p = ctx.spec, ctx.rng, ctx.params
    bindings = pick_objects(spec, ctx.variant, rng)
    cx, cy = spec.scene.table.center
    top = ctx.layout.table_top_z
    bx, by = spec.scene.anchors["bin_spot"]
    poses: dict[str, Pose] = {
        bindings["bin"]: yaw_pose(
            cx + bx + float(rng.uniform(-0.03, 0.03)),
            cy + by + float(rng.uniform(-0.03, 0.03)),
            ctx.layout.objects[bindings["bin"]].geometry.half_height,  # stands on the floor
            float(rng.uniform(-0.15, 0.15)),
        )
    }
    pieces = [bindings[f"waste_{i}"] for i in range(N_PIECES)]
    lying = {}
    radii = []
    for obj in pieces:
        handle = ctx.layout.objects[obj]
        geo = handle.geometry
        # only procedural cylinders lie: a real bottle's neck makes it roll when laid down
        lying[obj] = handle.kind == "cylinder" and bool(rng.random() < p.p_lying)
        radii.append(geo.height / 2 if lying[obj] else geo.yaw_radius)
    region = (cx + p.waste_region_x[0], cx + p.waste_region_x[1], cy + p.waste_region_y[0], cy + p.waste_region_y[1])
    extras = pick_distractors(ctx)  # not waste: they stay on the table
    spots = place_disks(rng, [region] * N_PIECES, radii, min_gap=p.waste_gap)
    distractors = place_distractors(ctx, extras, [(x, y, r) for (x, y), r in zip(spots, radii)])
    poses.update(distractors)
    words = {}
    for i, (obj, (x, y)) in enumerate(zip(pieces, spots)):
        handle = ctx.layout.objects[obj]
        yaw = float(rng.uniform(-math.pi, math.pi))
        if lying[obj]:
            poses[obj] = lying_pose(x, y, top + handle.geometry.footprint[0], yaw)
        else:
            poses[obj] = yaw_pose(x, y, top + handle.geometry.half_height, yaw)
        words[f"waste_{i}"] = label(spec.objects[obj], handle.geometry)
    looks = pick_surface_looks(spec, ctx.variant, rng)
    return ctx.episode(
        bindings,
        poses,
        looks,
        words=words,
        base_jitter=p.start_jitter,
        details={"lying": [lying[o] for o in pieces], "distractors": list(distractors)},
    )


# ----------------------------------------------------------------------------- expert
class Expert(ScriptedExpert):
    """Drive next to the bin; then, nearest the bin first, take each piece with the right hand
    (driving along the table when it is out of reach), come back and drop it in."""

    def plan(self, ctx: ExpertContext) -> Skill:
        words = self.env.episode.words
        work = ctx.entity_pos("work_spot")
        ctx.subtask = "Move next to the trash bin"
        yield from move_base(ctx, float(work[0]), float(work[1]), 0.0, max_steps=200)
        stages = self.env.rubric.states
        pieces = [f"waste_{i}" for i in range(N_PIECES)]
        for _ in range(2 * N_PIECES):
            piece = next_to_collect(ctx, pieces, [stages[i].reached for i in range(N_PIECES)], "bin")
            if piece is None:
                break
            ctx.subtask = f"Pick up the {words[piece]} and put it into the trash bin"
            yield from bring_within_reach(ctx, ARM, ctx.entity_pos(piece), window=0.1)
            grasp, psi = top_down_grasp(ctx, piece)
            if (yield from pick(ctx, ARM, piece, grasp, top_down_rotation(psi), approach=0.10, lift=0.12)):
                yield from move_base(ctx, float(work[0]), float(work[1]), 0.0)
                yield from drop_into(ctx, ARM, piece, "bin")
            yield from go_rest(ctx, ARM)
        yield from go_rest(ctx, ARM)
        while True:
            yield
