"""A grasp is a grasp: the ``grasped`` predicate and InstructionPickPlace's stages under pushes,
pinches and real picks, all in real MuJoCo with the real robot and skills.

Before the predicate asked for a squeeze, a lift and motion with the hand, a closed-finger push
earned ``grasped`` and pushing the target into its container was a full success."""

from __future__ import annotations

import numpy as np

from tests.conftest import put_object
from wallbench.engine.predicates import PREDICATES
from wallbench.seeding import episode_seed
from wallbench.skills import ScriptedExpert, pick, top_down_rotation
from wallbench.skills.manipulation import push, top_down_grasp
from wallbench.skills.motion import bring_within_reach, close_gripper, hold, move_tcp, open_gripper

TASK = "InstructionPickPlace"


def _bind(env, predicate: str, **args):
    return PREDICATES[predicate].bind(env.sim, {**_defaults(predicate), **args})


def _defaults(predicate: str) -> dict:
    return {name: arg.default for name, arg in PREDICATES[predicate].args.items() if arg.default is not None}


class _Pusher(ScriptedExpert):
    """Closed fingers shove the instructed object 12 cm across the table, twice."""

    def plan(self, ctx):
        side = "left" if ctx.to_robot(ctx.entity_pos("target"))[1] > 0 else "right"
        yield from bring_within_reach(ctx, side, ctx.entity_pos("target"))
        start = ctx.entity_pos("target").copy()
        toward = -np.sign(start[1]) or 1.0  # across the table, towards the robot's middle
        yield from push(ctx, side, "target", start + np.array([0.0, 0.12 * toward, 0.0]), max_pushes=2)
        while True:
            yield


class _PinchThenLift(ScriptedExpert):
    """The expert's own grasp of the instructed object, but the hand stays on the table for
    ``self.pinch_steps`` steps after the fingers close, then lifts."""

    pinch_steps = 30
    phase = "approach"

    def plan(self, ctx):
        side = "left" if ctx.to_robot(ctx.entity_pos("target"))[1] > 0 else "right"
        yield from bring_within_reach(ctx, side, ctx.entity_pos("target"))
        grasp, psi = top_down_grasp(ctx, "target")
        mat = top_down_rotation(psi)
        yield from open_gripper(ctx, side, 1.0, max_steps=5)
        yield from move_tcp(ctx, side, grasp - mat[:, 2] * 0.10, mat, speed=0.35, tol=0.01, settle=40)
        yield from move_tcp(ctx, side, grasp, mat, speed=0.15, tol=0.005, settle=25)
        yield from close_gripper(ctx, side)
        self.phase = "pinch"
        yield from hold(ctx, self.pinch_steps)
        self.phase = "lift"
        pos, mat = ctx.target(side)
        yield from move_tcp(ctx, side, pos + np.array([0.0, 0.0, 0.10]), mat, speed=0.25, tol=0.02)
        self.phase = "held"
        yield from hold(ctx, 30)
        while True:
            yield


def _run(env, policy, steps):
    for _ in range(steps):
        _, _, _, _, info = env.step(policy.act())
        yield info


#: Episodes pushed: in at least one of them both fingers touch the object for 5+ steps in a row
#: (what the old two-finger rule counted as a grasp). Which ones do has changed between machines
#: with the same physics checksums (episode 1 where this was written; 0 and 1 on a later one: the
#: IK-driven push is sensitive to the last bits), so the test asks for one, not for which.
PUSHES = (0, 1, 2)


def test_a_closed_finger_push_never_earns_grasped(env_cache):
    env = env_cache(TASK, control_mode="ee_pose", obs_mode="state", cameras=())
    longest = {}
    for index in PUSHES:
        env.reset(seed=episode_seed(TASK, "id", index))
        start = env.sim.body_pos(env.sim.entity("target")).copy()
        grasped = _bind(env, "grasped", object="target")
        pinched = _bind(env, "pinched", object="target")
        touching = _bind(env, "touching_robot", object="target")
        pusher = _Pusher(env)
        pusher.reset()
        touched = run = longest_pinch = 0
        for info in _run(env, pusher, 400):
            assert not grasped(), f"episode {index}, step {info['step']}: a push counted as a grasp"
            assert not info["stages"][0]["reached"]
            touched += touching()
            run = run + 1 if pinched() else 0
            longest_pinch = max(longest_pinch, run)
        moved = np.linalg.norm(env.sim.body_pos(env.sim.entity("target"))[:2] - start[:2])
        assert touched >= 10 and moved > 0.03, (
            f"episode {index}: the push must really move the object (touched {touched}, moved {moved:.3f} m)"
        )
        longest[index] = longest_pinch
    assert max(longest.values()) >= 5, f"no push held both fingers on the object 5 steps: {longest}"


