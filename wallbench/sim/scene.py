"""Scene builder: room, furniture, the robot and a task's object pool, compiled with ``MjSpec``.

One model is compiled per task (and embodiment) and cached per process. It holds the union of
everything either split may show: every pool object (unused ones wait outside the room, asleep),
and a material for every look a surface may take. An episode is then applied by writing state
(poses) and a few model fields (materials, lights, camera jitter), never by recompiling.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from wallbench.assets.geoms import WORLD_COLLISION
from wallbench.assets.objects import KINDS, Geometry, MeshAssets
from wallbench.assets.textures import DEFAULT_LOOKS, parse_look
from wallbench.embodiment.base import Embodiment
from wallbench.embodiment.mjcf import quiet_empty_prefix
from wallbench.engine.spec import SURFACES, TaskSpec

PHYSICS_TIMESTEP = 0.002  # s; grasps hold reliably at 2 ms with the solver settings below
SURFACE_REPEAT = {"floor": (6.0, 6.0), "wall": (3.0, 1.5), "table": (1.0, 1.0)}
"""Texture repeats per surface (a table top shows its texture once)."""
PARK_X_OFFSET = 3.0  # parked objects wait this far beyond the room's +x wall

# Light budget. MuJoCo's classic renderer is OpenGL fixed-function lighting: per fragment, the lit
# colour (material rgba x the sum of every enabled light's ambient + diffuse + specular term) is
# clamped to 1 *before* it is multiplied by the texture (GL_MODULATE; textured materials are
# white). With shadows off (the ``fast`` preset) all lights shade in one pass, so a sum above 1
# is cut off and the lighting axis' intensity, colour and direction vanish on textured surfaces;
# with shadows on, the shadow-casting key light is added in a separate blended pass with its own
# clamp, which hid the problem in ``quality``. So the lights are scaled to sum to about 0.9 on an
# upward-facing surface under ID light, leaving headroom; almost all of the light follows the
# episode's lighting (the headlight, fixed, is small) and both presets shade alike.
HEADLIGHT_AMBIENT = 0.05
HEADLIGHT_DIFFUSE = 0.12
KEY_GAIN = 0.5
"""Key light diffuse = this x the episode's ``key_diffuse`` (which is 0.85 x intensity x tint)."""
FILL_GAIN = 1.0
"""Fill light diffuse = this x the episode's ``fill_diffuse`` (0.35 x intensity x tint)."""
FILL_AMBIENT = 0.8
"""Ambient (sky and bounce) light = this x the episode's ``fill_diffuse``: it follows the
sampled intensity and tint. It sits on the fill light, which casts no shadow, so both presets
draw it in their main pass."""


@dataclass
class ObjectHandle:
    """Indices of one pool object in the compiled model."""

    name: str
    kind: str
    geometry: Geometry
    body_id: int
    geom_ids: NDArray[np.int32]
    body_ids: NDArray[np.int32] = field(default_factory=lambda: np.zeros(0, np.int32))
    """The object's body and, for articulated objects, every body below it."""
    qpos_adr: int = -1
    """Start of the freejoint's 7 qpos (pos, quat), or -1 for mocap objects."""
    dof_adr: int = -1
    mocap_id: int = -1
    park_pos: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))


@dataclass
class LookSlot:
    """Geoms whose material is chosen per episode, and the material id of each allowed look."""

    geom_ids: NDArray[np.int32]
    materials: dict[str, int]


@dataclass
class SceneLayout:
    """Names and indices of the compiled scene, shared by every env of the task in a process."""

    objects: dict[str, ObjectHandle]
    slots: dict[str, LookSlot]
    table_top_z: float
    light_ids: tuple[int, int]
    head_camera_id: int
    overview_camera_id: int


