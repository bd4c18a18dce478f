"""SetTable hooks: the centre pile's layouts, the fruit distractors at the far edge, and the expert
that sets both places."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wallbench.engine.episode import Episode, Pose, pick_objects, pick_surface_looks, yaw_pose
from wallbench.engine.spec import TaskSpec
from wallbench.geometry import wrap_angle
from wallbench.skills import ExpertContext, ScriptedExpert, Skill, pick, place, top_down_rotation
from wallbench.skills.manipulation import FINGERTIP_BELOW_TCP, perpendicular_grasp_yaws, symmetric_yaw
from wallbench.skills.motion import bring_within_reach, go_rest, move_base, retreat_up, together
from wallbench.tasks import SampleContext
from wallbench.tasks.distractors import check_distractors, pick_distractors, place_distractors

PLACES = ("left", "right")
CUTLERY = ("knife_a", "knife_b", "fork_a", "fork_b")


@dataclass(frozen=True)
class Params:
    p_flip_ood: float
    """In the scattered layout, the chance that a utensil points at the robot."""


def check_spec(spec: TaskSpec) -> None:
    check_distractors(spec)


def sample_episode(ctx: SampleContext) -> Episode:
    spec, rng = ctx.spec, ctx.rng
    bindings = pick_objects(spec, ctx.variant, rng)
    layout = ctx.variant.value(spec, "layout")
    cx, cy = spec.scene.table.center
    top = ctx.layout.table_top_z
    jitter = float(layout["jitter"])
    yaw_lim = math.radians(float(layout["yaw_deg"]))
    scattered = layout["style"] == "scattered"

    def value(key: str) -> float:
        v = layout[key]
        if isinstance(v, tuple):
            return float(rng.uniform(*v))
        return float(v) + float(rng.uniform(-jitter, jitter))

    plate_sides = [1.0, -1.0] if rng.random() < 0.5 else [-1.0, 1.0]
    poses: dict[str, Pose] = {}
    for role, sign in zip(("plate_a", "plate_b"), plate_sides):
        obj = bindings[role]
        x, y = cx + value("plate_x"), cy + sign * abs(value("plate_y"))
        poses[obj] = yaw_pose(x, y, top + ctx.layout.objects[obj].geometry.half_height, 0.0)
    slots = list(layout["cutlery_y"]) if not scattered else list(np.linspace(*layout["cutlery_y"], 4))
    plates = [
        (poses[bindings[r]].pos[:2], ctx.layout.objects[bindings[r]].geometry.footprint[0])
        for r in ("plate_a", "plate_b")
    ]
    for _ in range(200):  # resample the row until nothing overlaps (turned cutlery may reach a plate)
        order = rng.permutation(len(CUTLERY))
        utensils = []
        for role, k in zip(CUTLERY, order):
            obj = bindings[role]
            y = cy + float(slots[k]) + float(rng.uniform(-0.015, 0.015) if scattered else rng.uniform(-jitter, jitter))
            yaw = float(rng.uniform(-yaw_lim, yaw_lim))
            if scattered and rng.random() < ctx.params.p_flip_ood:
                yaw = wrap_angle(yaw + math.pi)
            utensils.append((obj, cx + value("cutlery_x"), y, yaw))
        if _clear(ctx, utensils, plates):
            break
    else:  # (about 1 draw in 25 overlaps, so never in practice) the row straight, in slot order
        utensils = straight_row(ctx, bindings, slots, layout)
        if not _clear(ctx, utensils, plates):
            raise RuntimeError(f"the card's cutlery row {layout} overlaps its plates even laid straight")
    for obj, x, y, yaw in utensils:
        poses[obj] = yaw_pose(x, y, top + ctx.layout.objects[obj].geometry.half_height, yaw)
    taken = [(float(c[0]), float(c[1]), float(r)) for c, r in plates]
    taken += [(x, y, ctx.layout.objects[obj].geometry.footprint[0]) for obj, x, y, _ in utensils]
    distractors = place_distractors(ctx, pick_distractors(ctx), taken)
    poses.update(distractors)
    looks = pick_surface_looks(spec, ctx.variant, rng)
    return ctx.episode(bindings, poses, looks, details={"layout": layout["style"], "distractors": list(distractors)})


def straight_row(ctx: SampleContext, bindings: dict[str, str], slots, layout) -> list[tuple[str, float, float, float]]:
    """The deterministic fallback layout: every utensil straight (yaw 0) at its slot's centre and
    the middle of the row's x range, in role order."""
    cx, cy = ctx.spec.scene.table.center
    x = layout["cutlery_x"]
    x = (float(x[0]) + float(x[1])) / 2 if isinstance(x, tuple) else float(x)
    return [(bindings[role], cx + x, cy + float(slot), 0.0) for role, slot in zip(CUTLERY, slots)]


