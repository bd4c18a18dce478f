"""Manipulation skills: approach, grasp, lift, carry, place, release, reorient, push."""

from __future__ import annotations

import math

import numpy as np

from wallbench.assets.objects.base import handled_as
from wallbench.geometry import wrap_angle
from wallbench.skills.context import Array, ExpertContext, Skill
from wallbench.skills.motion import close_gripper, move_tcp, open_gripper

MAX_OPENING = 0.10  # m, the gripper's full opening
FINGERTIP_BELOW_TCP = 0.022
"""How far the fingertips reach below the TCP (m): the TCP stays this high above the table, so the
fingers close over it rather than jam against it (thin things are pinched above their middle)."""


def top_down_rotation(psi: float) -> Array:
    """TCP pointing straight down with the fingers opening along yaw ``psi`` (robot frame)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[-s, c, 0.0], [c, s, 0.0], [0.0, 0.0, -1.0]])


def side_rotation(alpha: float) -> Array:
    """TCP approaching horizontally along yaw ``alpha`` (robot frame), fingers closing horizontally."""
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[0.0, -s, c], [0.0, c, s], [-1.0, 0.0, 0.0]])


def symmetric_yaw(psi: float) -> float:
    """Of ``psi`` and ``psi + pi`` (the same grasp, the gripper being symmetric), the one nearer the
    wrist's rest yaw (fingers opening along robot y, ``pi / 2``)."""
    psi = math.pi / 2 + wrap_angle(psi - math.pi / 2)
    return psi - math.copysign(math.pi, psi - math.pi / 2) if abs(psi - math.pi / 2) > math.pi / 2 else psi


def pushing_rotation(ctx: ExpertContext, side: str, direction_robot: Array) -> Array:
    """Top-down TCP orientation with the closed fingers side by side across a push along
    ``direction_robot``. Closed fingers push the same either way round, so of the two yaws the one
    nearer the current wrist yaw wins (no needless half turns of the wrist)."""
    psi = math.atan2(direction_robot[1], direction_robot[0]) + math.pi / 2
    _, mat = ctx.target(side)
    current = math.atan2(mat[1, 1], mat[0, 1])  # yaw of the TCP's y axis (the finger axis)
    if abs(wrap_angle(psi - current)) > math.pi / 2:
        psi += math.pi
    return top_down_rotation(psi)


def perpendicular_grasp_yaws(axis_yaw: float, turn: float) -> tuple[float, float]:
    """Finger yaws before and after turning a held object by ``turn`` (rad), for a top-down grasp
    across an axis at ``axis_yaw`` (a cup's handle, a utensil's length). Of the two symmetric
    choices the one keeping the wrist nearer its rest (fingers opening along robot y) wins."""
    best: tuple[float, float, float] | None = None
    for psi0 in (axis_yaw + math.pi / 2, axis_yaw - math.pi / 2):
        psi0 = math.pi / 2 + wrap_angle(psi0 - math.pi / 2)
        psi1 = psi0 + turn
        cost = max(abs(psi0 - math.pi / 2), abs(psi1 - math.pi / 2))
        if best is None or cost < best[0]:
            best = (cost, psi0, psi1)
    assert best is not None
    return best[1], best[2]


def opening_for(width: float, margin: float = 0.035) -> float:
    """Gripper opening fraction that clears an object ``width`` m wide by ``margin``."""
    return min(1.0, (width + margin) / MAX_OPENING)


def pick(
    ctx: ExpertContext,
    side: str,
    entity: str,
    grasp_pos: Array,
    grasp_mat: Array,
    approach: float = 0.10,
    lift: float = 0.10,
    speed: float = 0.35,
) -> Skill:
    """Approach ``grasp_pos``/``grasp_mat`` (TCP, robot frame) along the TCP's z axis, grasp, lift.

    Returns True if both fingers hold ``entity`` after the lift.
    """
    width = ctx.geometry(entity).grasp_width
    pre = grasp_pos - grasp_mat[:, 2] * approach
    yield from open_gripper(ctx, side, opening_for(width), max_steps=5)
    if not (yield from move_tcp(ctx, side, pre, grasp_mat, speed=speed, tol=0.01, ang_tol=0.08, settle=40)):
        return False
    yield from move_tcp(ctx, side, grasp_pos, grasp_mat, speed=0.15, tol=0.005, settle=25)
    yield from close_gripper(ctx, side)
    if not ctx.grasping(side, entity):
        yield from open_gripper(ctx, side, opening_for(width))
        yield from move_tcp(ctx, side, pre, grasp_mat, speed=0.2, tol=0.02)
        return False
    pos, mat = ctx.target(side)
    yield from move_tcp(ctx, side, pos + np.array([0.0, 0.0, lift]), mat, speed=0.25, tol=0.02)
    return ctx.grasping(side, entity)


