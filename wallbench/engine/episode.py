"""Episodes: everything that one ``reset(seed=)`` decides, as a frozen, JSON-able value.

All randomness flows from the ``np.random.Generator`` created from the reset seed and passed
explicitly to the samplers here and in the task hooks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from wallbench.assets.textures import DEFAULT_LOOKS
from wallbench.engine.spec import TaskSpec
from wallbench.engine.variant import Variant


@dataclass(frozen=True)
class Pose:
    pos: tuple[float, float, float]
    """World position (m)."""
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """World orientation (w, x, y, z)."""


@dataclass(frozen=True)
class Lighting:
    key_dir: tuple[float, float, float]
    key_diffuse: tuple[float, float, float]
    fill_diffuse: tuple[float, float, float]


@dataclass(frozen=True)
class RobotInit:
    base: tuple[float, float, float]
    """World x, y (m), yaw (rad)."""
    torso: float
    head: tuple[float, float]
    arms: Mapping[str, tuple[float, ...]]
    """Arm joint angles per side (rad)."""
    gripper: float = 1.0
    """Opening fraction of both grippers, 1 = fully open."""


@dataclass(frozen=True)
class Episode:
    task: str
    seed: int | None
    split: str
    ood_axes: tuple[str, ...]
    bindings: Mapping[str, str]
    """Entity (role or hook-defined name) -> pool object."""
    poses: Mapping[str, Pose]
    """Initial pose of every object in play; pool objects not listed wait outside the room."""
    looks: Mapping[str, str]
    """Look slot (surface or object) -> look string."""
    lighting: Lighting
    camera_offset: tuple[float, ...]
    """Head camera jitter: dx, dy, dz (m, camera frame) and rotation vector (rad, camera frame)."""
    robot: RobotInit
    instruction: str
    words: Mapping[str, str] = field(default_factory=dict)
    """Values of the ``{placeholders}`` in stage subtask texts (e.g. a ball's colour)."""
    joint_qpos: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    """Internal joint positions of articulated objects (after their free joint), in qpos order."""
    details: Mapping[str, Any] = field(default_factory=dict)
    """Task-specific facts about the initial state (e.g. which initial-state modes were drawn)."""
    groups: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Group name -> the entities (roles) that count as interchangeable this episode (e.g. every
    block showing the letter a slot needs). A group may be empty: stages naming it do not apply."""

    def to_json(self) -> dict[str, Any]:
        return _jsonable(asdict(self))


def _jsonable(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# --------------------------------------------------------------------------- generic samplers
def pick_objects(spec: TaskSpec, variant: Variant, rng: np.random.Generator) -> dict[str, str]:
    """One pool object per role, from the split's candidates of the ``objects`` axis."""
    axis = spec.axes.get("objects")
    if axis is None:
        return {}
    table = variant.value(spec, "objects")
    chosen: dict[str, str] = {}
    for role in axis.id:
        free = [o for o in table[role] if o not in chosen.values()]
        if not free:
            raise ValueError(f"{spec.id}: no unused object left for role {role!r}")
        chosen[role] = free[int(rng.integers(len(free)))]
    return chosen


def pick_surface_looks(spec: TaskSpec, variant: Variant, rng: np.random.Generator) -> dict[str, str]:
    looks = dict(DEFAULT_LOOKS)
    if "textures" in spec.axes:
        for surface, options in variant.value(spec, "textures").items():
            looks[surface] = options[int(rng.integers(len(options)))]
    return looks


def sample_lighting(spec: TaskSpec, variant: Variant, rng: np.random.Generator) -> Lighting:
    """Key light from an azimuth/elevation range, intensity range and colour tint (``lighting`` axis)."""
    cfg = dict(variant.value(spec, "lighting")) if "lighting" in spec.axes else {}
    lo, hi = cfg.get("intensity", (0.8, 0.8))
    az_lo, az_hi = cfg.get("azimuth_deg", (20.0, 20.0))
    el_lo, el_hi = cfg.get("elevation_deg", (65.0, 65.0))
    tint = float(cfg.get("tint", 0.0))
    intensity = float(rng.uniform(lo, hi))
    az = math.radians(float(rng.uniform(az_lo, az_hi)))
    el = math.radians(float(rng.uniform(el_lo, el_hi)))
    direction = (-math.cos(el) * math.cos(az), -math.cos(el) * math.sin(az), -math.sin(el))
    colour = 1.0 + tint * rng.uniform(-1.0, 1.0, size=3)
    key = tuple(float(v) for v in np.clip(intensity * 0.85 * colour, 0.0, 1.5))
    fill = tuple(float(v) for v in np.clip(intensity * 0.35 * colour, 0.0, 1.0))
    return Lighting(key_dir=direction, key_diffuse=key, fill_diffuse=fill)  # type: ignore[arg-type]


def sample_camera_offset(spec: TaskSpec, variant: Variant, rng: np.random.Generator) -> tuple[float, ...]:
    cfg = dict(variant.value(spec, "camera")) if "camera" in spec.axes else {}
    pos = float(cfg.get("pos_jitter", 0.0))
    rot = math.radians(float(cfg.get("rot_jitter_deg", 0.0)))
    values = np.concatenate([rng.uniform(-pos, pos, 3), rng.uniform(-rot, rot, 3)])
    return tuple(float(v) for v in values)


def pick_instruction(spec: TaskSpec, variant: Variant, rng: np.random.Generator, **fields: str) -> str:
    """A template from the ``instruction`` axis, formatted with ``fields`` (``{name}`` placeholders)."""
    templates = variant.value(spec, "instruction")
    template = templates[int(rng.integers(len(templates)))]
    return template.format(**fields)


def yaw_pose(x: float, y: float, z: float, yaw: float) -> Pose:
    return Pose((float(x), float(y), float(z)), (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)))


