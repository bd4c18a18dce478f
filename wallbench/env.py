"""The Gymnasium environment shared by every wallbench task.

    env = gym.make("wallbench/PickPlaceCup-v1", split="ood", obs_mode="rgb", control_mode="ee_pose")

Observations (``obs_mode``):

* ``rgb``: ``images`` (camera key -> HxWx3 uint8), ``proprio_ee`` (20, the ``ee_pose`` layout,
  measured), ``proprio_joint`` (22, the ``joint_pos`` layout, measured), ``instruction`` (text);
* ``state``: the same without images: proprioception and the instruction, what a real robot has;
* ``rgb+state``: the same as ``rgb`` (which already carries the proprioception);
* ``state+privileged`` and ``rgb+state+privileged``: also ``privileged``, the world pose of every
  task entity (7 numbers each: position m, quaternion w x y z; order in
  ``env.unwrapped.privileged_layout``). That reveals answers (which object the instruction
  means, where each ball belongs, the order of the blocks), so it is for oracles, RL and
  debugging, and an evaluation whose policy asks for it is marked privileged.

``info`` after every step: ``progress`` in [0, 1], ``success``, ``stages`` (per stage:
applicable, reached, reached_step, holds), ``subtask`` (the oracle subtask of the first stage
not yet reached), ``instruction``, ``action_clipped``, ``split``, ``ood_axes``, ``render_preset``,
and, for tasks whose card has ``[first_touch]``, ``first_touch`` (``category``, ``touched``: the
entity the robot touched first of the candidates, ``step``, ``correct``: whether it was the
instructed one; the paper's Table 3 measure).
``reset`` adds ``episode`` (the JSON-able initial state). The reward is the increase of progress,
so an episode's rewards sum to its final progress. ``terminated`` is success; the step limit of
the card truncates (Gymnasium's ``TimeLimit``), and so does a physics instability
(:mod:`wallbench.sim.stability`: MuJoCo's bad-state warnings, contacts sunk too deep for too
long): that step's ``info`` has ``physics_failure`` (a reason starting ``physics:``), nothing is
scored from it on, and stepping again without a reset is an error.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from wallbench.control.controller import Controller
from wallbench.embodiment.base import CAMERA_ALIASES, CANONICAL_CAMERAS
from wallbench.engine.episode import Episode
from wallbench.engine.first_touch import FirstTouch
from wallbench.engine.rubric import Rubric
from wallbench.engine.spec import INSTRUCTION_CHARS, TaskSpec, load_task
from wallbench.engine.variant import Variant
from wallbench.errors import ConfigError
from wallbench.sim.render import CameraRig, get_preset, tile
from wallbench.sim.simulation import Simulation
from wallbench.sim.stability import StabilityMonitor
from wallbench.tasks import SampleContext, hooks_for

OBS_MODES: tuple[str, ...] = ("rgb", "state", "rgb+state", "state+privileged", "rgb+state+privileged")


def obs_mode_sees(obs_mode: str) -> tuple[bool, bool]:
    """Whether an observation mode has (camera images, privileged simulator state)."""
    if obs_mode not in OBS_MODES:
        raise ConfigError(f"unknown obs_mode {obs_mode!r}; modes: {', '.join(OBS_MODES)}")
    parts = obs_mode.split("+")
    return "rgb" in parts, "privileged" in parts


INSTRUCTION_CHARSET = "".join(sorted(INSTRUCTION_CHARS))
EXTRA_CAMERAS = ("overview",)


class WallbenchEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: str | TaskSpec,
        split: str = "id",
        ood_axes: Sequence[str] | None = None,
        obs_mode: str = "rgb",
        control_mode: str = "joint_pos",
        render_mode: str | None = None,
        image_size: int | tuple[int, int] = 224,
        cameras: Sequence[str] = CANONICAL_CAMERAS,
        render_preset: str = "fast",
        embodiment: str = "wheeled_bimanual",
    ) -> None:
        self.spec_task: TaskSpec = task if isinstance(task, TaskSpec) else load_task(task)
        self.variant = Variant.make(self.spec_task, split, ood_axes)
        self.sees_images, self.sees_privileged = obs_mode_sees(obs_mode)
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"unknown render_mode {render_mode!r}; wallbench renders 'rgb_array' (or None)")
        self.obs_mode, self.render_mode = obs_mode, render_mode
        self.image_hw = (image_size, image_size) if isinstance(image_size, int) else tuple(image_size)
        if len(self.image_hw) != 2 or min(self.image_hw) < 16 or max(self.image_hw) > 1280:
            raise ConfigError(f"image_size must be an int or (height, width) between 16 and 1280, got {image_size!r}")
        self.render_preset = get_preset(render_preset)
        self.hooks = hooks_for(self.spec_task)
        self.sim = Simulation(self.spec_task, embodiment)
        self.controller = Controller(self.sim, control_mode)
        self.rubric = Rubric(self.spec_task.rubric)
        self.first_touch = FirstTouch(self.spec_task.first_touch) if self.spec_task.first_touch else None
        self.stability = StabilityMonitor(self.sim.model, self.sim.data)
        self.metadata = dict(self.metadata, render_fps=int(round(self.spec_task.control_hz)))
        self.camera_names = self._resolve_cameras(cameras)
        self._rig: CameraRig | None = None
        self.entities = tuple(self.spec_task.roles) + tuple(getattr(self.hooks.module, "EXTRA_ENTITIES", ()))
        self.privileged_layout = [f"{e}.{k}" for e in self.entities for k in ("x", "y", "z", "qw", "qx", "qy", "qz")]
        layout = self.controller.layout
        self.action_space = spaces.Box(layout.low.astype(np.float32), layout.high.astype(np.float32), dtype=np.float32)
        self.observation_space = self._make_observation_space()
        self.episode: Episode | None = None
        self._progress = 0.0
        self._steps = 0

    # ------------------------------------------------------------------ spaces
    def _resolve_cameras(self, cameras: Sequence[str]) -> dict[str, int]:
        emap = self.sim.embodiment.map
        out = {}
        for name in cameras:
            canonical = CAMERA_ALIASES.get(name, name)
            if canonical in emap.cameras:
                mj_name = emap.cameras[canonical]
            elif canonical in EXTRA_CAMERAS:
                mj_name = canonical
            else:
                allowed = list(CANONICAL_CAMERAS) + list(CAMERA_ALIASES) + list(EXTRA_CAMERAS)
                raise ConfigError(f"unknown camera {name!r}; cameras: {', '.join(allowed)}")
            out[name] = mujoco.mj_name2id(self.sim.model, mujoco.mjtObj.mjOBJ_CAMERA, mj_name)
        if not out and self.sees_images:
            raise ConfigError(f"obs_mode {self.obs_mode!r} needs at least one camera")
        return out

    def _make_observation_space(self) -> spaces.Dict:
        ee = self.controller.layout_of("ee_pose")
        joint = self.controller.layout_of("joint_pos")
        entries: dict[str, spaces.Space] = {
            "proprio_ee": spaces.Box(-np.inf, np.inf, (ee.size,), np.float64),
            "proprio_joint": spaces.Box(-np.inf, np.inf, (joint.size,), np.float64),
            "instruction": spaces.Text(max_length=512, min_length=1, charset=INSTRUCTION_CHARSET),
        }
        if self.sees_images:
            h, w = self.image_hw
            entries["images"] = spaces.Dict(
                {name: spaces.Box(0, 255, (h, w, 3), np.uint8) for name in self.camera_names}
            )
        if self.sees_privileged:
            entries["privileged"] = spaces.Box(-np.inf, np.inf, (len(self.privileged_layout),), np.float64)
        return spaces.Dict(entries)

    @property
    def action_layout(self):
        """The control mode's :class:`~wallbench.control.layout.ActionLayout`: named fields, bounds, DoF mask."""
        return self.controller.layout

    @property
    def rig(self) -> CameraRig:
        if self._rig is None:
            self._rig = CameraRig(self.sim.model, self.camera_names, *self.image_hw, self.render_preset)
        return self._rig

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.episode = self.hooks.sample_episode(self._context(self.np_random, seed))
        self.sim.apply(self.episode)
        self.controller.reset()
        self.stability.reset()
        self.physics_failure: str | None = None
        self.rubric.bind(self.sim)
        if self.first_touch is not None:
            self.first_touch.bind(self.sim, self.episode)
        self._entity_bodies = np.array([self.sim.bindings[e].body_id for e in self.entities], dtype=np.intp)
        self._progress = self.rubric.progress
        self._steps = 0
        info = self._info()
        info["episode"] = self.episode.to_json()
        return self._observation(), info

    def sample_context(self, seed: int) -> SampleContext:
        """What the task's sampler gets on ``reset(seed=seed)``: the same generator state, unused."""
        rng, _ = gym.utils.seeding.np_random(seed)
        return self._context(rng, seed)

    def sample_episode(self, seed: int) -> Episode:
        """The initial state ``reset(seed=seed)`` lays out, drawn without touching the simulation
        (for checks over many seeds; nothing of this env changes)."""
        return self.hooks.sample_episode(self.sample_context(seed))

    def _context(self, rng: np.random.Generator, seed: int | None) -> SampleContext:
        return SampleContext(
            spec=self.spec_task,
            variant=self.variant,
            rng=rng,
            seed=seed,
            layout=self.sim.layout,
            embodiment=self.sim.embodiment.map,
        )

    def step(self, action):
        if self.episode is None:
            raise ConfigError("call reset() before step()")
        if self.physics_failure is not None:
            raise ConfigError(f"the episode ended in a physics failure ({self.physics_failure}); call reset()")
        self.controller.apply(self.controller.validate(action))
        self.sim.step()
        self._steps += 1
        failure = self.stability.check(self._steps)
        if failure is not None:  # the state is not to be trusted: nothing more is scored, the episode ends
            self.physics_failure = failure
            info = self._info(self._progress, False)
            info["physics_failure"] = failure
            return self._observation(), 0.0, False, True, info
        rubric = self.rubric
        rubric.update(self._steps)
        if self.first_touch is not None:
            self.first_touch.update(self._steps)
        progress = rubric.progress
        reward = progress - self._progress
        self._progress = progress
        success = rubric.success
        return self._observation(), reward, success, False, self._info(progress, success)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        images = self.rig.render(self.sim.data)
        return tile(list(images.values()))

    def close(self) -> None:
        if self._rig is not None:
            self._rig.close()
            self._rig = None

    # ------------------------------------------------------------------ helpers
    def _observation(self) -> dict[str, Any]:
        ee, joint = self.controller.proprio()
        obs: dict[str, Any] = {"proprio_ee": ee, "proprio_joint": joint, "instruction": self.episode.instruction}
        if self.sees_images:
            obs["images"] = self.rig.render(self.sim.data)
        if self.sees_privileged:
            obs["privileged"] = self.privileged_state()
        return obs

    def privileged_state(self) -> np.ndarray:
        """World pose of every entity: (x, y, z, qw, qx, qy, qz) each, in ``privileged_layout`` order."""
        ids = self._entity_bodies
        return np.concatenate([self.sim.data.xpos[ids], self.sim.data.xquat[ids]], axis=1).ravel()

    def _info(self, progress: float | None = None, success: bool | None = None) -> dict[str, Any]:
        info = {
            "progress": self.rubric.progress if progress is None else progress,
            "success": self.rubric.success if success is None else success,
            "stages": self.rubric.records(),
            "subtask": self.rubric.current_subtask(self.episode.words),
            "instruction": self.episode.instruction,
            "action_clipped": self.controller.last_clipped,
            "split": self.variant.split,
            "ood_axes": sorted(self.variant.ood_axes),
            "render_preset": self.render_preset.name,
            "step": self._steps,
        }
        if self.first_touch is not None:
            info["first_touch"] = self.first_touch.record()
        return info
