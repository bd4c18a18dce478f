"""TidyBedroom hooks: crumpled garments on the bed, the pillow askew, the basket's spot; the expert."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from wallbench.assets.objects import JOINTS_PER_BEND
from wallbench.engine.episode import Episode, Pose, pick_objects, pick_surface_looks, yaw_pose
from wallbench.engine.spec import TaskSpec
from wallbench.skills import ExpertContext, ScriptedExpert, Skill, next_to_collect, pick, top_down_rotation
from wallbench.skills.manipulation import drop_into, perpendicular_grasp_yaws, push_at, push_by_driving
from wallbench.skills.motion import bring_within_reach, go_rest, hold, move_tcp
from wallbench.tasks import SampleContext

N_GARMENTS = 3
CARRY_HEIGHT = 1.0  # TCP height over the floor while a garment is carried (robot frame, m)
PILLOW_SQUARE_DEG = 5.0  # the expert turns the pillow until it is this square before pushing it home
HEAD = (0.0, 0.70)
"""Head pan and tilt (rad) from reset to the end (the expert holds it). Looking straight ahead and
40 deg down, the 70 deg view spans 5 to 75 deg below the horizon: the bed from its near edge
(~70 deg down) to the wall, the garments at the near edge, and the basket and pillow whenever
the base has brought them to an arm's shoulder line (~30 deg to the side). The chest's front
edge lies 82 deg down, out of view even with the OOD camera jitter; the old 0.95 tilt (89 deg at
the image's bottom) filled a quarter of the image with it. Panning towards the work is worse:
the working arm's raised upper arm and the chest's corner come into view (the robot's mean share
of the image, on the first seeds: 30-32 % ID / 33-42 % OOD panning straight at the garment,
basket or pillow at 0.8 tilt; 11-13 % / 18-21 % panning half-way at 0.70; 3.5-6 % / 6-7 % straight
ahead at 0.70. tests/test_tidy_bedroom_view.py measures it)."""


@dataclass(frozen=True)
class Params:
    garment_region_x: tuple[float, float]
    garment_region_y: tuple[float, float]
    garment_gap: float
    fold: float
    pillow_offset_y: tuple[float, float]
    pillow_yaw_deg: float


def garment_label(name: str) -> str:
    """``shirt_blue`` -> ``blue shirt``: how a garment is called in subtask texts."""
    parts = name.split("_")
    return " ".join(reversed(parts)) if len(parts) == 2 else " ".join(parts)


Box = tuple[float, float, float, float]  # x_min, x_max, y_min, y_max (world, m)
Disk = tuple[np.ndarray, float]  # points (k, 2) and the clearance radius around them (m)
LaidGarment = tuple[np.ndarray, float, np.ndarray]  # segment centres (n, 2), heading of segment 0, yaw bends (n - 1)


def garment_boxes(spec: TaskSpec) -> tuple[Box, Box]:
    """Where garments lie (world): every point of one on the bed inside the first box, its middle
    within reach in the second (the card's ``garment_region_*``)."""
    cx, cy = spec.scene.table.center
    bed, p = spec.scene.table, spec.params
    bounds = (
        cx - bed.size[0] / 2 + 0.03,
        cx + bed.size[0] / 2 - 0.03,
        cy - bed.size[1] / 2 + 0.05,
        cy + bed.size[1] / 2 - 0.05,
    )
    region = (
        cx + p.garment_region_x[0],
        cx + p.garment_region_x[1],
        cy + p.garment_region_y[0],
        cy + p.garment_region_y[1],
    )
    return bounds, region


def _chain(yaw: float, bends: np.ndarray, half: float, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    """A garment's segment centres with its middle segment at (x, y), and the points the layout
    checks (centres and joints)."""
    headings = yaw + np.concatenate([[0.0], np.cumsum(bends)])
    steps = half * (
        np.stack([np.cos(headings[:-1]), np.sin(headings[:-1])], 1)
        + np.stack([np.cos(headings[1:]), np.sin(headings[1:])], 1)
    )
    centres = np.concatenate([[[0.0, 0.0]], np.cumsum(steps, axis=0)])
    centres = centres - centres[len(centres) // 2] + np.array([x, y])
    return centres, np.concatenate([centres, (centres[:-1] + centres[1:]) / 2])  # segments and joints


def _fits(points: np.ndarray, radius: float, bounds: Box, placed: list[Disk], gap: float) -> bool:
    """Every point on the bed (inside ``bounds``), and clear of everything already placed."""
    on_bed = np.all(
        (points[:, 0] > bounds[0])
        & (points[:, 0] < bounds[1])
        & (points[:, 1] > bounds[2])
        & (points[:, 1] < bounds[3])
    )
    return bool(on_bed) and all(
        np.linalg.norm(points[:, None, :] - other[None, :, :], axis=2).min() > reach + radius + gap
        for other, reach in placed
    )


def _lay_garments(
    rng: np.random.Generator,
    geos: list,
    p: Params,
    region: Box,
    bounds: Box,
    pillow: Disk,
    tries: int = 500,
    rounds: int = 20,
) -> list[LaidGarment]:
    """Lay the garments one after another: each a random heading and folds, its middle in
    ``region`` (within reach), the whole chain on the bed and clear of the pillow and of the
    garments before it. A garment that finds no spot in ``tries`` draws starts a new round from
    the first garment; after ``rounds`` rounds (never seen: none of 20 000 seeds needed even a
    second round) it falls back to :func:`_fallback_layout`, so the sampler never fails."""
    for _ in range(rounds):
        placed, laid = [pillow], []
        for geo in geos:
            n = geo.joints // JOINTS_PER_BEND + 1
            half = geo.footprint[0] / n  # half a segment
            for _ in range(tries):
                yaw = float(rng.uniform(-math.pi, math.pi))
                bends = rng.uniform(-p.fold, p.fold, size=n - 1)
                x, y = float(rng.uniform(region[0], region[1])), float(rng.uniform(region[2], region[3]))
                centres, points = _chain(yaw, bends, half, x, y)
                if _fits(points, geo.footprint[1], bounds, placed, p.garment_gap):
                    break
            else:
                break  # no spot for this garment: a new round
            placed.append((points, geo.footprint[1]))
            laid.append((centres, yaw, bends))
        else:
            return laid
    return _fallback_layout(geos, region, bounds)


def _fallback_layout(geos: list, region: Box, bounds: Box) -> list[LaidGarment]:
    """The deterministic layout of last resort: straight garments lengthwise along the bed (+y),
    alternately at the near and far edge of ``region``, each from the bed's foot end upwards with
    a 10 cm gap to the one before it in its column. For the card's garments (any three, ID or
    OOD, and any pillow draw) it passes the same checks as a sampled layout
    (tests/test_tidy_bedroom_view.py); it is not checked again here."""
    columns = {0: bounds[2] + 0.05, 1: bounds[2] + 0.05}  # the next free y of each column
    xs = (region[0] + 0.01, region[1] - 0.01)
    laid = []
    for i, geo in enumerate(geos):
        n = geo.joints // JOINTS_PER_BEND + 1
        half = geo.footprint[0] / n
        col = i % 2
        low = columns[col]
        y = min(max(low + 2 * half * (n // 2), region[2]), region[3])
        centres, _ = _chain(math.pi / 2, np.zeros(n - 1), half, xs[col], y)
        columns[col] = float(centres[-1][1]) + 0.10
        laid.append((centres, math.pi / 2, np.zeros(n - 1)))
    return laid


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng, p = ctx.spec, ctx.rng, ctx.params
    bindings = pick_objects(spec, ctx.variant, rng)
    cx, cy = spec.scene.table.center
    top = ctx.layout.table_top_z
    bx, by = ctx.variant.value(spec, "layout")["basket"]
    poses: dict[str, Pose] = {
        bindings["basket"]: yaw_pose(
            cx + float(bx),
            cy + float(by),
            ctx.layout.objects[bindings["basket"]].geometry.half_height,  # stands on the floor
            float(rng.uniform(-0.1, 0.1)),
        )
    }
    sx, sy = spec.scene.anchors["pillow_spot"]
    pillow = ctx.layout.objects[bindings["pillow"]].geometry
    px = cx + sx + float(rng.uniform(-0.03, 0.03))
    py = cy + sy + float(rng.uniform(*p.pillow_offset_y))
    poses[bindings["pillow"]] = yaw_pose(
        px, py, top + pillow.half_height, math.radians(float(rng.uniform(-p.pillow_yaw_deg, p.pillow_yaw_deg)))
    )
    garments = [bindings[f"garment_{i}"] for i in range(N_GARMENTS)]
    bounds, region = garment_boxes(spec)
    pillow_disk = (np.array([[px, py]]), math.hypot(*pillow.footprint))
    geos = [ctx.layout.objects[g].geometry for g in garments]
    laid = _lay_garments(rng, geos, p, region, bounds, pillow_disk)
    joints, words = {}, {}
    for i, (g, geo, (centres, yaw, bends)) in enumerate(zip(garments, geos, laid, strict=True)):
        poses[g] = yaw_pose(centres[0][0], centres[0][1], top + geo.half_height, yaw)
        joints[g] = tuple(v for a in bends for v in (float(a), 0.0))  # yaw bends, lying flat
        words[f"garment_{i}"] = garment_label(g)
    looks = pick_surface_looks(spec, ctx.variant, rng)
    episode = ctx.episode(
        bindings, poses, looks, words=words, joint_qpos=joints, details={"basket_end": "foot" if by < 0 else "head"}
    )
    return replace(episode, robot=replace(episode.robot, head=HEAD))  # the task's head pose from the first frame


# ----------------------------------------------------------------------------- expert
class Expert(ScriptedExpert):
    """Lower the torso to the bed, take each garment by its middle with the arm on the basket's
    side, drive to the basket and drop it in; then push the pillow square against the headboard."""

    def plan(self, ctx: ExpertContext) -> Skill:
        words = self.env.episode.words
        ctx.subtask = "Lower the torso to the bed"
        ctx.set_torso(0.0)
        ctx.set_head(*HEAD)
        yield from hold(ctx, 10)
        arm = "right" if ctx.to_robot(ctx.entity_pos("basket"))[1] < 0 else "left"
        stages = self.env.rubric.states
        garments = [f"garment_{i}" for i in range(N_GARMENTS)]
        for _ in range(2 * N_GARMENTS):
            garment = next_to_collect(ctx, garments, [stages[i].reached for i in range(N_GARMENTS)], "basket")
            if garment is None:
                break
            ctx.subtask = f"Pick up the {words[garment]} and put it in the dirty clothes basket"
            if (yield from self._pick_garment(ctx, arm, garment)):
                ctx.subtask = "Move to dirty clothes basket"
                pos, mat = ctx.target(arm)  # carry it high: the dangling ends clear the bed, headboard and basket
                yield from move_tcp(ctx, arm, np.array([pos[0], pos[1], CARRY_HEIGHT]), mat, speed=0.3, tol=0.03)
                yield from bring_within_reach(ctx, arm, ctx.entity_pos("basket"), window=0.05)
                yield from drop_into(ctx, arm, garment, "basket", tcp_height=0.30)
            yield from go_rest(ctx, arm)
        ctx.subtask = "Adjust the pillow at the head of the bed"
        yield from self._straighten_pillow(ctx)
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield

    def _pick_garment(self, ctx: ExpertContext, arm: str, garment: str) -> Skill:
        geo = ctx.geometry(garment)
        middle = (geo.joints // JOINTS_PER_BEND + 1) // 2
        obj = ctx.sim.entity(garment).name
        body = obj if middle == 0 else f"{obj}_seg{middle}"
        pos, _ = ctx.body_pose(body)
        yield from bring_within_reach(ctx, arm, pos, window=0.08)
        pos, mat = ctx.body_pose(body)
        axis = ctx.to_robot_mat(mat)[:, 0]
        psi, _ = perpendicular_grasp_yaws(math.atan2(axis[1], axis[0]), 0.0)
        grasp = ctx.to_robot(pos) + np.array([0.0, 0.0, 0.003])
        return (yield from pick(ctx, arm, garment, grasp, top_down_rotation(psi), approach=0.08, lift=0.30))

    def _straighten_pillow(self, ctx: ExpertContext) -> Skill:
        """Turn the pillow square by nudging its near end sideways, then push it up to the headboard."""
        spot = ctx.entity_pos("pillow_spot")
        middle = (ctx.entity_pos("pillow") + spot) / 2 - np.array([0.0, 0.1, 0.0])
        yield from bring_within_reach(ctx, "right", middle, window=0.05)
        half_x, half_y = ctx.geometry("pillow").footprint
        hover = ctx.geometry("pillow").height + 0.05 - 0.03
        for _ in range(4):
            centre, mat = ctx.entity_pos("pillow"), ctx.entity_mat("pillow")
            yaw = math.atan2(mat[1, 0], mat[0, 0])
            yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2  # the pillow is symmetric end to end
            if abs(yaw) < math.radians(PILLOW_SQUARE_DEG):
                break
            axis = np.array([math.cos(yaw), math.sin(yaw)])
            normal = np.array([-axis[1], axis[0]])  # the pillow's local +y
            near = -1.0 if axis[0] > 0 else 1.0  # which end of the long axis is nearer the robot
            sign = 1.0 if yaw > 0 else -1.0  # push the near end along +y if yaw > 0, else along -y
            contact = centre[:2] + near * axis * (half_x - 0.05) - sign * normal * half_y
            yield from push_at(
                ctx, "right", contact, sign * normal, distance=0.35 * abs(math.sin(yaw)) * half_x * 2 + 0.01
            )
        # Home: fingers behind the pillow's middle, then the base drives it up against the headboard.
        centre = ctx.entity_pos("pillow")
        contact = centre[:2] - np.array([0.0, half_y])
        yield from bring_within_reach(ctx, "right", np.array([*contact, 0.0]), window=0.03)
        yield from push_by_driving(
            ctx, "right", contact, np.array([0.0, 1.0]), spot[1] - centre[1] + 0.012, hover=hover
        )
        ok = bool(np.linalg.norm(ctx.entity_pos("pillow")[:2] - spot[:2]) < 0.03)
        yield from go_rest(ctx, "right")
        return ok
