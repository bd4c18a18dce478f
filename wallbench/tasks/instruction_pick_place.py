"""InstructionPickPlace hooks: which object into which container, how the instruction says it,
and the expert.

The instructed object is bound to the entity ``target`` and the container to ``goal``; the group
``items`` holds every object on the table (the candidates of the first-touch measure).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from wallbench.assets.meshes import mesh_model
from wallbench.engine.episode import Episode, Pose, pick_objects, pick_surface_looks, place_disks, yaw_pose
from wallbench.engine.spec import ObjectSpec, TaskSpec
from wallbench.errors import CardError
from wallbench.skills import ExpertContext, ScriptedExpert, Skill, pick, top_down_rotation
from wallbench.skills.manipulation import drop_into, top_down_grasp
from wallbench.skills.motion import bring_within_reach, go_rest
from wallbench.tasks import SampleContext

N_ITEMS, N_CONTAINERS = 4, 3
ITEMS = tuple(f"item_{i}" for i in range(N_ITEMS))
CONTAINERS = tuple(f"container_{i}" for i in range(N_CONTAINERS))
EXTRA_ENTITIES = ("target", "goal")
"""``target``: the object the instruction names; ``goal``: the container it names."""
GROUPS = ("items",)


@dataclass(frozen=True)
class Params:
    p_description: float
    item_gap: float
    phrases: Mapping[str, tuple[str, ...]]
    """Pool object -> its name, then descriptions that single it out."""
    container_names: Mapping[str, str]
    """Non-bowl containers' names; bowls are named by their colour."""


def is_bowl(obj: ObjectSpec) -> bool:
    """A bowl (procedural, or a mesh of a bowl): named by the colour it takes per episode."""
    return obj.kind == "bowl" or (obj.kind == "mesh" and mesh_model(obj.params.model).category == "bowl")


def check_spec(spec: TaskSpec) -> None:
    p = spec.params
    for role in ITEMS:
        for obj in spec.role_candidates(role):
            phrases = p.phrases.get(obj)
            if not phrases or not all(isinstance(t, str) and t for t in phrases):
                raise CardError(
                    spec.path, f"params.phrases.{obj}", "needs the object's name and descriptions (strings)"
                )
    everything = [t for phrases in p.phrases.values() for t in phrases]
    repeated = sorted({t for t in everything if everything.count(t) > 1})
    if repeated:
        raise CardError(spec.path, "params.phrases", f"phrases must single one object out; {repeated} are shared")
    for role in CONTAINERS:
        for obj in spec.role_candidates(role):
            if not is_bowl(spec.objects[obj]) and obj not in p.container_names:
                raise CardError(spec.path, f"params.container_names.{obj}", "a container that is no bowl needs a name")
    colours = spec.axes["colors"]
    for split, values in (("id", colours.id), ("ood", colours.ood)):
        if values is not None and len(values) < N_CONTAINERS:
            raise CardError(spec.path, f"axes.colors.{split}", f"needs at least {N_CONTAINERS} bowl colours")


