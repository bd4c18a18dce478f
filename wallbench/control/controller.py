"""Turns an action vector of the env's control mode into actuator targets (``MjData.ctrl``).

Arms: joint targets directly (``joint_pos``) or TCP poses solved by mink IK (``ee_pose``,
``ee_delta``). Arm joint, base and torso targets are rate-limited to the embodiment's speed
limits, as a real robot's controllers would; head and grippers are set directly.

This runs every control step, so index arrays are computed once here and the step path does
a handful of vectorised numpy operations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wallbench.control.ik import ArmIK
from wallbench.control.layout import CONTROL_MODES, ActionLayout, make_layout
from wallbench.embodiment.base import SIDES
from wallbench.errors import ActionError, ConfigError
from wallbench.geometry import axis_angle_to_mat, mat_to_axis_angle, rpy_of_rows, rpy_to_mat, wrap_angle
from wallbench.sim.simulation import Simulation

Array = NDArray[np.float64]


@dataclass(frozen=True)
class _Slots:
    """Where each part sits in one layout's action vector."""

    arm: dict[str, slice]
    """joint_pos: the arm's joints; ee layouts: the TCP position."""
    rot: dict[str, slice]
    grippers: NDArray[np.intp]
    head: slice
    torso: int
    base: slice

    @classmethod
    def of(cls, layout: ActionLayout) -> _Slots:
        ee = layout.mode != "joint_pos"
        return cls(
            arm={s: layout.field(f"{s}_ee_pos" if ee else f"{s}_arm").slice for s in SIDES},
            rot={s: layout.field(f"{s}_ee_rot").slice for s in SIDES} if ee else {},
            grippers=np.array([layout.field(f"{s}_gripper").start for s in SIDES], dtype=np.intp),
            head=layout.field("head").slice,
            torso=layout.field("torso").start,
            base=layout.field("base").slice,
        )