def object_offset(ctx: ExpertContext, side: str, entity: str) -> Array:
    """Held object's centre in the TCP frame (m)."""
    tcp_pos, tcp_mat = ctx.tcp(side)
    return tcp_mat.T @ (ctx.to_robot(ctx.entity_pos(entity)) - tcp_pos)


def place(
    ctx: ExpertContext,
    side: str,
    entity: str,
    goal: Array,
    goal_mat: Array,
    carry_height: float = 0.10,
    clearance: float = 0.004,
    retreat: float = 0.08,
    speed: float = 0.3,
) -> Skill:
    """Carry the held ``entity`` so its centre lands at ``goal`` (robot frame), TCP ending at ``goal_mat``.

    Moves at ``carry_height`` above the goal, descends, releases and backs off along the TCP's
    approach axis. Returns True if the object was still held when it was set down.
    """
    offset = object_offset(ctx, side, entity)
    above = goal + np.array([0.0, 0.0, carry_height + clearance]) - goal_mat @ offset
    pos, mat = ctx.target(side)
    if pos[2] < above[2] - 0.01:
        yield from move_tcp(ctx, side, np.array([pos[0], pos[1], above[2]]), mat, speed=0.25, tol=0.02)
    yield from move_tcp(ctx, side, above, goal_mat, speed=speed, tol=0.01, ang_tol=0.06, settle=30)
    held = ctx.grasping(side, entity)
    if held:  # the object may have slipped in the fingers on the way (turning, say): measure it again
        offset = object_offset(ctx, side, entity)
    down = goal + np.array([0.0, 0.0, clearance]) - goal_mat @ offset
    yield from move_tcp(ctx, side, down, goal_mat, speed=0.1, tol=0.004, settle=20)
    held = held and ctx.grasping(side, entity)
    yield from open_gripper(ctx, side, opening_for(ctx.geometry(entity).grasp_width))
    pos, mat = ctx.target(side)
    yield from move_tcp(ctx, side, pos - mat[:, 2] * retreat, mat, speed=0.2, tol=0.02)
    return held


def push(
    ctx: ExpertContext,
    side: str,
    entity: str,
    goal_world: Array,
    tol: float = 0.012,
    max_pushes: int = 5,
    finger_height: float = 0.007,
    speed: float = 0.12,
    overshoot: float = 0.0,
) -> Skill:
    """Push ``entity`` (a round or box-shaped object) over the table so its centre reaches
    ``goal_world`` (xy).

    Closed fingers pointing down, their tips ``finger_height`` above the surface, slide along the
    line through the object's centre; repeated until within ``tol`` (m). ``overshoot`` pushes that
    much past the goal (against a wall, say, to square a box up). Returns True on success.
    """
    geo = ctx.geometry(entity)
    finger_half = 0.013  # half the closed fingers' depth along the push
    goal = ctx.to_robot(np.array([goal_world[0], goal_world[1], ctx.table_z]))
    tcp_z = goal[2] + finger_height + 0.02  # the TCP sits 2 cm above the fingertips
    # Move between pushes with the fingertips well over the object, never dragging across it.
    hover = max(0.08, geo.half_height * 2 + 0.05 - finger_height)
    yield from close_gripper(ctx, side, max_steps=12)
    for _ in range(max_pushes):
        centre = ctx.to_robot(ctx.entity_pos(entity))
        delta = goal[:2] - centre[:2]
        dist = float(np.linalg.norm(delta))
        if dist < tol:
            return True
        u = delta / dist
        radius = _extent_along(ctx, entity, geo, u)
        rot = pushing_rotation(ctx, side, u)
        start = np.array([*(centre[:2] - u * (radius + finger_half + 0.025)), tcp_z])
        end = np.array([*(goal[:2] - u * (radius + finger_half - 0.002 - overshoot)), tcp_z])
        yield from _line_up_fingers(ctx, side, start, rot, hover)
        yield from move_tcp(ctx, side, end, rot, speed=speed, tol=0.006, settle=10)
        yield from _withdraw(ctx, side, u, hover)
    centre = ctx.to_robot(ctx.entity_pos(entity))
    return float(np.linalg.norm(goal[:2] - centre[:2])) < tol


