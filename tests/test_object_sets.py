"""InstructionPickPlace's seen and novel objects are what their labels say, so that its Table 3
measure (first touch by object set) compares objects a policy was trained on with ones it never saw.

* seen (the ID item pool): each has an identical object (kind, geometry, look) in a training task
  (not zero-shot) whose ID episodes, the ones exported as demonstrations, actually show it;
* novel (the OOD item pool): no other task, in any split, has an object of the same kind and
  geometry (in any look), and no other task's object wears any of their looks.

Episodes are drawn with the tasks' own samplers and seeds, as ``env.reset`` draws them, without
running physics.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import pytest
from gymnasium.utils import seeding

from wallbench.assets.textures import parse_look
from wallbench.embodiment import get_embodiment
from wallbench.engine.spec import TaskSpec, load_task
from wallbench.engine.variant import Variant
from wallbench.registry import task_table
from wallbench.seeding import episode_seed
from wallbench.sim.scene import compile_scene
from wallbench.tasks import SampleContext, hooks_for

IPP = "InstructionPickPlace"
EPISODES = 40
MIN_SHARE = 0.1  # a seen object must be in at least this share of a training task's ID episodes
APPEARANCE = {"look"}  # besides every *_rgba field
PHYSICS = {"mass", "friction"}


def _items(spec: TaskSpec, split: str) -> set[str]:
    table = spec.axes["objects"].id if split == "id" else spec.axes["objects"].ood
    return {o for role, objs in table.items() if role.startswith("item_") for o in objs}


def _other_specs() -> list[TaskSpec]:
    return [load_task(row["task"]) for row in task_table() if row["task"] != IPP]


def _training_specs() -> list[TaskSpec]:
    return [spec for spec in _other_specs() if not spec.zero_shot]


@cache
def _episodes(task: str, split: str = "id", ood_axes: tuple[str, ...] | None = None, n: int = EPISODES):
    """The first ``n`` episodes of the split (the seeds evaluation and export use), sampled only."""
    spec = load_task(task)
    variant = Variant.make(spec, split, ood_axes)
    _, layout = compile_scene(spec)
    emap = get_embodiment("wheeled_bimanual").map
    hooks = hooks_for(spec)
    out = []
    for i in range(n):
        seed = episode_seed(task, split, i)
        rng, _ = seeding.np_random(seed)
        ctx = SampleContext(spec=spec, variant=variant, rng=rng, seed=seed, layout=layout, embodiment=emap)
        out.append(hooks.sample(ctx))
    return out


def _shape_key(obj) -> tuple:
    """An object's kind and geometry, whatever its look (box sizes in any order: a box turned)."""
    params = dataclasses.asdict(obj.params)
    geometry = []
    for key, value in sorted(params.items()):
        if key in APPEARANCE or key in PHYSICS or key.endswith("rgba"):
            continue
        if obj.kind == "box" and key == "size":
            value = sorted(value)
        if isinstance(value, (list, tuple)):
            value = tuple(round(float(v), 4) for v in value)
        elif isinstance(value, float):
            value = round(value, 4)
        geometry.append((key, value))
    return obj.kind, tuple(geometry)


def _look_key(look: str):
    """A look as seen: a printed look by name, a plain colour by its rgb (color:orange is rgb:0.96,...)."""
    parsed = parse_look(look)
    if parsed.image is not None:
        return look
    return tuple(round(c, 3) for c in parsed.rgba[:3])


def _looks(spec: TaskSpec, name: str, colour_fields: bool = True) -> set:
    """Every look an object of ``spec`` may wear: its card look, the looks its task may switch it to
    per episode, and (``colour_fields``) the colours of its parts (a cup's, a rim's, a stem's)."""
    obj = spec.objects[name]
    params = dataclasses.asdict(obj.params)
    looks = {_look_key(params["look"])} if "look" in params else set()
    if obj.kind == "mesh":  # a mesh looks like its model, at any size
        looks.add(("mesh", params["model"]))
    looks |= {_look_key(look) for look in hooks_for(spec).extra_looks(spec).get(name, [])}
    for key, value in params.items() if colour_fields else ():
        if key.endswith("rgba") and value[3] > 0:
            looks.add(tuple(round(float(c), 3) for c in value[:3]))
    return looks


def test_the_sets_are_disjoint_and_ipp_is_zero_shot():
    spec = load_task(IPP)
    seen, novel = _items(spec, "id"), _items(spec, "ood")
    assert spec.zero_shot and seen and novel and not seen & novel


@pytest.mark.parametrize("obj", sorted(_items(load_task(IPP), "id")))
def test_each_seen_object_is_shown_by_a_training_tasks_id_episodes(obj):
    spec = load_task(IPP)
    mine = spec.objects[obj]
    found = []
    for other in _training_specs():
        for name, candidate in other.objects.items():
            if candidate.kind != mine.kind or candidate.params != mine.params:
                continue
            table = other.scene.table
            shown = 0
            for ep in _episodes(other.id):
                pose = ep.poses.get(name)
                if pose is None:
                    continue
                look = getattr(mine.params, "look", None)  # a mesh wears its model's own textures
                assert ep.looks.get(name, look) == look, (other.id, name, ep.looks[name])
                (x, y, z), (cx, cy) = pose.pos, table.center
                assert abs(x - cx) < table.size[0] / 2 and abs(y - cy) < table.size[1] / 2 and z > table.height
                shown += 1
            found.append((other.id, name, shown / EPISODES))
    assert found, f"{obj!r}: no training task has an identical object (kind, geometry, look)"
    assert max(share for *_, share in found) >= MIN_SHARE, f"{obj!r} is too rarely in ID episodes: {found}"


@pytest.mark.parametrize("obj", sorted(_items(load_task(IPP), "ood")))
def test_each_novel_object_is_in_no_other_task_in_any_look(obj):
    spec = load_task(IPP)
    shape, looks = _shape_key(spec.objects[obj]), _looks(spec, obj, colour_fields=False)  # a stem is no identity
    for other in _other_specs():
        for name, candidate in other.objects.items():
            assert _shape_key(candidate) != shape, f"{obj!r} has the shape of {other.id}'s {name!r}"
            shared = looks & _looks(other, name)
            assert not shared, f"{obj!r} wears a look of {other.id}'s {name!r}: {shared}"


def test_distractors_are_no_task_objects():
    """Distractors fill no role (so no stage, group or expert uses them) and vary per episode."""
    for spec in _training_specs():
        axis = spec.axes.get("distractors")
        if axis is None:
            continue
        roles = {o for role in spec.roles for o in spec.role_candidates(role)}
        names = set(axis.id["objects"]) | set((axis.ood or {}).get("objects", ()))
        assert names and not names & roles, spec.id
        episodes = _episodes(spec.id)
        shown = [set(ep.poses) & names for ep in episodes]
        assert all(set(ep.details["distractors"]) == s for ep, s in zip(episodes, shown))
        assert all(not names & set(ep.bindings.values()) for ep in episodes)
        assert len({frozenset(s) for s in shown}) > 1, f"{spec.id}: the same distractors every episode"


@pytest.mark.parametrize(
    ("split", "ood_axes", "category"), [("id", None, "seen"), ("ood", None, "novel"), ("ood", ("lighting",), "seen")]
)
def test_first_touch_category_names_the_object_set_on_the_table(split, ood_axes, category):
    spec = load_task(IPP)
    allowed = _items(spec, "id" if category == "seen" else "ood")
    for ep in _episodes(IPP, split, ood_axes, 12):
        assert spec.first_touch.category.format_map(ep.words) == category
        assert {ep.bindings[r] for r in ep.groups["items"]} <= allowed
