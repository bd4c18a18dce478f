"""Plugging in another MJCF robot with a small mapping file.

    env = gym.make("wallbench/PickPlaceCup-v2", embodiment="path/to/my_robot.toml")

The mapping file (TOML) points at the MJCF and names the elements that play each role::

    name = "my_robot"
    mjcf = "my_robot.xml"          # relative to this file
    root_body = "base"             # the body attached to the scene's world (at the origin)

    [base]                         # optional: holonomic base joints in the world frame
    joints = ["base_x", "base_y", "base_yaw"]
    actuators = ["base_x_act", "base_y_act", "base_yaw_act"]

    [torso]                        # optional
    joint = "torso_lift"
    actuator = "torso_lift_act"
    home = 0.10

    [head]                         # optional: pan, tilt (tilt > 0 looks down)
    joints = ["head_pan", "head_tilt"]
    actuators = ["head_pan_act", "head_tilt_act"]
    home = [0.0, 0.75]

    [arms.left]                    # and [arms.right]
    joints = [...]                 # shoulder to wrist
    actuators = [...]              # position actuators, same order
    mount_body = "left_mount"      # root of the arm's IK chain
    tcp_site = "left_tcp"          # z = approach, y = finger opening direction
    gripper_actuator = "left_gripper_act"
    gripper_joints = ["left_finger_l", "left_finger_r"]
    finger_bodies = ["left_finger_l_link", "left_finger_r_link"]
    rest_pose = [...]              # radians

    [cameras]                      # canonical key -> MJCF camera
    face_view = "head_cam"
    left_wrist_view = "left_wrist_cam"
    right_wrist_view = "right_wrist_cam"

    [limits]                       # optional
    base_speed = [0.5, 1.0]        # m/s, rad/s
    torso_speed = 0.15             # m/s
    arm_speed = 2.5                # rad/s

Every name is checked against the compiled scene when an env is made; a missing one is an error
naming the role and the element.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from pathlib import Path

import mujoco

from wallbench.embodiment.base import CANONICAL_CAMERAS, ArmMap, EmbodimentMap
from wallbench.engine.cardio import TableReader, load_toml
from wallbench.errors import CardError

EMPTY_PREFIX_WARNING = "Attaching a spec with an empty prefix"


@contextmanager
def quiet_empty_prefix():
    """Silence MuJoCo's warning about attaching without a name prefix (which it would otherwise
    also append to a MUJOCO_LOG.TXT in the working directory); other warnings pass on as Python
    warnings."""
    previous = mujoco.get_mju_user_warning()

    def on_warning(message: str) -> None:
        if not message.startswith(EMPTY_PREFIX_WARNING):
            warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)

    mujoco.set_mju_user_warning(on_warning)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=EMPTY_PREFIX_WARNING)
            yield
    finally:
        mujoco.set_mju_user_warning(previous)


class MjcfEmbodiment:
    """A robot read from an MJCF file, its roles named by a mapping file."""

    def __init__(self, mapping_path: str | Path) -> None:
        self.mapping_path = Path(mapping_path)
        path = str(self.mapping_path)
        root = TableReader(load_toml(path), path, "")
        name = root.get("name", str)
        self.mjcf_path = (self.mapping_path.parent / root.get("mjcf", str)).resolve()
        if not self.mjcf_path.is_file():
            raise CardError(path, "mjcf", f"file {self.mjcf_path} does not exist")
        self.root_body = root.get("root_body", str)

        def optional(key: str) -> TableReader | None:
            return root.table(key) if root.has(key) else None

        base, torso, head = optional("base"), optional("torso"), optional("head")
        arms_reader = root.table("arms")
        arms = {}
        for side in ("left", "right"):
            a = arms_reader.table(side)
            arms[side] = ArmMap(
                joints=a.string_list("joints"),
                actuators=a.string_list("actuators"),
                mount_body=a.get("mount_body", str),
                tcp_site=a.get("tcp_site", str),
                gripper_actuator=a.get("gripper_actuator", str),
                gripper_joints=a.string_list("gripper_joints"),
                finger_bodies=tuple(a.string_list("finger_bodies")),  # type: ignore[arg-type]
                rest_pose=a.number_list("rest_pose"),
            )
            if len(arms[side].joints) != len(arms[side].actuators) or len(arms[side].rest_pose) != len(
                arms[side].joints
            ):
                raise a.error("joints", "joints, actuators and rest_pose must have the same length")
            if len(arms[side].finger_bodies) != 2:
                raise a.error("finger_bodies", "must name exactly two finger bodies")
            a.done()
        arms_reader.done()
        cams = root.table("cameras")
        cameras = {key: cams.get(key, str) for key in list(cams.data)}
        for key in cameras:
            if key not in CANONICAL_CAMERAS:
                raise cams.error(key, f"is not a camera key; keys: {', '.join(CANONICAL_CAMERAS)}")
        cams.done()
        limits = root.table("limits", {})
        base_speed = limits.number_list("base_speed", 2, (0.5, 1.0))
        self.map = EmbodimentMap(
            name=name,
            base_body=self.root_body,
            base_joints=tuple(base.string_list("joints")) if base else None,  # type: ignore[arg-type]
            base_actuators=tuple(base.string_list("actuators")) if base else None,  # type: ignore[arg-type]
            torso_joint=torso.get("joint", str) if torso else None,
            torso_actuator=torso.get("actuator", str) if torso else None,
            head_joints=tuple(head.string_list("joints")) if head else None,  # type: ignore[arg-type]
            head_actuators=tuple(head.string_list("actuators")) if head else None,  # type: ignore[arg-type]
            arms=arms,
            cameras=cameras,
            home_torso=torso.get("home", float, 0.0) if torso else 0.0,
            home_head=head.number_list("home", 2, (0.0, 0.0)) if head else (0.0, 0.0),  # type: ignore[arg-type]
            base_speed_limits=base_speed,  # type: ignore[arg-type]
            torso_speed_limit=limits.get("torso_speed", float, 0.15),
            arm_speed_limit=limits.get("arm_speed", float, 2.5),
        )
        for reader in (base, torso, head):
            if reader is not None:
                reader.done()
        limits.done()
        root.done()
        self._check_lengths(path)

    def _check_lengths(self, path: str) -> None:
        m = self.map
        if m.base_joints is not None and (len(m.base_joints) != 3 or len(m.base_actuators or ()) != 3):
            raise CardError(path, "base", "needs three joints (x, y, yaw) and three actuators")
        if m.head_joints is not None and (len(m.head_joints) != 2 or len(m.head_actuators or ()) != 2):
            raise CardError(path, "head", "needs two joints (pan, tilt) and two actuators")

    def _robot_spec(self) -> mujoco.MjSpec:
        spec = mujoco.MjSpec.from_file(str(self.mjcf_path))
        if spec.body(self.root_body) is None:
            raise CardError(str(self.mapping_path), "root_body", f"{self.root_body!r} is no body of {self.mjcf_path}")
        return spec

    def add_to(self, spec: mujoco.MjSpec) -> None:
        robot = self._robot_spec()
        frame = spec.worldbody.add_frame()
        with quiet_empty_prefix():  # names are kept as they are, on purpose: the mapping uses them
            frame.attach_body(robot.body(self.root_body), "", "")

    def arm_spec(self, side: str) -> mujoco.MjSpec:
        robot = self._robot_spec()
        mount = robot.body(self.map.arms[side].mount_body)
        if mount is None:
            raise CardError(str(self.mapping_path), f"arms.{side}.mount_body", "is no body of the MJCF")
        mount.pos = [0, 0, 0]
        mount.quat = [1, 0, 0, 0]
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.worldbody.add_frame().attach_body(mount, "ik_", "")
        return spec