def _extent_along(ctx: ExpertContext, entity: str, geo, u: Array) -> float:
    """How far an object reaches from its centre along the horizontal direction ``u`` (robot frame)."""
    if len(geo.footprint) == 1:
        return geo.footprint[0]
    mat = ctx.to_robot_mat(ctx.entity_mat(entity))
    return float(abs(u @ mat[:2, 0]) * geo.footprint[0] + abs(u @ mat[:2, 1]) * geo.footprint[1])


def top_down_grasp(ctx: ExpertContext, entity: str, palm_clearance: float = 0.008) -> tuple[Array, float]:
    """Where to take a ball, cylinder (standing or lying), box or fruit from above: the TCP position (robot
    frame) and the finger yaw ``psi``. Fingers close across the object's narrowest horizontal width;
    tall objects are taken near the top, with the palm ``palm_clearance`` above it."""
    geo = ctx.geometry(entity)
    kind = handled_as(ctx.sim.entity(entity).kind, geo)
    centre = ctx.to_robot(ctx.entity_pos(entity))
    mat = ctx.to_robot_mat(ctx.entity_mat(entity))
    psi = math.pi / 2
    top = centre[2] + geo.half_height
    if kind in ("cylinder", "box"):
        up = int(np.argmax(np.abs(mat[2, :])))  # the local axis nearest vertical
        if kind == "cylinder" and up != 2:  # lying: close across it, at mid-height
            axis = mat[:, 2]
            psi = math.atan2(axis[1], axis[0]) + math.pi / 2
            top = centre[2] + geo.footprint[0]
        elif kind == "box":
            half = np.array([geo.footprint[0], geo.footprint[1], geo.half_height])
            horizontal = [k for k in range(3) if k != up]
            narrow = min(horizontal, key=lambda k: half[k])
            axis = mat[:, narrow]
            psi = math.atan2(axis[1], axis[0])
            top = centre[2] + half[up]
    elif kind == "fruit":
        top = centre[2] + geo.top
        if len(geo.footprint) == 2:  # elongated (a banana, a carrot): close across its length
            axis = mat[:, 0]
            psi = math.atan2(axis[1], axis[0]) + math.pi / 2
    psi = symmetric_yaw(psi)
    z = max(centre[2], top - (0.04 - palm_clearance))  # the fingers reach 4 cm below the palm to the TCP
    z = max(z, ctx.to_robot(np.array([0.0, 0.0, ctx.table_z]))[2] + FINGERTIP_BELOW_TCP)
    return np.array([centre[0], centre[1], z]), psi


def drop_into(
    ctx: ExpertContext,
    side: str,
    entity: str,
    container: str,
    height: float = 0.16,
    speed: float = 0.3,
    tcp_height: float | None = None,
) -> Skill:
    """Carry the held ``entity`` over ``container``'s opening, let go from ``height`` above the rim
    (or with the TCP ``tcp_height`` above it, for floppy things), and lift the hand clear. Returns
    True if the object was still held over the opening."""
    rim = ctx.to_robot(ctx.entity_pos(container))
    rim[2] += ctx.geometry(container).top
    pos, mat = ctx.target(side)
    if tcp_height is not None:
        above = rim + np.array([0.0, 0.0, tcp_height])
    else:
        offset = object_offset(ctx, side, entity)
        above = rim + np.array([0.0, 0.0, height + ctx.geometry(entity).half_height]) - mat @ offset
    if pos[2] < above[2] - 0.01:
        yield from move_tcp(ctx, side, np.array([pos[0], pos[1], above[2]]), mat, speed=0.25, tol=0.02)
    yield from move_tcp(ctx, side, above, mat, speed=speed, tol=0.015, ang_tol=0.1, settle=20)
    held = ctx.grasping(side, entity)
    yield from open_gripper(ctx, side)
    for _ in range(8):
        yield
    pos, mat = ctx.target(side)
    yield from move_tcp(ctx, side, pos + np.array([0.0, 0.0, 0.05]), mat, speed=0.2, tol=0.03)
    return held