class _Materials(MeshAssets):
    """Creates one texture + material per look, and one mesh asset per mesh file, once."""

    def __init__(self, spec: mujoco.MjSpec) -> None:
        super().__init__(spec)
        self.names: dict[tuple[str, tuple[float, float]], str] = {}
        self.mesh_materials: dict[tuple[str, tuple[float, ...]], str] = {}

    def material(self, look: str, repeat: tuple[float, float] = (1.0, 1.0)) -> str:
        key = (look, repeat)
        if key in self.names:
            return self.names[key]
        parsed = parse_look(look)
        name = f"mat{len(self.names)}_{look.replace(':', '_').replace(',', '_')}"
        mat = self.spec.add_material(name=name, rgba=list(parsed.rgba), specular=0.15, shininess=0.2)
        if parsed.image is not None:
            height, width = parsed.image.shape[:2]
            tex = self.spec.add_texture(
                name=f"tex_{name}", type=mujoco.mjtTexture.mjTEXTURE_2D, width=width, height=height, nchannel=3
            )
            tex.data = parsed.image.tobytes()
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"tex_{name}"
            mat.texrepeat = list(repeat)
            mat.texuniform = repeat != (1.0, 1.0)
        self.names[key] = name
        return name

    def mesh_material(self, texture: Path | None, rgba: tuple[float, float, float, float]) -> str:
        key = (str(texture), tuple(rgba))
        if key not in self.mesh_materials:
            name = f"meshmat{len(self.mesh_materials)}"
            mat = self.spec.add_material(name=name, rgba=list(rgba), specular=0.2, shininess=0.3)
            if texture is not None:
                self.spec.add_texture(name=f"tex_{name}", type=mujoco.mjtTexture.mjTEXTURE_2D, file=str(texture))
                mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = f"tex_{name}"
                mat.rgba = [1.0, 1.0, 1.0, rgba[3]]  # the texture carries the colour
            self.mesh_materials[key] = name
        return self.mesh_materials[key]


def surface_looks(spec: TaskSpec) -> dict[str, list[str]]:
    """Every look each surface may take, over both splits (the first is the ID default)."""
    looks = {s: [DEFAULT_LOOKS[s]] for s in SURFACES}
    axis = spec.axes.get("textures")
    if axis is not None:
        for value in (axis.id, axis.ood):
            for surface, entries in (value or {}).items():
                looks[surface].extend(entries)
    return {s: list(dict.fromkeys(v)) for s, v in looks.items()}


@dataclass
class BuiltScene:
    """An uncompiled scene and what the builder recorded about it."""

    spec: mujoco.MjSpec
    materials: _Materials
    geometry: dict[str, Geometry]
    surface_looks: dict[str, list[str]]
    extra_looks: dict[str, list[str]]


def build_spec(task: TaskSpec, embodiment: Embodiment, extra_looks: dict[str, list[str]]) -> BuiltScene:
    spec = mujoco.MjSpec()
    spec.compiler.degree = False  # all angles in radians
    spec.modelname = f"wallbench_{task.id}_v{task.version}"
    opt = spec.option
    opt.timestep = PHYSICS_TIMESTEP
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 10.0
    opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    spec.stat.extent = 2.0
    spec.stat.center = [0.5, 0.0, 0.8]
    spec.visual.map.znear = 0.002  # relative to extent: 4 mm, so wrist cameras do not clip the fingers
    spec.visual.headlight.ambient = [HEADLIGHT_AMBIENT] * 3
    spec.visual.headlight.diffuse = [HEADLIGHT_DIFFUSE] * 3
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    spec.visual.quality.shadowsize = 2048
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    mats = _Materials(spec)
    world = spec.worldbody
    surface = surface_looks(task)

    room_x, room_y = task.scene.room_size
    floor = world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[room_x / 2, room_y / 2, 0.05],
        material=mats.material(surface["floor"][0], SURFACE_REPEAT["floor"]),
    )
    floor.contype, floor.conaffinity = WORLD_COLLISION
    h = task.scene.wall_height
    for name, (pos, half) in _walls(room_x, room_y).items():
        wall = world.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half[0], half[1], h / 2],
            pos=[pos[0], pos[1], h / 2],
            material=mats.material(surface["wall"][0], SURFACE_REPEAT["wall"]),
        )
        wall.contype, wall.conaffinity = WORLD_COLLISION

    if task.scene.table is not None:
        _add_table(world, task.scene.table, mats.material(surface["table"][0], SURFACE_REPEAT["table"]))

    world.add_light(
        name="key_light",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        castshadow=True,
        dir=[0.3, 0.2, -1.0],
        pos=[0, 0, 3],
        diffuse=[KEY_GAIN * 0.7] * 3,  # direction and diffuse are rewritten per episode (Simulation.apply)
        specular=[0.1, 0.1, 0.1],
        ambient=[0, 0, 0],
    )
    world.add_light(
        name="fill_light",  # from the robot's side, where the key light comes from the far side
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        castshadow=False,
        dir=[0.5, -0.3, -0.6],
        pos=[0, 0, 3],
        diffuse=[FILL_GAIN * 0.3] * 3,
        specular=[0, 0, 0],
        ambient=[FILL_AMBIENT * 0.3] * 3,
    )
    t = task.scene.table
    _add_overview_camera(world, (t.center[0] - 0.1, t.center[1], t.height) if t else (0.5, 0.0, 0.6))

    embodiment.add_to(spec)

    geometry: dict[str, Geometry] = {}
    for i, (name, obj) in enumerate(task.objects.items()):
        kind = KINDS[obj.kind]
        park = _park_position(task, i)
        if kind.free:
            body = world.add_body(name=name, pos=list(park))
            body.add_freejoint(name=f"{name}_joint")
        else:
            body = world.add_body(name=name, pos=list(park), mocap=True)
        geometry[name] = kind.build(mats, body, name, obj.params)
        for look in extra_looks.get(name, []):
            mats.material(look)

    for s in SURFACES:
        for look in surface[s]:
            mats.material(look, SURFACE_REPEAT[s])
    return BuiltScene(spec, mats, geometry, surface, extra_looks)