def test_a_pinch_on_the_table_is_no_grasp_until_the_object_is_lifted(env_cache):
    env = env_cache(TASK, control_mode="ee_pose", obs_mode="state", cameras=())
    env.reset(seed=episode_seed(TASK, "id", 0))
    grasped = _bind(env, "grasped", object="target")
    pinched = _bind(env, "pinched", object="target")
    policy = _PinchThenLift(env)
    policy.reset()
    seen: dict[str, list[tuple[bool, bool]]] = {}
    for info in _run(env, policy, 300):  # noqa: B007 - the last info is read below
        seen.setdefault(policy.phase, []).append((pinched(), grasped()))
    pinch = seen["pinch"]
    assert all(p for p, _ in pinch[5:]), "the fingers hold the object on the table"
    assert not any(g for _, g in pinch), "a pinch on the table is not a grasp"
    held = seen["held"]
    assert all(g for _, g in held[5:]), "lifted 10 cm and carried along, the object is grasped"
    assert info["stages"][0]["reached"]


def test_an_object_pushed_into_its_container_earns_nothing(env_cache):
    """What a push into the container leaves: the target at rest inside it, never lifted. The
    container stage follows the grasp, so neither stage is reached."""
    env = env_cache(TASK, control_mode="ee_pose", obs_mode="state", cameras=())
    env.reset(seed=episode_seed(TASK, "id", 0))
    goal = env.sim.body_pos(env.sim.entity("goal")).copy()
    half = env.sim.entity("target").geometry.half_height
    put_object(env, "target", (goal[0], goal[1], goal[2] + half + 0.02))
    inside = _bind(env, "inside", object="target", container="goal")
    policy = _Idle(env)
    policy.reset()
    *_, info = _run(env, policy, 60)
    assert inside(), "set-up: the target lies in its container"
    assert [s["reached"] for s in info["stages"]] == [False, False]
    assert info["progress"] == 0.0 and not info["success"]


class _Idle(ScriptedExpert):
    def plan(self, ctx):
        while True:
            yield


def test_the_expert_still_earns_both_stages(env_cache):
    env = env_cache(TASK, control_mode="ee_pose", obs_mode="state", cameras=())
    from wallbench.tasks import hooks_for

    for index in (0, 1):
        env.reset(seed=episode_seed(TASK, "ood", index))
        expert = hooks_for(env.spec_task).expert(env)
        expert.reset()
        for info in _run(env, expert, env.spec_task.max_episode_steps):
            if info["success"]:
                break
        assert info["success"], f"ood index {index}: {info['stages']}"


class _WrongThenRight(ScriptedExpert):
    """Picks up another object first, lets it drop, then picks up the instructed one."""

    def __init__(self, env, first: str) -> None:
        super().__init__(env)
        self.first = first
        self.phase = "first"

    def plan(self, ctx):
        for item in (self.first, "target"):
            side = "left" if ctx.to_robot(ctx.entity_pos(item))[1] > 0 else "right"
            yield from bring_within_reach(ctx, side, ctx.entity_pos(item))
            grasp, psi = top_down_grasp(ctx, item)
            assert (yield from pick(ctx, side, item, grasp, top_down_rotation(psi), lift=0.10))
            yield from hold(ctx, 20)
            self.phase = "second" if item == self.first else "held"
            if item == self.first:
                yield from open_gripper(ctx, side, 1.0)
                pos, mat = ctx.target(side)
                yield from move_tcp(ctx, side, pos + np.array([0.0, 0.0, 0.08]), mat, speed=0.25, tol=0.02)
        while True:
            yield


def test_the_instructed_object_must_be_the_first_one_picked_up(env_cache):
    env = env_cache(TASK, control_mode="ee_pose", obs_mode="state", cameras=())
    env.reset(seed=episode_seed(TASK, "id", 0))
    ep = env.episode
    first = next(r for r in ("item_0", "item_1", "item_2", "item_3") if ep.bindings[r] != ep.bindings["target"])
    plain = _bind(env, "grasped", object="target")  # without first_of
    wrong = _bind(env, "grasped", object=first)
    policy = _WrongThenRight(env, first)
    policy.reset()
    held_first = held_target = 0
    for info in _run(env, policy, 400):
        held_first += policy.phase == "first" and wrong()
        held_target += policy.phase == "held" and plain()
        assert not info["stages"][0]["reached"], f"step {info['step']}: the second object picked earned the grasp"
    assert held_first >= 10 and held_target >= 10, (held_first, held_target)
