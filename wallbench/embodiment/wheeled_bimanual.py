"""The wallbench robot: a wheeled bimanual manipulator in the spirit of the WALL-OSS platforms.

Built from primitive geoms with ``mujoco.MjSpec`` so it renders fast on CPUs.

==================  ======================================================================
part                what it is (dimensions in metres, masses in kg)
==================  ======================================================================
base                holonomic: slide x, slide y, hinge yaw in the world frame; 0.50 x 0.50
                    x 0.22 body on four visual wheels, 45 kg; position servos, rate-limited
                    by the controller to 0.5 m/s and 1 rad/s
torso lift          prismatic, 0 to 0.35; shoulders at 0.95 + lift above the floor, 12 kg
head                pan (+-1.6 rad) and tilt (-0.4 to 1.3 rad, positive looks down) carrying
                    the egocentric camera ``face_view`` (fovy 70 deg)
arms (x2)           7-DoF: shoulder pitch/yaw, upper-arm roll, elbow, forearm roll, wrist
                    pitch, wrist roll; upper arm 0.32, forearm 0.30, wrist to TCP 0.12;
                    2.2 + 1.4 + 0.9 kg; shoulder torque limits 80 N m, wrist 15 N m;
                    gravity-compensated as a real arm controller would be
grippers (x2)       parallel jaw, two 60 mm box fingers on slide joints coupled by an
                    equality constraint, 0 to 100 mm opening, 20 N actuator force limit;
                    a wrist camera per hand (``left_wrist_view``, ``right_wrist_view``)
==================  ======================================================================

Joint zero of each arm points it straight ahead (robot +x). Positive shoulder pitch, elbow and
wrist pitch bend downwards; the arm works elbow-up (upper arm raised, forearm down to the
table). Positive shoulder yaw swings the arm to the robot's left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco

from wallbench.assets.geoms import ROBOT_COLLISION, STIFF_CONTACT, add_geom
from wallbench.embodiment.base import ArmMap, EmbodimentMap

SHOULDER_HEIGHT = 0.95  # above the floor at zero torso lift
SHOULDER_OFFSET = (0.08, 0.22)  # forward, lateral from the torso axis
UPPER_ARM, FOREARM = 0.34, 0.32
HAND_OFFSET = 0.035  # wrist pitch axis to the hand's palm plate
FINGER_LENGTH, FINGER_THICKNESS, FINGER_WIDTH = 0.060, 0.012, 0.026
MAX_FINGER_TRAVEL = 0.05  # per finger: 100 mm total opening
TORSO_RANGE = (0.0, 0.35)
ARM_JOINTS = (
    # name, axis, range (rad), kp (N m/rad), torque limit (N m), armature (kg m^2)
    ("shoulder_pitch", (0, 1, 0), (-2.0, 2.0), 900.0, 80.0, 0.20),
    ("shoulder_yaw", (0, 0, 1), (-1.6, 1.6), 700.0, 80.0, 0.20),
    ("upper_arm_roll", (1, 0, 0), (-2.9, 2.9), 400.0, 40.0, 0.10),
    ("elbow", (0, 1, 0), (-0.2, 2.7), 600.0, 50.0, 0.10),
    ("forearm_roll", (1, 0, 0), (-2.9, 2.9), 200.0, 15.0, 0.05),
    ("wrist_pitch", (0, 1, 0), (-2.2, 2.2), 200.0, 15.0, 0.05),
    ("wrist_roll", (1, 0, 0), (-3.4, 3.4), 120.0, 15.0, 0.05),
)
#: Left arm's home posture (elbow up): hand pointing down at (0.34, 0.31, 1.0) in the robot frame,
#: outside the head camera's view. The right arm mirrors it.
ARM_REST = (-1.347, 0.161, 0.281, 2.255, 0.151, 0.632, 0.188)
MIRROR = (1, -1, -1, 1, -1, 1, -1)  # left -> right joint signs (yaw and roll joints flip)

ROBOT_RGBA = {
    "body": (0.82, 0.84, 0.87, 1.0),
    "dark": (0.18, 0.19, 0.22, 1.0),
    "accent": (0.95, 0.55, 0.15, 1.0),
    "finger": (0.25, 0.27, 0.30, 1.0),
}


#: A cylinder's quaternion that turns its axis from z to the body's y (across the arm).
ACROSS_Y = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)


@dataclass(frozen=True)
class Shell:
    """One geom of an arm link, in the link's frame: sizes and positions in metres, mass in kg.

    ``name`` follows the side prefix (``left_``/``right_``); ``collide=False`` makes it visual
    only; ``hidden`` puts it in geom group 3 (not rendered): a motor's mass without a shell."""

    name: str
    gtype: mujoco.mjtGeom
    size: tuple[float, ...]
    mass: float | None = None
    fromto: tuple[float, ...] | None = None
    quat: tuple[float, ...] | None = None
    rgba: tuple[float, float, float, float] = ROBOT_RGBA["body"]
    collide: bool = True
    hidden: bool = False


