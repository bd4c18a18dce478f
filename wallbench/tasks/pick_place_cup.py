"""PickPlaceCup hooks: initial states (inverted cup, misoriented handle, misplaced plate) and the expert."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wallbench.engine.episode import (
    Episode,
    flipped_yaw_pose,
    pick_objects,
    pick_surface_looks,
    place_disks,
    yaw_pose,
)
from wallbench.geometry import wrap_angle
from wallbench.skills import (
    ExpertContext,
    ScriptedExpert,
    Skill,
    pick,
    place,
    push,
    side_rotation,
    top_down_rotation,
)
from wallbench.skills.manipulation import perpendicular_grasp_yaws
from wallbench.skills.motion import close_gripper, go_rest, retreat_up, turn_tcp
from wallbench.tasks import SampleContext


@dataclass(frozen=True)
class Params:
    p_plate_misplaced: float
    p_cup_inverted: float
    plate_offset: tuple[float, float]
    plate_jitter: float
    cup_region_x: tuple[float, float]
    cup_region_y: tuple[float, float]
    handle_target: tuple[float, float, float]


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng, p = ctx.spec, ctx.rng, ctx.params
    bindings = pick_objects(spec, ctx.variant, rng)
    cup = ctx.layout.objects[bindings["cup"]].geometry
    plate = ctx.layout.objects[bindings["plate"]].geometry
    cx, cy = spec.scene.table.center
    top = ctx.layout.table_top_z
    side = 1.0 if rng.random() < 0.5 else -1.0  # the cup starts on this side (+y is the robot's left)
    misplaced = bool(rng.random() < p.p_plate_misplaced)
    if misplaced:
        offset = float(rng.uniform(*p.plate_offset))
        plate_xy = (cx + float(rng.uniform(-0.04, 0.04)), cy - side * offset)
    else:
        plate_xy = (
            cx + float(rng.uniform(-p.plate_jitter, p.plate_jitter)),
            cy + float(rng.uniform(-p.plate_jitter, p.plate_jitter)),
        )
    cup_reach = cup.footprint[0] + 0.03  # handle included
    y_lo, y_hi = (cy + side * p.cup_region_y[0], cy + side * p.cup_region_y[1])
    (cup_xy,) = place_disks(
        rng,
        [(cx + p.cup_region_x[0], cx + p.cup_region_x[1], min(y_lo, y_hi), max(y_lo, y_hi))],
        [cup_reach],
        min_gap=0.02,
        taken=[(plate_xy[0], plate_xy[1], plate.footprint[0])],
    )
    inverted = bool(rng.random() < p.p_cup_inverted)
    handle_yaw = float(rng.uniform(-math.pi, math.pi))
    cup_z = top + cup.half_height
    cup_pose = (flipped_yaw_pose if inverted else yaw_pose)(cup_xy[0], cup_xy[1], cup_z, handle_yaw)
    poses = {
        bindings["plate"]: yaw_pose(
            plate_xy[0], plate_xy[1], top + plate.half_height, float(rng.uniform(-math.pi, math.pi))
        ),
        bindings["cup"]: cup_pose,
    }
    looks = pick_surface_looks(spec, ctx.variant, rng)
    details = {
        "plate_misplaced": misplaced,
        "cup_inverted": inverted,
        "cup_side": "left" if side > 0 else "right",
        "handle_yaw": handle_yaw,
    }
    return ctx.episode(bindings, poses, looks, details=details)


# ----------------------------------------------------------------------------- expert
PALM_TO_TCP = 0.04  # the fingers reach 4 cm from the palm to the TCP
SIDE_GRASP_MIN_HEIGHT = 0.045  # a horizontal hand keeps its TCP this high over the table (m)
FLIP_HANDLE_TOL = math.radians(40)  # the flip's side grasp wants the handle within this of straight ahead
FLIP_SPOT_TOL = 0.05  # and the cup within this of the arm's flipping spot (m)
FLIP_SPOT = (-0.04, 0.20)  # flipping spot: from the table centre, forward and to each side (m)


class Expert(ScriptedExpert):
    """Push the plate to the centre, turn an inverted cup upright, then carry the cup onto the
    plate turning its handle to the right. Re-plans from the observed state after every step."""

    def plan(self, ctx: ExpertContext) -> Skill:
        params: Params = self.env.spec_task.params
        for _ in range(10):
            centre = ctx.entity_pos("table_center")
            plate = ctx.entity_pos("plate")
            if np.linalg.norm(plate[:2] - centre[:2]) > 0.015:
                ctx.subtask = "Move the plate to the center of the table"
                side = _side_of(ctx, plate)
                yield from push(ctx, side, "plate", centre[:2])
                yield from go_rest(ctx, side)
                continue
            if ctx.entity_mat("cup")[2, 2] < 0.5:
                ctx.subtask = "Turn the cup upright"
                yield from self._flip_cup(ctx)
                continue
            if not self.env.rubric.success:
                ctx.subtask = "Put the cup on the plate"
                yield from self._cup_to_plate(ctx, params)
                if self.env.rubric.success or _cup_on_plate(ctx):
                    break
                continue
            break
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield

    def _flip_cup(self, ctx: ExpertContext) -> Skill:
        """Side grasp, half a turn about the approach axis, set down upright.

        The flip runs from one well-reached spot per arm, the handle pointing away from the robot
        between the fingertips; a cup elsewhere, or turned otherwise, is first carried there
        (top-down grasp, turned on the way)."""
        cup = ctx.to_robot(ctx.entity_pos("cup"))
        side = _side_of(ctx, ctx.entity_pos("cup"))
        staging = _staging_spot(ctx, side)
        if abs(_handle_yaw(ctx)) > FLIP_HANDLE_TOL or np.linalg.norm(cup[:2] - staging[:2]) > FLIP_SPOT_TOL:
            yield from self._relocate(ctx, side, staging, handle_yaw=0.0)
            return False
        # Grasp high enough that the wrist clears the table, before and after the half turn.
        height = ctx.geometry("cup").half_height * 2
        above_table = max(height / 2, SIDE_GRASP_MIN_HEIGHT)
        grasp_mat = side_rotation(0.0)
        grasp = cup - grasp_mat[:, 2] * 0.004 + np.array([0.0, 0.0, above_table - height / 2])
        if not (yield from pick(ctx, side, "cup", grasp, grasp_mat, approach=0.10, lift=0.12)):
            yield from go_rest(ctx, side)
            return False
        # Half a turn about the approach axis, the way that keeps the wrist roll inside its range.
        wrist = ctx.sim.data.qpos[ctx.sim.robot.arms[side].joint_qpos[-1]]
        turn = -math.pi if wrist > 0 else math.pi
        yield from turn_tcp(ctx, side, turn, ang_speed=2.5)
        _, flipped = ctx.target(side)
        goal = cup.copy()
        goal[2] = ctx.to_robot(np.array([0, 0, ctx.table_z]))[2] + ctx.geometry("cup").half_height
        drop = max(height - above_table, SIDE_GRASP_MIN_HEIGHT) - (height - above_table)
        yield from place(ctx, side, "cup", goal, flipped, carry_height=0.03, clearance=drop + 0.004, retreat=0.10)
        yield from close_gripper(ctx, side, max_steps=10)
        yield from retreat_up(ctx, side, 0.10)
        yield from turn_tcp(ctx, side, -turn, ang_speed=2.5)  # unwind before going home
        yield from go_rest(ctx, side)
        return True

    def _relocate(self, ctx: ExpertContext, side: str, dest: np.ndarray, handle_yaw: float) -> Skill:
        """Top-down grasp, carry the cup to ``dest`` (robot frame), turning its handle to ``handle_yaw``."""
        cup = ctx.to_robot(ctx.entity_pos("cup"))
        h = _handle_yaw(ctx)
        psi0, psi1 = perpendicular_grasp_yaws(h, wrap_angle(handle_yaw - h))
        grasp = cup + np.array([0.0, 0.0, _top_grasp_height(ctx)])
        if (yield from pick(ctx, side, "cup", grasp, top_down_rotation(psi0), lift=0.06)):
            goal = np.array([dest[0], dest[1], cup[2]])
            yield from place(ctx, side, "cup", goal, top_down_rotation(psi1), carry_height=0.02)
        yield from go_rest(ctx, side)
        return True

    def _cup_to_plate(self, ctx: ExpertContext, params: Params) -> Skill:
        cup_w = ctx.entity_pos("cup")
        cup = ctx.to_robot(cup_w)
        side = _side_of(ctx, cup_w)
        h = _handle_yaw(ctx)
        target_w = np.array(params.handle_target, dtype=np.float64)
        target = ctx.to_robot_mat(np.eye(3)) @ target_w
        psi0, psi1 = perpendicular_grasp_yaws(h, wrap_angle(math.atan2(target[1], target[0]) - h))
        grasp = cup + np.array([0.0, 0.0, _top_grasp_height(ctx)])
        if not (yield from pick(ctx, side, "cup", grasp, top_down_rotation(psi0), lift=0.12)):
            yield from go_rest(ctx, side)
            return False
        plate = ctx.to_robot(ctx.entity_pos("plate"))
        goal = plate + np.array([0.0, 0.0, ctx.geometry("plate").top + ctx.geometry("cup").half_height])
        ok = yield from place(ctx, side, "cup", goal, top_down_rotation(psi1))
        yield from go_rest(ctx, side)
        return ok


def _staging_spot(ctx: ExpertContext, side: str) -> np.ndarray:
    """Where an arm flips the cup (robot frame): in front of its shoulder, clear of a centred plate."""
    centre = ctx.entity_pos("table_center")
    sign = 1.0 if side == "left" else -1.0
    return ctx.to_robot(centre + np.array([FLIP_SPOT[0], sign * FLIP_SPOT[1], 0.0]))


def _top_grasp_height(ctx: ExpertContext) -> float:
    """TCP height over the cup's centre for a top-down grasp: the palm stays 8 mm above the rim."""
    return ctx.geometry("cup").half_height - PALM_TO_TCP + 0.008


def _side_of(ctx: ExpertContext, point_world: np.ndarray) -> str:
    return "left" if ctx.to_robot(point_world)[1] > 0 else "right"


def _handle_yaw(ctx: ExpertContext) -> float:
    """Heading of the cup's handle in the robot frame (rad)."""
    axis = ctx.to_robot_mat(ctx.entity_mat("cup")) @ np.array([1.0, 0.0, 0.0])
    return math.atan2(axis[1], axis[0])


def _cup_on_plate(ctx: ExpertContext) -> bool:
    cup, plate = ctx.entity_pos("cup"), ctx.entity_pos("plate")
    return bool(np.linalg.norm(cup[:2] - plate[:2]) < ctx.geometry("plate").footprint[0] - 0.02)
