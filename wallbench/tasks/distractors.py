"""Distractors: pool objects a task's scene shows that no role, stage or expert uses.

A card's ``[axes.distractors]`` value is ``{objects, count, region_x, region_y, gap}``: per episode
``count`` (an inclusive range) of ``objects`` lie flat on the table at random spots of the region
(x, y from the table centre, m), ``gap`` apart from each other and from what the task laid out.
They are free bodies in play (``Episode.poses``), not entities: rubrics, experts and privileged
observations do not see them. SetTable and PickUpWaste use them to show InstructionPickPlace's
seen objects in training demonstrations.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from wallbench.engine.episode import Pose, place_disks, yaw_pose
from wallbench.engine.spec import TaskSpec
from wallbench.errors import CardError

KEYS = ("objects", "count", "region_x", "region_y", "gap")


def check_distractors(spec: TaskSpec) -> None:
    """Pool objects that fill no role, a count they allow, and a region on the table top that holds
    each of them whole."""
    axis = spec.axes.get("distractors")
    if axis is None:
        return
    from wallbench.assets.objects import object_geometry

    if spec.scene.table is None:
        raise CardError(spec.path, "axes.distractors", "lie on the table top; the scene has no [scene.table]")
    roles = {o for role in spec.roles for o in spec.role_candidates(role)}
    half = (spec.scene.table.size[0] / 2, spec.scene.table.size[1] / 2)
    for split, value in (("id", axis.id), ("ood", axis.ood)):
        if value is None:
            continue
        where = f"axes.distractors.{split}"
        if not isinstance(value, Mapping) or set(value) != set(KEYS):
            raise CardError(spec.path, where, f"needs exactly the keys {', '.join(KEYS)}")
        names = list(value["objects"])
        for obj in names:
            if obj not in spec.objects:
                raise CardError(spec.path, f"{where}.objects", f"unknown object {obj!r}")
            if obj in roles:
                raise CardError(spec.path, f"{where}.objects", f"{obj!r} fills a role; a distractor must not")
            if spec.objects[obj].kind in ("sheet", "board", "container", "garment"):
                raise CardError(spec.path, f"{where}.objects", f"{obj!r} is no loose object to lie on the table")
        lo, hi = (int(v) for v in value["count"])
        if not 0 <= lo <= hi <= len(names):
            raise CardError(spec.path, f"{where}.count", f"needs 0 <= lo <= hi <= {len(names)} (the objects)")
        if float(value["gap"]) < 0:
            raise CardError(spec.path, f"{where}.gap", "must not be negative")
        reach = max((object_geometry(spec.objects[o]).yaw_radius for o in names), default=0.0)
        for key, h in (("region_x", half[0]), ("region_y", half[1])):
            a, b = (float(v) for v in value[key])
            if not (a <= b and -h <= a - reach and b + reach <= h):
                raise CardError(spec.path, f"{where}.{key}", f"[{a}, {b}] must keep every distractor on the table")


def pick_distractors(ctx) -> list[str]:
    """This episode's distractors: ``count`` of the axis's objects, in a random order."""
    if "distractors" not in ctx.spec.axes:
        return []
    value = ctx.variant.value(ctx.spec, "distractors")
    names = list(value["objects"])
    lo, hi = (int(v) for v in value["count"])
    n = int(ctx.rng.integers(lo, hi + 1))
    return [names[int(i)] for i in ctx.rng.permutation(len(names))[:n]]


def place_distractors(ctx, names: Sequence[str], taken: Sequence[tuple[float, float, float]] = ()) -> dict[str, Pose]:
    """Poses for ``names``: flat on the table at random spots of the axis's region and random yaws,
    clear of each other and of ``taken`` (world x, y, radius). Raises ``RuntimeError`` if they find
    no room."""
    if not names:
        return {}
    spec, rng = ctx.spec, ctx.rng
    value = ctx.variant.value(spec, "distractors")
    cx, cy = spec.scene.table.center
    (x0, x1), (y0, y1) = value["region_x"], value["region_y"]
    region = (cx + float(x0), cx + float(x1), cy + float(y0), cy + float(y1))
    geometry = [ctx.layout.objects[o].geometry for o in names]
    spots = place_disks(
        rng, [region] * len(names), [g.yaw_radius for g in geometry], float(value["gap"]), taken=taken, restarts=5
    )
    top = ctx.layout.table_top_z
    return {
        obj: yaw_pose(x, y, top + geo.half_height, float(rng.uniform(-math.pi, math.pi)))
        for obj, geo, (x, y) in zip(names, geometry, spots)
    }
