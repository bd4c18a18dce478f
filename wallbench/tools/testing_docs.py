"""Each task's testing document: what a scorer needs to judge a run blind, generated from the task
card and the engine (the WALL-OSS paper scored its robot runs "from a detailed testing document").

    from wallbench.tools.testing_docs import write_docs
    write_docs(["PickPlaceCup"], Path("out/testing"), image_size=256)

For every task it writes ``<Task>.md`` and ``<Task>.html`` (the same document: the HTML is the
Markdown put through :func:`markdown_to_html`, a converter of the small Markdown subset the
documents use, every text escaped, images inlined) and, with images, four head-camera frames
(``<Task>_<split>_<index>.png``: episodes 0 and 1 of each split, seeds
``episode_seed(task, split, index)``); ``index.md`` / ``index.html`` list the documents in the
folder. Sections: the task (the card's description), environment set-up (robot, cameras,
control modes and action layouts, observations, physics, scene, object pool), the initial-state
distribution per split and OOD axis (with what the first public seeds drew), the instructions,
the rubric (stages, weights, hold times, conditions, success, step limit), the example frames,
and how an episode is scored and recorded.

Nothing in a document is written per task: every number and name comes from the card (values,
and the notes its comments give), the compiled model, the environment or the engine's modules,
so a changed card changes its document.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import inspect
import math
import re
import string
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wallbench.engine.cardio import load_toml, thaw
from wallbench.engine.spec import SPLITS, ConditionSpec, StageSpec, TaskSpec, card_paths, load_task
from wallbench.seeding import episode_seed

EXAMPLE_EPISODES: tuple[int, ...] = (0, 1)
"""Episode indices whose head-camera frames each document shows, per split."""
SAMPLED_EPISODES = 20
"""Public evaluation seeds per split whose initial states the document summarises."""
SEED_ROWS = 5
"""Episode indices listed with their seeds."""
MAX_LISTED = 24
"""Distinct values listed in a summary before the rest are counted."""
HEAD_CAMERA = "face_view"


# ============================================================================ Markdown helpers
_MD_SPECIAL = re.compile(r"([\\`*_\[\]<>|#!])")


def md(text: Any) -> str:
    """Plain text as Markdown that shows it as is (one line; Markdown's own characters escaped)."""
    return _MD_SPECIAL.sub(r"\\\1", " ".join(str(text).split()))


def code(text: Any) -> str:
    """Text as an inline code span (as escaped plain text if it holds a backtick)."""
    text = " ".join(str(text).split())
    return md(text) if "`" in text or "|" in text or not text else f"`{text}`"


def num(value: Any, digits: int = 6) -> str:
    """A number as short text (``0.03``, ``1000``, ``-9.81``), at most ``digits`` significant digits."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return f"{float(value):.{digits}g}"


def deg(value: float) -> str:
    """Degrees with their radians: ``15° (0.262 rad)``."""
    return f"{num(value)}° ({math.radians(float(value)):.3g} rad)"


def value_text(value: Any) -> str:
    """A card value as Markdown: lists joined by commas, tables as ``key: value`` pairs."""
    value = thaw(value)
    if isinstance(value, dict):
        return "; ".join(f"{md(k)}: {value_text(v)}" for k, v in value.items())
    if isinstance(value, list):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    if isinstance(value, (int, float, bool, np.number)):
        return num(value)
    return md(value)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.number)) and not isinstance(v, bool)


def quantity(key: str, value: Any) -> str:
    """A layout, distractor or parameter value with the units its key's name promises (the card
    validator's conventions): ``*_deg`` degrees (a ``±`` limit when one number), pairs under ``x``,
    ``y``, ``*_x``, ``*_y`` ranges in metres, ``*gap`` / ``*jitter`` metres, ``p_*`` a probability."""
    value = thaw(value)
    name = key.rsplit(".", 1)[-1]
    numbers = isinstance(value, list) and value and all(_is_number(v) for v in value)
    if name.endswith("_deg") or name == "deg":
        if _is_number(value):
            return f"±{deg(value)}"
        if numbers and len(value) == 2:
            return f"{deg(value[0])} to {deg(value[1])}"
    metric = name in ("x", "y") or name.endswith(("_x", "_y"))
    if metric and numbers and len(value) == 2:
        return f"{num(value[0])} to {num(value[1])} m"
    if metric and numbers:
        return ", ".join(num(v) for v in value) + " m (slots)"
    if (metric or name.endswith(("gap", "jitter", "offset"))) and _is_number(value):
        return f"{num(value)} m"
    if name.startswith("p_") and _is_number(value):
        return f"{num(value)} (probability)"
    if numbers and len(value) == 2 and all(isinstance(v, int) for v in value):
        return f"{num(value[0])} to {num(value[1])}"
    return value_text(value)


def table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """A Markdown table (cells already Markdown)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) if c != "" else " " for c in row) + " |" for row in rows]
    return lines + [""]


def listing(values: Iterable[Any], limit: int = MAX_LISTED) -> str:
    """Distinct values in first-seen order, as code spans; the rest counted."""
    distinct = list(dict.fromkeys(str(v) for v in values))
    shown = ", ".join(code(v) for v in distinct[:limit])
    return shown + (f" … ({len(distinct) - limit} more)" if len(distinct) > limit else "")


# ============================================================================ card comments
@dataclass(frozen=True)
class CardNotes:
    """What a card's comments say: the file's opening comment, notes on tables (``objects.cup``,
    ``axes.layout``, ``rubric[0]``: comments on or right around the table's header) and on keys
    (``params.p_word``: a comment at the end of the key's line)."""

    preamble: str
    tables: Mapping[str, str]
    keys: Mapping[str, str]

    def table(self, name: str) -> str:
        return self.tables.get(name, "")

    def key(self, name: str) -> str:
        return self.keys.get(name, "")


_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\"']+)\s*\]\]?")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+)\s*=")


def _split_comment(line: str) -> tuple[str, str]:
    """(code, comment) of one TOML line: the first ``#`` outside a string starts the comment."""
    quote = ""
    i = 0
    while i < len(line):
        ch = line[i]
        if quote:
            if ch == "\\" and quote == '"':
                i += 1
            elif ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return line[:i], line[i + 1 :].strip()
        i += 1
    return line, ""


