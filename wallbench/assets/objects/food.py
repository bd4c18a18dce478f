"""Fruit and vegetables, each from a few rigid primitives."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from wallbench.assets.objects.base import BuildContext, Geometry, _add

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
