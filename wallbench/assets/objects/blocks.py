"""Toy letter blocks and the wooden board with slots the spelling tasks lay them out on."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from wallbench.assets.geoms import STIFF_CONTACT
from wallbench.assets.objects.base import BuildContext, Geometry, _add


@dataclass(frozen=True)
class BlockParams:
    """A toy letter (or number) block: a cube printed with one character on every face, so it
    reads the same whichever face lies up."""

    size: float = 0.045
    look: str = "block:natural/A"
    mass: float = 0.04
    friction: float = 0.9


def build_block(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: BlockParams) -> Geometry:
    h = p.size / 2
    _add(
        body,
        f"{name}_cube",
        mujoco.mjtGeom.mjGEOM_BOX,
        (h, h, h),
        material=ctx.material(p.look),
        mass=p.mass,
        friction=(p.friction, 0.005, 0.0001),
        solref=STIFF_CONTACT,
    )
    return Geometry(
        half_height=h,
        top=h,
        footprint=(h, h),
        grasp_width=p.size,
        height=p.size,
        heading_axis=(1.0, 0.0, 0.0),
        look_geoms=(f"{name}_cube",),
    )


@dataclass(frozen=True)
class BoardParams:
    """A wooden board with a row of marked slots along its local y axis; slot ``k`` is the named
    point ``slot_k``, slot 0 at +y (the left end, for a robot facing the board's +x)."""

    slots: int = 6
    pitch: float = 0.07
    """Slot centre spacing (m)."""
    depth: float = 0.10
    thickness: float = 0.016
    look: str = "tex:wood_walnut"
    mark_rgba: tuple[float, float, float, float] = (0.86, 0.78, 0.60, 1.0)
    mark_size: float = 0.052
    mass: float = 1.2


def build_board(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: BoardParams) -> Geometry:
    t2 = p.thickness / 2
    half_y = p.slots * p.pitch / 2 + 0.015
    _add(
        body,
        f"{name}_plank",
        mujoco.mjtGeom.mjGEOM_BOX,
        (p.depth / 2, half_y, t2),
        material=ctx.material(p.look),
        mass=p.mass,
        friction=(0.9, 0.005, 0.0001),
    )
    points = []
    for k in range(p.slots):
        y = ((p.slots - 1) / 2 - k) * p.pitch
        _add(
            body,
            f"{name}_slot{k}",
            mujoco.mjtGeom.mjGEOM_BOX,
            (p.mark_size / 2, p.mark_size / 2, 0.0005),
            pos=(0, y, t2 + 0.0002),
            rgba=p.mark_rgba,
            collide=False,
        )
        points.append((f"slot_{k}", (0.0, y, t2)))
    return Geometry(
        half_height=t2,
        top=t2,
        footprint=(p.depth / 2, half_y),
        grasp_width=0.0,
        height=p.thickness,
        look_geoms=(f"{name}_plank",),
        points=tuple(points),
    )
