"""Object kinds: small builders that add one object (from primitive geoms) to a scene spec.

Each kind has a frozen parameter dataclass (the keys a card may give under ``[objects.NAME]``)
and a builder returning the object's :class:`Geometry`, which the rubric predicates and the
experts use (all lengths in metres, in the object's body frame, z up when resting upright).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import mujoco

from wallbench.sim.geoms import STIFF_CONTACT, WORLD_COLLISION, add_geom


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


class BuildContext(Protocol):
    def material(self, look: str) -> str: ...


def _add(
    body: mujoco.MjsBody, name: str, gtype: mujoco.mjtGeom, size, *, collide: bool = True, **kwargs
) -> mujoco.MjsGeom:
    return add_geom(body, name, gtype, size, collision=WORLD_COLLISION if collide else None, **kwargs)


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


# ----------------------------------------------------------------------------- container
@dataclass(frozen=True)
class ContainerParams:
    """An open box standing on the floor: a trash bin or a laundry basket. A free body, heavy enough
    to stand its ground (and, at rest, to sleep with what lies in it)."""

    size: tuple[float, float] = (0.32, 0.32)
    """Outer extent along local x and y (m)."""
    height: float = 0.55
    wall: float = 0.012
    look: str = "color:grey"
    rim_rgba: tuple[float, float, float, float] = (0.2, 0.2, 0.22, 1.0)
    mass: float = 3.0


BOTTOM_MIN = 0.03
"""Thinnest container bottom (m)."""


def build_container(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: ContainerParams) -> Geometry:
    hx, hy, w2 = p.size[0] / 2, p.size[1] / 2, p.wall / 2
    material = ctx.material(p.look)
    # A thick bottom: light things dropped from the rim (a foil ball at 4 m/s) must not tunnel through it.
    b2 = max(w2, BOTTOM_MIN / 2)
    _add(
        body,
        f"{name}_bottom",
        mujoco.mjtGeom.mjGEOM_BOX,
        (hx, hy, b2),
        pos=(0, 0, b2),
        material=material,
        mass=0.4 * p.mass,
    )
    # The walls stand on the bottom plate, so only the plate touches the floor (four contacts, not twenty).
    wall_h2, wall_z = (p.height - 2 * b2) / 2, 2 * b2 + (p.height - 2 * b2) / 2
    walls = {
        "px": ((hx - w2, 0, wall_z), (w2, hy, wall_h2)),
        "nx": ((-hx + w2, 0, wall_z), (w2, hy, wall_h2)),
        "py": ((0, hy - w2, wall_z), (hx, w2, wall_h2)),
        "ny": ((0, -hy + w2, wall_z), (hx, w2, wall_h2)),
    }
    for key, (pos, size) in walls.items():
        _add(
            body, f"{name}_wall_{key}", mujoco.mjtGeom.mjGEOM_BOX, size, pos=pos, material=material, mass=0.15 * p.mass
        )
    # A rim round the top edge: four flat bars over the walls (the opening stays open).
    lip = 0.004
    for key, (pos, size) in walls.items():
        _add(
            body,
            f"{name}_rim_{key}",
            mujoco.mjtGeom.mjGEOM_BOX,
            (size[0] + lip, size[1] + lip, 0.008),
            pos=(pos[0], pos[1], p.height - 0.008),
            rgba=p.rim_rgba,
            collide=False,
        )
    looks = tuple(f"{name}_{part}" for part in ("bottom", "wall_px", "wall_nx", "wall_py", "wall_ny"))
    return Geometry(
        half_height=0.0,
        top=p.height,
        footprint=(hx, hy),
        grasp_width=0.0,
        height=p.height,
        interior=(hx - p.wall, hy - p.wall, p.height),
        look_geoms=looks,
    )


# ----------------------------------------------------------------------------- simple rigid shapes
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


# ----------------------------------------------------------------------------- toy block, board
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


# ----------------------------------------------------------------------------- fruit and vegetables
FRUIT_SHAPES = ("round", "long", "banana", "pear", "carrot")


@dataclass(frozen=True)
class FruitParams:
    """A piece of fruit or a vegetable from a few rigid primitives. ``shape``:

    * ``round``: a sphere of ``radius`` (apple, orange, peach, lime, tomato), with an optional
      stem and leaf;
    * ``long``: an ellipsoid of half lengths ``length / 2``, ``radius``, ``radius`` lying along
      local x (lemon, eggplant, potato, strawberry);
    * ``banana``: three capsules of ``radius`` bent in an arc of total ``length`` in the xy plane;
    * ``pear``: a sphere of ``radius`` with a smaller one (``0.7 radius``) on top;
    * ``carrot``: a thick and a thin capsule along local x, ``length`` long, leaves at the thick end.
    """

    shape: str = "round"
    radius: float = 0.035
    length: float = 0.0
    look: str = "color:red"
    accent_rgba: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """Stem, leaves or cap; alpha 0 for none."""
    mass: float = 0.15
    friction: float = 1.0


def build_fruit(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: FruitParams) -> Geometry:
    if p.shape not in FRUIT_SHAPES:
        raise ValueError(f"fruit shape {p.shape!r}: choose {', '.join(FRUIT_SHAPES)}")
    if p.shape in ("long", "banana", "carrot") and p.length <= 2 * p.radius:
        raise ValueError(f"fruit shape {p.shape!r} needs a length longer than its width (2 radius)")
    material = ctx.material(p.look)
    r = p.radius
    physics = {"material": material, "friction": (p.friction, 0.005, 0.0005), "condim": 6}
    accent = p.accent_rgba[3] > 0
    looks = [f"{name}_flesh"]
    if p.shape == "round":
        _add(body, f"{name}_flesh", mujoco.mjtGeom.mjGEOM_SPHERE, (r,), mass=p.mass, **physics)
        if accent:
            _add(
                body,
                f"{name}_stem",
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                (0.003, 0.008),
                pos=(0, 0, r + 0.004),
                rgba=p.accent_rgba,
                collide=False,
            )
        geo = dict(half_height=r, top=r, footprint=(r,), grasp_width=2 * r, height=2 * r)
    elif p.shape == "long":
        _add(body, f"{name}_flesh", mujoco.mjtGeom.mjGEOM_ELLIPSOID, (p.length / 2, r, r), mass=p.mass, **physics)
        if accent:
            _add(
                body,
                f"{name}_cap",
                mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                (0.008, r * 0.75, r * 0.75),
                pos=(p.length / 2 - 0.004, 0, 0),
                rgba=p.accent_rgba,
                collide=False,
            )
        geo = dict(
            half_height=r,
            top=r,
            footprint=(p.length / 2, r),
            grasp_width=2 * r,
            height=2 * r,
            heading_axis=(1.0, 0.0, 0.0),
        )
    elif p.shape == "banana":
        # Three segments along an arc bulging towards local -y; the middle one is centred on the origin.
        seg = p.length / 3
        bend = 0.35  # rad between neighbouring segments
        for k, (dx, dy, yaw) in enumerate(
            (
                (-seg * math.cos(bend) * 0.98, seg * math.sin(bend) * 0.5, -bend),
                (0.0, 0.0, 0.0),
                (seg * math.cos(bend) * 0.98, seg * math.sin(bend) * 0.5, bend),
            )
        ):
            part = f"{name}_flesh" if k == 1 else f"{name}_end{k}"
            c, s = math.cos(yaw / 2), math.sin(yaw / 2)
            # a capsule's axis is its local z: lay it along x, then turn it by yaw about z
            quat = (c * math.sqrt(0.5), -s * math.sqrt(0.5), c * math.sqrt(0.5), s * math.sqrt(0.5))
            _add(
                body,
                part,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                (r, seg / 2 - r * 0.3),
                pos=(dx, dy, 0),
                quat=quat,
                mass=p.mass / 3,
                **physics,
            )
            if k != 1:
                looks.append(part)
        if accent:
            _add(
                body,
                f"{name}_tip",
                mujoco.mjtGeom.mjGEOM_SPHERE,
                (r * 0.45,),
                pos=(-p.length / 2 + 0.004, seg * math.sin(bend) * 1.1, 0),
                rgba=p.accent_rgba,
                collide=False,
            )
        geo = dict(
            half_height=r,
            top=r,
            footprint=(p.length / 2, r + seg * math.sin(bend) * 0.5),
            grasp_width=2 * r,
            height=2 * r,
            heading_axis=(1.0, 0.0, 0.0),
        )
    elif p.shape == "pear":
        _add(body, f"{name}_flesh", mujoco.mjtGeom.mjGEOM_SPHERE, (r,), mass=p.mass * 0.75, **physics)
        _add(
            body,
            f"{name}_neck",
            mujoco.mjtGeom.mjGEOM_SPHERE,
            (0.7 * r,),
            pos=(0, 0, 0.95 * r),
            mass=p.mass * 0.25,
            **physics,
        )
        looks.append(f"{name}_neck")
        if accent:
            _add(
                body,
                f"{name}_stem",
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                (0.003, 0.009),
                pos=(0, 0, 1.7 * r + 0.006),
                rgba=p.accent_rgba,
                collide=False,
            )
        geo = dict(half_height=r, top=1.65 * r, footprint=(r,), grasp_width=1.4 * r, height=2.65 * r)
    else:  # carrot
        thick = p.length * 0.55
        quat = (math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0)
        _add(
            body,
            f"{name}_flesh",
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            (r, thick / 2 - r),
            pos=(p.length / 2 - thick / 2, 0, 0),
            quat=quat,
            mass=p.mass * 0.7,
            **physics,
        )
        thin = p.length - thick
        _add(
            body,
            f"{name}_tip",
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            (r * 0.55, thin / 2),
            pos=(-p.length / 2 + thin / 2 + 0.004, 0, -r * 0.3),
            quat=quat,
            mass=p.mass * 0.3,
            **physics,
        )
        looks.append(f"{name}_tip")
        if accent:
            _add(
                body,
                f"{name}_leaves",
                mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                (0.02, 0.012, 0.006),
                pos=(p.length / 2 + 0.012, 0, 0.004),
                rgba=p.accent_rgba,
                collide=False,
            )
        geo = dict(
            half_height=r,
            top=r,
            footprint=(p.length / 2, r),
            grasp_width=2 * r,
            height=2 * r,
            heading_axis=(1.0, 0.0, 0.0),
        )
    return Geometry(look_geoms=tuple(looks), **geo)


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


# ----------------------------------------------------------------------------- garment (articulated cloth)
JOINTS_PER_BEND = 2
"""Joint coordinates between two garment segments: yaw (in the cloth's plane) then pitch (droop), rad."""
BEND_LIMIT = 1.6
"""Largest bend about either axis between two segments (rad)."""
GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class GarmentParams:
    """A rolled or crumpled piece of clothing: a chain of soft capsule segments, each hinged to the
    next about its yaw and pitch axes (cloth bends; twisting a rolled garment changes nothing, so
    there is no twist joint and the chain costs two degrees of freedom per bend).

    Deformable at the cost of a few rigid bodies (no flex solver): it bends, drapes over edges and
    dangles when lifted. Grasp it at any segment; the middle one is what the expert takes.
    """

    segments: int = 5
    segment_length: float = 0.075
    radius: float = 0.022
    look: str = "tex:fabric_blue"
    mass: float = 0.15
    """Whole garment (kg)."""
    stiffness: float = 0.0
    """Joint stiffness (N m/rad) towards the straight shape; cloth has none, so it stays as laid down."""
    damping: float = 0.02
    """Joint damping (N m s/rad)."""
    fold_hold: float = 0.35
    """Joint friction as a fraction of the torque one segment's weight exerts about its joint: a
    crumpled garment keeps its folds, and comes to rest (and sleeps) in a heap, yet hangs down when
    lifted. 0 makes the chain swing freely."""


def build_garment(ctx: BuildContext, body: mujoco.MjsBody, name: str, p: GarmentParams) -> Geometry:
    material = ctx.material(p.look)
    seg_mass = p.mass / p.segments
    half = p.segment_length / 2
    friction_loss = p.fold_hold * seg_mass * GRAVITY * half  # N m
    parent = body
    looks = []
    for k in range(p.segments):
        if k == 0:
            link = body
        else:
            link = parent.add_body(name=f"{name}_seg{k}", pos=[p.segment_length, 0, 0])
            for axis_name, axis in (("yaw", (0.0, 0.0, 1.0)), ("pitch", (0.0, 1.0, 0.0))):
                joint = link.add_joint(
                    name=f"{name}_bend{k}_{axis_name}",
                    type=mujoco.mjtJoint.mjJNT_HINGE,
                    axis=list(axis),
                    pos=[-half, 0, 0],
                    stiffness=p.stiffness,
                    damping=p.damping,
                    frictionloss=friction_loss,
                    armature=0.0002,
                )
                joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                joint.range = [-BEND_LIMIT, BEND_LIMIT]
        _add(
            link,
            f"{name}_cloth{k}",
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            (p.radius, half * 0.72),
            material=material,
            quat=(math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0),
            mass=seg_mass,
            friction=(1.0, 0.01, 0.001),
        )
        looks.append(f"{name}_cloth{k}")
        parent = link
    length = p.segments * p.segment_length
    return Geometry(
        half_height=p.radius,
        top=p.radius,
        footprint=(length / 2, p.radius),
        grasp_width=2 * p.radius,
        height=2 * p.radius,
        joints=JOINTS_PER_BEND * (p.segments - 1),
        look_geoms=tuple(looks),
        heading_axis=(1.0, 0.0, 0.0),
    )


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
}


class _NoMaterials:
    def material(self, look: str, repeat: tuple[float, float] = (1.0, 1.0)) -> str:
        return ""


def object_geometry(obj: Any) -> Geometry:
    """The :class:`Geometry` of a card's object (an ``ObjectSpec``), built into a scratch spec."""
    scratch = mujoco.MjSpec().worldbody.add_body()
    return KINDS[obj.kind].build(_NoMaterials(), scratch, obj.name, obj.params)