@dataclass(frozen=True)
class Link:
    """An arm link: its joint's offset along the parent link's x axis (m) and the geoms it carries."""

    offset: float
    shells: tuple[Shell, ...]


_SPHERE, _CAPSULE, _CYLINDER = (
    mujoco.mjtGeom.mjGEOM_SPHERE,
    mujoco.mjtGeom.mjGEOM_CAPSULE,
    mujoco.mjtGeom.mjGEOM_CYLINDER,
)
_DARK = ROBOT_RGBA["dark"]


def _motor(joint: str) -> Shell:
    """An unseen 0.2 kg motor mass for a roll/yaw joint that has no shell of its own."""
    return Shell(f"{joint}_motor", _SPHERE, (0.03,), mass=0.2, collide=False, hidden=True)


#: The arm's links by joint (ARM_JOINTS order), from the shoulder out; the last carries the hand.
ARM_LINKS: dict[str, Link] = {
    "shoulder_pitch": Link(0.0, (Shell("shoulder", _SPHERE, (0.058,), mass=0.8),)),
    "shoulder_yaw": Link(0.0, (_motor("shoulder_yaw"),)),
    "upper_arm_roll": Link(
        0.0, (Shell("upper_arm", _CAPSULE, (0.045,), mass=2.2, fromto=(0.06, 0, 0, UPPER_ARM - 0.04, 0, 0)),)
    ),
    "elbow": Link(
        UPPER_ARM,
        (
            Shell("elbow", _CYLINDER, (0.048, 0.045), mass=0.3, quat=ACROSS_Y, rgba=_DARK),
            Shell("forearm", _CAPSULE, (0.034,), mass=1.1, fromto=(0.05, 0, 0, FOREARM - 0.05, 0, 0)),
        ),
    ),
    "forearm_roll": Link(0.0, (_motor("forearm_roll"),)),
    "wrist_pitch": Link(FOREARM, (Shell("wrist", _CYLINDER, (0.028, 0.032), mass=0.3, quat=ACROSS_Y, rgba=_DARK),)),
    "wrist_roll": Link(0.0, ()),
}


def _geom(
    body: mujoco.MjsBody,
    name: str,
    gtype: mujoco.mjtGeom,
    size,
    *,
    collide: bool = True,
    rgba=ROBOT_RGBA["body"],
    **kwargs,
) -> mujoco.MjsGeom:
    return add_geom(body, name, gtype, size, rgba=rgba, collision=ROBOT_COLLISION if collide else None, **kwargs)


def _position_actuator(
    spec: mujoco.MjSpec, name: str, joint: str, kp: float, ctrlrange, forcelimit: float, dampratio: float = 1.0
) -> None:
    act = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=kp, dampratio=dampratio)
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = list(ctrlrange)
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-forcelimit, forcelimit]


