"""The shipped object meshes: each a folder under ``wallbench/assets/meshes/`` written by the asset
pipeline (``wallbench assets build``; :mod:`wallbench.tools.asset_pipeline`), read here.

A model's ``manifest.json`` gives its size (m, x y z, z up; the mesh is centred on its bounding
box), mass (kg), the visual parts (one OBJ per material, with an RGBA colour and maybe a PNG
texture), the collision geoms its recipe authored (object frame, m) and where it came from
(source package, archive, model, author, license). ``ATTRIBUTION.md`` in the same folder lists
every model's author and license.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

MESHES = Path(__file__).resolve().parent / "meshes"


@dataclass(frozen=True)
class MeshPart:
    file: Path
    rgba: tuple[float, float, float, float]
    texture: Path | None


@dataclass(frozen=True)
class CollisionGeom:
    """One collision geom in the object frame (m): ``box`` (half sizes), ``cylinder`` (radius,
    half height) or ``mesh`` (the convex hull in ``file``, at most ``max_vertices`` vertices);
    ``yaw`` (rad) turns it about z."""

    type: str
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    file: Path | None = None
    max_vertices: int = 32

    @property
    def volume(self) -> float:
        """m³ (a mesh's is its bounding volume's, filled by the caller)."""
        if self.type == "box":
            return 8.0 * self.size[0] * self.size[1] * self.size[2]
        if self.type == "cylinder":
            return 3.141592653589793 * self.size[0] ** 2 * 2.0 * self.size[1]
        if self.type == "ellipsoid":
            return 4.0 / 3.0 * 3.141592653589793 * self.size[0] * self.size[1] * self.size[2]
        return 0.0


@dataclass(frozen=True)
class MeshModel:
    id: str
    name: str
    category: str
    license: str
    author: str
    size: tuple[float, float, float]
    mass: float
    parts: tuple[MeshPart, ...]
    collision: tuple[CollisionGeom, ...]
    recipe: dict[str, Any]
    """The collision recipe and its parameters as the selection authored them."""
    handle: tuple[float, float, float] | None
    """The direction a handle points to (object frame), for models with one."""
    heading: tuple[float, float, float] | None
    """The direction the model points to (object frame): its handle's, or a utensil's head's."""
    manifest: dict[str, Any]


def mesh_ids(root: Path = MESHES) -> list[str]:
    """The ids of the shipped models."""
    return sorted(p.parent.name for p in root.glob("*/manifest.json"))


@cache
def mesh_model(model_id: str, root: Path = MESHES) -> MeshModel:
    """The shipped model ``model_id``; ``KeyError`` naming the known ones if there is none."""
    folder = root / model_id
    path = folder / "manifest.json"
    if not path.is_file():
        raise KeyError(f"no mesh model {model_id!r}; models: {', '.join(mesh_ids(root)) or 'none'}")
    m = json.loads(path.read_text())
    parts = tuple(
        MeshPart(folder / p["file"], tuple(p["rgba"]), folder / p["texture"] if p.get("texture") else None)
        for p in m["parts"]
    )
    collision = tuple(
        CollisionGeom(
            type=g["type"],
            size=tuple(g.get("size", ())),
            pos=tuple(g.get("pos", (0.0, 0.0, 0.0))),
            yaw=float(g.get("yaw", 0.0)),
            file=folder / g["file"] if g.get("file") else None,
            max_vertices=int(g.get("max_vertices", 32)),
        )
        for g in m["collision"]
    )
    return MeshModel(
        id=m["id"],
        name=m["name"],
        category=m["category"],
        license=m["license"],
        author=m["author"],
        size=tuple(m["size"]),
        mass=float(m["mass"]),
        parts=parts,
        collision=collision,
        recipe=m["recipe"],
        handle=_handle(m["collision"]),
        heading=tuple(m["heading"]) if "heading" in m else _handle(m["collision"]),
        manifest=m,
    )


def _handle(collision: list[dict[str, Any]]) -> tuple[float, float, float] | None:
    for g in collision:
        if "handle" in g:  # "+y", "-x" ...
            direction = [0.0, 0.0, 0.0]
            direction["xyz".index(g["handle"][1])] = 1.0 if g["handle"][0] == "+" else -1.0
            return (direction[0], direction[1], direction[2])
    return None