def card_notes(text: str) -> CardNotes:
    """Read a card's comments (see :class:`CardNotes`): the opening block of comment lines; per
    table, the comment on its header line, the comment lines right above it (no blank line
    between) and those right below it (before its first key); per key, the comment ending its
    line. Multi-line strings and the inner lines of multi-line arrays are skipped; the dashes of a
    ``# ---`` rule are dropped."""
    preamble: list[str] = []
    tables: dict[str, list[str]] = {}
    keys: dict[str, str] = {}
    arrays: Counter[str] = Counter()
    current, pending = "", []
    opening, before_keys, in_string, depth = True, False, False, 0
    for raw in text.splitlines():
        if in_string:
            in_string = raw.count('"""') % 2 == 0
            continue
        code_part, comment = _split_comment(raw)
        comment = comment.lstrip("-").strip()
        stripped = code_part.strip()
        if depth:  # inside a multi-line array
            depth = max(0, depth + stripped.count("[") - stripped.count("]"))
            continue
        if not stripped:
            if not raw.strip():  # a blank line
                opening = opening and not preamble
                pending = []
            elif opening:
                preamble.append(comment)
            elif before_keys:
                tables.setdefault(current, []).append(comment)
            else:
                pending.append(comment)
            continue
        opening = False
        header = _HEADER.match(code_part)
        if header:
            name = header.group(2)
            if header.group(1) == "[[":
                arrays[name] += 1
                name = f"{name}[{arrays[name] - 1}]"
            current, before_keys = name, True
            tables[current] = pending + ([comment] if comment else [])
            pending = []
            continue
        before_keys, pending = False, []
        key = _KEY.match(code_part)
        if key and comment:
            keys[f"{current}.{key.group(1)}"] = comment
        if stripped.count('"""') % 2 == 1:
            in_string = True
        depth = max(0, stripped.count("[") - stripped.count("]"))
    return CardNotes(
        " ".join(c for c in preamble if c),
        {k: " ".join(c for c in v if c) for k, v in tables.items() if any(v)},
        keys,
    )


# ============================================================================ predicates in words
def _names(value: Any) -> str:
    values = value if isinstance(value, (tuple, list)) else (value,)
    return " or ".join(code(v) for v in values)


def _vec(value: Any) -> str:
    return "(" + ", ".join(num(v) for v in value) + ")"


def _placed(a: Mapping[str, Any]) -> str:
    text = (
        f"one of {_names(a['object'])} rests (slower than {num(a['max_speed'])} m/s), not touching the robot, "
        f"within {num(a['tol'])} m (xy) of {code(a['at'])}"
    )
    if len(a["heading"]):
        either = ", either way" if a["heading_symmetric"] else ""
        text += f", its heading within {deg(a['heading_tol_deg'])} of world {_vec(a['heading'])}{either}"
    if a["upright_tol_deg"] >= 0:
        text += f", upright within {deg(a['upright_tol_deg'])}"
    if a["z_tol"] >= 0:
        text += f", its bottom within {num(a['z_tol'])} m of the target's height"
    return text


def _grasped(a: Mapping[str, Any]) -> str:
    arm = "either gripper" if a["arm"] == "any" else f"the {a['arm']} gripper"
    text = (
        f"{arm} squeezes {code(a['object'])} from opposite sides (at least {num(a['min_force'])} N per finger, "
        f"the forces at least {deg(a['opposed_deg'])} apart); the object touches nothing but the robot, is "
        f"at least {num(a['lift'])} m above where it lay at reset and moves with the hand (slip under "
        f"{num(a['max_slip'])} m/s)"
    )
    if a["first_of"]:
        text += f"; and no other of {_names(a['first_of'])} was grasped earlier in the episode"
    return text


PHRASES: dict[str, Any] = {
    "near": lambda a: f"{code(a['object'])} is within {num(a['tol'])} m of {code(a['target'])} ({a['axes']})",
    "upright": lambda a: f"{code(a['object'])}'s up axis is within {deg(a['tol_deg'])} of world +z",
    "aligned": lambda a: (
        f"{code(a['object'])}'s handle axis, projected on the floor plane, is within {deg(a['tol_deg'])} "
        f"of world {_vec(a['direction'])}"
    ),
    "on_top": lambda a: (
        f"{code(a['object'])}'s centre is over {code(a['support'])}'s footprint (shrunk by {num(a['margin'])} m) "
        f"and its bottom within {num(a['z_tol'])} m of {code(a['support'])}'s top"
    ),
    "grasped": _grasped,
    "pinched": lambda a: (
        f"both fingers of {'one gripper' if a['arm'] == 'any' else 'the ' + a['arm'] + ' gripper'} "
        f"touch {code(a['object'])} (contact only)"
    ),
    "touching": lambda a: f"{code(a['object'])} and {code(a['other'])} are in contact",
    "touching_robot": lambda a: f"a part of the robot touches {code(a['object'])}",
    "resting": lambda a: f"{code(a['object'])} moves slower than {num(a['max_speed'])} m/s",
    "lifted": lambda a: f"{code(a['object'])}'s bottom is more than {num(a['height'])} m above the table top",
    "placed": _placed,
    "inside": lambda a: (
        f"every body of {code(a['object'])} is within {code(a['container'])}'s opening (shrunk by "
        f"{num(a['margin'])} m), above its floor and sunk below its rim"
    ),
}
"""Per predicate of :data:`wallbench.engine.predicates.PREDICATES`, its validated arguments in words."""


def condition_call(cond: ConditionSpec) -> str:
    """``near(object=plate, target=table_center, tol=0.03, axes=xy)``: every argument, defaults included."""
    parts = []
    for key, value in cond.args.items():
        value = thaw(value)
        if isinstance(value, list):
            shown = "[" + ", ".join(num(v) if _is_number(v) else str(v) for v in value) + "]"
        else:
            shown = num(value) if _is_number(value) or isinstance(value, bool) else str(value)
        parts.append(f"{key}={shown}")
    call = f"{cond.predicate}({', '.join(parts)})"
    return ("not " if cond.negate else "") + call


def condition_words(cond: ConditionSpec) -> str:
    phrase = PHRASES.get(cond.predicate)
    text = phrase(cond.args) if phrase else f"predicate {code(cond.predicate)} holds"
    return f"**not**: {text}" if cond.negate else text


# ============================================================================ facts from the engine
@dataclass(frozen=True)
class Frame:
    """One example head-camera frame, saved next to the document."""

    split: str
    index: int
    seed: int
    file: str
    instruction: str
    ood_axes: tuple[str, ...]


@dataclass
class Facts:
    """What the document reads from the engine: one env per split (no rendering), the initial
    states the first public seeds draw, and the reset info of ID episode 0."""

    spec: TaskSpec
    envs: dict[str, Any]
    samples: dict[str, list[Any]]
    info_keys: tuple[str, ...]
    observation: Any

    @classmethod
    def gather(cls, spec: TaskSpec, episodes: int = SAMPLED_EPISODES) -> Facts:
        from wallbench.env import WallbenchEnv

        envs, samples = {}, {}
        for split in SPLITS:
            env = WallbenchEnv(spec, split=split, obs_mode="state+privileged")
            envs[split] = env
            samples[split] = [env.sample_episode(episode_seed(spec.id, split, i)) for i in range(episodes)]
        _, info = envs["id"].reset(seed=episode_seed(spec.id, "id", 0))
        return cls(spec, envs, samples, tuple(info), envs["id"].observation_space)

    def close(self) -> None:
        for env in self.envs.values():
            env.close()


