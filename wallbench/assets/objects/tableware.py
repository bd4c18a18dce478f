"""Tableware: a cup, a flat plate, a rimmed (deep) plate, cutlery and a bowl."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from wallbench.assets.geoms import STIFF_CONTACT
from wallbench.assets.objects.base import BuildContext, Geometry, _add


# ----------------------------------------------------------------------------- cup
@dataclass(frozen=True)
class CupParams:
    radius: float = 0.038
    height: float = 0.095
    rgba: tuple[float, float, float, float] = (0.95, 0.95, 0.93, 1.0)
    band_rgba: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """A decorative band round the cup's middle; alpha 0 for none."""
    interior_rgba: tuple[float, float, float, float] = (0.20, 0.14, 0.10, 1.0)
    mass: float = 0.25
    handle: bool = True
    handle_reach: float = 0.026
    friction: float = 1.0


def build_cup(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: CupParams) -> Geometry:
    h2 = p.height / 2
    _add(
        body,
        f"{name}_wall",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (p.radius, h2),
        rgba=p.rgba,
        mass=p.mass,
        friction=(p.friction, 0.005, 0.0001),
    )
    # The open top shows the dark inside: upright and inverted cups look different.
    _add(
        body,
        f"{name}_inside",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (p.radius - 0.005, 0.0008),
        pos=(0, 0, h2 + 0.0006),
        rgba=p.interior_rgba,
        collide=False,
    )
    if p.band_rgba[3] > 0:
        _add(
            body,
            f"{name}_band",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (p.radius + 0.0008, p.height * 0.12),
            rgba=p.band_rgba,
            collide=False,
        )
    if p.handle:
        reach = p.handle_reach
        bar_z = h2 * 0.55
        _add(
            body,
            f"{name}_handle_bar",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.006, 0.007, bar_z + 0.006),
            pos=(p.radius + reach - 0.006, 0, 0),
            rgba=p.rgba,
            mass=0.02,
        )
        for k, z in (("top", bar_z), ("bottom", -bar_z)):
            _add(
                body,
                f"{name}_handle_{k}",
                mujoco.mjtGeom.mjGEOM_BOX,
                (reach / 2, 0.007, 0.005),
                pos=(p.radius + reach / 2 - 0.002, 0, z),
                rgba=p.rgba,
                mass=0.01,
            )
    return Geometry(
        half_height=h2,
        top=h2,
        footprint=(p.radius,),
        grasp_width=2 * p.radius,
        heading_axis=(1.0, 0.0, 0.0) if p.handle else None,
        height=p.height,
    )


# ----------------------------------------------------------------------------- plate
@dataclass(frozen=True)
class PlateParams:
    radius: float = 0.11
    thickness: float = 0.016
    rgba: tuple[float, float, float, float] = (0.96, 0.96, 0.95, 1.0)
    well_rgba: tuple[float, float, float, float] = (0.88, 0.88, 0.86, 1.0)
    mass: float = 0.40
    friction: float = 0.45


def build_plate(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: PlateParams) -> Geometry:
    t2 = p.thickness / 2
    _add(
        body,
        f"{name}_disc",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (p.radius, t2),
        rgba=p.rgba,
        mass=p.mass,
        friction=(p.friction, 0.005, 0.0001),
    )
    _add(
        body,
        f"{name}_well",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (p.radius * 0.68, 0.0006),
        pos=(0, 0, t2 + 0.0004),
        rgba=p.well_rgba,
        collide=False,
    )
    return Geometry(half_height=t2, top=t2, footprint=(p.radius,), grasp_width=p.thickness)


# ----------------------------------------------------------------------------- rimmed plate
@dataclass(frozen=True)
class RimmedPlateParams:
    """A deep plate: a floor disc and a raised rim wall, which a gripper pinches to lift it."""

    radius: float = 0.105
    floor: float = 0.008
    rim_height: float = 0.032
    """Rim top above the plate's bottom (m)."""
    rim_thickness: float = 0.006
    segments: int = 18
    rgba: tuple[float, float, float, float] = (0.96, 0.96, 0.95, 1.0)
    rim_rgba: tuple[float, float, float, float] = (0.96, 0.96, 0.95, 1.0)
    mass: float = 0.28
    friction: float = 0.6


