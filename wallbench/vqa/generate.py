"""Generate the VQA dataset: frames sampled from the scripted experts' episodes, questions about
each frame, and their truth from the simulator at that instant (:mod:`wallbench.vqa.scene`).

As the paper samples frames from its robot action data, frames are drawn at random times of an
expert episode; half of them from the steps where a gripper holds an object (mid-grasp, where the
arm covers what it carries). Each episode is generated twice over: a first pass without images
finds its length and its holding steps, a second one (the same seed: the same states) renders
the chosen frames. Everything is a function of the dataset seed and the task versions.

Per frame, from the head camera unless said otherwise:

* grounding: up to two objects (one point, one box question), and one on a wrist camera, each
  described so that only it fits (category, colour, name, letter, printed word, the instruction's
  own phrase, or leftmost / rightmost of alike ones), only if at least
  :data:`~wallbench.vqa.dataset.GROUNDING_VISIBLE_MIN` of it is visible;
* caption, planning (the expert's current subtask; every available stage is as right where the
  order is free), progress (is one stage done?), spatial (left / right in the image, or nearer to
  the robot), counting (how many of a category the image shows).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from wallbench.engine.spec import load_task
from wallbench.errors import ConfigError
from wallbench.seeding import episode_seed
from wallbench.vqa.dataset import (
    CAPTION_VISIBLE_MIN,
    DATASET_VERSION,
    GROUNDING_VISIBLE_MIN,
    QUESTION_TYPES,
    Question,
)
from wallbench.vqa.grammar import parse_subtask
from wallbench.vqa.scene import FrameReader, ObjectFacts, ObjectView, stage_status

FRAMES_PER_EPISODE = 4
"""Frames drawn from one expert episode (half of them, rounded down, while a gripper holds something)."""
HEAD_CAMERA = "face_view"
WRIST_CAMERAS = ("left_wrist_view", "right_wrist_view")
MIN_PIXELS = 40
"""An object is asked about only if this many of its pixels are visible."""
HEAVY_OCCLUSION = 0.5
"""``heavy_occlusion``: an object of the question at most this fraction visible."""
ARM_OCCLUSION = 0.05
"""``arm_occludes``: the robot covers at least this fraction of an object of the question."""
SPATIAL_MIN_DX = 0.1
"""Left/right questions need the two centres this fraction of the image width apart."""
SPATIAL_MIN_DISTANCE_M = 0.1
"""Nearer-to-the-robot questions need the two distances this far apart (m)."""
MAX_BOX_AREA = 0.5
"""Grounding skips objects whose box covers more than this fraction of the image (a wrist camera
right at the object it holds: the answer would be the whole image)."""
RELATIVE_MIN_DX = 10
"""Leftmost / rightmost descriptions need the next alike object's centre this many pixels away."""

PROMPTS: dict[str, str] = {
    "grounding_point": "Point to the {description} in this image. Answer with <point>[x,y]</point> in pixels.",
    "grounding_box": "Give the bounding box of the {description} in this image. "
    "Answer with <box>[x1,y1,x2,y2]</box> in pixels.",
    "caption": "Describe the scene: the objects you see, with their colours and states, what the robot "
    "is holding and what it is doing.",
    "planning": "The task is: {instruction}. What should the robot do next? Answer with one subtask.",
    "progress": 'The task is: {instruction}. Has this step been completed: "{subtask}"? Answer yes or no.',
    "spatial_lr": "In the image, is the {a} to the left or to the right of the {b}? Answer left or right.",
    "spatial_near": "Which is nearer to the robot: the {a} or the {b}? Answer with the object.",
    "counting": "How many {plural} can you see in the image? Answer with a number.",
}
"""The question templates of :data:`~wallbench.vqa.dataset.DATASET_VERSION` (fixed per version)."""

PLURALS = {
    "socks": "pairs of socks",
    "jeans": "pairs of jeans",
    "crumpled paper": "crumpled paper balls",
    "glass": "glasses",
    "knife": "knives",
    "peach": "peaches",
    "cardboard box": "cardboard boxes",
    "strawberry": "strawberries",
    "soap dispenser": "soap dispensers",
}


