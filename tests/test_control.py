"""Control modes: layouts, tracking, rate limits, conversion; and physical grasps."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from wallbench.control.layout import WALLX_KEYS
from wallbench.env import WallbenchEnv
from wallbench.evaluation.rollout import run_episode
from wallbench.geometry import mat_to_axis_angle, rpy_to_mat

WALLX_DOF_CONFIG = [  # wall-x workspace/lerobot_example/config_qact.yml, in order
    ("follow_left_ee_cartesian_pos", 3),
    ("follow_left_ee_rotation", 3),
    ("follow_left_gripper", 1),
    ("follow_right_ee_cartesian_pos", 3),
    ("follow_right_ee_rotation", 3),
    ("follow_right_gripper", 1),
    ("head_actions", 2),
    ("height", 1),
    ("car_pose", 3),
]


@pytest.fixture(scope="module")
def envs():
    made = {
        m: WallbenchEnv("PickPlaceCup", obs_mode="state", control_mode=m) for m in ("joint_pos", "ee_pose", "ee_delta")
    }
    yield made
    for e in made.values():
        e.close()


def test_ee_pose_layout_is_the_wallx_dof_layout(envs):
    layout = envs["ee_pose"].controller.layout
    assert [(WALLX_KEYS[f.name], f.size) for f in layout.fields] == WALLX_DOF_CONFIG
    assert layout.size == 20 and layout.mask.all()
    assert envs["joint_pos"].controller.layout.size == 22


def test_ee_pose_tracks_an_absolute_pose(envs):
    env = envs["ee_pose"]
    obs, _ = env.reset(seed=0)
    action = obs["proprio_ee"].copy()
    action[0:3] += (0.12, -0.05, -0.10)
    action[3:6] = (math.pi, 0.3, -math.pi / 2)
    for _ in range(40):
        obs, *_ = env.step(action)
    pos, mat = env.sim.tcp_pose("left")
    assert np.linalg.norm(pos - action[0:3]) < 0.006
    assert np.linalg.norm(mat_to_axis_angle(mat @ rpy_to_mat(action[3:6]).T)) < 0.03
    assert np.allclose(obs["proprio_ee"][0:3], pos)


def test_ee_delta_increments_are_exact_and_zero_holds(envs):
    """Increments add to the previous command: in free space they are exact, and zero increments hold
    still (no drift)."""
    env = envs["ee_delta"]
    env.reset(seed=0)
    start = env.sim.tcp_pose("right")[0].copy()
    action = np.zeros(20)
    action[[6, 13]] = 1.0  # grippers open
    action[9] = -0.02  # right TCP down 2 cm per step
    depths = []
    for _ in range(10):
        env.step(action)
        depths.append(start[2] - env.sim.tcp_pose("right")[0][2])
    assert all(b > a for a, b in zip(depths, depths[1:]))
    action[9] = 0.0
    for _ in range(10):
        env.step(action)
    settled = env.sim.tcp_pose("right")[0].copy()
    for _ in range(20):
        env.step(action)
    moved = env.sim.tcp_pose("right")[0] - start
    assert moved[2] == pytest.approx(-0.20, abs=0.01)
    assert abs(moved[0]) < 0.005 and abs(moved[1]) < 0.005
    assert np.linalg.norm(env.sim.tcp_pose("right")[0] - settled) < 0.002


def test_ee_delta_does_not_wind_up_when_blocked(envs):
    env = envs["ee_delta"]
    env.reset(seed=0)
    action = np.zeros(20)
    action[[6, 13]] = 1.0
    action[9] = -0.05  # push the right hand down into the table for 2 s
    for _ in range(40):
        env.step(action)
    lead = env.controller._delta_tcp["right"][0] - env.sim.tcp_pose("right")[0]
    assert np.linalg.norm(lead) <= 0.05 + 0.002  # the bound holds when set; the arm moved a little since
    action[9] = 0.05  # and back up: it responds at once
    before = env.sim.tcp_pose("right")[0][2]
    for _ in range(3):
        env.step(action)
    assert env.sim.tcp_pose("right")[0][2] > before + 0.02


def test_joint_pos_tracks_targets(envs):
    env = envs["joint_pos"]
    obs, _ = env.reset(seed=0)
    target = obs["proprio_joint"].copy()
    target[0:7] += np.array([0.2, -0.2, 0.3, -0.3, 0.4, -0.2, 0.5])
    for _ in range(40):
        obs, *_ = env.step(target)
    assert np.abs(obs["proprio_joint"][0:7] - target[0:7]).max() < 0.02


def test_base_and_torso_are_rate_limited(envs):
    env = envs["joint_pos"]
    obs, _ = env.reset(seed=0)
    target = obs["proprio_joint"].copy()
    x0 = target[19]
    target[19] = x0 - 1.0  # one metre backwards
    target[18] = 0.35  # torso to the top
    for _ in range(20):  # one second
        obs, *_ = env.step(target)
    emap = env.sim.embodiment.map
    travelled = x0 - obs["proprio_joint"][19]
    assert 0.8 * emap.base_speed_limits[0] < travelled <= emap.base_speed_limits[0] + 0.02
    assert obs["proprio_joint"][18] <= env.episode.robot.torso + emap.torso_speed_limit + 0.02


def test_expert_works_in_every_control_mode():
    """The expert speaks ee_pose; the controller converts it (IK for joint_pos, increments for ee_delta)."""
    for mode in ("joint_pos", "ee_delta"):
        env = WallbenchEnv("PlaceByColor", obs_mode="state", control_mode=mode)
        result = run_episode(env, "expert", seed=3)
        assert result.success, mode
        env.close()


def test_grasps_are_physical():
    """No weld, connect or mocap attachments anywhere: equality constraints only couple finger joints."""
    for task in ("PickPlaceCup", "PlaceByColor"):
        env = WallbenchEnv(task, obs_mode="state")
        m = env.sim.model
        assert all(m.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT for i in range(m.neq))
        finger_joints = {n for arm in env.sim.embodiment.map.arms.values() for n in arm.gripper_joints}
        for i in range(m.neq):
            names = {
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.eq_obj1id[i])),
                mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.eq_obj2id[i])),
            }
            assert names <= finger_joints
        mocap_bodies = {
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(m.nbody) if m.body_mocapid[b] >= 0
        }
        assert all(env.sim.layout.objects[b].kind == "sheet" for b in mocap_bodies)  # paper lies still
        env.close()


def test_held_cup_stays_in_the_fingers_while_carried(envs):
    """Friction alone holds a lifted cup through a fast carry and a 5 s hold."""
    from wallbench.skills import ExpertContext, pick, top_down_rotation
    from wallbench.skills.motion import hold, move_tcp

    env = envs["ee_pose"]
    seed = next(s for s in range(50) if not env.reset(seed=s)[1]["episode"]["details"]["cup_inverted"])
    env.reset(seed=seed)
    ctx = ExpertContext(env)
    side = "left" if ctx.to_robot(ctx.entity_pos("cup"))[1] > 0 else "right"
    handle = ctx.to_robot_mat(ctx.entity_mat("cup"))[:, 0]
    psi = math.atan2(handle[1], handle[0]) + math.pi / 2
    grasp = ctx.to_robot(ctx.entity_pos("cup")) + [0, 0, ctx.geometry("cup").half_height - 0.032]

    def plan():
        ok = yield from pick(ctx, side, "cup", grasp, top_down_rotation(psi), lift=0.15)
        assert ok
        pos, mat = ctx.target(side)
        yield from move_tcp(ctx, side, pos + [0.05, -0.15 if side == "left" else 0.15, 0.05], speed=0.6)
        yield from hold(ctx, 100)

    gen = plan()
    for _ in gen:
        env.step(ctx.action())
    assert ctx.grasping(side, "cup")
    assert ctx.entity_pos("cup")[2] > ctx.table_z + 0.15