def render_frames(spec: TaskSpec, out: Path, size: int) -> list[Frame]:
    """Reset each split at the public seeds of :data:`EXAMPLE_EPISODES` and save the head camera's
    frame (``size`` px square) as ``<Task>_<split>_<index>.png`` in ``out``."""
    from PIL import Image

    from wallbench.env import WallbenchEnv

    frames = []
    for split in SPLITS:
        env = WallbenchEnv(spec, split=split, obs_mode="rgb", cameras=(HEAD_CAMERA,), image_size=size)
        try:
            for index in EXAMPLE_EPISODES:
                seed = episode_seed(spec.id, split, index)
                obs, info = env.reset(seed=seed)
                name = f"{spec.id}_{split}_{index}.png"
                Image.fromarray(np.asarray(obs["images"][HEAD_CAMERA], dtype=np.uint8)).save(out / name)
                frames.append(Frame(split, index, seed, name, str(obs["instruction"]), tuple(info["ood_axes"])))
        finally:
            env.close()
    return frames


# ============================================================================ sections
def _header(spec: TaskSpec) -> list[str]:
    import mujoco

    import wallbench

    lines = [
        f"# {md(spec.id)}: testing document",
        "",
        f"**{md(spec.summary)}**",
        "",
        f"- Gym id: {code(spec.gym_id)} (paper task {code(spec.paper_task)}), task version **{spec.version}**",
        f"- Card: {code(Path(spec.path).name)}, SHA-256 {code(spec.fingerprint)} "
        "(every episode record carries it as `asset_hash`, with the version as `task_version`)",
        f"- Zero-shot: {'yes: never exported as training demonstrations' if spec.zero_shot else 'no'}",
        f"- Step limit: **{spec.max_episode_steps}** control steps ({num(spec.max_episode_steps / spec.control_hz)} s "
        f"at {num(spec.control_hz)} Hz)",
        f"- Generated by `wallbench docs` from the card and the engine (wallbench {wallbench.__version__}, "
        f"MuJoCo {mujoco.__version__}); it changes when the card does.",
        "",
    ]
    return lines


def _task_section(spec: TaskSpec, notes: CardNotes) -> list[str]:
    lines = ["## 1. The task", ""]
    label = re.compile(r"(?m)^([A-Z][A-Za-z-]*(?: [A-Za-z-]+){0,2}(?: \([A-Z]+\))?):\s")
    text = spec.description.strip()
    starts = [m.start() for m in label.finditer(text)] or [0]
    if starts[0] != 0:
        starts.insert(0, 0)
    for begin, end in zip(starts, starts[1:] + [len(text)]):
        part = text[begin:end].strip()
        match = label.match(part)
        if match:
            lines += [f"**{md(match.group(1))}.** {md(part[match.end() :])}", ""]
        elif part:
            lines += [md(part), ""]
    if notes.preamble:
        lines += [f"**Card notes.** {md(notes.preamble)}", ""]
    return lines


def _robot(env: Any) -> list[str]:
    import mujoco

    model, emap = env.sim.model, env.sim.embodiment.map
    lines = [
        "### Robot",
        "",
        f"Embodiment {code(emap.name)}. Frames: world z up, metres; the robot frame is the base body's "
        f"({code(emap.base_body)}): x forward, y left, z up. Home posture: torso lift {num(emap.home_torso)} m, "
        f"head pan/tilt {num(emap.home_head[0])} / {num(emap.home_head[1])} rad (tilt > 0 looks down; what this "
        "task's resets draw is in section 3). "
        f"Speed limits the controller applies: base {num(emap.base_speed_limits[0])} m/s and "
        f"{num(emap.base_speed_limits[1])} rad/s, torso {num(emap.torso_speed_limit)} m/s, arm joints "
        f"{num(emap.arm_speed_limit)} rad/s.",
        "",
    ]
    parts: list[tuple[str, str, str | None]] = []
    for joint, act in zip(emap.base_joints or (), emap.base_actuators or ()):
        parts.append(("base", joint, act))
    if emap.torso_joint:
        parts.append(("torso", emap.torso_joint, emap.torso_actuator))
    for joint, act in zip(emap.head_joints or (), emap.head_actuators or ()):
        parts.append(("head", joint, act))
    for side, arm in emap.arms.items():
        parts += [(f"{side} arm", j, a) for j, a in zip(arm.joints, arm.actuators)]
        parts += [
            (f"{side} gripper", j, arm.gripper_actuator if i == 0 else None) for i, j in enumerate(arm.gripper_joints)
        ]
    rows = []
    for part, joint, act in parts:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        kind = mujoco.mjtJoint(model.jnt_type[jid]).name.removeprefix("mjJNT_").lower()
        unit = "m" if kind == "slide" else "rad"
        limited = bool(model.jnt_limited[jid])
        lo, hi = model.jnt_range[jid]
        span = f"{num(lo)} to {num(hi)} {unit}" if limited else "unlimited"
        force = ""
        if act:
            aid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, act)
            if model.actuator_forcelimited[aid]:
                f_lo, f_hi = model.actuator_forcerange[aid]
                force = f"{num(f_lo)} to {num(f_hi)} {'N' if kind == 'slide' else 'N m'}"
        rows.append([part, code(joint), kind, span, code(act) if act else "(coupled)", force])
    lines += table(["part", "joint", "type", "range", "actuator", "force limit"], rows)
    return lines


def _cameras(env: Any) -> list[str]:
    import mujoco

    from wallbench.embodiment.base import CAMERA_ALIASES
    from wallbench.env import EXTRA_CAMERAS, WallbenchEnv

    model, emap = env.sim.model, env.sim.embodiment.map
    params = inspect.signature(WallbenchEnv.__init__).parameters
    size = params["image_size"].default
    default_cameras = params["cameras"].default
    alias = {v: k for k, v in CAMERA_ALIASES.items()}
    rows = []
    for key, mj_name in [*emap.cameras.items(), *((c, c) for c in EXTRA_CAMERAS)]:
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, mj_name)
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.cam_bodyid[cid])) or "world"
        role = "policy camera (default)" if key in default_cameras else "extra"
        rows.append(
            [
                code(key),
                code(alias.get(key, "")) if key in alias else "",
                code(mj_name),
                code(body),
                f"{num(model.cam_fovy[cid])}°",
                role,
            ]
        )
    hw = f"{size} × {size}" if isinstance(size, int) else " × ".join(map(str, size))
    return [
        "### Cameras",
        "",
        f"Images are H × W × 3 `uint8`, at the `image_size` given to `gym.make` (default {hw} px; "
        f"`wallbench eval --image-size`), in the `fast` render preset unless `render_preset` says otherwise. "
        f"{code(HEAD_CAMERA)} is the head (egocentric) camera; it pans and tilts with the head.",
        "",
        *table(["camera", "LeRobot name", "MJCF camera", "mounted on", "vertical field of view", "use"], rows),
    ]