def _add_table(world: mujoco.MjsBody, t, material: str) -> None:
    """The work surface: a table (top on legs) or a bed (frame, mattress, headboard at +y).
    Its top geom is named ``table_top`` either way, the surface whose look an episode picks."""
    table = world.add_body(name="table", pos=[t.center[0], t.center[1], 0.0])

    def box(name: str, half, pos, **kwargs) -> None:
        geom = table.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=list(half), pos=list(pos), **kwargs)
        geom.contype, geom.conaffinity = WORLD_COLLISION

    hx, hy = t.size[0] / 2, t.size[1] / 2
    box(
        "table_top",
        (hx, hy, t.thickness / 2),
        (0, 0, t.height - t.thickness / 2),
        material=material,
        friction=[0.7, 0.005, 0.0001],
    )
    frame = [0.25, 0.2, 0.16, 1]
    if t.style == "bed":
        base_h = (t.height - t.thickness) / 2
        box("bed_frame", (hx + 0.02, hy + 0.02, base_h), (0, 0, base_h), rgba=frame)
        top = t.height + 0.24  # a low headboard: a hand carrying laundry passes over it
        box("bed_headboard", (hx + 0.02, 0.025, top / 2), (0, hy + 0.045, top / 2), rgba=frame)
        return
    leg_h = (t.height - t.thickness) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        box(f"table_leg{i}", (0.025, 0.025, leg_h), (sx * (hx - 0.05), sy * (hy - 0.05), leg_h), rgba=frame)


def _walls(room_x: float, room_y: float) -> dict[str, tuple[tuple[float, float], tuple[float, float]]]:
    return {
        "wall_north": ((room_x / 2 + 0.05, 0), (0.05, room_y / 2 + 0.1)),
        "wall_south": ((-room_x / 2 - 0.05, 0), (0.05, room_y / 2 + 0.1)),
        "wall_east": ((0, -room_y / 2 - 0.05), (room_x / 2 + 0.1, 0.05)),
        "wall_west": ((0, room_y / 2 + 0.05), (room_x / 2 + 0.1, 0.05)),
    }


def _add_overview_camera(world: mujoco.MjsBody, target: tuple[float, float, float]) -> None:
    """A fixed third-person camera, front-right of the table, looking back at the robot's workspace."""
    eye = np.array([target[0] + 1.05, target[1] - 0.95, target[2] + 0.75])
    forward = np.asarray(target) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0, 0, 1])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    over = world.add_camera(name="overview", pos=list(eye), fovy=50.0)
    over.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    over.alt.xyaxes = list(right) + list(up)


