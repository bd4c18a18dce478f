"""Motion skills: smooth TCP moves, gripper actions, base navigation."""

from __future__ import annotations

import math

import numpy as np

from wallbench.geometry import axis_angle_to_mat, mat_to_axis_angle, wrap_angle
from wallbench.skills.context import Array, ExpertContext, Skill


def _smooth(t: float) -> float:
    """Ease-in-out profile on [0, 1] (zero velocity at both ends)."""
    return t * t * (3.0 - 2.0 * t)


def move_tcp(
    ctx: ExpertContext,
    side: str,
    pos: Array,
    mat: Array | None = None,
    speed: float = 0.35,
    ang_speed: float = 1.8,
    tol: float = 0.006,
    ang_tol: float = 0.05,
    settle: int = 30,
) -> Skill:
    """Move the TCP target along a straight line (and a slerp) to ``pos``/``mat`` (robot frame).

    ``speed`` in m/s and ``ang_speed`` in rad/s are peak speeds of the profile. Returns True once
    the measured TCP is within ``tol`` (m) and ``ang_tol`` (rad) of the goal.
    """
    p0, r0 = ctx.target(side)
    goal_mat = r0 if mat is None else np.asarray(mat)
    goal = np.asarray(pos, dtype=np.float64)
    rel = mat_to_axis_angle(r0.T @ goal_mat)
    dist = float(np.linalg.norm(goal - p0))
    angle = float(np.linalg.norm(rel))
    steps = max(1, math.ceil(1.5 * max(dist / speed, angle / ang_speed) / ctx.dt))
    for i in range(1, steps + 1):
        s = _smooth(i / steps)
        ctx.set_target(side, p0 + s * (goal - p0), r0 @ axis_angle_to_mat(s * rel))
        yield
    for _ in range(settle):
        err, ang = ctx.tcp_error(side)
        if err < tol and ang < ang_tol:
            return True
        yield
    err, ang = ctx.tcp_error(side)
    return err < tol and ang < ang_tol


def hold(ctx: ExpertContext, steps: int) -> Skill:
    for _ in range(steps):
        yield
    return True


def _gripper_to(ctx: ExpertContext, side: str, opening: float, max_steps: int) -> Skill:
    ctx.set_gripper(side, opening)
    last = ctx.sim.gripper_opening(side)
    still = 0
    for _ in range(max_steps):
        yield
        now = ctx.sim.gripper_opening(side)
        still = still + 1 if abs(now - last) < 0.002 else 0
        last = now
        if still >= 3:
            break
    return True


def close_gripper(ctx: ExpertContext, side: str, max_steps: int = 25) -> Skill:
    """Close until the fingers stop (on an object or fully shut)."""
    return (yield from _gripper_to(ctx, side, 0.0, max_steps))


def open_gripper(ctx: ExpertContext, side: str, opening: float = 1.0, max_steps: int = 20) -> Skill:
    return (yield from _gripper_to(ctx, side, opening, max_steps))


def release(ctx: ExpertContext, side: str, opening: float = 1.0) -> Skill:
    yield from open_gripper(ctx, side, opening)
    return True


def retreat_up(ctx: ExpertContext, side: str, height: float = 0.10, speed: float = 0.3) -> Skill:
    pos, mat = ctx.target(side)
    return (yield from move_tcp(ctx, side, pos + np.array([0.0, 0.0, height]), mat, speed=speed, tol=0.02))


def go_rest(ctx: ExpertContext, side: str, speed: float = 0.4) -> Skill:
    pos, mat = ctx.rest[side]
    return (yield from move_tcp(ctx, side, pos, mat, speed=speed, tol=0.03, ang_tol=0.2))


def move_base(
    ctx: ExpertContext,
    x: float,
    y: float,
    yaw: float,
    tol: float = 0.02,
    yaw_tol: float = 0.03,
    max_steps: int = 300,
    stall_steps: int = 25,
    settle_tol: float = 0.004,
) -> Skill:
    """Drive the holonomic base to a world pose (the controller limits its speed).

    Once within ``tol`` (m) and ``yaw_tol`` (rad) it waits for the base to come to rest (or within
    ``settle_tol``), so targets then given in the robot frame stay put in the world. Returns False
    if it is not there within ``max_steps``, or stops short (blocked) for ``stall_steps`` steps in
    a row."""
    ctx.set_base(x, y, yaw)
    last = ctx.sim.base_pose()
    still = 0
    arrived = False
    for _ in range(max_steps):
        yield
        bx, by, byaw = ctx.sim.base_pose()
        dist = math.hypot(bx - x, by - y)
        moved = math.hypot(bx - last[0], by - last[1]) + abs(wrap_angle(byaw - last[2]))
        still = still + 1 if moved < 1e-4 else 0
        last = (bx, by, byaw)
        arrived = arrived or (dist < tol and abs(wrap_angle(byaw - yaw)) < yaw_tol)
        if arrived and ((dist < settle_tol and abs(wrap_angle(byaw - yaw)) < yaw_tol / 4) or still >= 3):
            return True
        if still >= stall_steps:
            return False
    return arrived


def turn_tcp(
    ctx: ExpertContext,
    side: str,
    angle: float,
    axis: int = 2,
    ang_speed: float = 2.0,
    ang_tol: float = 0.06,
    settle: int = 30,
) -> Skill:
    """Rotate the TCP target by ``angle`` (rad, sign respected) about its own ``axis`` (0 x, 1 y, 2 z).

    Unlike :func:`move_tcp`, which takes the shortest rotation, this turns the stated way: used
    to keep a wrist clear of its joint limits on half turns.
    """
    pos, r0 = ctx.target(side)
    local = np.zeros(3)
    local[axis] = 1.0
    steps = max(1, math.ceil(1.5 * abs(angle) / ang_speed / ctx.dt))
    for i in range(1, steps + 1):
        ctx.set_target(side, pos, r0 @ axis_angle_to_mat(local * angle * _smooth(i / steps)))
        yield
    for _ in range(settle):
        if ctx.tcp_error(side)[1] < ang_tol:
            return True
        yield
    return ctx.tcp_error(side)[1] < ang_tol


def bring_within_reach(ctx: ExpertContext, side: str, point_world: Array, window: float = 0.14) -> Skill:
    """Shift the base sideways (robot y) until ``point_world`` lies within ``window`` (m) of the
    ``side`` arm mount's line (measured on the robot, so any embodiment's shoulders work)."""
    shoulder_y = float(ctx.sim.mount_pose(side)[0][1])
    offset = ctx.to_robot(point_world)[1] - shoulder_y
    if abs(offset) <= window:
        return True
    x, y, yaw = ctx.sim.base_pose()
    shift = offset - math.copysign(window * 0.5, offset)
    return (yield from move_base(ctx, x - math.sin(yaw) * shift, y + math.cos(yaw) * shift, yaw))


def together(*skills: Skill) -> Skill:
    """Run skills side by side, one control step each per step (e.g. one per arm); returns their results."""
    results: list[bool | None] = [None] * len(skills)
    running = list(range(len(skills)))
    while running:
        for i in list(running):
            try:
                next(skills[i])
            except StopIteration as stop:
                results[i] = stop.value
                running.remove(i)
        if running:
            yield
    return all(bool(r) for r in results)
