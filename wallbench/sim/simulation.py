"""One env's physics: the compiled scene, its ``MjData``, and read access for rubrics and experts."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from wallbench.embodiment import get_embodiment
from wallbench.embodiment.base import SIDES, EmbodimentMap
from wallbench.engine.episode import Episode
from wallbench.engine.spec import TaskSpec
from wallbench.geometry import axis_angle_to_mat, mat_to_quat, quat_to_mat
from wallbench.sim.scene import (
    FILL_AMBIENT,
    FILL_GAIN,
    KEY_GAIN,
    ObjectHandle,
    compile_scene,
    subtree_bodies,
)

Array = NDArray[np.float64]
HIDDEN_GROUP = 5  # geom group the renderers leave out (MuJoCo draws groups 0-2 by default)


def _ids(model: mujoco.MjModel, obj: mujoco.mjtObj, names: tuple[str, ...]) -> NDArray[np.int32]:
    out = []
    for name in names:
        idx = mujoco.mj_name2id(model, obj, name)
        if idx < 0:
            raise ValueError(
                f"the robot map names {obj.name.removeprefix('mjOBJ_').lower()} {name!r}, which the model lacks"
            )
        out.append(idx)
    return np.array(out, dtype=np.int32)


@dataclass
class ArmIndex:
    joint_qpos: NDArray[np.int32]
    joint_dof: NDArray[np.int32]
    actuators: NDArray[np.int32]
    gripper_actuator: int
    gripper_qpos: int
    gripper_range: tuple[float, float]
    finger_bodies: NDArray[np.int32]
    tcp_site: int
    mount_body: int
    joint_range: Array


class RobotIndex:
    """Model indices of every role in an :class:`EmbodimentMap`."""

    def __init__(self, model: mujoco.MjModel, emap: EmbodimentMap) -> None:
        J, A, B = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_BODY
        self.map = emap
        self.base_body = int(_ids(model, B, (emap.base_body,))[0])
        self.has_base = emap.base_joints is not None
        self.base_qpos = model.jnt_qposadr[_ids(model, J, emap.base_joints)] if self.has_base else np.zeros(0, int)
        self.base_act = _ids(model, A, emap.base_actuators) if self.has_base else np.zeros(0, np.int32)
        self.has_torso = emap.torso_joint is not None
        self.torso_qpos = int(model.jnt_qposadr[_ids(model, J, (emap.torso_joint,))[0]]) if self.has_torso else -1
        self.torso_act = int(_ids(model, A, (emap.torso_actuator,))[0]) if self.has_torso else -1
        self.has_head = emap.head_joints is not None
        self.head_qpos = model.jnt_qposadr[_ids(model, J, emap.head_joints)] if self.has_head else np.zeros(0, int)
        self.head_act = _ids(model, A, emap.head_actuators) if self.has_head else np.zeros(0, np.int32)
        self.arms: dict[str, ArmIndex] = {}
        for side in SIDES:
            arm = emap.arms[side]
            jids = _ids(model, J, arm.joints)
            gact = int(_ids(model, A, (arm.gripper_actuator,))[0])
            gjoint = _ids(model, J, arm.gripper_joints[:1])[0]
            self.arms[side] = ArmIndex(
                joint_qpos=model.jnt_qposadr[jids].astype(np.int32),
                joint_dof=model.jnt_dofadr[jids].astype(np.int32),
                actuators=_ids(model, A, arm.actuators),
                gripper_actuator=gact,
                gripper_qpos=int(model.jnt_qposadr[gjoint]),
                gripper_range=(float(model.actuator_ctrlrange[gact, 0]), float(model.actuator_ctrlrange[gact, 1])),
                finger_bodies=_ids(model, B, arm.finger_bodies),
                tcp_site=int(_ids(model, mujoco.mjtObj.mjOBJ_SITE, (arm.tcp_site,))[0]),
                mount_body=int(_ids(model, B, (arm.mount_body,))[0]),
                joint_range=model.jnt_range[jids].copy(),
            )
        # Every body of the robot's kinematic tree.
        root = self.base_body
        self.bodies = subtree_bodies(model, root)


class Simulation:
    """Physics of one env. ``apply(episode)`` resets it; ``step()`` advances one control period."""

    def __init__(
        self,
        task: TaskSpec,
        embodiment: str = "wheeled_bimanual",
        extra_looks: Mapping[str, Sequence[str]] | None = None,
    ) -> None:
        """``extra_looks``: the looks each object may switch between per episode (the task hooks'
        ``extra_looks(spec)``), compiled into the scene."""
        self.task = task
        self.model, self.layout = compile_scene(task, embodiment, extra_looks)
        self.data = mujoco.MjData(self.model)
        self.embodiment = get_embodiment(embodiment)
        self.robot = RobotIndex(self.model, self.embodiment.map)
        self.substeps = int(round(1.0 / task.control_hz / self.model.opt.timestep))
        self.control_dt = self.substeps * self.model.opt.timestep
        self.bindings: dict[str, ObjectHandle] = {}
        self.groups: dict[str, list[ObjectHandle]] = {}
        self.active: list[ObjectHandle] = []
        self.steps = 0
        self._contact_step = -1
        self._contact_bodies = np.zeros((0, 2), dtype=np.int32)
        head = self.layout.head_camera_id
        self._head_cam_default = (self.model.cam_pos[head].copy(), self.model.cam_quat[head].copy())
        self._robot_body_mask = np.zeros(self.model.nbody, dtype=bool)
        self._robot_body_mask[self.robot.bodies] = True
        self._geom_group = self.model.geom_group.copy()
        self._object_geoms = np.concatenate(
            [h.geom_ids for h in self.layout.objects.values()] or [np.zeros(0, np.int32)]
        )
        anchors = {}
        if task.scene.table is not None:
            cx, cy = task.scene.table.center
            for name, (ax, ay) in task.scene.anchors.items():
                anchors[name] = np.array([cx + ax, cy + ay, self.layout.table_top_z])
        self.anchors = anchors

    # ------------------------------------------------------------------ reset
    def apply(self, episode: Episode) -> None:
        m, d = self.model, self.data
        for slot, look in episode.looks.items():
            s = self.layout.slots[slot]
            m.geom_matid[s.geom_ids] = s.materials[look]
        key, fill = self.layout.light_ids
        direction = np.asarray(episode.lighting.key_dir) / np.linalg.norm(episode.lighting.key_dir)
        # World lights are static: MuJoCo takes their global frame from light_dir0 at reset.
        m.light_dir[key] = direction
        m.light_dir0[key] = direction
        # Scaled to the scene's light budget (see scene.py: fixed-function lighting clamps the sum).
        m.light_diffuse[key] = KEY_GAIN * np.asarray(episode.lighting.key_diffuse)
        m.light_diffuse[fill] = FILL_GAIN * np.asarray(episode.lighting.fill_diffuse)
        m.light_ambient[fill] = FILL_AMBIENT * np.asarray(episode.lighting.fill_diffuse)
        head = self.layout.head_camera_id
        pos0, quat0 = self._head_cam_default
        off = np.asarray(episode.camera_offset)
        rot0 = quat_to_mat(quat0)
        m.cam_pos[head] = pos0 + rot0 @ off[:3]
        m.cam_quat[head] = mat_to_quat(rot0 @ axis_angle_to_mat(off[3:]))
        mujoco.mj_resetData(m, d)  # after the model edits, which it may copy from

        self.bindings = {entity: self.layout.objects[obj] for entity, obj in episode.bindings.items()}
        self.groups = {name: [self.bindings[e] for e in members] for name, members in episode.groups.items()}
        self.active = [self.layout.objects[name] for name in episode.poses]
        # Objects not in play wait outside the room; they are not drawn either (geom group 5 is hidden).
        m.geom_group[self._object_geoms] = HIDDEN_GROUP
        for handle in self.active:
            m.geom_group[handle.geom_ids] = self._geom_group[handle.geom_ids]
        for handle in self.layout.objects.values():
            shape = episode.joint_qpos.get(handle.name)
            if shape is not None:  # an articulated object's internal joints
                adr = handle.qpos_adr + 7
                d.qpos[adr : adr + len(shape)] = shape
            pose = episode.poses.get(handle.name)
            pos = np.asarray(pose.pos) if pose else handle.park_pos + [0, 0, handle.geometry.half_height - 0.3]
            quat = np.asarray(pose.quat) if pose else np.array([1.0, 0, 0, 0])
            if handle.mocap_id >= 0:
                d.mocap_pos[handle.mocap_id] = pos
                d.mocap_quat[handle.mocap_id] = quat
            else:
                d.qpos[handle.qpos_adr : handle.qpos_adr + 3] = pos
                d.qpos[handle.qpos_adr + 3 : handle.qpos_adr + 7] = quat
        self.set_robot(episode.robot)
        self.steps = 0
        self._contact_step = -1
        mujoco.mj_forward(m, d)

    def set_robot(self, init) -> None:
        d, r = self.data, self.robot
        if r.has_base:
            d.qpos[r.base_qpos] = init.base
            d.ctrl[r.base_act] = init.base
        if r.has_torso:
            d.qpos[r.torso_qpos] = init.torso
            d.ctrl[r.torso_act] = init.torso
        if r.has_head:
            d.qpos[r.head_qpos] = init.head
            d.ctrl[r.head_act] = init.head
        for side, arm in r.arms.items():
            q = np.asarray(init.arms[side])
            d.qpos[arm.joint_qpos] = q
            d.ctrl[arm.actuators] = q
            lo, hi = arm.gripper_range
            g = lo + init.gripper * (hi - lo)
            finger_qpos = [arm.gripper_qpos, arm.gripper_qpos + 1]
            d.qpos[finger_qpos] = g
            d.ctrl[arm.gripper_actuator] = g

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        self.steps += 1

    # ------------------------------------------------------------------ queries
    def entity(self, name: str) -> ObjectHandle:
        return self.bindings[name]

    def entities(self, name: str) -> list[ObjectHandle]:
        """A group's members this episode, or the one entity of that name."""
        return self.groups[name] if name in self.groups else [self.bindings[name]]

    def body_pos(self, handle: ObjectHandle) -> Array:
        return self.data.xpos[handle.body_id]

    def body_mat(self, handle: ObjectHandle) -> Array:
        return self.data.xmat[handle.body_id].reshape(3, 3)

    def contact_bodies(self) -> NDArray[np.int32]:
        """(ncon, 2) body ids of the current contacts; computed once per control step."""
        if self._contact_step != self.steps:
            ncon = self.data.ncon
            if ncon:
                geoms = self.data.contact.geom[:ncon]
                self._contact_bodies = self.model.geom_bodyid[geoms]
            else:
                self._contact_bodies = np.zeros((0, 2), dtype=np.int32)
            self._contact_step = self.steps
        return self._contact_bodies

    def in_contact(self, bodies_a: NDArray[np.int32], bodies_b: NDArray[np.int32]) -> bool:
        """Whether any body of ``bodies_a`` touches any body of ``bodies_b``."""
        pairs = self.contact_bodies()
        if not len(pairs):
            return False
        a0, a1 = np.isin(pairs[:, 0], bodies_a), np.isin(pairs[:, 1], bodies_a)
        return bool(np.any(a0 & np.isin(pairs[:, 1], bodies_b)) or np.any(a1 & np.isin(pairs[:, 0], bodies_b)))

    @property
    def robot_body_mask(self) -> NDArray[np.bool_]:
        """Per body id, whether it belongs to the robot (read-only)."""
        return self._robot_body_mask

    def touches_robot(self, bodies: NDArray[np.int32]) -> bool:
        """Whether any robot geom touches any of ``bodies``."""
        pairs = self.contact_bodies()
        if not len(pairs):
            return False
        mask = self._robot_body_mask
        return bool(
            np.any(np.isin(pairs[:, 0], bodies) & mask[pairs[:, 1]])
            or np.any(np.isin(pairs[:, 1], bodies) & mask[pairs[:, 0]])
        )

    def grasping_side(self, bodies: NDArray[np.int32]) -> str | None:
        """The arm whose two fingers both touch ``bodies`` (an object's), if any."""
        if not len(self.contact_bodies()):
            return None
        for side, arm in self.robot.arms.items():
            if self.in_contact(bodies, arm.finger_bodies[:1]) and self.in_contact(bodies, arm.finger_bodies[1:]):
                return side
        return None

    def finger_forces(self, bodies: NDArray[np.int32], side: str) -> tuple[Array, Array]:
        """Net normal contact force (world frame, N) each finger of ``side`` exerts on ``bodies``
        (an object's), as ``(first finger, second finger)``; zero vectors where a finger does not
        touch. Friction is left out: a squeeze is told by the normals."""
        pairs = self.contact_bodies()
        out = (np.zeros(3), np.zeros(3))
        if not len(pairs):
            return out
        fingers = self.robot.arms[side].finger_bodies
        on_a, on_b = np.isin(pairs[:, 0], bodies), np.isin(pairs[:, 1], bodies)
        frames, force = self.data.contact.frame, np.zeros(6)
        for k, finger in enumerate(fingers):
            # MuJoCo's contact normal points from geom 1 to geom 2; the normal force pushes geom 2 along it.
            for i in np.flatnonzero((on_b & (pairs[:, 0] == finger)) | (on_a & (pairs[:, 1] == finger))):
                mujoco.mj_contactForce(self.model, self.data, int(i), force)
                normal = frames[i, :3]
                out[k][:] += force[0] * normal if on_b[i] else -force[0] * normal
        return out

    def supported(self, bodies: NDArray[np.int32]) -> bool:
        """Whether ``bodies`` (an object's) touch anything but themselves and the robot: a table,
        the floor, another object."""
        pairs = self.contact_bodies()
        if not len(pairs):
            return False
        on_a, on_b = np.isin(pairs[:, 0], bodies), np.isin(pairs[:, 1], bodies)
        other = np.where(on_a, pairs[:, 1], pairs[:, 0])
        outside = (on_a ^ on_b) & ~self._robot_body_mask[other]
        return bool(np.any(outside))

    def tcp_velocity(self, side: str) -> tuple[Array, Array]:
        """World-frame angular (rad/s) and linear (m/s) velocity of the TCP."""
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.robot.arms[side].tcp_site, vel, 0
        )
        return vel[:3], vel[3:]

    def base_pose(self) -> tuple[float, float, float]:
        """World x, y (m) and yaw (rad) of the robot frame."""
        pos = self.data.xpos[self.robot.base_body]
        mat = self.data.xmat[self.robot.base_body].reshape(3, 3)
        return float(pos[0]), float(pos[1]), math.atan2(mat[1, 0], mat[0, 0])

    def world_to_base(self) -> tuple[Array, Array]:
        """(R, p) such that x_base = R @ (x_world - p)."""
        pos = self.data.xpos[self.robot.base_body]
        mat = self.data.xmat[self.robot.base_body].reshape(3, 3)
        return mat.T, pos

    def tcp_pose(self, side: str) -> tuple[Array, Array]:
        """TCP position and rotation matrix in the robot frame."""
        arm = self.robot.arms[side]
        rot, origin = self.world_to_base()
        pos = rot @ (self.data.site_xpos[arm.tcp_site] - origin)
        mat = rot @ self.data.site_xmat[arm.tcp_site].reshape(3, 3)
        return pos, mat

    def mount_pose(self, side: str) -> tuple[Array, Array]:
        """Arm mount position and rotation in the robot frame (moves with the torso lift)."""
        arm = self.robot.arms[side]
        rot, origin = self.world_to_base()
        return rot @ (self.data.xpos[arm.mount_body] - origin), rot @ self.data.xmat[arm.mount_body].reshape(3, 3)

    def gripper_opening(self, side: str) -> float:
        """Measured opening fraction, 0 closed to 1 fully open."""
        arm = self.robot.arms[side]
        lo, hi = arm.gripper_range
        return float((self.data.qpos[arm.gripper_qpos] - lo) / (hi - lo))

    def object_speed(self, handle: ObjectHandle) -> float:
        if handle.dof_adr < 0:
            return 0.0
        vx, vy, vz = self.data.qvel[handle.dof_adr : handle.dof_adr + 3].tolist()
        return math.sqrt(vx * vx + vy * vy + vz * vz)