def _line_up_fingers(ctx: ExpertContext, side: str, start: Array, rot: Array, hover: float) -> Skill:
    """Closed fingers to ``start`` (TCP, robot frame), coming down from ``hover`` above it."""
    yield from move_tcp(ctx, side, start + np.array([0, 0, hover]), rot, speed=0.35, tol=0.01, ang_tol=0.08)
    yield from move_tcp(ctx, side, start, rot, speed=0.15, tol=0.006)


def _withdraw(ctx: ExpertContext, side: str, pushed_along: Array, hover: float) -> Skill:
    """After a push: back the hand off 3 cm against ``pushed_along`` (robot xy), then up by ``hover``."""
    pos, mat = ctx.target(side)
    back = pos - np.array([*(0.03 * pushed_along), 0.0])
    yield from move_tcp(ctx, side, back, mat, speed=0.2, tol=0.02)
    yield from move_tcp(ctx, side, back + np.array([0.0, 0.0, hover]), mat, speed=0.2, tol=0.02)


def _push_line(
    ctx: ExpertContext, side: str, point_world: Array, direction_world: Array, lead: float, finger_height: float
) -> tuple[Array, Array, Array, Array]:
    """For a push at ``point_world`` (xy) along ``direction_world``: the unit direction (world xy and
    robot xy), the pushing hand rotation and the TCP start, ``lead`` (m) short of the point."""
    u = np.asarray(direction_world[:2], dtype=np.float64)
    u = u / np.linalg.norm(u)
    surface = ctx.to_robot(np.array([0.0, 0.0, ctx.table_z]))[2]
    rot_u = ctx.to_robot_mat(np.eye(3))[:2, :2] @ u
    rot = pushing_rotation(ctx, side, rot_u)
    start = ctx.to_robot(np.array([*(np.asarray(point_world[:2]) - u * lead), 0.0]))
    start[2] = surface + finger_height + 0.02  # the TCP sits 2 cm above the fingertips
    return u, rot_u, rot, start


def push_at(
    ctx: ExpertContext,
    side: str,
    point_world: Array,
    direction_world: Array,
    distance: float,
    finger_height: float = 0.03,
    speed: float = 0.1,
    hover: float = 0.08,
) -> Skill:
    """Push with closed fingers at ``point_world`` (on an object's face, xy) along ``direction_world``
    (horizontal) by ``distance`` (m): a nudge that turns or slides a box. Fingertips run
    ``finger_height`` above the surface; between nudges the hand moves ``hover`` higher, which
    must clear the object's top."""
    u, rot_u, rot, start = _push_line(ctx, side, point_world, direction_world, 0.04, finger_height)
    end = ctx.to_robot(np.array([*(np.asarray(point_world[:2]) + u * (distance - 0.013)), 0.0]))
    end[2] = start[2]
    yield from close_gripper(ctx, side, max_steps=12)
    yield from _line_up_fingers(ctx, side, start, rot, hover)
    yield from move_tcp(ctx, side, end, rot, speed=speed, tol=0.006, settle=10)
    yield from _withdraw(ctx, side, rot_u, hover)
    return True


def push_by_driving(
    ctx: ExpertContext,
    side: str,
    point_world: Array,
    direction_world: Array,
    distance: float,
    finger_height: float = 0.03,
    speed: float = 0.15,
    hover: float = 0.08,
) -> Skill:
    """Put the closed fingers against ``point_world`` (xy) and drive the base along the horizontal
    ``direction_world`` by ``distance`` (m) at ``speed`` (m/s), the hand held still in the robot
    frame: a long push the arm alone could not reach."""
    u, rot_u, rot, start = _push_line(ctx, side, point_world, direction_world, 0.03, finger_height)
    yield from close_gripper(ctx, side, max_steps=12)
    yield from _line_up_fingers(ctx, side, start, rot, hover)
    x, y, yaw = (float(v) for v in ctx.base_command())
    steps = max(1, int(math.ceil(distance / (speed * ctx.dt))))
    for i in range(1, steps + 1):
        s = distance * i / steps
        ctx.set_base(x + u[0] * s, y + u[1] * s, yaw)
        yield
    for _ in range(10):
        yield
    yield from _withdraw(ctx, side, rot_u, hover)
    return True