def build_rimmed_plate(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: RimmedPlateParams) -> Geometry:
    f2 = p.floor / 2
    inner = p.radius - p.rim_thickness
    _add(
        body,
        f"{name}_floor",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (inner, f2),
        rgba=p.rgba,
        mass=p.mass * 0.6,
        friction=(p.friction, 0.005, 0.0001),
    )
    wall_h = (p.rim_height - p.floor) / 2 + f2
    centre_r = p.radius - p.rim_thickness / 2
    half_len = math.pi * centre_r / p.segments + 0.0015
    for k in range(p.segments):
        a = 2 * math.pi * k / p.segments
        _add(
            body,
            f"{name}_rim{k}",
            mujoco.mjtGeom.mjGEOM_BOX,
            (p.rim_thickness / 2, half_len, wall_h),
            pos=(centre_r * math.cos(a), centre_r * math.sin(a), p.rim_height / 2 - f2),
            quat=(math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)),
            rgba=p.rim_rgba,
            mass=p.mass * 0.4 / p.segments,
            friction=(p.friction, 0.005, 0.0001),
        )
    return Geometry(half_height=f2, top=f2, footprint=(p.radius,), grasp_width=p.rim_thickness, height=p.rim_height)


# ----------------------------------------------------------------------------- cutlery
@dataclass(frozen=True)
class CutleryParams:
    """A knife, fork or spoon lying flat; local +x points to its head (blade, tines, bowl)."""

    style: str = "knife"
    length: float = 0.20
    width: float = 0.020
    thickness: float = 0.012
    rgba: tuple[float, float, float, float] = (0.78, 0.79, 0.80, 1.0)
    handle_rgba: tuple[float, float, float, float] = (0.78, 0.79, 0.80, 1.0)
    mass: float = 0.08


def build_cutlery(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: CutleryParams) -> Geometry:
    if p.style not in ("knife", "fork", "spoon"):
        raise ValueError(f"cutlery style {p.style!r}: choose knife, fork or spoon")
    half = p.length / 2
    head = p.length * 0.42
    t2 = p.thickness / 2
    # One collision box along the whole length: what a gripper and the table feel.
    _add(
        body,
        f"{name}_body",
        mujoco.mjtGeom.mjGEOM_BOX,
        (half, p.width / 2, t2),
        rgba=p.handle_rgba,
        mass=p.mass,
        friction=(0.9, 0.005, 0.0001),
        solref=STIFF_CONTACT,
    )
    # The head's look, drawn on top: a blade, tines or a bowl.
    hx = half - head / 2
    if p.style == "knife":
        _add(
            body,
            f"{name}_blade",
            mujoco.mjtGeom.mjGEOM_BOX,
            (head / 2, p.width * 0.62, 0.0012),
            pos=(hx, 0, t2 + 0.0006),
            rgba=p.rgba,
            collide=False,
        )
    elif p.style == "fork":
        for k in (-1.5, -0.5, 0.5, 1.5):
            _add(
                body,
                f"{name}_tine{int(k * 2)}",
                mujoco.mjtGeom.mjGEOM_BOX,
                (head / 2, p.width * 0.12, 0.0012),
                pos=(hx, k * p.width * 0.42, t2 + 0.0006),
                rgba=p.rgba,
                collide=False,
            )
    else:
        _add(
            body,
            f"{name}_bowl",
            mujoco.mjtGeom.mjGEOM_ELLIPSOID,
            (head / 2, p.width * 0.9, 0.004),
            pos=(hx, 0, t2),
            rgba=p.rgba,
            collide=False,
        )
    return Geometry(
        half_height=t2,
        top=t2,
        footprint=(half, p.width / 2),
        grasp_width=p.width,
        heading_axis=(1.0, 0.0, 0.0),
        height=p.thickness,
    )


# ----------------------------------------------------------------------------- bowl
@dataclass(frozen=True)
class BowlParams:
    """A round bowl on the table: a floor disc and a ring of wall segments."""

    radius: float = 0.085
    height: float = 0.055
    wall: float = 0.006
    segments: int = 16
    look: str = "color:blue"
    mass: float = 0.6


def build_bowl(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: BowlParams) -> Geometry:
    material = ctx.material(p.look)
    floor = 0.006
    inner = p.radius - p.wall
    _add(
        body,
        f"{name}_floor",
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        (inner, floor / 2),
        pos=(0, 0, floor / 2),
        material=material,
        mass=p.mass * 0.4,
    )
    centre_r = p.radius - p.wall / 2
    half_len = math.pi * centre_r / p.segments + 0.0015
    wall_h2 = (p.height - floor) / 2
    looks = [f"{name}_floor"]
    for k in range(p.segments):
        a = 2 * math.pi * k / p.segments
        part = f"{name}_wall{k}"
        _add(
            body,
            part,
            mujoco.mjtGeom.mjGEOM_BOX,
            (p.wall / 2, half_len, wall_h2),
            pos=(centre_r * math.cos(a), centre_r * math.sin(a), floor + wall_h2),
            quat=(math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)),
            material=material,
            mass=p.mass * 0.6 / p.segments,
        )
        looks.append(part)
    return Geometry(
        half_height=0.0,
        top=p.height,
        footprint=(p.radius,),
        grasp_width=0.0,
        height=p.height,
        interior=(inner, inner, p.height),
        look_geoms=tuple(looks),
    )
