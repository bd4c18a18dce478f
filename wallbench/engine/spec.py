"""Task cards (TOML) loaded into frozen, validated :class:`TaskSpec` values.

A card is data: scene contents, the object pool, the factorised variant axes with their ID and
OOD values, instruction templates, rubric stages and limits. Code that data cannot express
lives in the card's ``hooks`` module (initial-state sampling and the scripted expert).
See ``tasks/README.md`` for the card format.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import math
import os
import re
import string
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wallbench.engine.cardio import (
    FINITE,
    NON_NEGATIVE,
    POSITIVE,
    UNIT,
    Bound,
    TableReader,
    check_finite,
    check_number,
    check_numbers,
    check_range,
    dataclass_from_table,
    freeze,
    load_toml,
)
from wallbench.errors import CardError, UnknownTaskError

SPLITS: tuple[str, ...] = ("id", "ood")
#: The factorised OOD axes of DESIGN.md. Each is selectable on its own (``ood_axes=``).
AXES: tuple[str, ...] = (
    "objects",
    "colors",
    "textures",
    "styles",
    "lighting",
    "camera",
    "layout",
    "distractors",
    "occlusion",
    "words",
    "instruction",
)
SURFACES: tuple[str, ...] = ("floor", "wall", "table")
#: Characters an instruction may use (the observation space's text charset).
INSTRUCTION_CHARS = frozenset(string.ascii_letters + string.digits + string.punctuation + " ")
#: What a task id may be: it becomes the Gymnasium id ``wallbench/<id>-v<version>``.
TASK_ID = re.compile(r"[A-Za-z0-9_-]+")


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    kind: str
    params: Any
    """The kind's frozen parameter dataclass (see :mod:`wallbench.assets.objects`)."""


@dataclass(frozen=True)
class ConditionSpec:
    predicate: str
    args: Mapping[str, Any]
    negate: bool = False


@dataclass(frozen=True)
class StageSpec:
    name: str
    subtask: str
    """Oracle subtask text of the stage, in the paper's wording style."""
    conditions: tuple[ConditionSpec, ...]
    """All must hold (conjunction)."""
    weight: float = 1.0
    hold_steps: int = 5
    """Control steps the conditions must hold in a row before the stage counts."""
    hold_at_end: bool = False
    """Success also needs this stage's conditions true at the end of the episode."""
    credit_initial: bool = False
    """If False, a stage already true at reset is not applicable and earns no progress."""
    after: tuple[str, ...] = ()
    """Stages that must have been reached before this one can be (an order, e.g. letters of a word)."""


@dataclass(frozen=True)
class FirstTouchSpec:
    """The fine-grained instruction-following measure (the paper's Table 3): of ``candidates``,
    which the robot touched first, and whether it was one of ``instructed``."""

    candidates: tuple[str, ...]
    """Entities or groups the robot might pick from (blocks, objects)."""
    instructed: str
    """The entity or group the instruction (or first subtask) asks for."""
    category: str = ""
    """Reporting category, ``{placeholders}`` filled per episode (e.g. letter or number blocks)."""


@dataclass(frozen=True)
class TableSpec:
    size: tuple[float, float]
    """Top size along world x (depth) and y (width), metres."""
    height: float
    center: tuple[float, float]
    """World xy of the top's centre."""
    thickness: float = 0.04
    style: str = "table"
    """``table`` (a top on four legs) or ``bed`` (a frame, a mattress of ``thickness``, a headboard at +y)."""


@dataclass(frozen=True)
class SceneSpec:
    room_size: tuple[float, float]
    wall_height: float
    table: TableSpec | None
    robot_start: tuple[float, float, float]
    """World x, y (m) and yaw (rad) of the base at reset."""
    anchors: Mapping[str, tuple[float, float]]
    """Named points on the table top, xy relative to the table centre (world axes)."""


@dataclass(frozen=True)
class AxisSpec:
    name: str
    id: Any
    ood: Any | None

    def value(self, ood: bool) -> Any:
        return self.ood if ood and self.ood is not None else self.id

    def every_value(self) -> list[Any]:
        """A list axis's entries over both splits, ID first, without repeats."""
        return list(dict.fromkeys(list(self.id) + list(self.ood or [])))


@dataclass(frozen=True, eq=False)
class TaskSpec:
    id: str
    version: int
    paper_task: str
    summary: str
    description: str
    hooks: str
    max_episode_steps: int
    control_hz: float
    zero_shot: bool
    scene: SceneSpec
    objects: Mapping[str, ObjectSpec]
    axes: Mapping[str, AxisSpec]
    rubric: tuple[StageSpec, ...]
    params: Any
    path: str
    fingerprint: str
    """SHA-256 of the card's bytes: part of every result's asset hash."""
    first_touch: FirstTouchSpec | None = None

    @property
    def gym_id(self) -> str:
        return f"wallbench/{self.id}-v{self.version}"

    @property
    def ood_axes(self) -> tuple[str, ...]:
        """Axes whose OOD value differs from ID: the OOD split varies all of them."""
        return tuple(a for a in AXES if a in self.axes and self.axes[a].ood is not None)

    @property
    def roles(self) -> tuple[str, ...]:
        axis = self.axes.get("objects")
        return tuple(axis.id) if axis else ()

    def role_candidates(self, role: str) -> tuple[str, ...]:
        """Every pool object that may fill ``role`` in either split."""
        return _role_candidates(self.axes["objects"], role)


def _role_candidates(objects: AxisSpec, role: str) -> tuple[str, ...]:
    names = list(objects.id[role]) + list((objects.ood or {}).get(role, ()))
    return tuple(dict.fromkeys(names))


# --------------------------------------------------------------------------- card search path
def shipped_card_dir() -> Path:
    """The cards that ship with wallbench (inside the wheel, or ``tasks/`` of a source checkout)."""
    packaged = Path(__file__).resolve().parent.parent / "cards"
    source = Path(__file__).resolve().parent.parent.parent / "tasks"
    return packaged if packaged.is_dir() else source


def card_dirs() -> list[Path]:
    """Where cards are looked up: ``$WALLBENCH_TASK_PATH`` entries, then the shipped cards."""
    dirs = [Path(p) for p in os.environ.get("WALLBENCH_TASK_PATH", "").split(os.pathsep) if p]
    dirs.append(shipped_card_dir())
    return dirs


@dataclass(frozen=True)
class CardEntry:
    """One card file on the search path, as registration reads it: its ``[task]`` table only."""

    path: Path
    task_id: str | None
    """The task the card defines; for a card that cannot be read, the id its ``[task]`` text seems
    to give (so that loading that task fails with the card's error), or None."""
    version: int | None
    header: Mapping[str, Any] | None
    """The ``[task]`` table plus ``path``, when the card reads and its task id, version and step
    limit are valid; None otherwise."""
    error: CardError | None = None
    """Why the card cannot be registered (it does not read, or its ``[task]`` table is invalid)."""

    @property
    def gym_id(self) -> str | None:
        if self.task_id is None or not TASK_ID.fullmatch(self.task_id) or self.version is None or self.version < 0:
            return None
        return f"wallbench/{self.task_id}-v{self.version}"


def card_entries() -> list[CardEntry]:
    """Every card file on the search path, in search order (``$WALLBENCH_TASK_PATH`` first)."""
    return [_read_entry(path) for directory in card_dirs() for path in sorted(directory.glob("*.toml"))]


def card_index() -> tuple[dict[str, CardEntry], list[CardEntry]]:
    """The card that defines each task id (the first on the search path, readable or not), and
    every card that cannot be registered (to report; a task id such a card defines fails to load
    with the card's error, it does not fall back to a card further down the path)."""
    chosen: dict[str, CardEntry] = {}
    broken: list[CardEntry] = []
    for entry in card_entries():
        if entry.error is not None:
            broken.append(entry)
        if entry.task_id is not None:
            chosen.setdefault(entry.task_id, entry)
    return chosen, broken


def card_paths() -> dict[str, Path]:
    """Task id -> card path for every card on the search path (first one wins)."""
    return {task_id: entry.path for task_id, entry in card_index()[0].items()}


def find_card(task_id: str) -> Path:
    chosen, broken = card_index()
    if task_id not in chosen:
        message = f"unknown task {task_id!r}; known tasks: {', '.join(sorted(chosen))}"
        unnamed = [str(entry.error) for entry in broken if entry.task_id is None]
        if unnamed:
            message += "; cards that cannot be read: " + "; ".join(unnamed)
        raise UnknownTaskError(message)
    return chosen[task_id].path


def _read_entry(path: Path) -> CardEntry:
    try:
        data = load_toml(str(path))
    except CardError as exc:
        return CardEntry(path, *_guess_identity(path), None, exc)
    task = data.get("task")
    try:
        check_finite(task, str(path), "task")
        task_id, version, _ = _read_identity(TableReader(data, str(path), "").table("task"))
    except CardError as exc:
        raw_id, raw_version = (task.get("id"), task.get("version")) if isinstance(task, dict) else (None, None)
        known_version = raw_version if isinstance(raw_version, int) and not isinstance(raw_version, bool) else None
        return CardEntry(path, raw_id if isinstance(raw_id, str) else None, known_version, None, exc)
    return CardEntry(path, task_id, version, {**task, "path": str(path)})


def _guess_identity(path: Path) -> tuple[str | None, int | None]:
    """The task id and version a card that does not parse seems to give in its ``[task]`` table."""
    try:
        text = path.read_bytes().decode("utf-8", errors="replace")
    except OSError:
        return None, None
    table = re.search(r"(?ms)^[ \t]*\[task\][ \t\r]*(?:#[^\n]*)?$(.*?)(?=^[ \t]*\[|\Z)", text)
    if table is None:
        return None, None
    task_id = re.search(r'(?m)^[ \t]*id[ \t]*=[ \t]*"([A-Za-z0-9_-]+)"', table.group(1))
    version = re.search(r"(?m)^[ \t]*version[ \t]*=[ \t]*(\d+)\b", table.group(1))
    return (task_id.group(1) if task_id else None), (int(version.group(1)) if version else None)


def _read_identity(task: TableReader) -> tuple[str, int, int]:
    """A card's task id, version and step limit, validated (registration needs nothing else)."""
    task_id = task.get("id", str)
    if not TASK_ID.fullmatch(task_id):
        raise task.error(
            "id",
            f"must be letters, digits, '_' or '-' (it is part of the Gymnasium id), got {task_id!r}",
        )
    version = task.get("version", int)
    if version < 0:
        raise task.error("version", f"must be an integer >= 0, got {version}")
    max_steps = task.get("max_episode_steps", int)
    if max_steps <= 0:
        raise task.error("max_episode_steps", f"must be positive, got {max_steps}")
    return task_id, version, max_steps


# --------------------------------------------------------------------------- hooks
REQUIRED_HOOKS: tuple[str, ...] = ("sample_episode", "Expert")
"""What every hooks module defines (the protocol: :class:`wallbench.tasks.TaskModule`)."""


class CardHooks:
    """A card's hooks module (``task.hooks``) as the card loader reads it: the optional hooks that
    shape what a card may say, with their defaults. :class:`wallbench.tasks.TaskHooks` adds the
    sampler, the expert and the extra looks; the engine finds the module by name and reads it only
    through these accessors."""

    def __init__(self, module: Any) -> None:
        missing = [name for name in REQUIRED_HOOKS if not hasattr(module, name)]
        if missing:
            raise TypeError(f"module {module.__name__!r} defines no {' and no '.join(missing)}")
        self.module = module

    def _optional(self, name: str, default: Any) -> Any:
        return getattr(self.module, name, default)

    @property
    def params_class(self) -> type | None:
        """``Params``: the frozen dataclass of the card's ``[params]`` (None: the card has none)."""
        return self._optional("Params", None)

    @property
    def extra_entities(self) -> tuple[str, ...]:
        """``EXTRA_ENTITIES``: names bound per episode besides the roles (none by default)."""
        return tuple(self._optional("EXTRA_ENTITIES", ()))

    @property
    def groups(self) -> tuple[str, ...]:
        """``GROUPS``: names of entity groups bound per episode (none by default)."""
        return tuple(self._optional("GROUPS", ()))

    def check_spec(self, spec: TaskSpec) -> None:
        """``check_spec(spec)``: the task's own card validation (none by default)."""
        check = self._optional("check_spec", None)
        if check is not None:
            check(spec)


# --------------------------------------------------------------------------- loading
def load_task(task: str | os.PathLike[str]) -> TaskSpec:
    """Load and validate a card, by task id (``"PickPlaceCup"``) or by file path."""
    path = Path(task) if str(task).endswith(".toml") else find_card(str(task))
    data = load_toml(str(path))
    return parse_card(data, str(path), hashlib.sha256(path.read_bytes()).hexdigest())


def parse_card(data: dict[str, Any], path: str, fingerprint: str = "") -> TaskSpec:
    from wallbench.assets.objects import KINDS
    from wallbench.engine.predicates import PREDICATES

    check_finite(data, path)
    root = TableReader(data, path, "")
    task = root.table("task")
    task_id, version, max_steps = _read_identity(task)
    paper_task = task.get("paper_task", str)
    summary = task.get("summary", str)
    description = task.get("description", str, "")
    hooks = task.get("hooks", str)
    control_hz = task.get("control_hz", float, 20.0)
    zero_shot = task.get("zero_shot", bool, False)
    if (
        not math.isfinite(control_hz)
        or control_hz <= 0
        or (1.0 / control_hz) / 0.002 != round((1.0 / control_hz) / 0.002)
    ):
        raise task.error("control_hz", f"must divide 500 Hz physics evenly (e.g. 10, 20, 25, 50), got {control_hz}")
    task.done()
    try:
        hooks_module = importlib.import_module(hooks)
    except ImportError as exc:
        raise CardError(path, "task.hooks", f"module {hooks!r} cannot be imported: {exc}") from None
    try:
        card_hooks = CardHooks(hooks_module)
    except TypeError as exc:
        raise CardError(path, "task.hooks", str(exc)) from None

    scene = _parse_scene(root.table("scene"))

    pool_reader = root.table("objects")
    pool: dict[str, ObjectSpec] = {}
    for name in pool_reader.data:
        obj = pool_reader.table(name)
        kind = obj.choice("kind", tuple(KINDS))
        params = dataclass_from_table(KINDS[kind].params, _without(obj, "kind"))
        _check_object(path, obj.where, kind, params)
        pool[name] = ObjectSpec(name, kind, params)
    pool_reader.done()
    _check_objects_build(path, pool)

    axes = _parse_axes(root.table("axes"), pool)
    roles = tuple(axes["objects"].id) if "objects" in axes else ()

    params_cls = card_hooks.params_class
    params_reader = root.table("params", {})
    if params_cls is None:
        params_reader.done()
        params = None
    else:
        params = dataclass_from_table(params_cls, params_reader)
        _check_params(path, params)

    stages_data = root.get("rubric", list)
    if not stages_data:
        raise root.error("rubric", "needs at least one stage")
    names_ok = _names_for_predicates(card_hooks, roles, scene, axes, pool)
    stages = []
    seen: set[str] = set()
    for i, stage_data in enumerate(stages_data):
        st = TableReader(stage_data, path, f"rubric[{i}]")
        name = st.get("name", str)
        if name in seen:
            raise st.error("name", f"{name!r} is used by an earlier stage; stage names must be unique")
        seen.add(name)
        cond_list = st.get("conditions", list)
        if not cond_list:
            raise st.error("conditions", "needs at least one condition")
        conditions = []
        for j, cond_data in enumerate(cond_list):
            cr = _with_params(TableReader(cond_data, path, f"rubric[{i}].conditions[{j}]"), params)
            pred_name = cr.choice("predicate", tuple(PREDICATES))
            negate = cr.get("negate", bool, False)
            args = PREDICATES[pred_name].validate(_without(_without(cr, "predicate"), "negate"), names_ok)
            conditions.append(ConditionSpec(pred_name, freeze(args), negate))
        weight = st.get("weight", float, 1.0)
        if weight <= 0:
            raise st.error("weight", f"must be positive, got {weight}")
        hold = st.get("hold_steps", int, 5)
        if hold < 1:
            raise st.error("hold_steps", f"must be at least 1, got {hold}")
        after = st.get("after", list, [])
        for other in after:
            if other not in seen - {name}:
                raise st.error("after", f"names {other!r}, which is no earlier stage; earlier: {sorted(seen - {name})}")
        stage = StageSpec(
            name=name,
            subtask=st.get("subtask", str),
            conditions=tuple(conditions),
            weight=weight,
            hold_steps=hold,
            hold_at_end=st.get("hold_at_end", bool, i == len(stages_data) - 1),
            credit_initial=st.get("credit_initial", bool, False),
            after=tuple(after),
        )
        st.done()
        stages.append(stage)
    first_touch = None
    if root.has("first_touch"):
        ft = root.table("first_touch")
        candidates = ft.get("candidates", list)
        instructed = ft.get("instructed", str)
        for key, values in (("candidates", candidates), ("instructed", [instructed])):
            for v in values:
                if not isinstance(v, str) or v not in names_ok["entities"]:
                    raise ft.error(key, f"names {v!r}; allowed: {', '.join(sorted(names_ok['entities']))}")
        first_touch = FirstTouchSpec(tuple(candidates), instructed, ft.get("category", str, ""))
        ft.done()
    root.done()
    spec = TaskSpec(
        id=task_id,
        version=version,
        paper_task=paper_task,
        summary=summary,
        description=description,
        hooks=hooks,
        max_episode_steps=max_steps,
        control_hz=control_hz,
        zero_shot=zero_shot,
        scene=scene,
        objects=freeze(pool),
        axes=freeze(axes),
        rubric=tuple(stages),
        params=params,
        path=path,
        fingerprint=fingerprint,
        first_touch=first_touch,
    )
    _check_predicate_objects(spec)
    card_hooks.check_spec(spec)
    return spec


def _names_for_predicates(
    hooks: CardHooks, roles: tuple[str, ...], scene: SceneSpec, axes: Mapping[str, AxisSpec], pool: Mapping[str, Any]
) -> dict[str, set[str]]:
    """Per predicate argument kind, the names a card may use: roles and the hooks' per-episode
    entities; groups (``GROUPS``: several interchangeable entities under one name, bound per
    episode) where a list of objects is allowed; anchors and object points where a target is."""
    from wallbench.assets.objects import object_geometry

    entities = set(roles) | set(hooks.extra_entities)
    points: set[str] = set()
    if "objects" in axes:
        for role in roles:
            candidates = _role_candidates(axes["objects"], role)
            common = None
            for obj in candidates:
                names = {k for k, _ in object_geometry(pool[obj]).points}
                common = names if common is None else common & names
            points |= {f"{role}.{p}" for p in common or ()}
    return {
        "entity": entities,
        "entities": entities | set(hooks.groups),
        "target": entities | set(scene.anchors) | points,
    }


def _check_predicate_objects(spec: TaskSpec) -> None:
    """Every object that may fill a role must suit the predicates the rubric applies to it
    (a heading for ``aligned``, an opening for ``inside``...)."""
    from wallbench.assets.objects import object_geometry
    from wallbench.engine.predicates import PREDICATES

    roles = set(spec.roles)
    for i, stage in enumerate(spec.rubric):
        for j, cond in enumerate(stage.conditions):
            for arg, (test, need) in PREDICATES[cond.predicate].needs(cond.args).items():
                names = cond.args[arg] if isinstance(cond.args[arg], tuple) else (cond.args[arg],)
                for role in (n for n in names if n in roles):
                    for obj in spec.role_candidates(role):
                        if not test(object_geometry(spec.objects[obj])):
                            raise CardError(
                                spec.path,
                                f"rubric[{i}].conditions[{j}].{arg}",
                                f"{cond.predicate!r} needs {need}; {obj!r} (a {spec.objects[obj].kind}, "
                                f"candidate for {role!r}) has none",
                            )


PARAMS_REF = "params."
"""A predicate argument written ``"params.NAME"`` takes the value of the card's ``[params]`` NAME."""


def _with_params(reader: TableReader, params: Any) -> TableReader:
    """The condition's table with its ``"params.NAME"`` arguments replaced by those values, so a
    number the sampler and the rubric share is written once in the card."""
    if not isinstance(reader.data, dict):
        return reader
    data = dict(reader.data)
    for key, value in reader.data.items():
        if not (isinstance(value, str) and value.startswith(PARAMS_REF)):
            continue
        name = value[len(PARAMS_REF) :]
        known = [f.name for f in dataclasses.fields(params)] if params is not None else []
        if name not in known:
            raise reader.error(
                key,
                f"refers to [params].{name}, which this card's [params] has not (it has: {', '.join(known) or 'none'})",
            )
        resolved = getattr(params, name)
        data[key] = list(resolved) if isinstance(resolved, tuple) else resolved
    return TableReader(data, reader.path, reader.where)


def _without(reader: TableReader, key: str) -> TableReader:
    reader.get(key, (str, bool, int, float, list, dict), None)
    rest = {k: v for k, v in reader.data.items() if k != key}
    return TableReader(rest, reader.path, reader.where)


def _parse_scene(sc: TableReader) -> SceneSpec:
    room = sc.number_list("room_size", 2, (5.0, 5.0))
    check_numbers(sc.path, sc.key("room_size"), room, POSITIVE, "two finite numbers (m)")
    wall_height = sc.get("wall_height", float, 2.6)
    check_number(sc.path, sc.key("wall_height"), wall_height, POSITIVE, "a finite number (m)")
    table = None
    if sc.has("table"):
        tr = sc.table("table")
        table = TableSpec(
            size=tr.number_list("size", 2),
            height=tr.get("height", float),
            center=tr.number_list("center", 2),
            thickness=tr.get("thickness", float, 0.04),
            style=tr.choice("style", ("table", "bed"), "table"),
        )
        tr.done()
        check_numbers(tr.path, tr.key("size"), table.size, POSITIVE, "two finite numbers (m)")
        for key in ("height", "thickness"):
            check_number(tr.path, tr.key(key), getattr(table, key), POSITIVE, "a finite number (m)")
        if table.thickness >= table.height:
            raise tr.error("thickness", f"must be less than the height ({table.height:g} m), got {table.thickness:g}")
        for axis, name in enumerate("xy"):
            reach = abs(table.center[axis]) + table.size[axis] / 2
            if reach > room[axis] / 2:
                raise tr.error(
                    "center",
                    f"puts the table's {name} edge {reach:g} m from the room's centre, outside the room "
                    f"(room_size {room[axis]:g} m: at most {room[axis] / 2:g})",
                )
    start = sc.table("robot_start", {})
    robot_start = (start.get("x", float, 0.0), start.get("y", float, 0.0), start.get("yaw", float, 0.0))
    for axis, name in enumerate("xy"):
        if not abs(robot_start[axis]) < room[axis] / 2:
            raise start.error(
                name, f"must be inside the room: within +-{room[axis] / 2:g} m, got {robot_start[axis]:g}"
            )
    start.done()
    anchors_reader = sc.table("anchors", {})
    anchors = {name: anchors_reader.number_list(name, 2) for name in list(anchors_reader.data)}
    anchors_reader.done()
    if anchors and table is None:
        raise sc.error("anchors", "are points on the table top; the scene has no [scene.table]")
    sc.done()
    return SceneSpec(
        room_size=room, wall_height=wall_height, table=table, robot_start=robot_start, anchors=freeze(anchors)
    )


def _parse_axes(ax: TableReader, pool: Mapping[str, ObjectSpec]) -> dict[str, AxisSpec]:
    from wallbench.assets.textures import parse_look

    axes: dict[str, AxisSpec] = {}
    for name in list(ax.data):
        if name not in AXES:
            raise ax.error(name, f"is not a variant axis; axes are: {', '.join(AXES)}")
        entry = ax.table(name)
        id_value = entry.get("id", (dict, list))
        ood_value = entry.get("ood", (dict, list), None)
        entry.done()
        if ood_value is not None and type(ood_value) is not type(id_value):
            raise entry.error("ood", "must have the same shape as 'id'")
        for split, value in (("id", id_value), ("ood", ood_value)):
            if value is None:
                continue
            key = f"{entry.where}.{split}"
            if name == "objects":
                _check_roles(ax.path, key, value, pool, id_value)
            elif name == "textures":
                for surface, looks in value.items():
                    if surface not in SURFACES:
                        raise CardError(
                            ax.path, f"{key}.{surface}", f"is not a surface; surfaces: {', '.join(SURFACES)}"
                        )
                    if not isinstance(looks, list) or not looks:
                        raise CardError(ax.path, f"{key}.{surface}", "must be a non-empty list of looks")
                    for look in looks:
                        try:
                            parse_look(look)
                        except ValueError as exc:
                            raise CardError(ax.path, f"{key}.{surface}", str(exc)) from None
            elif name in _AXIS_NUMBERS:
                _check_axis_numbers(ax.path, key, name, value)
            elif name == "layout":
                _check_layout(ax.path, key, value)
            elif name == "instruction":
                if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
                    raise CardError(ax.path, key, "must be a non-empty list of instruction templates (strings)")
                for text in value:
                    bad = sorted({c for c in text if c not in INSTRUCTION_CHARS})
                    if bad or len(text) > 400:
                        raise CardError(
                            ax.path,
                            key,
                            f"template {text!r} must be printable ASCII (no {bad}), at most 400 characters",
                        )
        axes[name] = AxisSpec(name, freeze(id_value), freeze(ood_value))
    ax.done()
    return axes


def _check_roles(path: str, key: str, value: Any, pool: Mapping[str, ObjectSpec], id_value: Any) -> None:
    if not isinstance(value, dict) or not value:
        raise CardError(path, key, "must map each role to a list of pool objects")
    if set(value) != set(id_value):
        raise CardError(path, key, f"must name the same roles as 'id': {', '.join(sorted(id_value))}")
    for role, names in value.items():
        if not isinstance(names, list) or not names:
            raise CardError(path, f"{key}.{role}", "must be a non-empty list of pool objects")
        for obj in names:
            if obj not in pool:
                raise CardError(
                    path,
                    f"{key}.{role}",
                    f"unknown object {obj!r}; the card's [objects] are: {', '.join(sorted(pool))}",
                )


# --------------------------------------------------------------------------- numbers
#: The numeric axes' keys: (``"range"`` for a [lo, hi] pair or ``"number"``, what the values must be).
_AXIS_NUMBERS: dict[str, dict[str, tuple[str, Bound]]] = {
    "lighting": {
        "intensity": ("range", NON_NEGATIVE),
        "azimuth_deg": ("range", FINITE),
        "elevation_deg": ("range", Bound(0.0, 90.0)),
        "tint": ("number", UNIT),
    },
    "camera": {"pos_jitter": ("number", NON_NEGATIVE), "rot_jitter_deg": ("number", Bound(0.0, 180.0))},
}


def _check_axis_numbers(path: str, key: str, axis: str, value: Any) -> None:
    schema = _AXIS_NUMBERS[axis]
    if not isinstance(value, dict):
        raise CardError(path, key, f"must be a table of {', '.join(schema)}")
    for name, v in value.items():
        if name not in schema:
            raise CardError(path, f"{key}.{name}", f"is not a known key here; allowed: {', '.join(schema)}")
        shape, bound = schema[name]
        if shape == "range":
            check_range(path, f"{key}.{name}", v, bound)
        else:
            check_number(path, f"{key}.{name}", v, bound)


def _check_layout(path: str, key: str, value: Any) -> None:
    """The ``layout`` axis is the hooks' to read; what its keys' names promise holds here: a pair of
    numbers under ``x``, ``y``, ``*_x`` or ``*_y`` is a [lo, hi] range (longer lists are rows of
    slots, other pairs points), and ``*jitter``, ``*gap`` and ``*yaw_deg`` (a limit, +-) are >= 0."""
    if not isinstance(value, dict):
        return
    for name, v in value.items():
        where = f"{key}.{name}"
        pair = isinstance(v, list) and len(v) == 2 and all(type(x) in (int, float) for x in v)
        if pair and (name in ("x", "y") or name.endswith(("_x", "_y"))):
            check_range(path, where, v, what="numbers (m)")
        elif name.endswith(("jitter", "gap", "yaw_deg")) and not isinstance(v, list):
            check_number(path, where, v, NON_NEGATIVE)


#: Object parameters (``wallbench/assets/objects/``) by name: sizes (m) and masses (kg) are > 0,
#: friction, joint stiffness and damping >= 0; a field ending in ``rgba`` is a colour.
_OBJECT_BOUNDS: dict[str, Bound] = {
    **dict.fromkeys(
        (
            "radius",
            "height",
            "size",
            "length",
            "width",
            "thickness",
            "depth",
            "pitch",
            "mark_size",
            "segment_length",
            "wall",
            "floor",
            "rim_height",
            "rim_thickness",
            "handle_reach",
            "mass",
        ),
        POSITIVE,
    ),
    **dict.fromkeys(("friction", "stiffness", "damping", "fold_hold"), NON_NEGATIVE),
    "segments": Bound(1),
    "slots": Bound(1),
}
_KIND_BOUNDS: dict[tuple[str, str], Bound] = {
    ("fruit", "length"): NON_NEGATIVE,  # a round fruit has none (0); the long shapes check theirs
    ("mesh", "mass"): NON_NEGATIVE,  # 0: the model's own mass
    ("mesh", "size"): NON_NEGATIVE,  # zeros: the model's own size
    ("bowl", "segments"): Bound(3),  # a ring of wall segments
    ("rimmed_plate", "segments"): Bound(3),
}
#: Fields of an object kind that must be less than another (what is left would be no object).
_OBJECT_LESS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "bowl": (("wall", "radius", "the wall must leave an inside"),),
    "rimmed_plate": (
        ("rim_thickness", "radius", "the rim must leave a floor"),
        ("floor", "rim_height", "the rim must stand above the floor"),
    ),
}


