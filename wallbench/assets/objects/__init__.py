"""Object kinds: small builders that add one object (from primitive geoms) to a scene spec.

Each kind has a frozen parameter dataclass (the keys a card may give under ``[objects.NAME]``)
and a builder returning the object's :class:`Geometry`, which the rubric predicates and the
experts use (all lengths in metres, in the object's body frame, z up when resting upright).

The kinds live in modules by family, all re-exported here; :data:`KINDS` names them for cards:

* :mod:`~wallbench.assets.objects.base` — :class:`Geometry`, :class:`BuildContext` and the geom
  helper every builder uses;
* :mod:`~wallbench.assets.objects.tableware` — ``cup``, ``plate``, ``rimmed_plate``, ``cutlery``,
  ``bowl``;
* :mod:`~wallbench.assets.objects.shapes` — ``ball``, ``sheet``, ``cylinder``, ``box``;
* :mod:`~wallbench.assets.objects.blocks` — ``block``, ``board``;
* :mod:`~wallbench.assets.objects.food` — ``fruit``;
* :mod:`~wallbench.assets.objects.containers` — ``container``;
* :mod:`~wallbench.assets.objects.textiles` — ``garment``;
* :mod:`~wallbench.assets.objects.meshed` — ``mesh``: a shipped model (:mod:`wallbench.assets.meshes`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco

from wallbench.assets.objects.base import BuildContext, Geometry
from wallbench.assets.objects.blocks import BlockParams, BoardParams, build_block, build_board
from wallbench.assets.objects.containers import BOTTOM_MIN, ContainerParams, build_container
from wallbench.assets.objects.food import FRUIT_SHAPES, FruitParams, build_fruit
from wallbench.assets.objects.meshed import MeshAssets, MeshParams, build_mesh
from wallbench.assets.objects.shapes import (
    BallParams,
    BoxParams,
    CylinderParams,
    SheetParams,
    build_ball,
    build_box,
    build_cylinder,
    build_sheet,
)
from wallbench.assets.objects.tableware import (
    BowlParams,
    CupParams,
    CutleryParams,
    PlateParams,
    RimmedPlateParams,
    build_bowl,
    build_cup,
    build_cutlery,
    build_plate,
    build_rimmed_plate,
)
from wallbench.assets.objects.textiles import BEND_LIMIT, GRAVITY, JOINTS_PER_BEND, GarmentParams, build_garment

__all__ = [
    "BEND_LIMIT",
    "BOTTOM_MIN",
    "FRUIT_SHAPES",
    "GRAVITY",
    "JOINTS_PER_BEND",
    "KINDS",
    "BallParams",
    "BlockParams",
    "BoardParams",
    "BowlParams",
    "BoxParams",
    "BuildContext",
    "ContainerParams",
    "CupParams",
    "CutleryParams",
    "CylinderParams",
    "FruitParams",
    "GarmentParams",
    "MeshAssets",
    "MeshParams",
    "Geometry",
    "Kind",
    "PlateParams",
    "RimmedPlateParams",
    "SheetParams",
    "build_ball",
    "build_block",
    "build_board",
    "build_bowl",
    "build_box",
    "build_container",
    "build_cup",
    "build_cutlery",
    "build_cylinder",
    "build_fruit",
    "build_garment",
    "build_mesh",
    "build_plate",
    "build_rimmed_plate",
    "build_sheet",
    "object_geometry",
]


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class Kind:
    params: type
    build: Callable[[BuildContext, mujoco.MjsBody, str, Any], Geometry]
    free: bool = True


KINDS: dict[str, Kind] = {
    "cup": Kind(CupParams, build_cup),
    "plate": Kind(PlateParams, build_plate),
    "ball": Kind(BallParams, build_ball),
    "sheet": Kind(SheetParams, build_sheet, free=False),
    "rimmed_plate": Kind(RimmedPlateParams, build_rimmed_plate),
    "cutlery": Kind(CutleryParams, build_cutlery),
    "container": Kind(ContainerParams, build_container),
    "cylinder": Kind(CylinderParams, build_cylinder),
    "box": Kind(BoxParams, build_box),
    "garment": Kind(GarmentParams, build_garment),
    "block": Kind(BlockParams, build_block),
    "board": Kind(BoardParams, build_board),
    "fruit": Kind(FruitParams, build_fruit),
    "bowl": Kind(BowlParams, build_bowl),
    "mesh": Kind(MeshParams, build_mesh),
}


class _NoMaterials(MeshAssets):
    """A build context that adds no materials: for an object's geometry alone, or (given a spec)
    for checking that it compiles, meshes included."""

    def __init__(self, spec: mujoco.MjSpec | None = None) -> None:
        super().__init__(spec)  # type: ignore[arg-type]

    def material(self, look: str, repeat: tuple[float, float] = (1.0, 1.0)) -> str:
        return ""

    def mesh(
        self, file: Path, max_hull_vertices: int | None = None, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ) -> str:
        return "" if self.spec is None else super().mesh(file, max_hull_vertices, scale)

    def mesh_material(self, texture: Path | None, rgba: tuple[float, float, float, float]) -> str:
        return ""


def object_geometry(obj: Any) -> Geometry:
    """The :class:`Geometry` of a card's object (an ``ObjectSpec``), built into a scratch spec."""
    scratch = mujoco.MjSpec().worldbody.add_body()
    return KINDS[obj.kind].build(_NoMaterials(), scratch, obj.name, obj.params)
