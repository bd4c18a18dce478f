"""One helper to add a primitive geom to an ``MjSpec`` body, shared by the robot and the objects.

Collision classes (``contype``, ``conaffinity``): the world and objects are ``(1, 3)``, the
robot is ``(2, 1)``, so everything collides except robot geoms with each other.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco

WORLD_COLLISION = (1, 3)
ROBOT_COLLISION = (2, 1)

#: Contact time constant and damping ratio of finger pads and of light, thin objects. MuJoCo's
#: default (0.02 s) scales contact stiffness with the bodies' mass, so a 20 N grip sinks several
#: millimetres into a 60 g utensil and squeezes it out; 5 ms (still above two 2 ms steps) holds it.
STIFF_CONTACT = (0.005, 1.0)


def add_geom(
    body: mujoco.MjsBody,
    name: str,
    gtype: mujoco.mjtGeom,
    size: Sequence[float],
    *,
    pos: Sequence[float] = (0, 0, 0),
    quat: Sequence[float] | None = None,
    fromto: Sequence[float] | None = None,
    rgba: Sequence[float] | None = None,
    material: str = "",
    mass: float | None = None,
    collision: tuple[int, int] | None = WORLD_COLLISION,
    friction: Sequence[float] = (1.0, 0.005, 0.0001),
    condim: int = 3,
    solref: Sequence[float] | None = None,
) -> mujoco.MjsGeom:
    """Add a geom; ``collision=None`` makes it visual only (no contacts, no mass, geom group 1).

    Its colour is ``rgba`` (white if not given), or, with a ``material``, the material's: MuJoCo
    lets a geom's rgba override its material's whenever it differs from the internal default, so
    a geom with a material keeps that default unless ``rgba`` is given (then it tints)."""
    geom = body.add_geom(
        name=name,
        type=gtype,
        size=list(size) + [0.0] * (3 - len(size)),
        pos=list(pos),
        friction=list(friction),
        condim=condim,
    )
    if rgba is not None or not material:
        colour = (1.0, 1.0, 1.0, 1.0) if rgba is None else tuple(rgba)
        geom.rgba = list(colour) + [1.0] * (4 - len(colour))
    if quat is not None:
        geom.quat = list(quat)
    if fromto is not None:
        geom.fromto = list(fromto)
    if material:
        geom.material = material
    if mass is not None:
        geom.mass = mass
    if solref is not None:
        geom.solref = list(solref)
    if collision is None:
        geom.contype = geom.conaffinity = 0
        geom.density = 0.0
        geom.group = 1
    else:
        geom.contype, geom.conaffinity = collision
    return geom