def _control(env: Any) -> list[str]:
    from wallbench.control import layout as layout_module
    from wallbench.control.layout import CONTROL_MODES, WALLX_KEYS
    from wallbench.env import DEFAULT_CONTROL_MODE

    spec, sim = env.spec_task, env.sim
    lines = [
        "### Control",
        "",
        f"Control rate {num(spec.control_hz)} Hz: one step is {num(sim.control_dt)} s = {sim.substeps} physics "
        f"substeps of {num(sim.model.opt.timestep)} s. Control modes: {', '.join(code(m) for m in CONTROL_MODES)}; "
        f"the default is {code(DEFAULT_CONTROL_MODE)} (WALL-OSS's own layout). Actions outside the bounds are "
        'clipped (and flagged in `info["action_clipped"]`); a wrong shape, NaN or infinity is an error.',
        "",
    ]
    for mode in CONTROL_MODES:
        layout = env.controller.layout_of(mode)
        rows = []
        for f in layout.fields:
            lo, hi = layout.low[f.slice], layout.high[f.slice]
            bounds = " × ".join(f"[{num(a)}, {num(b)}]" for a, b in zip(lo, hi))
            wallx = code(WALLX_KEYS[f.name]) if mode != "joint_pos" and f.name in WALLX_KEYS else ""
            present = "yes" if layout.mask[f.slice].all() else "no (ignored)"
            rows.append([f"{f.start}:{f.start + f.size}", code(f.name), md(f.unit), wallx, bounds, present])
        lines += [f"**{code(mode)}**: {layout.size} numbers.", ""]
        lines += table(["slice", "field", "unit", "wall-x key", "bounds", "on this robot"], rows)
    doc = inspect.getdoc(layout_module) or ""
    lines += ["How the modes read (`wallbench/control/layout.py`):", "", "```", *doc.splitlines(), "```", ""]
    return lines


def _observation(facts: Facts) -> list[str]:
    from wallbench.env import OBS_MODES, WallbenchEnv

    env = facts.envs["id"]
    space = facts.observation
    default_mode = inspect.signature(WallbenchEnv.__init__).parameters["obs_mode"].default
    rows = []
    for key, sub in space.spaces.items():
        shape = getattr(sub, "shape", None)
        if key == "instruction":
            what = f"text, at most {sub.max_length} characters"
        else:
            what = f"{'×'.join(map(str, shape))} `{sub.dtype}`"
        rows.append([code(key), what])
    rows.insert(0, [code("images"), "per camera, H × W × 3 `uint8` (modes with `rgb`)"])
    entities = ", ".join(code(e) for e in env.entities)
    return [
        "### Observation",
        "",
        f"Modes: {', '.join(code(m) for m in OBS_MODES)} (default {code(default_mode)}). `proprio_ee` is the measured "
        "state in the `ee_pose` layout, `proprio_joint` in the `joint_pos` layout. `privileged` (modes with "
        f"`privileged`, and `flat`) is the world pose of every task entity, 7 numbers each (x, y, z in m; "
        f"quaternion w, x, y, z), in this order: {entities}; it gives answers away, so a run whose policy "
        "reads it is marked privileged.",
        "",
        *table(["entry", "shape"], rows),
        f"`info` after reset and every step: {', '.join(code(k) for k in facts.info_keys)}. "
        "The reward is the increase of progress (rewards sum to the final progress).",
        "",
    ]


def _physics(env: Any) -> list[str]:
    import mujoco

    from wallbench.sim import stability

    opt = env.sim.model.opt
    rows = [
        ["time step", f"{num(opt.timestep)} s"],
        ["substeps per control step", str(env.sim.substeps)],
        ["integrator", code(mujoco.mjtIntegrator(opt.integrator).name.removeprefix("mjINT_").lower())],
        ["friction cone", code(mujoco.mjtCone(opt.cone).name.removeprefix("mjCONE_").lower())],
        ["impratio", num(opt.impratio)],
        [
            "solver",
            f"{code(mujoco.mjtSolver(opt.solver).name.removeprefix('mjSOL_').lower())}, "
            f"{opt.iterations} iterations, tolerance {num(opt.tolerance)}",
        ],
        ["gravity", f"{_vec(opt.gravity)} m/s²"],
        ["grasps", "friction contacts only: no welds or attachments"],
        [
            "physics failure",
            f"MuJoCo warnings {', '.join(code(w) for w in stability.WATCHED_WARNINGS)}, or a contact "
            f"deeper than {num(stability.MAX_PENETRATION_M)} m for {stability.MAX_PENETRATION_STEPS} "
            "control steps: the episode ends (truncated) and is recorded as `physics`",
        ],
    ]
    return ["### Physics", "", *table(["setting", "value"], rows)]


def _scene(spec: TaskSpec, notes: CardNotes) -> list[str]:
    sc = spec.scene
    rows = [["room", f"{num(sc.room_size[0])} × {num(sc.room_size[1])} m, walls {num(sc.wall_height)} m high"]]
    if sc.table:
        t = sc.table
        rows.append(
            [
                t.style,
                f"top {num(t.size[0])} m (x, depth) × {num(t.size[1])} m (y, width), "
                f"{num(t.height)} m high, {num(t.thickness)} m thick, centre at world "
                f"({num(t.center[0])}, {num(t.center[1])}) m",
            ]
        )
    x, y, yaw = sc.robot_start
    rows.append(["robot start", f"base at world ({num(x)}, {num(y)}) m, yaw {num(yaw)} rad (before jitter)"])
    lines = ["### Scene", "", *table(["what", "value"], rows)]
    if sc.anchors:
        cx, cy = sc.table.center if sc.table else (0.0, 0.0)
        rows = [
            [
                code(name),
                f"({num(ax)}, {num(ay)})",
                f"({num(cx + ax)}, {num(cy + ay)})",
                md(notes.key(f"scene.anchors.{name}")),
            ]
            for name, (ax, ay) in sc.anchors.items()
        ]
        note = notes.table("scene.anchors")
        lines += [f"Anchors (named points on the top){': ' + md(note.rstrip('.')) if note else ''}.", ""]
        lines += table(["anchor", "xy from the top's centre (m)", "world xy (m)", "card note"], rows)
    return lines


