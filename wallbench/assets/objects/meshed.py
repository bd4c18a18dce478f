"""Objects from the shipped meshes (:mod:`wallbench.assets.meshes`): the model's textured visual
parts (drawn, never collided with) and the collision geoms its recipe authored (collided with,
never drawn: geom group 3), which carry the real mass in proportion to their volume."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco

from wallbench.assets.geoms import STIFF_CONTACT, WORLD_COLLISION, add_geom
from wallbench.assets.meshes import CollisionGeom, MeshModel, mesh_model
from wallbench.assets.objects.base import BuildContext, Geometry

COLLISION_GROUP = 3
"""Geom group of the collision geoms: MuJoCo's renderer draws groups 0-2 only."""
LIGHT = 0.1
"""Objects lighter than this (kg) get stiff contacts (:data:`STIFF_CONTACT`): cutlery, cartons."""


@dataclass(frozen=True)
class MeshParams:
    model: str = "mug_white"
    """A shipped model id (``wallbench assets list``)."""
    mass: float = 0.0
    """kg; 0 (the default) takes the model's own (its manifest's)."""
    friction: float = 1.0
    """Sliding friction coefficient of the collision geoms."""
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Bounding box to scale the model to (m, x y z); zeros (the default) keep its own. A round
    container scales alike in x and y. The default mass scales with the volume."""


class MeshAssets:
    """The mesh assets of one spec, each added once (per file, hull limit and scale): the part of
    a build context that meshes need."""

    def __init__(self, spec: mujoco.MjSpec) -> None:
        self.spec = spec
        self._meshes: dict[tuple[str, int | None, tuple[float, float, float]], str] = {}

    def mesh(
        self, file: Path, max_hull_vertices: int | None = None, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ) -> str:
        """The OBJ ``file`` as a mesh asset scaled per axis; a collision mesh (``max_hull_vertices``)
        collides as its convex hull of at most that many vertices and takes the hull's inertia."""
        key = (str(file), max_hull_vertices, tuple(scale))
        if key not in self._meshes:
            name = f"mesh{len(self._meshes)}_{file.parent.name}_{file.stem}"
            mesh = self.spec.add_mesh(name=name, file=str(file))
            mesh.scale = list(scale)
            if max_hull_vertices is not None:
                mesh.maxhullvert = max_hull_vertices
                mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX
            self._meshes[key] = name
        return self._meshes[key]


def build_mesh(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: MeshParams) -> Geometry:
    try:
        original = mesh_model(p.model)
    except KeyError as exc:
        raise ValueError(exc.args[0]) from None
    scale = _scale(original, p.size)
    model = scaled(original, scale)
    visual = [f"{name}_visual{k}" for k in range(len(model.parts))]
    for k, part in enumerate(model.parts):
        geom = add_geom(
            body,
            visual[k],
            mujoco.mjtGeom.mjGEOM_MESH,
            (0.0,),
            material=ctx.mesh_material(part.texture, part.rgba),
            collision=None,
        )
        geom.meshname = ctx.mesh(part.file, scale=scale)
    mass = p.mass or model.mass
    volumes = [_volume(g, model.size) for g in model.collision]
    total = sum(volumes)
    solref = STIFF_CONTACT if mass < LIGHT else None
    for k, (g, volume) in enumerate(zip(model.collision, volumes)):
        yaw = (math.cos(g.yaw / 2), 0.0, 0.0, math.sin(g.yaw / 2)) if g.yaw else None
        gtype = {
            "box": mujoco.mjtGeom.mjGEOM_BOX,
            "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
            "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
        }.get(g.type, mujoco.mjtGeom.mjGEOM_MESH)
        geom = add_geom(
            body,
            f"{name}_collision{k}",
            gtype,
            g.size or (0.0,),
            pos=g.pos,
            quat=yaw,
            rgba=(0.5, 0.5, 0.5, 1.0),
            mass=mass * volume / total,
            collision=WORLD_COLLISION,
            friction=(p.friction, 0.005, 0.0001),
            solref=solref,
        )
        if g.type == "mesh":
            geom.meshname = ctx.mesh(g.file, max_hull_vertices=g.max_vertices, scale=scale)
        geom.group = COLLISION_GROUP
    # A task may switch the visual parts to a look per episode (a bowl's colour, which the
    # instruction names): they are the object's look geoms.
    return dataclasses.replace(_geometry(model, min(scale[0], scale[1])), look_geoms=tuple(visual))