class Controller:
    def __init__(self, sim: Simulation, mode: str) -> None:
        if mode not in CONTROL_MODES:
            raise ConfigError(f"unknown control_mode {mode!r}; modes: {', '.join(CONTROL_MODES)}")
        self.sim = sim
        self.mode = mode
        model, robot = sim.model, sim.robot
        self.robot = robot
        head_range = (
            model.jnt_range[[model.actuator_trnid[a, 0] for a in robot.head_act]]
            if robot.has_head
            else np.zeros((2, 2))
        )
        torso_range = tuple(model.actuator_ctrlrange[robot.torso_act]) if robot.has_torso else (0.0, 0.0)
        room = sim.task.scene.room_size
        args = (
            {s: robot.arms[s].joint_range for s in SIDES},
            head_range,
            torso_range,
            (room[0] / 2 - 0.3, room[1] / 2 - 0.3),
        )
        self._layouts = {m: make_layout(m, sim.embodiment.map, *args) for m in CONTROL_MODES}
        self._slots = {m: _Slots.of(lay) for m, lay in self._layouts.items()}
        self.layout: ActionLayout = self._layouts[mode]
        self._ik: dict[str, ArmIK] | None = None
        self._last_ik_target: dict[str, tuple[Array, Array]] = {}
        self._ik_solution: dict[str, Array] = {}
        emap = sim.embodiment.map
        dt = sim.control_dt
        lin, ang = emap.base_speed_limits
        self._base_step = np.array([lin * dt, lin * dt, ang * dt])
        self._torso_step = emap.torso_speed_limit * dt
        self._arm_step = emap.arm_speed_limit * dt
        self._arm_act = {s: robot.arms[s].actuators for s in SIDES}
        self._grip_act = np.array([robot.arms[s].gripper_actuator for s in SIDES], dtype=np.intp)
        self._grip_qpos = np.array([robot.arms[s].gripper_qpos for s in SIDES], dtype=np.intp)
        self._grip_lo = np.array([robot.arms[s].gripper_range[0] for s in SIDES])
        self._grip_span = np.array([robot.arms[s].gripper_range[1] - robot.arms[s].gripper_range[0] for s in SIDES])
        self._tcp_sites = np.array([robot.arms[s].tcp_site for s in SIDES], dtype=np.intp)
        #: How far an ee_delta command may run ahead of the measured state (m or rad).
        self._delta_lead = {"pos": 0.05, "rot": 0.35, "head": 0.3, "torso": 0.05, "base": 0.10, "yaw": 0.2}
        self._arm_act_both = np.concatenate([self._arm_act[s] for s in SIDES])
        self._arm_qpos_both = np.concatenate([robot.arms[s].joint_qpos for s in SIDES])
        joint_slots = self._slots["joint_pos"]
        self._joint_arm_src = np.concatenate(
            [np.arange(joint_slots.arm[s].start, joint_slots.arm[s].stop) for s in SIDES]
        )
        self.last_clipped = False

    # ------------------------------------------------------------------ helpers
    @property
    def ik(self) -> dict[str, ArmIK]:
        if self._ik is None:
            self._ik = {side: ArmIK(self.sim.embodiment, side) for side in SIDES}
        return self._ik

    def layout_of(self, mode: str) -> ActionLayout:
        return self._layouts[mode]

    def reset(self) -> None:
        self._last_ik_target.clear()
        self._ik_solution.clear()
        d, r = self.sim.data, self.robot
        self._delta_tcp = {side: tuple(v.copy() for v in self.sim.tcp_pose(side)) for side in SIDES}
        self._delta_head = d.qpos[r.head_qpos].copy() if r.has_head else np.zeros(2)
        self._delta_torso = float(d.qpos[r.torso_qpos]) if r.has_torso else 0.0
        self._delta_base = self.sim.base_pose()
        if self._ik is not None or self.mode != "joint_pos":
            for side, ik in self.ik.items():
                ik.seed(self.sim.data.qpos[self.robot.arms[side].joint_qpos])

    def validate(self, action: object) -> Array:
        """Check shape and finiteness; clip to bounds. Raises :class:`ActionError` naming the layout."""
        lay = self.layout
        try:
            arr = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ActionError(f"action must be numeric; expected {lay.describe()}") from None
        if arr.shape != lay.low.shape:
            raise ActionError(f"action has shape {arr.shape}; expected ({lay.size},): {lay.describe()}")
        if not np.isfinite(arr).all():
            names = [lay.names()[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise ActionError(f"action has NaN/inf at {names}; expected finite numbers: {lay.describe()}")
        clipped = np.minimum(np.maximum(arr, lay.low), lay.high)
        self.last_clipped = not np.array_equal(clipped, arr)
        return clipped

    # ------------------------------------------------------------------ apply
    def apply(self, a: Array) -> None:
        """Write actuator targets for a validated action of this controller's mode."""
        d, r, sl = self.sim.data, self.robot, self._slots[self.mode]
        if self.mode == "joint_pos":
            self._set_arms(a[self._joint_arm_src])
            head, torso, base = a[sl.head], float(a[sl.torso]), a[sl.base]
        elif self.mode == "ee_pose":
            for side in SIDES:
                self._arm_to_pose(side, a[sl.arm[side]], rpy_to_mat(a[sl.rot[side]]))
            head, torso, base = a[sl.head], float(a[sl.torso]), a[sl.base]
        else:  # ee_delta: increments on the previous command, which may lead the measured state by a bounded amount
            for side in SIDES:
                pos, mat = self._delta_tcp[side]
                pos = pos + a[sl.arm[side]]
                mat = axis_angle_to_mat(a[sl.rot[side]]) @ mat
                pos, mat = self._bounded_lead(side, pos, mat)
                self._delta_tcp[side] = (pos, mat)
                self._arm_to_pose(side, pos, mat)
            lead = self._delta_lead
            measured_head = d.qpos[r.head_qpos] if r.has_head else np.zeros(2)
            head = np.clip(self._delta_head + a[sl.head], measured_head - lead["head"], measured_head + lead["head"])
            measured_torso = float(d.qpos[r.torso_qpos]) if r.has_torso else 0.0
            torso = min(
                max(self._delta_torso + float(a[sl.torso]), measured_torso - lead["torso"]),
                measured_torso + lead["torso"],
            )
            x, y, yaw = self._delta_base
            dx, dy, dyaw = a[sl.base]
            c, s = math.cos(yaw), math.sin(yaw)
            mx, my, myaw = self.sim.base_pose()
            base = np.array([x + c * dx - s * dy, y + s * dx + c * dy, yaw + dyaw])
            base[:2] = np.clip(base[:2], [mx - lead["base"], my - lead["base"]], [mx + lead["base"], my + lead["base"]])
            base[2] = myaw + max(-lead["yaw"], min(lead["yaw"], wrap_angle(base[2] - myaw)))
            self._delta_head, self._delta_torso, self._delta_base = head, torso, tuple(base)
        d.ctrl[self._grip_act] = self._grip_lo + a[sl.grippers] * self._grip_span
        if r.has_head:
            d.ctrl[r.head_act] = head
        if r.has_torso:
            current = float(d.ctrl[r.torso_act])
            d.ctrl[r.torso_act] = current + min(max(torso - current, -self._torso_step), self._torso_step)
        if r.has_base:
            current = d.ctrl[r.base_act]
            delta = base - current
            delta[2] = wrap_angle(float(delta[2]))
            d.ctrl[r.base_act] = current + np.minimum(np.maximum(delta, -self._base_step), self._base_step)

    def _bounded_lead(self, side: str, pos: Array, mat: Array) -> tuple[Array, Array]:
        """Keep an ee_delta target within the lead limits of the measured TCP (no wind-up when blocked)."""
        mpos, mmat = self.sim.tcp_pose(side)
        gap = pos - mpos
        dist = float(np.linalg.norm(gap))
        if dist > self._delta_lead["pos"]:
            pos = mpos + gap * (self._delta_lead["pos"] / dist)
        rel = mat_to_axis_angle(mat @ mmat.T)
        angle = float(np.linalg.norm(rel))
        if angle > self._delta_lead["rot"]:
            mat = axis_angle_to_mat(rel * (self._delta_lead["rot"] / angle)) @ mmat
        return pos, mat

    def _set_arms(self, q: Array) -> None:
        """Both arms' joint targets at once (left then right), rate-limited."""
        self._rate_limited(self._arm_act_both, q)

    def _set_arm(self, side: str, q: Array) -> None:
        self._rate_limited(self._arm_act[side], q)

    def _rate_limited(self, actuators: Array, q: Array) -> None:
        """Move the arm actuators' targets toward ``q`` (rad) by at most the embodiment's joint
        speed limit times one control period."""
        ctrl, step = self.sim.data.ctrl, self._arm_step
        current = ctrl[actuators]
        ctrl[actuators] = current + np.minimum(np.maximum(q - current, -step), step)

    def _arm_to_pose(self, side: str, pos: Array, mat: Array) -> None:
        mount_pos, mount_mat = self.sim.mount_pose(side)
        p = mount_mat.T @ (pos - mount_pos)
        m = mount_mat.T @ mat
        last = self._last_ik_target.get(side)
        if last is None or not (np.allclose(last[0], p, atol=1e-7) and np.allclose(last[1], m, atol=1e-7)):
            self._ik_solution[side] = self.ik[side].solve(p, m)[0]
            self._last_ik_target[side] = (p, m)
        self._set_arm(side, self._ik_solution[side])

    # ------------------------------------------------------------------ conversion
    def convert_ee_pose(self, action: Array) -> Array:
        """Express an ``ee_pose`` action (e.g. an expert's) in this controller's mode."""
        if self.mode == "ee_pose":
            return action
        src, dst, lay = self._slots["ee_pose"], self._slots[self.mode], self.layout
        out = np.zeros(lay.size)
        out[dst.grippers] = action[src.grippers]
        for side in SIDES:
            pos, mat = action[src.arm[side]], rpy_to_mat(action[src.rot[side]])
            if self.mode == "joint_pos":
                mount_pos, mount_mat = self.sim.mount_pose(side)
                out[dst.arm[side]] = self.ik[side].solve(mount_mat.T @ (pos - mount_pos), mount_mat.T @ mat)[0]
            else:
                cur_pos, cur_mat = self._delta_tcp[side]
                out[dst.arm[side]] = pos - cur_pos
                out[dst.rot[side]] = mat_to_axis_angle(mat @ cur_mat.T)
        head, torso, base = action[src.head], action[src.torso], action[src.base]
        if self.mode == "joint_pos":
            out[dst.head], out[dst.torso], out[dst.base] = head, torso, base
        else:
            out[dst.head] = head - self._delta_head
            out[dst.torso] = torso - self._delta_torso
            x, y, yaw = self._delta_base
            c, s = math.cos(yaw), math.sin(yaw)
            dxw, dyw = base[0] - x, base[1] - y
            out[dst.base] = [c * dxw + s * dyw, -s * dxw + c * dyw, wrap_angle(base[2] - yaw)]
        return np.clip(out, lay.low, lay.high)

    # ------------------------------------------------------------------ proprioception
    def measured(self, mode: str) -> Array:
        """The robot's current state in ``mode``'s layout (``joint_pos`` or ``ee_pose``)."""
        ee, joint = self.proprio()
        return joint if mode == "joint_pos" else ee

    def proprio(self) -> tuple[Array, Array]:
        """Measured state in the ``ee_pose`` and the ``joint_pos`` layouts, computed in one pass."""
        d, r = self.sim.data, self.robot
        qpos = d.qpos
        ee_sl, joint_sl = self._slots["ee_pose"], self._slots["joint_pos"]
        ee, joint = np.zeros(self._layouts["ee_pose"].size), np.zeros(self._layouts["joint_pos"].size)
        ee[ee_sl.grippers] = joint[joint_sl.grippers] = (qpos[self._grip_qpos] - self._grip_lo) / self._grip_span
        joint[self._joint_arm_src] = qpos[self._arm_qpos_both]
        pos, rpy = self._tcp_poses()
        for i, side in enumerate(SIDES):
            ee[ee_sl.arm[side]] = pos[i]
            ee[ee_sl.rot[side]] = rpy[i]
        if r.has_head:
            ee[ee_sl.head] = joint[joint_sl.head] = qpos[r.head_qpos]
        if r.has_torso:
            ee[ee_sl.torso] = joint[joint_sl.torso] = qpos[r.torso_qpos]
        if r.has_base:
            ee[ee_sl.base] = joint[joint_sl.base] = self.sim.base_pose()
        return ee, joint

    def _tcp_poses(self) -> tuple[Array, Array]:
        """Both TCPs in the robot frame: positions (2, 3) and roll-pitch-yaw (2, 3), vectorised."""
        d, b = self.sim.data, self.robot.base_body
        rot = d.xmat[b].reshape(3, 3)
        ids = self._tcp_sites
        pos = (d.site_xpos[ids] - d.xpos[b]) @ rot
        rpy = [rpy_of_rows(m) for m in np.matmul(rot.T, d.site_xmat[ids].reshape(2, 3, 3)).tolist()]
        return pos, rpy