FINGER_CLEARANCE = 0.05  # free space a gripper needs around the handle it takes (m)
GAP = 0.015  # free space between any two objects (m)
HANDLE = 0.3  # the expert takes a utensil this fraction of its half length behind its centre


def _segment(ctx: SampleContext, obj: str, x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """Points along a utensil's length, and the handle point a gripper takes (world xy)."""
    half = ctx.layout.objects[obj].geometry.footprint[0]
    direction = np.array([math.cos(yaw), math.sin(yaw)])
    t = np.linspace(-half, half, 9)[:, None]
    return np.array([x, y]) + t * direction, np.array([x, y]) - HANDLE * half * direction


def _clear(ctx: SampleContext, utensils, plates) -> bool:
    """Nothing overlaps, and every handle has room for the fingers."""
    shapes = [_segment(ctx, obj, x, y, yaw) for obj, x, y, yaw in utensils]
    for pts, grip in shapes:
        for centre, radius in plates:
            if np.min(np.linalg.norm(pts - np.asarray(centre), axis=1)) < radius + GAP:
                return False
            if np.linalg.norm(grip - np.asarray(centre)) < radius + FINGER_CLEARANCE:
                return False
    for i in range(len(shapes)):
        for j in range(len(shapes)):
            if i == j:
                continue
            if np.min(np.linalg.norm(shapes[j][0] - shapes[i][1], axis=1)) < FINGER_CLEARANCE:
                return False
            if i < j and np.linalg.norm(shapes[i][0][:, None, :] - shapes[j][0][None, :, :], axis=2).min() < GAP:
                return False
    return True


# ----------------------------------------------------------------------------- expert
ARM_FOR = {"fork": "left", "knife": "right"}  # the fork goes left of the plate, the knife right


class Expert(ScriptedExpert):
    """Per place: carry a plate there, then a fork (left hand) and a knife (right hand) together,
    driving the base between the centre pile and the place."""

    def plan(self, ctx: ExpertContext) -> Skill:
        stages = {s.name: s for s in self.env.rubric.states}
        start = ctx.sim.base_pose()
        for _ in range(3):
            for where in PLACES:
                if not stages[f"plate_{where}"].reached:
                    ctx.subtask = f"Move to the {where} position and place the plate"
                    plate = self._nearest_free(ctx, ("plate_a", "plate_b"), f"{where}_plate")
                    if plate is not None:
                        yield from self._carry_plate(ctx, plate, f"{where}_plate", start)
                if not stages[f"cutlery_{where}"].reached:
                    ctx.subtask = f"Move to the {where} position and place down the knife and fork"
                    fork = self._nearest_free(ctx, ("fork_a", "fork_b"), f"{where}_fork")
                    knife = self._nearest_free(ctx, ("knife_a", "knife_b"), f"{where}_knife")
                    if fork is not None and knife is not None:
                        yield from self._carry_cutlery(ctx, fork, knife, where, start)
            if self.env.rubric.success:
                break
        for side in ("left", "right"):
            yield from go_rest(ctx, side)
        while True:
            yield

    def _nearest_free(self, ctx: ExpertContext, names: tuple[str, ...], anchor: str) -> str | None:
        """The object of ``names`` nearest ``anchor`` that is not already at one of the places."""
        taken = [ctx.entity_pos(a) for a in ctx.sim.anchors if a != anchor and a.split("_")[1] == anchor.split("_")[1]]
        free = [n for n in names if all(np.linalg.norm(ctx.entity_pos(n)[:2] - t[:2]) > 0.06 for t in taken)]
        if not free:
            return None
        goal = ctx.entity_pos(anchor)
        return min(free, key=lambda n: np.linalg.norm(ctx.entity_pos(n)[:2] - goal[:2]))

    def _carry_plate(self, ctx: ExpertContext, plate: str, anchor: str, start) -> Skill:
        side = "left" if ctx.to_robot(ctx.entity_pos(plate))[1] > 0 else "right"
        yield from bring_within_reach(ctx, side, ctx.entity_pos(plate))
        geo = ctx.geometry(plate)
        centre = ctx.to_robot(ctx.entity_pos(plate))
        toward_robot = -centre[:2] / np.linalg.norm(centre[:2])
        rim = centre[:2] + toward_robot * (geo.footprint[0] - geo.grasp_width / 2)  # the rim's middle
        psi = symmetric_yaw(math.atan2(toward_robot[1], toward_robot[0]))  # fingers open along the radius
        grasp = np.array([rim[0], rim[1], centre[2] + geo.top + 0.024])  # fingertips 2 mm over the floor
        if not (yield from pick(ctx, side, plate, grasp, top_down_rotation(psi), approach=0.08, lift=0.08)):
            yield from go_rest(ctx, side)
            return False
        yield from _drive_to(ctx, side, ctx.entity_pos(anchor), start)
        goal = ctx.to_robot(ctx.entity_pos(anchor)) + np.array([0.0, 0.0, geo.half_height])
        _, mat = ctx.target(side)
        ok = yield from place(ctx, side, plate, goal, mat, carry_height=0.05, clearance=0.006, retreat=0.06)
        yield from go_rest(ctx, side)
        return ok

    def _carry_cutlery(self, ctx: ExpertContext, fork: str, knife: str, place_name: str, start) -> Skill:
        # kind -> (entity, put-down yaw, world spot it was picked from)
        held: dict[str, tuple[str, float, NDArray[np.float64]]] = {}
        for name, kind in ((fork, "fork"), (knife, "knife")):
            side = ARM_FOR[kind]
            yield from bring_within_reach(ctx, side, ctx.entity_pos(name))
            centre = ctx.to_robot(ctx.entity_pos(name))
            heading = ctx.to_robot_mat(ctx.entity_mat(name)) @ np.array([1.0, 0.0, 0.0])
            yaw = math.atan2(heading[1], heading[0])
            world_x = ctx.to_robot_mat(np.eye(3))[:, 0]  # the utensil must end pointing along world +x
            goal_yaw = math.atan2(world_x[1], world_x[0])
            psi0, psi1 = perpendicular_grasp_yaws(yaw, wrap_angle(goal_yaw - yaw))
            geo = ctx.geometry(name)
            handle = centre - heading * geo.footprint[0] * HANDLE  # take it by the handle
            grasp = np.array(
                [handle[0], handle[1], centre[2] - geo.half_height + FINGERTIP_BELOW_TCP]
            )  # tips on the table
            if not (yield from pick(ctx, side, name, grasp, top_down_rotation(psi0), approach=0.08, lift=0.06)):
                yield from go_rest(ctx, side)
                for other, (held_name, _, spot_world) in held.items():  # put down what the other hand holds
                    _, mat = ctx.target(ARM_FOR[other])
                    spot = ctx.to_robot(spot_world)  # the base may have moved since it was picked
                    yield from place(ctx, ARM_FOR[other], held_name, spot, mat, clearance=0.004, retreat=0.05)
                    yield from go_rest(ctx, ARM_FOR[other])
                return False
            held[kind] = (name, psi1, ctx.entity_pos(name))
        yield from _drive_to(ctx, "left", ctx.entity_pos(f"{place_name}_fork"), start, window=0.04)
        moves = []
        for kind, (name, psi1, _) in held.items():
            goal = ctx.to_robot(ctx.entity_pos(f"{place_name}_{kind}")) + np.array(
                [0.0, 0.0, ctx.geometry(name).half_height]
            )
            moves.append(
                place(
                    ctx,
                    ARM_FOR[kind],
                    name,
                    goal,
                    top_down_rotation(psi1),
                    carry_height=0.05,
                    clearance=0.004,
                    retreat=0.05,
                )
            )
        ok = yield from together(*moves)
        yield from together(retreat_up(ctx, "left", 0.04), retreat_up(ctx, "right", 0.04))
        yield from together(go_rest(ctx, "left"), go_rest(ctx, "right"))
        return ok


def _drive_to(ctx: ExpertContext, side: str, point_world: np.ndarray, start, window: float = 0.06) -> Skill:
    """Drive the base along the table (its start heading and distance kept) until ``point_world``
    is in front of the ``side`` shoulder."""
    x0, _, yaw0 = start
    x, y, yaw = ctx.sim.base_pose()
    if abs(x - x0) > 0.02 or abs(wrap_angle(yaw - yaw0)) > 0.03:
        yield from move_base(ctx, x0, y, yaw0)
    return (yield from bring_within_reach(ctx, side, point_world, window=window))