def _scale(model: MeshModel, size: tuple[float, float, float]) -> tuple[float, float, float]:
    if not any(size):
        return (1.0, 1.0, 1.0)
    if min(size) <= 0:
        raise ValueError(f"size {list(size)} of mesh {model.id!r} must be three lengths > 0 (m), or all zeros")
    scale = (size[0] / model.size[0], size[1] / model.size[1], size[2] / model.size[2])
    round_ = model.recipe["recipe"] in ("round_container", "plate") or model.recipe.get("round", False)
    if round_ and not math.isclose(scale[0], scale[1], rel_tol=0.01):
        raise ValueError(
            f"mesh {model.id!r} is round: its size must keep its x:y proportion "
            f"{model.size[0]:.4f}:{model.size[1]:.4f} (scale x and y alike, within 1 %)"
        )
    return scale


def scaled(model: MeshModel, scale: tuple[float, float, float]) -> MeshModel:
    """``model`` scaled per axis: its size, its collision geoms (sizes and positions) and its
    default mass (by volume). Yawed boxes and cylinders need x and y scaled alike."""
    if scale == (1.0, 1.0, 1.0):
        return model
    sx, sy, sz = scale
    geoms = []
    for g in model.collision:
        pos = (g.pos[0] * sx, g.pos[1] * sy, g.pos[2] * sz)
        if g.type == "box":
            size = (
                (g.size[0] * sx, g.size[1] * sy, g.size[2] * sz)
                if not g.yaw
                else (g.size[0] * sx, g.size[1] * sx, g.size[2] * sz)
            )
        elif g.type == "cylinder":
            size = (g.size[0] * sx, g.size[1] * sz)
        elif g.type == "ellipsoid":
            size = (g.size[0] * sx, g.size[1] * sy, g.size[2] * sz)
        else:
            size = g.size
        geoms.append(dataclasses.replace(g, pos=pos, size=size))
    return dataclasses.replace(
        model,
        size=(model.size[0] * sx, model.size[1] * sy, model.size[2] * sz),
        mass=model.mass * sx * sy * sz,
        collision=tuple(geoms),
    )


def _volume(g: CollisionGeom, size: tuple[float, float, float]) -> float:
    # a hull's share of the mass needs only to be positive: it is the model's only geom
    return g.volume if g.type != "mesh" else size[0] * size[1] * size[2]


def _geometry(model: MeshModel, scale_xy: float) -> Geometry:
    """The geometry of the (scaled) model; ``scale_xy`` its horizontal scale (walls scale with it)."""
    hx, hy, hz = (s / 2 for s in model.size)
    collision = model.collision
    kind = model.recipe["recipe"]
    if kind == "round_container":  # the floor's radius is the body's; walls are the yawed boxes
        floor = next(g for g in collision if g.type == "cylinder")
        inner = floor.size[0] - model.recipe["wall"] * scale_xy
        return Geometry(
            half_height=hz,
            top=hz,
            footprint=(floor.size[0],),
            grasp_width=2 * floor.size[0],
            heading_axis=model.heading,
            height=2 * hz,
            interior=(inner, inner, 2 * hz),
        )
    if kind == "plate":  # things put on it rest on its floor, in the well
        floor = next(g for g in collision if g.type == "cylinder")
        return Geometry(
            half_height=hz,
            top=floor.pos[2] + floor.size[1],
            footprint=(floor.size[0],),
            grasp_width=model.recipe["rim"] * scale_xy,  # a gripper pinches the rim
            height=2 * hz,
            grasp_as="cylinder",
        )
    if kind in ("hull", "ellipsoid") and model.category == "fruit":  # taken as the procedural fruit are
        footprint = (min(hx, hy),) if kind == "ellipsoid" or model.recipe["round"] else (hx, hy)
        return Geometry(
            half_height=hz,
            top=hz,
            footprint=footprint,
            grasp_width=min(2 * hx, 2 * hy),
            height=2 * hz,
            grasp_as="fruit",
        )
    if kind == "hull" and model.recipe["round"]:  # handled as a standing cylinder
        radius = min(hx, hy)
        return Geometry(
            half_height=hz, top=hz, footprint=(radius,), grasp_width=2 * radius, height=2 * hz, grasp_as="cylinder"
        )
    interior = None
    if kind == "box_container":  # the floor spans the walls' outer faces
        wall = model.recipe["wall"] * scale_xy
        floor = collision[0]
        interior = (floor.size[0] - wall, floor.size[1] - wall, 2 * hz)
    return Geometry(
        half_height=hz,
        top=hz,
        footprint=(hx, hy),
        grasp_width=min(2 * hx, 2 * hy),
        height=2 * hz,
        interior=interior,
        heading_axis=model.heading,
        grasp_as=None if interior else "box",
    )
