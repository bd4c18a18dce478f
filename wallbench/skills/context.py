"""What a scripted expert reads (privileged state) and writes (an ``ee_pose`` command)."""

from __future__ import annotations

from collections.abc import Generator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from wallbench.geometry import mat_to_axis_angle, mat_to_rpy

if TYPE_CHECKING:
    from wallbench.control.controller import Controller
    from wallbench.engine.episode import Episode
    from wallbench.engine.rubric import Rubric
    from wallbench.engine.spec import TaskSpec
    from wallbench.sim.simulation import Simulation

Array = NDArray[np.float64]
Skill = Generator[None, None, bool]
"""A skill: yields once per control step, returns whether it achieved its goal."""


class ExpertEnv(Protocol):
    """What a scripted expert reads of the (unwrapped) env it acts in; a
    :class:`wallbench.env.WallbenchEnv` is one. The skills sit below the env and never import it."""

    @property
    def sim(self) -> Simulation: ...

    @property
    def controller(self) -> Controller: ...

    @property
    def spec_task(self) -> TaskSpec: ...

    @property
    def episode(self) -> Episode | None:
        """The episode of the last reset."""
        ...

    @property
    def rubric(self) -> Rubric: ...


@dataclass(frozen=True)
class Home:
    """Where an episode started: each hand's TCP pose (position, rotation matrix; base frame) and
    the ``ee_pose`` command that held the robot there. An expert that takes over mid-episode
    (:attr:`wallbench.evaluation.jobs.EvalConfig.lead_in`) rests its hands there and holds the
    head, torso and base where the episode began, as it does when it plans from the start."""

    tcp: Mapping[str, tuple[Array, Array]]
    command: Array

    @classmethod
    def of(cls, env: ExpertEnv) -> Home:
        """The env's state now (call it right after the reset)."""
        tcp = {side: tuple(np.array(v, dtype=np.float64) for v in env.sim.tcp_pose(side)) for side in ("left", "right")}
        return cls(tcp, np.array(env.controller.measured("ee_pose"), dtype=np.float64))  # type: ignore[arg-type]


#: The ``ee_pose`` fields an expert holds where the episode began (it never moves them).
HELD_FIELDS = ("head", "torso", "base")


class ExpertContext:
    """Holds the command being built (the 20-number ``ee_pose`` layout) and the subtask text.

    ``home``: where the episode began (:class:`Home`), for an expert that takes over mid-episode;
    None: here (the current state), as when it plans from the start."""

    def __init__(self, env: ExpertEnv, home: Home | None = None) -> None:
        self.env = env
        self.sim = env.sim
        self.dt = env.sim.control_dt
        self.layout = env.controller.layout_of("ee_pose")
        self.command = env.controller.measured("ee_pose")
        self._targets: dict[str, tuple[Array, Array]] = {}
        for side in ("left", "right"):
            pos, mat = self.sim.tcp_pose(side)
            self._targets[side] = (pos.copy(), mat.copy())
            self.command[self.layout.field(f"{side}_gripper").start] = 1.0
        self.rest = dict(home.tcp) if home is not None else {side: self._targets[side] for side in ("left", "right")}
        if home is not None:
            for name in HELD_FIELDS:
                self.command[self.layout.field(name).slice] = home.command[self.layout.field(name).slice]
        self.subtask = ""
        self.thought = ""
        """Chain-of-thought text of the current step, for tasks whose paper annotation has one."""

    # ------------------------------------------------------------------ arm targets
    def target(self, side: str) -> tuple[Array, Array]:
        pos, mat = self._targets[side]
        return pos.copy(), mat.copy()

    def set_target(self, side: str, pos: Array, mat: Array) -> None:
        self._targets[side] = (np.asarray(pos, dtype=np.float64).copy(), np.asarray(mat, dtype=np.float64).copy())
        self.command[self.layout.field(f"{side}_ee_pos").slice] = pos
        self.command[self.layout.field(f"{side}_ee_rot").slice] = mat_to_rpy(mat)

    def set_gripper(self, side: str, opening: float) -> None:
        self.command[self.layout.field(f"{side}_gripper").start] = float(np.clip(opening, 0.0, 1.0))

    def gripper_command(self, side: str) -> float:
        return float(self.command[self.layout.field(f"{side}_gripper").start])

    def tcp(self, side: str) -> tuple[Array, Array]:
        return self.sim.tcp_pose(side)

    def tcp_error(self, side: str) -> tuple[float, float]:
        """Distance (m) and angle (rad) between the commanded and measured TCP pose."""
        pos, mat = self.tcp(side)
        tpos, tmat = self._targets[side]
        return float(np.linalg.norm(pos - tpos)), float(np.linalg.norm(mat_to_axis_angle(tmat @ mat.T)))

    # ------------------------------------------------------------------ head, torso, base
    def set_head(self, pan: float, tilt: float) -> None:
        self.command[self.layout.field("head").slice] = (pan, tilt)

    def set_torso(self, lift: float) -> None:
        self.command[self.layout.field("torso").start] = lift

    def set_base(self, x: float, y: float, yaw: float) -> None:
        self.command[self.layout.field("base").slice] = (x, y, yaw)

    def base_command(self) -> Array:
        return self.command[self.layout.field("base").slice].copy()

    # ------------------------------------------------------------------ world state
    def to_robot(self, point_world: Array) -> Array:
        rot, origin = self.sim.world_to_base()
        return rot @ (np.asarray(point_world) - origin)

    def to_robot_mat(self, mat_world: Array) -> Array:
        rot, _ = self.sim.world_to_base()
        return rot @ mat_world

    def entity_pos(self, name: str) -> Array:
        """World position of a task entity (role), an anchor, or a named point on an entity
        (``board.slot_2``): what a rubric target names, resolved the way the rubric does."""
        from wallbench.engine.predicates import target_point

        return np.array(target_point(self.sim, name)(), dtype=np.float64)

    def entity_mat(self, name: str) -> Array:
        return self.sim.body_mat(self.sim.entity(name)).copy()

    def body_pose(self, body: str) -> tuple[Array, Array]:
        """World position and rotation matrix of any body of the model, by name."""
        import mujoco

        bid = mujoco.mj_name2id(self.sim.model, mujoco.mjtObj.mjOBJ_BODY, body)
        if bid < 0:
            raise KeyError(f"no body named {body!r}")
        return self.sim.data.xpos[bid].copy(), self.sim.data.xmat[bid].reshape(3, 3).copy()

    def geometry(self, name: str):
        return self.sim.entity(name).geometry

    def in_container(self, name: str, container: str) -> bool:
        """Whether every body of entity ``name`` is within ``container``'s opening, below its rim
        (the rubric's ``inside`` predicate, evaluated now)."""
        from wallbench.engine.predicates import PREDICATES

        return PREDICATES["inside"].bind(self.sim, {"object": name, "container": container, "margin": 0.0})()

    @property
    def table_z(self) -> float:
        return self.sim.layout.table_top_z

    def grasping(self, side: str, name: str) -> bool:
        return self.sim.grasping_side(self.sim.entity(name).body_ids) == side

    def action(self) -> Array:
        """The command in the env's control mode."""
        return self.env.controller.convert_ee_pose(self.command.copy())
