"""The embodiment seam: cameras map onto WALL-OSS and LeRobot names; another MJCF robot plugs in
through a mapping file (tested here with our own robot exported to MJCF)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from wallbench.embodiment.wheeled_bimanual import WheeledBimanual
from wallbench.env import WallbenchEnv
from wallbench.errors import CardError


def _toml_list(values) -> str:
    return "[" + ", ".join(f'"{v}"' if isinstance(v, str) else repr(float(v)) for v in values) + "]"


def export_robot(directory: Path, with_base: bool = True) -> Path:
    robot = WheeledBimanual()
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    robot.add_to(spec)
    spec.compile()
    (directory / "robot.xml").write_text(spec.to_xml())
    m = robot.map
    lines = ['name = "exported"', 'mjcf = "robot.xml"', 'root_body = "base"']
    if with_base:
        lines += ["[base]", f"joints = {_toml_list(m.base_joints)}", f"actuators = {_toml_list(m.base_actuators)}"]
    lines += [
        "[torso]",
        f'joint = "{m.torso_joint}"',
        f'actuator = "{m.torso_actuator}"',
        f"home = {m.home_torso}",
        "[head]",
        f"joints = {_toml_list(m.head_joints)}",
        f"actuators = {_toml_list(m.head_actuators)}",
        f"home = {_toml_list(m.home_head)}",
    ]
    for side, arm in m.arms.items():
        lines += [
            f"[arms.{side}]",
            f"joints = {_toml_list(arm.joints)}",
            f"actuators = {_toml_list(arm.actuators)}",
            f'mount_body = "{arm.mount_body}"',
            f'tcp_site = "{arm.tcp_site}"',
            f'gripper_actuator = "{arm.gripper_actuator}"',
            f"gripper_joints = {_toml_list(arm.gripper_joints)}",
            f"finger_bodies = {_toml_list(arm.finger_bodies)}",
            f"rest_pose = {_toml_list(arm.rest_pose)}",
        ]
    lines += ["[cameras]"] + [f'{k} = "{v}"' for k, v in m.cameras.items()]
    path = directory / "robot.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_mjcf_robot_through_a_mapping_file_behaves_like_the_builtin(tmp_path):
    mapping = export_robot(tmp_path)
    builtin = WallbenchEnv("PickPlaceCup", obs_mode="state+privileged", control_mode="ee_pose")
    plugged = WallbenchEnv("PickPlaceCup", obs_mode="state+privileged", control_mode="ee_pose", embodiment=str(mapping))
    a, _ = builtin.reset(seed=3)
    b, _ = plugged.reset(seed=3)
    action = a["proprio_ee"].copy()
    action[2] -= 0.1
    for _ in range(30):
        a, *_ = builtin.step(action)
        b, *_ = plugged.step(action)
    for key in ("proprio_ee", "proprio_joint", "privileged"):
        assert np.allclose(a[key], b[key], atol=1e-6), key  # MJCF text rounds numbers to 6 digits


def test_mapping_without_a_base_masks_the_base_dofs(tmp_path):
    mapping = export_robot(tmp_path, with_base=False)
    env = WallbenchEnv("PickPlaceCup", obs_mode="state", control_mode="ee_pose", embodiment=str(mapping))
    layout = env.controller.layout
    base = layout.field("base").slice
    assert not layout.mask[base].any() and layout.mask[: base.start].all()
    obs, _ = env.reset(seed=0)
    action = obs["proprio_ee"].copy()
    action[base] = (1.0, 1.0, 0.5)  # ignored: no base in the map
    for _ in range(10):
        env.step(action)
    # The exported robot still has base joints, but unmapped they are left alone (at the origin).
    base_qpos = [
        env.sim.model.jnt_qposadr[mujoco.mj_name2id(env.sim.model, mujoco.mjtObj.mjOBJ_JOINT, j)]
        for j in ("base_x", "base_y")
    ]
    assert np.allclose(env.sim.data.qpos[base_qpos], 0.0, atol=1e-3)


def test_mapping_file_errors_name_the_key(tmp_path):
    mapping = export_robot(tmp_path)
    text = mapping.read_text().replace('tcp_site = "left_tcp"', 'tcp_site = "left_tcp"\nwrist_site = "x"')
    mapping.write_text(text)
    from wallbench.embodiment.mjcf import MjcfEmbodiment

    with pytest.raises(CardError, match=r"\[arms.left.wrist_site\] is not a known key"):
        MjcfEmbodiment(mapping)


@pytest.mark.parametrize(
    "names", [("face_view", "left_wrist_view", "right_wrist_view"), ("cam_high", "cam_left_wrist", "cam_right_wrist")]
)
def test_camera_names_wallx_and_lerobot_aliases(names):
    env = WallbenchEnv("PickPlaceCup", obs_mode="rgb", cameras=names, image_size=32)
    obs, _ = env.reset(seed=0)
    assert tuple(obs["images"]) == names
    canonical = WallbenchEnv("PickPlaceCup", obs_mode="rgb", image_size=32)
    ref, _ = canonical.reset(seed=0)
    for alias, key in zip(names, ("face_view", "left_wrist_view", "right_wrist_view")):
        assert np.array_equal(obs["images"][alias], ref["images"][key])
    env.close()
    canonical.close()