def _objects(spec: TaskSpec, notes: CardNotes) -> list[str]:
    raw = load_toml(spec.path).get("objects", {})
    roles: dict[str, dict[str, list[str]]] = {name: {"id": [], "ood": []} for name in spec.objects}
    axis = spec.axes.get("objects")
    if axis is not None:
        for split, value in (("id", axis.id), ("ood", axis.ood or axis.id)):
            for role, names in value.items():
                for name in names:
                    roles[name][split].append(role)
    rows = []
    for name, obj in spec.objects.items():
        params = "; ".join(f"{md(k)} = {value_text(v)}" for k, v in raw.get(name, {}).items() if k != "kind")
        ids, oods = roles[name]["id"], roles[name]["ood"]
        rows.append(
            [code(name), code(obj.kind), params, listing(ids), listing(oods), md(notes.table(f"objects.{name}"))]
        )
    return [
        "### Object pool",
        "",
        "Every object the card defines (parameters as the card gives them; sizes m, masses kg, the kind's "
        "defaults otherwise) and the roles it may play in each split (none: a distractor or an extra the hooks place).",
        "",
        *table(["object", "kind", "card parameters", "roles (ID)", "roles (OOD)", "card note"], rows),
    ]


def _setup_section(facts: Facts, notes: CardNotes) -> list[str]:
    from wallbench.env import WallbenchEnv
    from wallbench.sim.render import PRESETS

    env, spec = facts.envs["id"], facts.spec
    preset = inspect.signature(WallbenchEnv.__init__).parameters["render_preset"].default
    presets = "; ".join(
        f"{code(p.name)}: shadows {'on' if p.shadows else 'off'}, reflections {'on' if p.reflections else 'off'}, "
        f"skybox {'on' if p.skybox else 'off'}, {f'{p.offsamples}× MSAA' if p.offsamples else 'no MSAA'}"
        for p in PRESETS.values()
    )
    return [
        "## 2. Environment set-up",
        "",
        f"`gym.make({spec.gym_id!r}, split=..., control_mode=..., obs_mode=..., image_size=..., cameras=...)`. "
        f"Render presets: {presets} (default {code(preset)}; recorded in every step's `info`).",
        "",
        *_robot(env),
        *_cameras(env),
        *_control(env),
        *_observation(facts),
        *_physics(env),
        *_scene(spec, notes),
        *_objects(spec, notes),
    ]


_AXIS_WORDS = {
    "objects": "which pool object plays each role, drawn by the task's hooks from the split's candidates "
    "(no object plays two roles)",
    "textures": "one look per surface, uniformly from the split's list",
    "lighting": "key light: intensity uniform in its range, direction from an azimuth and an elevation uniform in "
    "theirs, colour 1 + tint × U(−1, 1) per channel",
    "camera": "head camera offset: position uniform within ± the jitter per axis (m, camera frame), rotation "
    "vector uniform within ± the angle per component",
    "instruction": "one template uniformly from the split's list (section 4)",
}
"""What the engine's generic samplers draw from an axis (the task's hooks read the others)."""


def _axis_rows(name: str, value: Any) -> list[tuple[str, str]]:
    value = thaw(value)
    if name == "lighting":
        out = []
        for key, v in value.items():
            if key == "intensity":
                out.append((key, f"{num(v[0])} to {num(v[1])}"))
            elif key == "tint":
                out.append((key, f"±{num(v)} per colour channel"))
            else:
                out.append((key, quantity(key, v)))
        return out
    if name == "camera":
        return [
            (k, f"±{num(v)} m per axis" if k == "pos_jitter" else f"±{deg(v)} per component") for k, v in value.items()
        ]
    if name == "instruction":
        return [("templates", f"{len(value)} (section 4)")]
    if isinstance(value, dict):
        return [
            (
                k,
                listing(v, limit=10**6)
                if isinstance(v, list) and not all(_is_number(x) for x in v)
                else quantity(k, v),
            )
            for k, v in value.items()
        ]
    return [("values", listing(value, limit=10**6))]


def _summary(values: Sequence[Any]) -> str:
    """What a per-episode fact took over the sampled episodes: a share (true/false), a range
    (numbers), counts (names, and the entries of lists of names), or a pointer to the record."""
    values = [thaw(v) for v in values]
    if all(isinstance(v, bool) for v in values):
        return f"true in {sum(values)} of {len(values)}"
    if all(_is_number(v) for v in values):
        return _span(values)
    flat = [x for v in values for x in (v if isinstance(v, list) else [v])]
    if flat and all(isinstance(x, (str, bool, int, float)) for x in flat):
        counts = Counter(str(x) for x in flat)
        shown = ", ".join(f"{code(k)} ×{c}" for k, c in counts.most_common(MAX_LISTED))
        more = len(counts) - MAX_LISTED
        return shown + (f" … ({more} more)" if more > 0 else "")
    return 'structured (see `info["episode"]`)'


def _span(values: Iterable[float]) -> str:
    values = list(values)
    low, high = min(values), max(values)
    return num(low, 3) if low == high else f"{num(low, 3)} to {num(high, 3)}"


def _sampled(facts: Facts, split: str) -> list[str]:
    episodes = facts.samples[split]
    rows: list[list[str]] = []
    for entity in dict.fromkeys(k for ep in episodes for k in ep.bindings):
        drawn = [ep.bindings.get(entity, "") for ep in episodes]
        if len(set(drawn)) > 1:  # an entity always played by one object is in the objects axis
            rows.append([f"{code(entity)} is", _summary(drawn)])
    for slot in ("table", "floor", "wall"):
        if any(slot in ep.looks for ep in episodes):
            rows.append([f"{slot} look", _summary([ep.looks.get(slot, "") for ep in episodes])])
    base = np.array([ep.robot.base for ep in episodes])
    head = np.array([ep.robot.head for ep in episodes])
    cam = np.abs(np.array([ep.camera_offset for ep in episodes]))
    rows += [
        ["robot base x, y (m, world)", f"{_span(base[:, 0])}; {_span(base[:, 1])}"],
        ["robot base yaw (rad)", _span(base[:, 2])],
        ["torso lift (m)", _span(ep.robot.torso for ep in episodes)],
        ["head pan; tilt (rad)", f"{_span(head[:, 0])}; {_span(head[:, 1])}"],
        [
            "head camera offset, largest absolute component",
            f"{num(cam[:, :3].max(), 3)} m; {num(cam[:, 3:].max(), 3)} rad",
        ],
        ["distinct instructions", str(len({ep.instruction for ep in episodes}))],
    ]
    for key in dict.fromkeys(k for ep in episodes for k in ep.details):
        rows.append([code(key), _summary([ep.details[key] for ep in episodes if key in ep.details])])
    return table(["drawn", f"over episodes 0–{len(episodes) - 1}"], rows)


