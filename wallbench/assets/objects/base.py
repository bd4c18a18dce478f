"""What every object kind shares: the :class:`Geometry` a builder returns (lengths in metres, in
the object's body frame, z up when resting upright), the :class:`BuildContext` it takes materials
from, and the geom helper the builders add their geoms with."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import mujoco

from wallbench.assets.geoms import WORLD_COLLISION, add_geom


@dataclass(frozen=True)
class Geometry:
    half_height: float
    """Body origin to the lowest point, resting upright."""
    top: float
    """Body origin to the top surface (the surface things are put on, for supports)."""
    footprint: tuple[float, ...]
    """(radius,) for round objects, (half_x, half_y) for boxes."""
    grasp_width: float
    """Width across the object where a parallel gripper takes it."""
    mocap: bool = False
    heading_axis: tuple[float, float, float] | None = None
    """Local direction the object points to, if it has one (a cup's handle, a utensil's head)."""
    look_geoms: tuple[str, ...] = ()
    """Geoms whose look may be switched per episode."""
    height: float = 0.0
    """Full height, bottom to top (m)."""
    joints: int = 0
    """Internal joint coordinates after the free joint (articulated objects), in qpos order."""
    interior: tuple[float, float, float] | None = None
    """Containers: half extents x, y of the opening and the wall height (m)."""
    points: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    """Named points on the object (body frame, m), e.g. a board's slots; rubric targets name them
    ``ENTITY.POINT``."""
    grasp_as: str | None = None
    """The primitive kind skills take, push and lay this object down as (a mesh bottle:
    ``"cylinder"``, a mesh carton: ``"box"``); None: as its own kind (:func:`handled_as`)."""

    @property
    def yaw_radius(self) -> float:
        """Radius of the disk the upright object covers at any yaw (m)."""
        fp = self.footprint
        return fp[0] if len(fp) == 1 else math.hypot(fp[0], fp[1])

    def point(self, name: str) -> tuple[float, float, float]:
        for key, value in self.points:
            if key == name:
                return value
        raise KeyError(f"no point {name!r}; points: {', '.join(k for k, _ in self.points) or 'none'}")


def handled_as(kind: str, geometry: Geometry) -> str:
    """The kind an object of ``kind`` and ``geometry`` is grasped and pushed as."""
    return geometry.grasp_as or kind


class BuildContext(Protocol):
    """What a builder asks of the scene it builds into: named assets, added once per scene."""

    def material(self, look: str) -> str: ...

    def mesh(
        self, file: Path, max_hull_vertices: int | None = None, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ) -> str:
        """The mesh asset of an OBJ file scaled per axis (collision meshes: hull at most that many
        vertices)."""
        ...

    def mesh_material(self, texture: Path | None, rgba: tuple[float, float, float, float]) -> str:
        """A material of that colour, textured from a PNG file if given."""
        ...


def _add(
    body: mujoco.MjsBody, name: str, gtype: mujoco.mjtGeom, size, *, collide: bool = True, **kwargs
) -> mujoco.MjsGeom:
    return add_geom(body, name, gtype, size, collision=WORLD_COLLISION if collide else None, **kwargs)