@dataclass(frozen=True)
class GenerateConfig:
    tasks: tuple[str, ...]
    splits: tuple[str, ...] = ("id", "ood")
    frames: int = 20
    """Frames per task and split."""
    seed: int = 0
    """The dataset seed: which times and questions are drawn."""
    image_size: int = 224
    seed_stream: str = "vqa"
    """Episode seeds: ``vqa`` (the benchmark's own initial states) or ``train`` (those of the
    demonstrations, for training a VQA head on training scenes only)."""

    def episodes(self) -> int:
        return -(-self.frames // FRAMES_PER_EPISODE)


# ---------------------------------------------------------------------- descriptions
def _phrases(name: str, facts: ObjectFacts, episode: Any) -> list[str]:
    """Ways to name one object (without the article), most plain first."""
    info = facts.info
    out = [info.category]
    if facts.color and facts.color not in info.category:
        out.append(f"{facts.color} {info.category}")
    if info.name != info.category:
        out.append(info.name)
        if facts.color and facts.color not in info.name:
            out.append(f"{facts.color} {info.name}")
    if facts.letter:
        out += [
            f"block with the letter {facts.letter}"
            if facts.letter.isalpha()
            else f"block with the number {facts.letter}"
        ]
    look = episode.looks.get(name, "")
    if look.startswith("word:"):
        out.append(f"sheet printed with the word {look[5:]}")
    role_names = {**episode.details.get("object_names", {}), **episode.details.get("container_names", {})}
    for role, pool in episode.bindings.items():
        if pool == name and role in role_names:
            out.append(role_names[role])
    words = episode.words
    if episode.bindings.get("target") == name and "object" in words:
        out.append(words["object"])
    if episode.bindings.get("goal") == name and "container" in words:
        out.append(words["container"])
    return list(dict.fromkeys(out))


def descriptions(
    target: str, facts: Mapping[str, ObjectFacts], views: Mapping[str, ObjectView], episode: Any
) -> list[str]:
    """Descriptions that single ``target`` out among every object in play (visible or not)."""
    phrases = {n: _phrases(n, f, episode) for n, f in facts.items()}
    others = set().union(*(set(p) for n, p in phrases.items() if n != target))
    unique = [p for p in phrases[target] if p not in others]
    if unique:
        return unique
    out = []
    for base in phrases[target]:
        alike = [n for n, p in phrases.items() if base in p]
        centres = {n: views[n].centre for n in alike}
        # only when every alike object is visible enough to be compared in the image
        if any(c is None or views[n].visible_fraction < GROUNDING_VISIBLE_MIN for n, c in centres.items()):
            continue
        xs = sorted((c[0], n) for n, c in centres.items())
        order = [n for _, n in xs]
        i = order.index(target)
        if i == 0 and xs[1][0] - xs[0][0] >= RELATIVE_MIN_DX:
            out.append(f"leftmost {base}" if len(xs) > 2 else f"{base} on the left")
        if i == len(xs) - 1 and xs[-1][0] - xs[-2][0] >= RELATIVE_MIN_DX:
            out.append(f"rightmost {base}" if len(xs) > 2 else f"{base} on the right")
    return out


def plural(category: str) -> str:
    if category in PLURALS:
        return PLURALS[category]
    return category + ("es" if category.endswith(("s", "x", "ch", "sh")) else "s")


# ---------------------------------------------------------------------- one episode
def _run_expert(env: Any, seed: int, visit: Callable[[int, dict[str, Any], Any], None] | None) -> tuple[int, list[int]]:
    """Run the expert from ``seed``; ``visit(step, info, expert)`` after each step. Returns the
    number of steps and the steps at which a gripper held an object."""
    from wallbench.tasks import hooks_for

    _, info = env.reset(seed=seed)
    expert = hooks_for(env.spec_task).expert(env)
    expert.reset()
    holding: list[int] = []
    steps = 0
    limit = env.spec_task.max_episode_steps
    for step in range(1, limit + 1):
        _, _, terminated, truncated, info = env.step(expert.act())
        steps = step
        if visit is None:
            if any(env.sim.grasping_side(h.body_ids) for h in env.sim.active):
                holding.append(step)
        else:
            visit(step, info, expert)
        if terminated or truncated:
            break
    return steps, holding


def _choose_steps(rng: np.random.Generator, steps: int, holding: Sequence[int], k: int) -> list[int]:
    k_hold = min(k // 2, len(holding))
    chosen = set(int(s) for s in rng.choice(np.asarray(holding), k_hold, replace=False)) if k_hold else set()
    pool = [s for s in range(1, steps + 1) if s not in chosen]
    chosen |= set(int(s) for s in rng.choice(np.asarray(pool), min(k - len(chosen), len(pool)), replace=False))
    return sorted(chosen)


def generate_episode(config: GenerateConfig, task: str, split: str, index: int, root: Path) -> list[dict[str, Any]]:
    """The questions of one expert episode's frames (their images and masks written under ``root``)."""
    from wallbench.env import WallbenchEnv

    spec = load_task(task)
    seed = episode_seed(task, split, index, config.seed_stream)
    env = WallbenchEnv(spec, split=split, obs_mode="state", image_size=config.image_size)
    reader = FrameReader(env, config.image_size, config.image_size)
    rng = np.random.default_rng([config.seed, DATASET_VERSION, _stable(task), _stable(split), index])
    try:
        steps, holding = _run_expert(env, seed, None)
        k = min(FRAMES_PER_EPISODE, config.frames - index * FRAMES_PER_EPISODE)
        chosen = set(_choose_steps(rng, steps, holding, k))
        rows: list[dict[str, Any]] = []

        def visit(step: int, info: dict[str, Any], expert: Any) -> None:
            if step in chosen:
                rows.extend(
                    _frame_questions(env, reader, rng, root, spec, split, index, seed, step, info, expert.subtask)
                )

        _run_expert(env, seed, visit)
        return rows
    finally:
        reader.close()
        env.close()


def _stable(text: str) -> int:
    import hashlib

    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


def _save_png(root: Path, rel: str, array: np.ndarray) -> str:
    path = root / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(array).save(path, optimize=False, compress_level=6)
    return rel


def _frame_questions(
    env: Any,
    reader: FrameReader,
    rng: np.random.Generator,
    root: Path,
    spec: Any,
    split: str,
    index: int,
    seed: int,
    step: int,
    info: Mapping[str, Any],
    expert_subtask: str,
) -> list[dict[str, Any]]:
    episode = env.episode
    stem = f"{spec.id}/{split}/{index:04d}_{step:04d}"
    rendered = env.rig.render(env.sim.data)
    images = {cam: _save_png(root, f"images/{stem}_{cam}.png", img) for cam, img in rendered.items()}
    facts = reader.facts()
    held = reader.held()
    cams = {name: env.camera_names[name] for name in rendered}
    views = {cam: reader.views(cid) for cam, cid in cams.items()}
    width = reader.width
    head = views[HEAD_CAMERA]
    stages = stage_status(env, info["stages"])
    base = dict(
        task=spec.id, task_version=spec.version, split=split, episode=index, seed=seed, step=step, images=images
    )
    out: list[Question] = []
    counter = iter(range(1000))

    def add(kind: str, camera: str, prompt: str, truth: Mapping[str, Any], objects: Iterable[str]) -> None:
        seen = [views[camera][o] for o in objects]
        flags = {
            "occluded": any(v.visible_fraction < 0.95 for v in seen),
            "heavy_occlusion": any(0 < v.pixels and v.visible_fraction <= HEAVY_OCCLUSION for v in seen),
            "arm_occludes": any(v.full_pixels and v.robot_pixels / v.full_pixels >= ARM_OCCLUSION for v in seen),
            "mid_grasp": bool(held),
        }
        qid = f"{stem}/{kind}/{next(counter)}"
        out.append(Question(id=qid, type=kind, camera=camera, prompt=prompt, truth=dict(truth), flags=flags, **base))

    def eligible(camera: str) -> list[str]:
        area = reader.width * reader.height
        return [
            n
            for n, v in views[camera].items()
            if v.pixels >= MIN_PIXELS
            and v.visible_fraction >= GROUNDING_VISIBLE_MIN
            and (v.box[2] - v.box[0] + 1) * (v.box[3] - v.box[1] + 1) <= MAX_BOX_AREA * area
        ]

    # ---- grounding: two on the head camera, one on a wrist camera
    def ground(camera: str, name: str, kind: str) -> bool:
        options = descriptions(name, facts, views[camera], episode)
        if not options:
            return False
        description = options[int(rng.integers(len(options)))]
        view = views[camera][name]
        mask_rel = _save_png(root, f"masks/{stem}_{camera}_{name}.png", (view.mask * 255).astype(np.uint8))
        truth = {
            "object": name,
            "description": description,
            "box": list(view.box),
            "mask": mask_rel,
            "visible_fraction": round(view.visible_fraction, 4),
        }
        add(kind, camera, PROMPTS[kind].format(description=description), truth, [name])
        return True

    candidates = eligible(HEAD_CAMERA)
    rng.shuffle(candidates)
    kinds = ["grounding_point", "grounding_box"]
    rng.shuffle(kinds)
    for name in candidates:
        if not kinds:
            break
        if ground(HEAD_CAMERA, name, kinds[0]):
            kinds.pop(0)
    wrists = [c for c in WRIST_CAMERAS if c in views and eligible(c)]
    if wrists:
        camera = wrists[int(rng.integers(len(wrists)))]
        names = eligible(camera)
        rng.shuffle(names)
        kind = "grounding_point" if rng.random() < 0.5 else "grounding_box"
        for name in names:
            if ground(camera, name, kind):
                break

    # ---- caption
    visible = [n for n, v in head.items() if v.pixels > 0]
    caption_objects = [
        {
            "pool": n,
            "category": facts[n].info.category,
            "name": facts[n].info.name,
            "color": facts[n].color,
            "material": facts[n].info.material,
            "state": list(facts[n].state),
            "text": facts[n].text,
            "visible_fraction": round(head[n].visible_fraction, 4),
        }
        for n in visible
    ]
    caption_truth = {
        "objects": caption_objects,
        "scene": sorted({f.info.category for f in facts.values()}),
        "held": {side: held.get(side) for side in ("left", "right")},
        "subtask": expert_subtask,
    }
    add("caption", HEAD_CAMERA, PROMPTS["caption"], caption_truth, visible)

    # ---- planning: the expert's subtask; the available stages are as right where the order is free
    instruction = episode.instruction
    available = [s["subtask"] for s in stages if s["available"]]
    acceptable = [expert_subtask] + (
        [s for s in available if s != expert_subtask] if expert_subtask in available else []
    )
    truth = {
        "subtask": expert_subtask,
        "slots": vars(parse_subtask(expert_subtask)),
        "acceptable": [{"subtask": s, "slots": vars(parse_subtask(s))} for s in acceptable],
    }
    add("planning", HEAD_CAMERA, PROMPTS["planning"].format(instruction=instruction), truth, [])

    # ---- progress: one applicable stage, done or not
    applicable = [s for s in stages if s["applicable"]]
    if applicable:
        stage = applicable[int(rng.integers(len(applicable)))]
        add(
            "progress",
            HEAD_CAMERA,
            PROMPTS["progress"].format(instruction=instruction, subtask=stage["subtask"]),
            {"answer": "yes" if stage["reached"] else "no", "stage": stage["name"]},
            [],
        )

    # ---- spatial: left/right in the image, or nearer to the robot
    named = {n: descriptions(n, facts, head, episode) for n in candidates}
    named = {
        n: d[0]
        for n, d in named.items()
        if d and not d[0].startswith(("leftmost", "rightmost")) and "on the" not in d[0]
    }
    pairs = [(a, b) for a in named for b in named if a < b]
    rng.shuffle(pairs)
    for a, b in pairs:
        if rng.random() < 0.5:
            a, b = b, a
        ca, cb = head[a].centre, head[b].centre
        if rng.random() < 0.5 and abs(ca[0] - cb[0]) >= SPATIAL_MIN_DX * width:
            add(
                "spatial",
                HEAD_CAMERA,
                PROMPTS["spatial_lr"].format(a=named[a], b=named[b]),
                {"answer": "left" if ca[0] < cb[0] else "right", "relation": "left_right"},
                [a, b],
            )
            break
        da, db = facts[a].distance_to_robot, facts[b].distance_to_robot
        if abs(da - db) >= SPATIAL_MIN_DISTANCE_M:
            add(
                "spatial",
                HEAD_CAMERA,
                PROMPTS["spatial_near"].format(a=named[a], b=named[b]),
                {"answer": named[a] if da < db else named[b], "choices": [named[a], named[b]], "relation": "nearer"},
                [a, b],
            )
            break

    # ---- counting: a category whose every object is clearly in or out of the image
    categories = sorted({f.info.category for f in facts.values()})
    rng.shuffle(categories)
    for category in categories:
        members = [n for n, f in facts.items() if f.info.category == category]
        fractions = [head[n].visible_fraction if head[n].pixels >= MIN_PIXELS // 2 else 0.0 for n in members]
        ambiguous = any(0.0 < f < CAPTION_VISIBLE_MIN for f in fractions) or any(
            0 < head[n].pixels < MIN_PIXELS // 2 for n in members
        )
        if ambiguous:
            continue
        count = sum(f >= CAPTION_VISIBLE_MIN for f in fractions)
        add(
            "counting",
            HEAD_CAMERA,
            PROMPTS["counting"].format(plural=plural(category)),
            {"answer": str(count), "category": category},
            [n for n in members if head[n].pixels],
        )
        break

    rows = []
    for q in out:
        row = q.to_json()
        row["stream"] = QUESTION_TYPES[q.type]
        row["image"] = q.images[q.camera]
        rows.append(row)
    return rows


# ---------------------------------------------------------------------- the dataset
def _part_path(root: Path, task: str, split: str, index: int) -> Path:
    return root / "parts" / task / split / f"{index:04d}.jsonl"


def _episode_job(args: tuple[GenerateConfig, str, str, int, str]) -> tuple[str, str, int, int]:
    config, task, split, index, root_s = args
    root = Path(root_s)
    rows = generate_episode(config, task, split, index, root)
    part = _part_path(root, task, split, index)
    part.parent.mkdir(parents=True, exist_ok=True)
    tmp = part.with_suffix(".tmp")
    tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
    os.replace(tmp, part)  # a part exists only once whole: an interrupted run redoes that episode
    return task, split, index, len(rows)


def generate(
    config: GenerateConfig, root: Path, workers: int = 1, progress: Callable[[str, str, int, int], None] | None = None
) -> dict[str, Any]:
    """Write the dataset to ``root`` (resumable: episodes already written are kept); returns the manifest."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    manifest_path = root / "dataset.json"
    specs = {t: load_task(t) for t in config.tasks}
    manifest = {
        "format": "wallbench-vqa",
        "dataset_version": DATASET_VERSION,
        "seed": config.seed,
        "seed_stream": config.seed_stream,
        "frames_per_task_split": config.frames,
        "image_size": config.image_size,
        "tasks": {t: s.version for t, s in specs.items()},
        "splits": list(config.splits),
        "prompts": PROMPTS,
    }
    if manifest_path.is_file():
        old = json.loads(manifest_path.read_text())
        old_keys = {k: old.get(k) for k in manifest if k != "counts"}
        if old_keys != manifest:
            raise ConfigError(
                f"{root} holds a VQA dataset generated with other settings; generate into a new folder "
                "(or delete it). Differing: " + ", ".join(k for k in manifest if old.get(k) != manifest[k])
            )
    manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    jobs = [
        (config, t, s, i, str(root))
        for t in config.tasks
        for s in config.splits
        for i in range(config.episodes())
        if not _part_path(root, t, s, i).is_file()
    ]
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(workers, mp_context=get_context("forkserver")) as pool:
            for done in pool.map(_episode_job, jobs):
                if progress:
                    progress(*done)
    else:
        for job in jobs:
            done = _episode_job(job)
            if progress:
                progress(*done)
    rows: list[dict[str, Any]] = []
    for t in config.tasks:
        for s in config.splits:
            for i in range(config.episodes()):
                rows += [json.loads(line) for line in _part_path(root, t, s, i).read_text().splitlines() if line]
    questions = [Question.from_json(r) for r in rows]
    (root / "questions.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
    counts: dict[str, int] = {}
    for q in questions:
        counts[q.type] = counts.get(q.type, 0) + 1
    manifest["counts"] = {
        "questions": len(questions),
        "frames": len({(q.task, q.split, q.episode, q.step) for q in questions}),
        **counts,
    }
    manifest_path.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    return manifest