def extra_looks(spec: TaskSpec) -> dict[str, list[str]]:
    colours = spec.axes["colors"].every_value()
    return {
        obj: [f"color:{c}" for c in colours]
        for role in CONTAINERS
        for obj in spec.role_candidates(role)
        if is_bowl(spec.objects[obj])
    }


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng, p = ctx.spec, ctx.rng, ctx.params
    bindings = pick_objects(spec, ctx.variant, rng)
    layout = ctx.variant.value(spec, "layout")
    cx, cy = spec.scene.table.center
    top = ctx.layout.table_top_z
    looks = pick_surface_looks(spec, ctx.variant, rng)
    poses: dict[str, Pose] = {}

    colours = list(ctx.variant.value(spec, "colors"))
    colours = [colours[i] for i in rng.permutation(len(colours))]
    names: dict[str, str] = {}
    slots = [float(y) for y in layout["container_y"]]
    order = rng.permutation(N_CONTAINERS)
    jitter = float(layout["jitter"])
    taken = []
    for i, role in enumerate(CONTAINERS):
        obj = bindings[role]
        x = cx + float(layout["container_x"]) + float(rng.uniform(-jitter, jitter))
        y = cy + slots[int(order[i])] + float(rng.uniform(-jitter, jitter))
        rise = ctx.layout.objects[obj].geometry.half_height  # its origin above its bottom
        poses[obj] = yaw_pose(x, y, top + rise, float(rng.uniform(-0.3, 0.3)))
        taken.append((x, y, ctx.layout.objects[obj].geometry.yaw_radius))
        if is_bowl(spec.objects[obj]):
            colour = colours.pop()
            looks[obj] = f"color:{colour}"
            names[role] = f"{colour} bowl"
        else:
            names[role] = p.container_names[obj]

    region = (cx + layout["item_x"][0], cx + layout["item_x"][1], cy + layout["item_y"][0], cy + layout["item_y"][1])
    radii = [ctx.layout.objects[bindings[r]].geometry.yaw_radius for r in ITEMS]
    xy = place_disks(rng, [region] * N_ITEMS, radii, min_gap=p.item_gap, taken=taken, restarts=50)
    for role, (x, y) in zip(ITEMS, xy):
        handle = ctx.layout.objects[bindings[role]]
        yaw = float(rng.uniform(-math.pi, math.pi))
        poses[handle.name] = yaw_pose(x, y, top + handle.geometry.half_height, yaw)

    target_role = ITEMS[int(rng.integers(N_ITEMS))]
    goal_role = CONTAINERS[int(rng.integers(N_CONTAINERS))]
    bindings["target"], bindings["goal"] = bindings[target_role], bindings[goal_role]
    phrases = p.phrases[bindings[target_role]]
    described = bool(rng.random() < p.p_description)
    phrase = phrases[1 + int(rng.integers(len(phrases) - 1))] if described and len(phrases) > 1 else phrases[0]
    words = {
        "object": phrase,
        "container": names[goal_role],
        "object_set": "novel" if ctx.variant.is_ood("objects") else "seen",
    }
    details = {
        "target_role": target_role,
        "goal_role": goal_role,
        "described": described,
        "object_names": {r: p.phrases[bindings[r]][0] for r in ITEMS},
        "container_names": {r: names[r] for r in CONTAINERS},
    }
    return ctx.episode(
        bindings,
        poses,
        looks,
        words=words,
        details=details,
        groups={"items": ITEMS},
    )


# ----------------------------------------------------------------------------- expert
class Expert(ScriptedExpert):
    """Take the instructed object from above (across its narrowest width) with the arm on its side,
    carry it over the instructed container and let go a little above the rim."""

    CHOOSES_FROM_INSTRUCTION = True

    def plan(self, ctx: ExpertContext) -> Skill:
        ep = self.env.episode
        item, container = "target", "goal"
        obj_name, container_name = ep.words["object"], ep.words["container"]
        if self.random_choice is not None:  # the control: any object into any container
            item = ITEMS[int(self.random_choice.integers(N_ITEMS))]
            container = CONTAINERS[int(self.random_choice.integers(N_CONTAINERS))]
            obj_name, container_name = ep.details["object_names"][item], ep.details["container_names"][container]
        for _ in range(3):
            if ctx.in_container(item, container):
                break
            ctx.subtask = f"Pick up the {obj_name}"
            side = "left" if ctx.to_robot(ctx.entity_pos(item))[1] > 0 else "right"
            yield from bring_within_reach(ctx, side, ctx.entity_pos(item))
            grasp, psi = top_down_grasp(ctx, item)
            if not (yield from pick(ctx, side, item, grasp, top_down_rotation(psi), lift=0.10)):
                yield from go_rest(ctx, side)
                continue
            ctx.subtask = f"Put the {obj_name} into the {container_name}"
            yield from bring_within_reach(ctx, side, ctx.entity_pos(container))
            yield from drop_into(ctx, side, item, container, height=0.04)
            yield from go_rest(ctx, side)
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield
