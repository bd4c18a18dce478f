"""Task cards (TOML) loaded into frozen, validated :class:`TaskSpec` values.

A card is data: scene contents, the object pool, the factorised variant axes with their ID and
OOD values, instruction templates, rubric stages and limits. Code that data cannot express
lives in the card's ``hooks`` module (initial-state sampling and the scripted expert).
See ``tasks/README.md`` for the card format.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import string
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wallbench.engine.cardio import TableReader, dataclass_from_table, freeze, load_toml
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


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    kind: str
    params: Any
    """The kind's frozen parameter dataclass (see :mod:`wallbench.sim.objects`)."""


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
def card_dirs() -> list[Path]:
    """Where cards are looked up: ``$WALLBENCH_TASK_PATH`` entries, then the shipped cards."""
    dirs = [Path(p) for p in os.environ.get("WALLBENCH_TASK_PATH", "").split(os.pathsep) if p]
    packaged = Path(__file__).resolve().parent.parent / "cards"
    source = Path(__file__).resolve().parent.parent.parent / "tasks"
    dirs.append(packaged if packaged.is_dir() else source)
    return dirs


def card_paths() -> dict[str, Path]:
    """Task id -> card path for every card on the search path (first one wins)."""
    found: dict[str, Path] = {}
    for directory in card_dirs():
        for path in sorted(directory.glob("*.toml")):
            header = load_toml(str(path)).get("task", {})
            task_id = header.get("id") if isinstance(header, dict) else None
            if not isinstance(task_id, str):
                raise CardError(str(path), "task.id", "is required (a string)")
            found.setdefault(task_id, path)
    return found


def card_headers() -> list[dict[str, Any]]:
    """The ``[task]`` table of every card, cheap enough for import-time registration."""
    headers = []
    for path in card_paths().values():
        header = dict(load_toml(str(path))["task"])
        header["path"] = str(path)
        headers.append(header)
    return headers


def find_card(task_id: str) -> Path:
    paths = card_paths()
    if task_id not in paths:
        raise UnknownTaskError(f"unknown task {task_id!r}; known tasks: {', '.join(sorted(paths))}")
    return paths[task_id]


# --------------------------------------------------------------------------- loading
def load_task(task: str | os.PathLike[str]) -> TaskSpec:
    """Load and validate a card, by task id (``"PickPlaceCup"``) or by file path."""
    path = Path(task) if str(task).endswith(".toml") else find_card(str(task))
    data = load_toml(str(path))
    return parse_card(data, str(path), hashlib.sha256(path.read_bytes()).hexdigest())


def parse_card(data: dict[str, Any], path: str, fingerprint: str = "") -> TaskSpec:
    from wallbench.engine import predicates
    from wallbench.sim import objects as object_kinds

    root = TableReader(data, path, "")
    task = root.table("task")
    task_id = task.get("id", str)
    version = task.get("version", int)
    paper_task = task.get("paper_task", str)
    summary = task.get("summary", str)
    description = task.get("description", str, "")
    hooks = task.get("hooks", str)
    max_steps = task.get("max_episode_steps", int)
    control_hz = task.get("control_hz", float, 20.0)
    zero_shot = task.get("zero_shot", bool, False)
    if max_steps <= 0:
        raise task.error("max_episode_steps", f"must be positive, got {max_steps}")
    if control_hz <= 0 or (1.0 / control_hz) / 0.002 != round((1.0 / control_hz) / 0.002):
        raise task.error("control_hz", f"must divide 500 Hz physics evenly (e.g. 10, 20, 25, 50), got {control_hz}")
    task.done()
    try:
        hooks_module = importlib.import_module(hooks)
    except ImportError as exc:
        raise CardError(path, "task.hooks", f"module {hooks!r} cannot be imported: {exc}") from None

    scene = _parse_scene(root.table("scene"))

    pool_reader = root.table("objects")
    pool: dict[str, ObjectSpec] = {}
    for name in pool_reader.data:
        obj = pool_reader.table(name)
        kind = obj.choice("kind", tuple(object_kinds.KINDS))
        params = dataclass_from_table(object_kinds.KINDS[kind].params, _without(obj, "kind"))
        pool[name] = ObjectSpec(name, kind, params)
    pool_reader.done()

    axes = _parse_axes(root.table("axes"), pool)
    roles = tuple(axes["objects"].id) if "objects" in axes else ()

    params_cls = getattr(hooks_module, "Params", None)
    params_reader = root.table("params", {})
    if params_cls is None:
        params_reader.done()
        params = None
    else:
        params = dataclass_from_table(params_cls, params_reader)

    stages_data = root.get("rubric", list)
    if not stages_data:
        raise root.error("rubric", "needs at least one stage")
    names_ok = _names_for_predicates(hooks_module, roles, scene, axes, pool)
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
            cr = TableReader(cond_data, path, f"rubric[{i}].conditions[{j}]")
            pred_name = cr.choice("predicate", tuple(predicates.PREDICATES))
            negate = cr.get("negate", bool, False)
            args = predicates.PREDICATES[pred_name].validate(_without(_without(cr, "predicate"), "negate"), names_ok)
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
    check = getattr(hooks_module, "check_spec", None)
    if check is not None:
        check(spec)
    return spec


def _names_for_predicates(
    hooks_module: Any, roles: tuple[str, ...], scene: SceneSpec, axes: Mapping[str, AxisSpec], pool: Mapping[str, Any]
) -> dict[str, set[str]]:
    """Per predicate argument kind, the names a card may use: roles and the hooks' per-episode
    entities; groups (``GROUPS``: several interchangeable entities under one name, bound per
    episode) where a list of objects is allowed; anchors and object points where a target is."""
    from wallbench.sim.objects import object_geometry

    entities = set(roles) | set(getattr(hooks_module, "EXTRA_ENTITIES", ()))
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
        "entities": entities | set(getattr(hooks_module, "GROUPS", ())),
        "target": entities | set(scene.anchors) | points,
    }


def _check_predicate_objects(spec: TaskSpec) -> None:
    """Every object that may fill a role must suit the predicates the rubric applies to it
    (a heading for ``aligned``, an opening for ``inside``...)."""
    from wallbench.engine import predicates
    from wallbench.sim.objects import object_geometry

    roles = set(spec.roles)
    for i, stage in enumerate(spec.rubric):
        for j, cond in enumerate(stage.conditions):
            for arg, (test, need) in predicates.PREDICATES[cond.predicate].needs(cond.args).items():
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


def _without(reader: TableReader, key: str) -> TableReader:
    reader.get(key, (str, bool, int, float, list, dict), None)
    rest = {k: v for k, v in reader.data.items() if k != key}
    return TableReader(rest, reader.path, reader.where)


def _parse_scene(sc: TableReader) -> SceneSpec:
    room = sc.number_list("room_size", 2, (5.0, 5.0))
    wall_height = sc.get("wall_height", float, 2.6)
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
    start = sc.table("robot_start", {})
    robot_start = (start.get("x", float, 0.0), start.get("y", float, 0.0), start.get("yaw", float, 0.0))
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
    from wallbench.sim.textures import parse_look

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