def flipped_yaw_pose(x: float, y: float, z: float, yaw: float) -> Pose:
    """Upside down (rotated pi about the world x axis after the yaw)."""
    c, s = math.cos(yaw / 2), math.sin(yaw / 2)
    # q = yaw(z) * rot_x(pi)
    return Pose((float(x), float(y), float(z)), (0.0, c, s, 0.0))


def place_disks(
    rng: np.random.Generator,
    regions: Sequence[tuple[float, float, float, float]],
    radii: Sequence[float],
    min_gap: float,
    taken: Sequence[tuple[float, float, float]] = (),
    tries: int = 200,
    restarts: int = 0,
) -> list[tuple[float, float]]:
    """Non-overlapping disk centres; never fails for a layout that has room.

    ``regions[i]`` is (x_lo, x_hi, y_lo, y_hi) for disk ``i`` (world xy); ``taken`` are disks
    (x, y, r) already placed. Rejection sampling first: a disk that finds no room in ``tries``
    draws starts the whole layout again, up to ``restarts`` times. Should that run out (crowded
    layouts, unlucky draws), each disk is drawn uniformly from the points of a
    :data:`GRID_STEP` grid over its region where it fits, which fails only when no such point is
    left, retried :data:`GRID_RETRIES` times; then, deterministically, each disk goes to the first
    point where it fits along its region's longer side (first-fit packing). Only a layout with no
    room for its disks at all (a card error, which the sampler tests over thousands of seeds would
    show) raises :class:`RuntimeError`. The fallback draws from ``rng`` too, so the result is still a function
    of the seed; seeds that rejection sampling places get the same layout as before.
    """
    for _ in range(restarts + 1):
        placed = _place_disks_once(rng, regions, radii, min_gap, taken, tries)
        if placed is not None:
            return placed
    for _ in range(GRID_RETRIES):
        placed = _place_disks_on_grid(rng, regions, radii, min_gap, taken)
        if placed is not None:
            return placed
    placed = _place_disks_on_grid(rng, regions, radii, min_gap, taken, packed=True)
    if placed is not None:
        return placed
    raise RuntimeError(
        f"no room for disks of radii {list(radii)} in regions {list(regions)} (gap {min_gap}) next to "
        f"{len(taken)} placed ones: the card's layout is too crowded"
    )