def object_bound(kind: str, field: str) -> Bound | None:
    """What a numeric parameter of an object kind must be (None: no rule, only finite)."""
    if field.endswith("rgba"):
        return UNIT
    return _KIND_BOUNDS.get((kind, field), _OBJECT_BOUNDS.get(field))


def _check_object(path: str, where: str, kind: str, params: Any) -> None:
    from wallbench.assets.textures import parse_look

    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if f.name == "look" and isinstance(value, str):
            try:
                parse_look(value)
            except ValueError as exc:
                raise CardError(path, f"{where}.look", str(exc)) from None
        bound = object_bound(kind, f.name)
        if bound is None or isinstance(value, (str, bool)):
            continue
        key = f"{where}.{f.name}"
        if f.name.endswith("rgba"):
            check_numbers(path, key, value, UNIT, "four numbers (red, green, blue, alpha)")
        elif isinstance(value, tuple):
            check_numbers(path, key, value, bound, "finite numbers")
        elif isinstance(value, int):
            if value < bound.low:
                raise CardError(path, key, f"must be an integer >= {bound.low:g}, got {value}")
        else:
            check_number(path, key, value, bound)
    for small, large, why in _OBJECT_LESS.get(kind, ()):
        if getattr(params, small) >= getattr(params, large):
            raise CardError(
                path,
                f"{where}.{small}",
                f"must be less than {large} ({getattr(params, large):g}): {why}; got {getattr(params, small):g}",
            )
    if kind == "container" and 2 * params.wall >= min(params.size):
        raise CardError(
            path,
            f"{where}.wall",
            f"must be less than half the size {list(params.size)}, so that the walls leave an opening",
        )


def _check_objects_build(path: str, pool: Mapping[str, ObjectSpec]) -> None:
    """Every pool object builds into a model MuJoCo compiles (sizes the builders derive stay positive)."""
    import mujoco

    from wallbench.assets.objects import KINDS, _NoMaterials

    for name, obj in pool.items():
        scratch = mujoco.MjSpec()
        body = scratch.worldbody.add_body(name="scratch")
        if KINDS[obj.kind].free:
            body.add_freejoint()
        try:
            KINDS[obj.kind].build(_NoMaterials(scratch), body, obj.name, obj.params)
            scratch.compile()
        except ValueError as exc:
            problem = " ".join(str(exc).replace("Error: ", "").split())
            raise CardError(path, f"objects.{name}", f"does not build: {problem}") from None


def _param_rule(field: dataclasses.Field, value: Any) -> tuple[str, Bound] | None:
    """The rule for a hooks ``Params`` field: ``field.metadata["check"]`` (``"probability"``,
    ``"range"``, ``"positive"``, ``"non_negative"`` or ``"finite"``) if given, else from its name and
    value: ``p_*`` is a probability, a pair of numbers a [lo, hi] range, ``*gap`` and ``*jitter``
    are >= 0. Returns (``"range"`` or ``"number"``, bound), or None for a value that is no number."""
    named = {
        "probability": ("number", UNIT),
        "range": ("range", FINITE),
        "positive": ("number", POSITIVE),
        "non_negative": ("number", NON_NEGATIVE),
        "finite": ("number", FINITE),
    }
    if "check" in field.metadata:
        return named[field.metadata["check"]]
    if isinstance(value, bool) or not isinstance(value, (int, float, tuple)):
        return None
    if isinstance(value, tuple):
        pair = len(value) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        return ("range", FINITE) if pair else None
    if field.name.startswith("p_"):
        return named["probability"]
    if field.name.endswith(("gap", "jitter")):
        return named["non_negative"]
    return named["finite"]


def _check_params(path: str, params: Any) -> None:
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        rule = _param_rule(f, value)
        if rule is None:
            continue
        shape, bound = rule
        if shape == "range":
            check_range(path, f"params.{f.name}", value, bound)
        elif bound is UNIT:
            check_number(path, f"params.{f.name}", value, UNIT, "a probability: a number")
        else:
            check_number(path, f"params.{f.name}", value, bound)