def _params_rows(spec: TaskSpec, notes: CardNotes) -> list[list[str]]:
    if spec.params is None:
        return []
    rows = []
    for f in dataclasses.fields(spec.params):
        value = thaw(getattr(spec.params, f.name))
        if isinstance(value, dict):
            note = notes.table(f"params.{f.name}")
            for k, v in value.items():
                rows.append([code(f"{f.name}.{k}"), quantity(k, v), md(note)])
                note = ""
        else:
            rows.append([code(f.name), quantity(f.name, value), md(notes.key(f"params.{f.name}"))])
    return rows


def _initial_section(facts: Facts, notes: CardNotes) -> list[str]:
    spec = facts.spec
    seeds = [[str(i), *(str(episode_seed(spec.id, s, i)) for s in SPLITS)] for i in range(SEED_ROWS)]
    ood = ", ".join(code(a) for a in spec.ood_axes) or "none"
    lines = [
        "## 3. Initial-state distribution",
        "",
        "`reset(seed=)` draws everything from one generator made from the seed: the same seed gives the same "
        "episode, bit for bit. Episode *i* of a split has the public seed `episode_seed(task, split, i)`: the "
        f'first 4 bytes (little endian) of SHA-256(`"wallbench/{spec.id}/<split>/<i>"`); demonstrations use '
        "another stream, so no policy is scored on the initial states it was trained from.",
        "",
        *table(["episode", *(f"{s} seed" for s in SPLITS)], seeds),
        f"**Splits.** `id`: every axis at its ID value. `ood`: the axes with an OOD value ({ood}) at their OOD "
        "value, the others at ID; `ood_axes=(...)` (`wallbench eval --ood-axes`) varies only the axes named.",
        "",
    ]
    for name, axis in spec.axes.items():
        varied = name in spec.ood_axes
        lines += [f"### Axis {code(name)}{' (an OOD axis)' if varied else ' (same in both splits)'}", ""]
        drawn = _AXIS_WORDS.get(name, "the task's hooks read these values (section 1 says how)")
        note = notes.table(f"axes.{name}")
        lines += [f"What is drawn: {md(drawn)}.{' Card note: ' + md(note) if note else ''}", ""]
        id_rows = dict(_axis_rows(name, axis.id))
        ood_rows = dict(_axis_rows(name, axis.ood)) if axis.ood is not None else {}
        keys = list(dict.fromkeys([*id_rows, *ood_rows]))
        rows = [[code(k), id_rows.get(k, ""), ood_rows.get(k, "same as ID") if varied else "same as ID"] for k in keys]
        lines += table(["key", "ID", "OOD"], rows)
    params = _params_rows(spec, notes)
    if params:
        lines += [
            "### Task parameters (`[params]`)",
            "",
            "Numbers the task's sampler (and, where a condition says `params.NAME`, the rubric) reads; both splits.",
            "",
            *table(["parameter", "value", "card note"], params),
        ]
    lines += [
        f"### What the first {SAMPLED_EPISODES} public seeds draw",
        "",
        "The initial states of episodes 0 to "
        f"{SAMPLED_EPISODES - 1} of each split, as `reset(seed=episode_seed(task, split, i))` lays them out "
        '(each reset\'s whole initial state is in `info["episode"]`):',
        "",
    ]
    for split in SPLITS:
        lines += [f"**{split.upper()}**", "", *_sampled(facts, split)]
    return lines


def _placeholders(texts: Iterable[str]) -> list[str]:
    out: list[str] = []
    for text in texts:
        out += [f for _, f, _, _ in string.Formatter().parse(text) if f]
    return list(dict.fromkeys(out))


def _instruction_section(facts: Facts) -> list[str]:
    spec = facts.spec
    axis = spec.axes.get("instruction")
    lines = ["## 4. Instructions", ""]
    if axis is None:
        return lines + ["The card has no instruction templates.", ""]
    lines += [
        "One template per episode, uniformly from the split's list, its `{placeholders}` filled by the task's "
        'hooks; the policy gets the text as `obs["instruction"]` (and `info["instruction"]`).',
        "",
    ]
    for split, value in (("ID", axis.id), ("OOD", axis.ood)):
        if value is None:
            lines += [f"**{split} templates**: the ID templates.", ""]
            continue
        lines += [f"**{split} templates** ({len(value)}):", "", *(f"- {md(t)}" for t in value), ""]
    fields = _placeholders([*axis.id, *(axis.ood or ())])
    subtask_fields = [f for f in _placeholders(s.subtask for s in spec.rubric) if f not in fields]
    if fields or subtask_fields:
        rows = []
        for name in [*fields, *subtask_fields]:
            where = "instruction" if name in fields else "stage subtasks"
            cells = [
                listing(ep.words.get(name, "") for ep in facts.samples[split] if name in ep.words) for split in SPLITS
            ]
            rows.append([code("{" + name + "}"), where, *cells])
        lines += [
            f"Fill-in values, as the first {SAMPLED_EPISODES} public seeds of each split draw them (the vocabularies "
            "they come from are the card's axes and parameters, section 3):",
            "",
            *table(["placeholder", "used in", *(f"{s.upper()} values" for s in SPLITS)], rows),
        ]
    else:
        lines += ["The templates have no placeholders.", ""]
    return lines


def _stage_rows(spec: TaskSpec) -> list[list[str]]:
    total = sum(s.weight for s in spec.rubric)
    rows = []
    for i, s in enumerate(spec.rubric):
        rows.append(
            [
                str(i),
                code(s.name),
                num(s.weight),
                f"{100 * s.weight / total:.1f} %",
                f"{s.hold_steps} steps ({num(s.hold_steps / spec.control_hz)} s)",
                "yes" if s.hold_at_end else "no",
                listing(s.after) if s.after else "",
                "yes" if s.credit_initial else "no",
                md(s.subtask),
            ]
        )
    return rows


def _stage(spec: TaskSpec, index: int, stage: StageSpec, notes: CardNotes) -> list[str]:
    lines = [f"### Stage {index}: {code(stage.name)} (weight {num(stage.weight)})", ""]
    after = (
        f" Counts only once {listing(stage.after)} {'is' if len(stage.after) == 1 else 'are'} reached "
        "(or not applicable)."
        if stage.after
        else ""
    )
    end = " Must still hold at the end for success." if stage.hold_at_end else " Need not hold at the end."
    lines += [
        f"Reached when all these hold for {stage.hold_steps} control steps in a row "
        f"({num(stage.hold_steps / spec.control_hz)} s).{after}{end} Oracle subtask: “{md(stage.subtask)}”.",
        "",
    ]
    for cond in stage.conditions:
        lines.append(f"- {code(condition_call(cond))}: {condition_words(cond)}")
    lines.append("")
    note = notes.table(f"rubric[{index}]")
    if note:
        lines += [f"Card note: {md(note)}", ""]
    return lines