def _park_position(task: TaskSpec, index: int) -> tuple[float, float, float]:
    return (task.scene.room_size[0] / 2 + PARK_X_OFFSET + 0.6 * (index % 8), 0.6 * (index // 8), 0.3)


def _layout(task: TaskSpec, model: mujoco.MjModel, built: BuiltScene) -> SceneLayout:
    def mat_id(look: str, repeat: tuple[float, float] = (1.0, 1.0)) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, built.materials.names[(look, repeat)])

    def geom_id(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)

    slots: dict[str, LookSlot] = {}
    surface_geoms = {"floor": ["floor"], "wall": list(_walls(1, 1)), "table": ["table_top"]}
    for s in SURFACES:
        gids = [g for g in (geom_id(n) for n in surface_geoms[s]) if g >= 0]
        if gids:
            slots[s] = LookSlot(
                np.array(gids, dtype=np.int32), {lk: mat_id(lk, SURFACE_REPEAT[s]) for lk in built.surface_looks[s]}
            )

    objects: dict[str, ObjectHandle] = {}
    for i, (name, obj) in enumerate(task.objects.items()):
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
        geom = built.geometry[name]
        bodies = subtree_bodies(model, bid)
        gids = np.flatnonzero(np.isin(model.geom_bodyid, bodies)).astype(np.int32)
        handle = ObjectHandle(
            name=name,
            kind=obj.kind,
            geometry=geom,
            body_id=bid,
            geom_ids=gids,
            body_ids=bodies,
            park_pos=np.array(_park_position(task, i)),
        )
        if model.body_mocapid[bid] >= 0:
            handle.mocap_id = int(model.body_mocapid[bid])
        else:
            jid = model.body_jntadr[bid]
            handle.qpos_adr = int(model.jnt_qposadr[jid])
            handle.dof_adr = int(model.jnt_dofadr[jid])
        objects[name] = handle
        looks = built.extra_looks.get(name, [])
        if looks and geom.look_geoms:
            slots[name] = LookSlot(
                np.array([geom_id(g) for g in geom.look_geoms], dtype=np.int32), {lk: mat_id(lk) for lk in looks}
            )

    return SceneLayout(
        objects=objects,
        slots=slots,
        table_top_z=task.scene.table.height if task.scene.table is not None else 0.0,
        light_ids=(
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "key_light"),
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "fill_light"),
        ),
        head_camera_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "head_cam"),
        overview_camera_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview"),
    )


def subtree_bodies(model: mujoco.MjModel, root: int) -> np.ndarray:
    """Ids of ``root`` and every body below it in the kinematic tree (all bodies for the world)."""

    def below(body: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = int(model.body_parentid[body])
        return root == 0

    return np.array([b for b in range(model.nbody) if below(b)], dtype=np.int32)


_CACHE: dict[tuple[Any, ...], tuple[mujoco.MjModel, SceneLayout]] = {}


def compile_scene(
    task: TaskSpec,
    embodiment_name: str = "wheeled_bimanual",
    extra_looks: Mapping[str, Sequence[str]] | None = None,
) -> tuple[mujoco.MjModel, SceneLayout]:
    """The task's compiled model (a private copy, safe to edit) and its layout (shared, read-only).

    ``extra_looks`` are the looks each object may switch between per episode, besides its own
    (the task hooks' ``extra_looks(spec)``, which the caller reads). Compiled once per card
    content, embodiment and extra looks in a process.
    """
    from wallbench.embodiment import get_embodiment

    looks = {name: list(options) for name, options in (extra_looks or {}).items()}
    key = (task.path, task.fingerprint, embodiment_name, tuple((k, tuple(v)) for k, v in sorted(looks.items())))
    if key not in _CACHE:
        built = build_spec(task, get_embodiment(embodiment_name), looks)
        with quiet_empty_prefix():  # an MJCF robot keeps its element names (no prefix), on purpose
            model = built.spec.compile()
        _CACHE[key] = (model, _layout(task, model, built))
    model, layout = _CACHE[key]
    return copy.deepcopy(model), layout
