"""Clothing: a garment as a chain of hinged capsule segments (articulated cloth)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from wallbench.assets.objects.base import BuildContext, Geometry, _add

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
