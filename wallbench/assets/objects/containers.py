"""Open containers standing on the floor: trash bins and laundry baskets."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

from wallbench.assets.objects.base import BuildContext, Geometry, _add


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