def _add_camera(body: mujoco.MjsBody, name: str, pos, forward, up, fovy: float) -> None:
    """A camera at ``pos`` looking along ``forward`` with image-up ``up`` (body frame)."""
    f = [float(v) for v in forward]
    u = [float(v) for v in up]
    # MuJoCo cameras look along -z with +y up: x_cam = up x (-forward)... computed as y x z.
    z = [-f[0], -f[1], -f[2]]
    x = [u[1] * z[2] - u[2] * z[1], u[2] * z[0] - u[0] * z[2], u[0] * z[1] - u[1] * z[0]]
    cam = body.add_camera(name=name, pos=list(pos), fovy=fovy)
    cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    cam.alt.xyaxes = x + u


class WheeledBimanual:
    """Builder and map of the built-in robot. ``add_to(spec)`` puts it in a scene."""

    def __init__(self) -> None:
        arms = {}
        for side in ("left", "right"):
            arms[side] = ArmMap(
                joints=tuple(f"{side}_{j[0]}" for j in ARM_JOINTS),
                actuators=tuple(f"{side}_{j[0]}_act" for j in ARM_JOINTS),
                mount_body=f"{side}_mount",
                tcp_site=f"{side}_tcp",
                gripper_actuator=f"{side}_gripper_act",
                gripper_joints=(f"{side}_finger_l", f"{side}_finger_r"),
                finger_bodies=(f"{side}_finger_l_link", f"{side}_finger_r_link"),
                rest_pose=ARM_REST if side == "left" else tuple(q * m for q, m in zip(ARM_REST, MIRROR)),
            )
        self.map = EmbodimentMap(
            name="wheeled_bimanual",
            base_body="base",
            base_joints=("base_x", "base_y", "base_yaw"),
            base_actuators=("base_x_act", "base_y_act", "base_yaw_act"),
            torso_joint="torso_lift",
            torso_actuator="torso_lift_act",
            head_joints=("head_pan", "head_tilt"),
            head_actuators=("head_pan_act", "head_tilt_act"),
            arms=arms,
            cameras={
                "face_view": "head_cam",
                "left_wrist_view": "left_wrist_cam",
                "right_wrist_view": "right_wrist_cam",
            },
            home_torso=0.10,
            home_head=(0.0, 0.75),
        )

    # ------------------------------------------------------------------ building
    def add_to(self, spec: mujoco.MjSpec) -> None:
        if spec.compiler.degree:
            raise ValueError("the robot is specified in radians: set spec.compiler.degree = False first")
        base = spec.worldbody.add_body(name="base", pos=[0, 0, 0])
        for name, jtype, axis in (
            ("base_x", mujoco.mjtJoint.mjJNT_SLIDE, (1, 0, 0)),
            ("base_y", mujoco.mjtJoint.mjJNT_SLIDE, (0, 1, 0)),
            ("base_yaw", mujoco.mjtJoint.mjJNT_HINGE, (0, 0, 1)),
        ):
            joint = base.add_joint(name=name, type=jtype, axis=list(axis), damping=20.0, armature=1.0)
            if jtype == mujoco.mjtJoint.mjJNT_SLIDE:
                joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                joint.range = [-6.0, 6.0]
        _geom(
            base,
            "base_chassis",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.25, 0.25, 0.11),
            pos=(0, 0, 0.16),
            mass=38.0,
            rgba=ROBOT_RGBA["dark"],
        )
        _geom(
            base,
            "base_bumper",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.255, 0.255, 0.02),
            pos=(0, 0, 0.07),
            rgba=ROBOT_RGBA["accent"],
            collide=False,
        )
        for i, (x, y) in enumerate(((0.17, 0.19), (0.17, -0.19), (-0.17, 0.19), (-0.17, -0.19))):
            _geom(
                base,
                f"base_wheel{i}",
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                (0.05, 0.02),
                pos=(x, y, 0.05),
                quat=ACROSS_Y,
                rgba=(0.05, 0.05, 0.05, 1),
                collide=False,
            )
        _geom(base, "torso_column", mujoco.mjtGeom.mjGEOM_BOX, (0.07, 0.09, 0.27), pos=(0, 0, 0.54), mass=7.0)

        torso = base.add_body(name="torso", pos=[0, 0, 0], gravcomp=1.0)
        lift = torso.add_joint(
            name="torso_lift", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], damping=50.0, armature=1.0
        )
        lift.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        lift.range = list(TORSO_RANGE)
        _geom(
            torso,
            "torso_chest",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.09, 0.17, 0.12),
            pos=(0.0, 0, SHOULDER_HEIGHT - 0.04),
            mass=9.0,
        )
        _geom(
            torso,
            "torso_sleeve",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.075, 0.095, 0.15),
            pos=(0, 0, SHOULDER_HEIGHT - 0.25),
            collide=False,
            rgba=ROBOT_RGBA["dark"],
        )
        _geom(
            torso,
            "torso_stripe",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.091, 0.12, 0.01),
            pos=(0.0, 0, SHOULDER_HEIGHT + 0.04),
            rgba=ROBOT_RGBA["accent"],
            collide=False,
        )

        neck = torso.add_body(name="neck", pos=[0.02, 0, SHOULDER_HEIGHT + 0.12], gravcomp=1.0)
        neck.add_joint(
            name="head_pan",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=[-1.6, 1.6],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=1.0,
            armature=0.02,
        )
        _geom(
            neck,
            "neck_post",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (0.025, 0.05),
            pos=(0, 0, 0.05),
            mass=0.5,
            rgba=ROBOT_RGBA["dark"],
            collide=False,
        )
        head = neck.add_body(name="head", pos=[0, 0, 0.12], gravcomp=1.0)
        head.add_joint(
            name="head_tilt",
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 1, 0],
            range=[-0.4, 1.3],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=1.0,
            armature=0.02,
        )
        _geom(head, "head_shell", mujoco.mjtGeom.mjGEOM_BOX, (0.06, 0.09, 0.05), pos=(0.0, 0, 0), mass=1.2)
        _geom(
            head,
            "head_visor",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.005, 0.07, 0.02),
            pos=(0.06, 0, 0.005),
            rgba=(0.05, 0.05, 0.08, 1),
            collide=False,
        )
        _add_camera(head, "head_cam", pos=(0.07, 0, 0.0), forward=(1, 0, 0), up=(0, 0, 1), fovy=70.0)

        for side in ("left", "right"):
            self._add_arm(torso, side)

        for name, joint, kp, ctrl, force in (
            ("base_x_act", "base_x", 30000.0, (-6, 6), 600.0),
            ("base_y_act", "base_y", 30000.0, (-6, 6), 600.0),
            ("base_yaw_act", "base_yaw", 6000.0, (-1e3, 1e3), 300.0),
            ("torso_lift_act", "torso_lift", 20000.0, TORSO_RANGE, 800.0),
            ("head_pan_act", "head_pan", 40.0, (-1.6, 1.6), 10.0),
            ("head_tilt_act", "head_tilt", 40.0, (-0.4, 1.3), 10.0),
        ):
            _position_actuator(spec, name, joint, kp, ctrl, force)
        for side in ("left", "right"):
            for jname, _axis, jrange, kp, force, _arm in ARM_JOINTS:
                _position_actuator(spec, f"{side}_{jname}_act", f"{side}_{jname}", kp, jrange, force)
            _position_actuator(spec, f"{side}_gripper_act", f"{side}_finger_l", 1500.0, (0.0, MAX_FINGER_TRAVEL), 20.0)
            eq = spec.add_equality(
                name=f"{side}_finger_coupling",
                type=mujoco.mjtEq.mjEQ_JOINT,
                name1=f"{side}_finger_r",
                name2=f"{side}_finger_l",
            )
            eq.data[0:5] = [0, 1, 0, 0, 0]
            eq.solref = [0.005, 1.0]

    def _add_arm(self, torso: mujoco.MjsBody, side: str) -> None:
        sign = 1.0 if side == "left" else -1.0
        mount = torso.add_body(
            name=f"{side}_mount", pos=[SHOULDER_OFFSET[0], sign * SHOULDER_OFFSET[1], SHOULDER_HEIGHT], gravcomp=1.0
        )
        _geom(
            mount,
            f"{side}_shoulder_cap",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (0.055, 0.04),
            quat=ACROSS_Y,
            rgba=ROBOT_RGBA["dark"],
            collide=False,
        )
        parent = mount
        for jname, axis, jrange, _kp, _force, armature in ARM_JOINTS:
            link = ARM_LINKS[jname]
            body = parent.add_body(name=f"{side}_{jname}_link", pos=[link.offset, 0, 0], gravcomp=1.0)
            body.add_joint(
                name=f"{side}_{jname}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=list(axis),
                range=list(jrange),
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=0.5,
                armature=armature,
            )
            for shell in link.shells:
                geom = _geom(
                    body,
                    f"{side}_{shell.name}",
                    shell.gtype,
                    shell.size,
                    quat=shell.quat,
                    fromto=shell.fromto,
                    rgba=shell.rgba,
                    mass=shell.mass,
                    collide=shell.collide,
                )
                if shell.hidden:
                    geom.group = 3
            if jname == ARM_JOINTS[-1][0]:
                self._add_hand(body, side)
            parent = body

    def _add_hand(self, hand: mujoco.MjsBody, side: str) -> None:
        palm_x = HAND_OFFSET
        _geom(
            hand,
            f"{side}_wrist_flange",
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            (0.027, 0.012),
            pos=(palm_x - 0.012, 0, 0),
            quat=(math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0),
            rgba=ROBOT_RGBA["accent"],
            mass=0.15,
            collide=False,
        )
        _geom(
            hand,
            f"{side}_palm",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.022, 0.068, 0.022),
            pos=(palm_x + 0.022, 0, 0),
            mass=0.45,
            rgba=ROBOT_RGBA["dark"],
        )
        finger_base = palm_x + 0.044
        tcp_x = finger_base + FINGER_LENGTH - 0.02
        for finger, sgn in (("l", 1.0), ("r", -1.0)):
            link = hand.add_body(name=f"{side}_finger_{finger}_link", pos=[finger_base, 0, 0], gravcomp=1.0)
            joint = link.add_joint(
                name=f"{side}_finger_{finger}",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=[0, sgn, 0],
                range=[0.0, MAX_FINGER_TRAVEL],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=2.0,
                armature=0.01,
            )
            del joint
            # Inner face at y = +-travel: the fingers touch when closed.
            _geom(
                link,
                f"{side}_finger_{finger}_pad",
                mujoco.mjtGeom.mjGEOM_BOX,
                (FINGER_LENGTH / 2, FINGER_THICKNESS / 2, FINGER_WIDTH / 2),
                pos=(FINGER_LENGTH / 2, sgn * FINGER_THICKNESS / 2, 0),
                mass=0.08,
                rgba=ROBOT_RGBA["finger"],
                friction=(1.0, 0.01, 0.0001),
                condim=4,
                solref=STIFF_CONTACT,
            )
        # TCP: z = approach (+x of the hand), y = opening direction (+y of the hand).
        hand.add_site(
            name=f"{side}_tcp",
            pos=[tcp_x, 0, 0],
            quat=[math.cos(math.pi / 4), 0, math.sin(math.pi / 4), 0],
            size=[0.005, 0, 0],
            rgba=[1, 0, 0, 0],
            group=4,
        )
        _add_camera(
            hand, f"{side}_wrist_cam", pos=(palm_x + 0.044, 0, 0.046), forward=(1, 0, -0.5), up=(0.5, 0, 1), fovy=80.0
        )
        _geom(
            hand,
            f"{side}_wrist_cam_housing",
            mujoco.mjtGeom.mjGEOM_BOX,
            (0.016, 0.018, 0.009),
            pos=(palm_x + 0.027, 0, 0.038),
            rgba=ROBOT_RGBA["dark"],
            collide=False,
        )

    def arm_spec(self, side: str) -> mujoco.MjSpec:
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.modelname = f"{side}_arm_ik"
        full = mujoco.MjSpec()
        full.compiler.degree = False
        self.add_to(full)
        mount = full.body(f"{side}_mount")
        mount.pos = [0, 0, 0]
        frame = spec.worldbody.add_frame()
        frame.attach_body(mount, "ik_", "")
        return spec