def _rubric_section(facts: Facts, notes: CardNotes) -> list[str]:
    spec = facts.spec
    hooks = facts.envs["id"].hooks
    total = sum(s.weight for s in spec.rubric)
    end_stages = [s.name for s in spec.rubric if s.hold_at_end]
    bound = [f"roles {listing(spec.roles)}"] if spec.roles else []
    if hooks.extra_entities:
        bound.append(f"entities {listing(hooks.extra_entities)}")
    if hooks.groups:
        bound.append(
            f"groups {listing(hooks.groups)} (several interchangeable entities; a stage naming an empty "
            "group does not apply this episode)"
        )
    lines = [
        "## 5. Rubric",
        "",
        "The rubric evaluates every stage once per control step. A stage is reached when all its conditions have "
        "held for its hold time in a row, and then stays reached (latches), recording the step. A stage already "
        "true at reset is *not applicable* (nothing was done to earn it) unless it credits the initial state. "
        "**Progress** = (weight of the reached applicable stages) / (weight of the applicable stages), in [0, 1] "
        "and never decreasing (1 when nothing applies). **Success** = every applicable stage reached and every "
        "stage marked *at end* true at the current step; success ends the episode (`terminated`).",
        "",
        *table(
            ["#", "stage", "weight", "share", "hold", "at end", "after", "credits initial state", "oracle subtask"],
            _stage_rows(spec),
        ),
        f"Total weight (every stage applicable): **{num(total)}**. Stages that must hold at the end: "
        f"{listing(end_stages) or 'none'}.",
        "",
        f"**Step limit**: {spec.max_episode_steps} control steps ({num(spec.max_episode_steps / spec.control_hz)} s); "
        "the episode is truncated there and scored with the progress it reached.",
        "",
        f"**Names the conditions use** are bound per episode by the task's hooks: {'; '.join(bound) or 'none'}. "
        "Positions are world-frame metres; anchors are in section 2.",
        "",
    ]
    for i, stage in enumerate(spec.rubric):
        lines += _stage(spec, i, stage, notes)
    if spec.first_touch:
        ft = spec.first_touch
        lines += [
            "### First touch",
            "",
            f'The paper\'s Table 3 measure, in `info["first_touch"]`: of {listing(ft.candidates)}, which the robot '
            f"touched first, and whether it was {code(ft.instructed)}; reported by category "
            f"{code(ft.category) if ft.category else '(none)'}. It scores nothing.",
            "",
        ]
    return lines


def _frames_section(spec: TaskSpec, frames: Sequence[Frame] | None) -> list[str]:
    lines = ["## 6. Example head-camera frames", ""]
    if not frames:
        return lines + ["Not rendered (made with `--no-images`). `wallbench docs TASK --out DIR` renders them.", ""]
    rows = []
    for f in frames:
        axes = ", ".join(f.ood_axes) or "none"
        rows.append(
            [
                f.split.upper(),
                str(f.index),
                str(f.seed),
                f"![{md(spec.id)} {f.split} {f.index}]({f.file})",
                f"“{md(f.instruction)}” (OOD axes: {md(axes)})",
            ]
        )
    return lines + [
        f"The {code(HEAD_CAMERA)} image at reset of public episodes {', '.join(map(str, EXAMPLE_EPISODES))} of each "
        "split, as a policy sees it in the default render preset.",
        "",
        *table(["split", "episode", "seed", "head camera", "instruction"], rows),
    ]


def _scoring_section(spec: TaskSpec) -> list[str]:
    from wallbench.evaluation.records import FAILURE_KINDS, EpisodeRecord

    fields = ", ".join(code(f.name) for f in dataclasses.fields(EpisodeRecord))
    return [
        "## 7. Scoring and records",
        "",
        f"`wallbench eval --policy SPEC --tasks {spec.id} --splits id,ood --episodes N` runs episodes 0 to N−1 of "
        "each split at their public seeds; an episode ends at success, at the step limit or at a failure, and "
        "scores the rubric's progress and success at that point (a failed episode keeps the progress it had "
        f"reached; failure kinds: {', '.join(code(k) for k in FAILURE_KINDS)}). The summary gives per split the "
        "mean progress with a 95 % bootstrap interval and the success rate with a Wilson interval. Each finished "
        f"episode is one record in the results store with the fields {fields}; "
        "`asset_hash` is this card's SHA-256 above. A run's records form a hash chain (each record's hash covers "
        "the previous one's and its own canonical JSON, from a start derived from the run id and configuration); "
        "`wallbench runs verify RUN` recomputes it and names any edited, deleted, inserted or reordered record, "
        "and `wallbench runs show RUN` prints the run's configuration, chain head and summary.",
        "",
    ]


def task_markdown(facts: Facts, frames: Sequence[Frame] | None = None) -> str:
    """The testing document of ``facts.spec`` as Markdown (``frames``: the example frames, or None)."""
    spec = facts.spec
    notes = card_notes(Path(spec.path).read_text(encoding="utf-8"))
    lines = [
        *_header(spec),
        *_task_section(spec, notes),
        *_setup_section(facts, notes),
        *_initial_section(facts, notes),
        *_instruction_section(facts),
        *_rubric_section(facts, notes),
        *_frames_section(spec, frames),
        *_scoring_section(spec),
    ]
    return "\n".join(lines).rstrip() + "\n"


def index_markdown(specs: Sequence[TaskSpec]) -> str:
    rows = [
        [
            f"[{md(s.id)}]({s.id}.md)",
            code(s.gym_id),
            code(s.paper_task),
            str(s.version),
            str(len(s.rubric)),
            num(sum(st.weight for st in s.rubric)),
            listing(s.ood_axes),
            str(s.max_episode_steps),
            "yes" if s.zero_shot else "no",
        ]
        for s in sorted(specs, key=lambda s: s.id)
    ]
    return (
        "\n".join(
            [
                "# wallbench testing documents",
                "",
                "One document per task, generated by `wallbench docs` from its card and the engine: set-up, initial "
                "states per split and OOD axis, instructions, rubric, example frames, scoring.",
                "",
                *table(
                    [
                        "task",
                        "gym id",
                        "paper task",
                        "version",
                        "stages",
                        "total weight",
                        "OOD axes",
                        "step limit",
                        "zero-shot",
                    ],
                    rows,
                ),
            ]
        ).rstrip()
        + "\n"
    )


