"""Plain shapes dressed by a look: a ball (of yarn, crumpled paper or foil), a sheet of paper, a
cylinder (a can, a bottle) and a box (a carton, a pillow)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from wallbench.assets.objects.base import BuildContext, Geometry, _add


# ----------------------------------------------------------------------------- ball (yarn)
@dataclass(frozen=True)
class BallParams:
    radius: float = 0.035
    look: str = "yarn:red"
    mass: float = 0.06


def build_ball(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: BallParams) -> Geometry:
    # condim 6 with a little rolling friction: a released ball stays where it is put.
    _add(
        body,
        f"{name}_ball",
        mujoco.mjtGeom.mjGEOM_SPHERE,
        (p.radius,),
        material=ctx.material(p.look),
        mass=p.mass,
        friction=(1.0, 0.005, 0.001),
        condim=6,
    )
    return Geometry(
        half_height=p.radius,
        top=p.radius,
        footprint=(p.radius,),
        grasp_width=2 * p.radius,
        look_geoms=(f"{name}_ball",),
    )


# ----------------------------------------------------------------------------- sheet of paper
@dataclass(frozen=True)
class SheetParams:
    size: tuple[float, float] = (0.15, 0.21)
    """Extent along the sheet's local x and y (metres)."""
    look: str = "color:white"


def build_sheet(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: SheetParams) -> Geometry:
    half = (p.size[0] / 2, p.size[1] / 2)
    _add(
        body,
        f"{name}_paper",
        mujoco.mjtGeom.mjGEOM_BOX,
        (half[0], half[1], 0.0005),
        pos=(0, 0, 0.0005),
        material=ctx.material(p.look),
        friction=(0.8, 0.005, 0.0001),
    )
    return Geometry(
        half_height=0.0, top=0.001, footprint=half, grasp_width=0.0, mocap=True, look_geoms=(f"{name}_paper",)
    )


# ----------------------------------------------------------------------------- cylinder, box
@dataclass(frozen=True)
class CylinderParams:
    """An upright cylinder (a can, a bottle lying or standing)."""

    radius: float = 0.033
    height: float = 0.12
    look: str = "color:grey"
    cap_rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.72, 1.0)
    mass: float = 0.05


def build_cylinder(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: CylinderParams) -> Geometry:
    h2 = p.height / 2
    _add(
        body,
        f"{name}_body",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (p.radius, h2),
        material=ctx.material(p.look),
        mass=p.mass,
        friction=(0.9, 0.005, 0.001),
        condim=6,  # rolling friction: a can on its side comes to rest instead of rolling on for ever
    )
    _add(
        body,
        f"{name}_cap",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (p.radius * 0.92, 0.0008),
        pos=(0, 0, h2 + 0.0006),
        rgba=p.cap_rgba,
        collide=False,
    )
    return Geometry(
        half_height=h2,
        top=h2,
        footprint=(p.radius,),
        grasp_width=2 * p.radius,
        height=p.height,
        look_geoms=(f"{name}_body",),
    )


@dataclass(frozen=True)
class BoxParams:
    """A small box (a carton, a pillow): local z up."""

    size: tuple[float, float, float] = (0.10, 0.06, 0.05)
    look: str = "color:brown"
    mass: float = 0.05
    friction: float = 0.8


def build_box(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: BoxParams) -> Geometry:
    half = tuple(v / 2 for v in p.size)
    _add(
        body,
        f"{name}_body",
        mujoco.mjtGeom.mjGEOM_BOX,
        half,
        material=ctx.material(p.look),
        mass=p.mass,
        friction=(p.friction, 0.005, 0.0001),
    )
    return Geometry(
        half_height=half[2],
        top=half[2],
        footprint=half[:2],
        grasp_width=2 * min(half[:2]),
        height=p.size[2],
        heading_axis=(1.0, 0.0, 0.0),
        look_geoms=(f"{name}_body",),
    )