GRID_STEP = 0.005
"""Spacing (m) of the candidate points :func:`place_disks` falls back to."""
GRID_RETRIES = 20


def _fits(x: float, y: float, radius: float, min_gap: float, placed: Sequence[tuple[float, float, float]]) -> bool:
    return all(math.hypot(x - px, y - py) >= radius + pr + min_gap for px, py, pr in placed)


def _place_disks_once(
    rng: np.random.Generator,
    regions: Sequence[tuple[float, float, float, float]],
    radii: Sequence[float],
    min_gap: float,
    taken: Sequence[tuple[float, float, float]],
    tries: int,
) -> list[tuple[float, float]] | None:
    placed: list[tuple[float, float, float]] = list(taken)
    out: list[tuple[float, float]] = []
    for region, radius in zip(regions, radii):
        for _ in range(tries):
            x = float(rng.uniform(region[0], region[1]))
            y = float(rng.uniform(region[2], region[3]))
            if _fits(x, y, radius, min_gap, placed):
                placed.append((x, y, radius))
                out.append((x, y))
                break
        else:
            return None
    return out


def _place_disks_on_grid(
    rng: np.random.Generator,
    regions: Sequence[tuple[float, float, float, float]],
    radii: Sequence[float],
    min_gap: float,
    taken: Sequence[tuple[float, float, float]],
    packed: bool = False,
) -> list[tuple[float, float]] | None:
    placed = np.asarray(list(taken), dtype=np.float64).reshape(-1, 3)
    out: list[tuple[float, float]] = []
    for (x_lo, x_hi, y_lo, y_hi), radius in zip(regions, radii):
        xs = np.linspace(x_lo, x_hi, max(2, int((x_hi - x_lo) / GRID_STEP) + 1))
        ys = np.linspace(y_lo, y_hi, max(2, int((y_hi - y_lo) / GRID_STEP) + 1))
        grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        if len(placed):
            dist = np.linalg.norm(grid[:, None, :] - placed[None, :, :2], axis=-1)
            grid = grid[np.all(dist >= radius + placed[None, :, 2] + min_gap, axis=1)]
        if not len(grid):
            return None
        if packed:  # the fitting point furthest towards the region's low end, along its longer side
            along = 0 if x_hi - x_lo >= y_hi - y_lo else 1
            choice = int(np.lexsort((grid[:, 1 - along], grid[:, along]))[0])
        else:
            choice = int(rng.integers(len(grid)))
        x, y = (float(v) for v in grid[choice])
        placed = np.vstack([placed, [x, y, radius]])
        out.append((x, y))
    return out


def sample_robot_init(
    spec: TaskSpec,
    emap: Any,
    rng: np.random.Generator,
    base_jitter: float = 0.01,
    yaw_jitter_deg: float = 1.5,
    joint_jitter: float = 0.02,
) -> RobotInit:
    """The home posture at the card's start pose, with a small jitter of base and arm joints."""
    x, y, yaw = spec.scene.robot_start
    base = (
        x + float(rng.uniform(-base_jitter, base_jitter)),
        y + float(rng.uniform(-base_jitter, base_jitter)),
        yaw + math.radians(float(rng.uniform(-yaw_jitter_deg, yaw_jitter_deg))),
    )
    arms = {
        side: tuple(float(q + rng.uniform(-joint_jitter, joint_jitter)) for q in arm.rest_pose)
        for side, arm in emap.arms.items()
    }
    return RobotInit(base=base, torso=emap.home_torso, head=tuple(emap.home_head), arms=arms)  # type: ignore[arg-type]


def lying_pose(x: float, y: float, z: float, yaw: float) -> Pose:
    """On its side: the local z axis turned horizontal (a quarter turn about x), then ``yaw`` about world z."""
    c, s, r = math.cos(yaw / 2), math.sin(yaw / 2), math.sqrt(0.5)
    return Pose((float(x), float(y), float(z)), (c * r, c * r, s * r, s * r))