# ============================================================================ Markdown -> HTML
_INLINE = re.compile(
    r"\\(?P<esc>[\\`*_\[\]<>|#!(){}.+-])"
    r"|`(?P<code>[^`]+)`"
    r"|!\[(?P<alt>(?:\\.|[^\]\\])*)\]\((?P<src>[^)\s]+)\)"
    r"|\[(?P<text>(?:\\.|[^\]\\])+)\]\((?P<href>[^)\s]+)\)"
    r"|\*\*(?P<bold>.+?)\*\*"
    r"|\*(?P<em>[^*\s](?:[^*]*[^*\s])?)\*"
)
_UNESCAPE = re.compile(r"\\([\\`*_\[\]<>|#!(){}.+-])")
_CELL_SPLIT = re.compile(r"(?<!\\)\|")


def _image_src(src: str, image_dir: Path | None) -> str:
    if image_dir is not None and "/" not in src and src.endswith(".png") and (image_dir / src).is_file():
        return "data:image/png;base64," + base64.b64encode((image_dir / src).read_bytes()).decode("ascii")
    return src


def inline_html(text: str, image_dir: Path | None = None) -> str:
    """One line of the Markdown subset as HTML: backslash escapes, `code`, images, links (a relative
    ``.md`` link becomes ``.html``), **bold**, *emphasis*; all other text escaped with :func:`html.escape`."""
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos : m.start()]))
        pos = m.end()
        if m.group("esc") is not None:
            out.append(html.escape(m.group("esc")))
        elif m.group("code") is not None:
            out.append(f"<code>{html.escape(m.group('code'))}</code>")
        elif m.group("src") is not None:
            alt = _UNESCAPE.sub(r"\1", m.group("alt"))
            src = _image_src(m.group("src"), image_dir)
            out.append(f'<img src="{html.escape(src)}" alt="{html.escape(alt)}">')
        elif m.group("href") is not None:
            href = m.group("href")
            if "://" not in href and href.endswith(".md"):
                href = href[:-3] + ".html"
            out.append(f'<a href="{html.escape(href)}">{inline_html(m.group("text"), image_dir)}</a>')
        elif m.group("bold") is not None:
            out.append(f"<strong>{inline_html(m.group('bold'), image_dir)}</strong>")
        else:
            out.append(f"<em>{inline_html(m.group('em'), image_dir)}</em>")
    out.append(html.escape(text[pos:]))
    return "".join(out)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", _UNESCAPE.sub(r"\1", text).lower()).strip("-")


_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.5rem 0 1rem; font-size: 0.9rem; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.5rem; vertical-align: top; text-align: left; }
th { background: #eee; }
code { background: #f3f3f3; padding: 0 0.2rem; }
pre { background: #f3f3f3; padding: 0.5rem; overflow-x: auto; }
img { max-width: 256px; }
"""


def markdown_to_html(text: str, title: str = "", image_dir: Path | None = None) -> str:
    """A self-contained HTML page from the Markdown subset the documents use: ``#`` headings,
    paragraphs, ``- `` lists, pipe tables, fenced code blocks, and :func:`inline_html`'s inline
    markup. Every text is escaped; PNG images found in ``image_dir`` are inlined (base64)."""
    body: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
        elif line.startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            body.append("<pre><code>" + html.escape("\n".join(lines[i + 1 : j])) + "</code></pre>")
            i = j + 1
        elif m := re.match(r"(#{1,6}) (.*)", line):
            level, content = len(m.group(1)), m.group(2)
            body.append(f'<h{level} id="{_slug(content)}">{inline_html(content, image_dir)}</h{level}>')
            i += 1
        elif line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append([c.strip() for c in _CELL_SPLIT.split(lines[i].strip())[1:-1]])
                i += 1
            header, rest = rows[0], [r for r in rows[1:] if not all(re.fullmatch(r":?-+:?", c) for c in r)]
            out = ["<table>", "<tr>" + "".join(f"<th>{inline_html(c, image_dir)}</th>" for c in header) + "</tr>"]
            out += ["<tr>" + "".join(f"<td>{inline_html(c, image_dir)}</td>" for c in r) + "</tr>" for r in rest]
            body.append("\n".join(out + ["</table>"]))
        elif line.startswith("- "):
            items = []
            while i < len(lines) and (lines[i].startswith("- ") or (items and lines[i].startswith("  "))):
                if lines[i].startswith("- "):
                    items.append(lines[i][2:])
                else:
                    items[-1] += " " + lines[i].strip()
                i += 1
            body.append("<ul>\n" + "\n".join(f"<li>{inline_html(t, image_dir)}</li>" for t in items) + "\n</ul>")
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not re.match(r"(#{1,6} |\||- |```)", lines[i]):
                para.append(lines[i].strip())
                i += 1
            body.append(f"<p>{inline_html(' '.join(para), image_dir)}</p>")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


# ============================================================================ writing
def resolve_tasks(task: str) -> list[TaskSpec]:
    """``all`` (every task of the registry) or one task as :func:`load_task` takes it (an id, or
    a card's path); an unknown id raises :class:`~wallbench.errors.UnknownTaskError` listing the tasks."""
    if task == "all":
        from wallbench.registry import task_table

        return [load_task(row["task"]) for row in task_table()]
    return [load_task(task)]


def write_docs(tasks: Sequence[str | TaskSpec], out: Path, image_size: int = 256, images: bool = True) -> list[Path]:
    """Write each task's document (``.md``, ``.html``, and with ``images`` its frames) into ``out``,
    then the index of every task document there. Returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    specs = [t if isinstance(t, TaskSpec) else load_task(t) for t in tasks]
    for spec in specs:
        frames = render_frames(spec, out, image_size) if images else None
        facts = Facts.gather(spec)
        try:
            text = task_markdown(facts, frames)
        finally:
            facts.close()
        written += [out / f.file for f in frames or ()]
        md_path, html_path = out / f"{spec.id}.md", out / f"{spec.id}.html"
        md_path.write_text(text, encoding="utf-8")
        html_path.write_text(markdown_to_html(text, f"{spec.id}: testing document", out), encoding="utf-8")
        written += [md_path, html_path]
    known = {s.id: s for s in specs}
    for task_id in card_paths():
        if task_id not in known and (out / f"{task_id}.md").is_file():
            known[task_id] = load_task(task_id)
    index = index_markdown(list(known.values()))
    (out / "index.md").write_text(index, encoding="utf-8")
    (out / "index.html").write_text(markdown_to_html(index, "wallbench testing documents", out), encoding="utf-8")
    return written + [out / "index.md", out / "index.html"]
