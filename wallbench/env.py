"""The Gymnasium environment shared by every wallbench task.

    env = gym.make("wallbench/PickPlaceCup-v2", split="ood", obs_mode="rgb", control_mode="ee_pose")

Observations (``obs_mode``):

* ``rgb``: ``images`` (camera key -> HxWx3 uint8), ``proprio_ee`` (20, the ``ee_pose`` layout,
  measured), ``proprio_joint`` (22, the ``joint_pos`` layout, measured), ``instruction`` (text);
* ``state``: the same without images: proprioception and the instruction, what a real robot has;
* ``rgb+state``: the same as ``rgb`` (which already carries the proprioception);
* ``state+privileged`` and ``rgb+state+privileged``: also ``privileged``, the world pose of every
  task entity (7 numbers each: position m, quaternion w x y z; order in
  ``env.unwrapped.privileged_layout``). That reveals answers (which object the instruction
  means, where each ball belongs, the order of the blocks), so it is for oracles, RL and
  debugging, and an evaluation whose policy asks for it is marked privileged;
* ``flat``: one float32 vector, what plain RL libraries take as is (stable-baselines3's
  ``MlpPolicy``, ``FlattenObservation``): ``proprio_ee``, ``proprio_joint`` and ``privileged``
  concatenated in that order (``env.unwrapped.flat_layout`` names every entry). It includes the
  object poses, so a run with it is privileged. The instruction is not in the observation:
  ``info["instruction"]`` has it (after ``reset`` and every step, as in every mode).

The instruction's space is :class:`InstructionText`, a ``Text`` that also crosses
``AsyncVectorEnv``'s shared memory intact (``gym.make_vec(..., vectorization_mode="async")``).
An OpenGL context does not survive a fork: in a process forked from one that has rendered, an env
refuses to render (a renderer made there would hang); start such workers by forkserver or spawn
(``vector_kwargs={"context": "forkserver"}``).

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

import os
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.vector.utils import read_from_shared_memory
from numpy.typing import ArrayLike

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

Observation = dict[str, Any] | np.ndarray
"""A dict of named entries, or one float32 vector in the ``flat`` observation mode."""
FLAT_MODE = "flat"
"""The observation mode that is one float32 ``Box``: proprioception, then the privileged state."""
DEFAULT_CONTROL_MODE = "ee_pose"
"""Every entry point's default (``gym.make``, ``wallbench eval`` for classes that do not say, the
websocket and LeRobot adapters, the exported demonstrations): WALL-OSS's own 20-number
end-effector layout, the action space of the paper's policies."""
OBS_MODES: tuple[str, ...] = ("rgb", "state", "rgb+state", "state+privileged", "rgb+state+privileged", FLAT_MODE)


def obs_mode_sees(obs_mode: str) -> tuple[bool, bool]:
    """Whether an observation mode has (camera images, privileged simulator state); ``flat`` has
    the privileged state (the object poses), no images."""
    if obs_mode not in OBS_MODES:
        raise ConfigError(f"unknown obs_mode {obs_mode!r}; modes: {', '.join(OBS_MODES)}")
    if obs_mode == FLAT_MODE:
        return False, True
    parts = obs_mode.split("+")
    return "rgb" in parts, "privileged" in parts


class InstructionText(spaces.Text):
    """The instruction's space: a :class:`gymnasium.spaces.Text` that survives
    ``AsyncVectorEnv``'s shared memory. Gymnasium decodes a ``Text`` buffer once, when the vector
    env is made, so every batch after would read as blanks; this one is read when it is used."""


class SharedInstructions(Sequence):
    """One instruction per sub-env, read from an ``AsyncVectorEnv`` shared-memory buffer when
    indexed. Copying it (the vector env copies its observations unless ``copy=False``) gives a
    plain tuple of strings, what the other vector envs return."""

    def __init__(self, space: spaces.Text, buffer: Any, n: int) -> None:
        self._space, self._buffer, self._n = space, buffer, n

    def read(self) -> tuple[str, ...]:
        codes = np.frombuffer(self._buffer.get_obj(), dtype=np.int32).reshape(self._n, self._space.max_length)
        chars, size = self._space.character_list, len(self._space.character_set)
        return tuple("".join(chars[c] for c in row if c < size) for row in codes)

    def __getitem__(self, index):
        return self.read()[index]

    def __iter__(self):
        return iter(self.read())

    def __len__(self) -> int:
        return self._n

    def __eq__(self, other: object) -> bool:
        return self.read() == (tuple(other) if isinstance(other, Sequence) else other)

    __hash__ = None  # type: ignore[assignment]  # it changes with the buffer

    def __repr__(self) -> str:
        return repr(self.read())

    def __copy__(self) -> tuple[str, ...]:
        return self.read()

    def __deepcopy__(self, memo: dict) -> tuple[str, ...]:
        return self.read()

    def __reduce__(self):
        return tuple, (self.read(),)


@read_from_shared_memory.register(InstructionText)
def _read_instructions(space: InstructionText, shared_memory: Any, n: int = 1) -> SharedInstructions:
    return SharedInstructions(space, shared_memory, n)


INSTRUCTION_CHARSET = "".join(sorted(INSTRUCTION_CHARS))
_RENDERING_PID: int | None = None
"""The process whose envs made a renderer (a forked child inherits the value, not the renderer)."""
FORKED_AFTER_RENDERING = (
    "this process was forked from one that had already rendered with MuJoCo (MUJOCO_GL={gl}), and an "
    "OpenGL context does not survive a fork: making a renderer here would hang. Start the processes "
    "with spawn or forkserver, e.g. gym.make_vec(..., vectorization_mode='async', "
    "vector_kwargs={{'context': 'forkserver'}}), or make the vector env before anything renders."
)
EXTRA_CAMERAS = ("overview",)


def _image_hw(image_size: Any) -> tuple[int, int]:
    """``image_size`` as (height, width): an integer (Python's or numpy's) for a square image, or a
    (height, width) pair of integers; each from 16 to 1280."""

    def is_int(v: Any) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    value = image_size[()] if isinstance(image_size, np.ndarray) and image_size.ndim == 0 else image_size
    hw = None
    if is_int(value):
        hw = (int(value), int(value))
    elif isinstance(value, (tuple, list, np.ndarray)) and len(value) == 2 and all(is_int(v) for v in value):
        hw = (int(value[0]), int(value[1]))
    if hw is None or not all(16 <= v <= 1280 for v in hw):
        raise ConfigError(
            "image_size must be an integer or a (height, width) pair of integers, each from 16 to 1280; "
            f"got {image_size!r} ({type(image_size).__name__})"
        )
    return hw


def _camera_names(cameras: Any) -> tuple[str, ...]:
    """``cameras`` as a tuple of names: one name (a string) is one camera, not its letters."""
    if isinstance(cameras, str):
        return (cameras,)
    try:
        names = tuple(cameras)
    except TypeError:
        raise ConfigError(f"cameras must be a camera name or a list of them, got {cameras!r}") from None
    bad = [n for n in names if not isinstance(n, str)]
    if bad:
        raise ConfigError(f"cameras must be camera names (strings), got {bad[0]!r} in {cameras!r}")
    return names


class WallbenchEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: str | TaskSpec,
        split: str = "id",
        ood_axes: Sequence[str] | str | None = None,
        obs_mode: str = "rgb",
        control_mode: str = DEFAULT_CONTROL_MODE,
        render_mode: str | None = None,
        image_size: int | tuple[int, int] = 224,
        cameras: Sequence[str] | str = CANONICAL_CAMERAS,
        render_preset: str = "fast",
        embodiment: str = "wheeled_bimanual",
    ) -> None:
        self.spec_task: TaskSpec = task if isinstance(task, TaskSpec) else load_task(task)
        self.variant = Variant.make(self.spec_task, split, ood_axes)
        self.sees_images, self.sees_privileged = obs_mode_sees(obs_mode)
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"unknown render_mode {render_mode!r}; wallbench renders 'rgb_array' (or None)")
        self.obs_mode, self.render_mode = obs_mode, render_mode
        self.image_hw = _image_hw(image_size)
        cameras = _camera_names(cameras)
        self.render_preset = get_preset(render_preset)
        self.hooks = hooks_for(self.spec_task)
        self.sim = Simulation(self.spec_task, embodiment, extra_looks=self.hooks.extra_looks(self.spec_task))
        self.controller = Controller(self.sim, control_mode)
        self.rubric = Rubric(self.spec_task.rubric)
        self.first_touch = FirstTouch(self.spec_task.first_touch) if self.spec_task.first_touch else None
        self.stability = StabilityMonitor(self.sim.model, self.sim.data)
        self.metadata = dict(self.metadata, render_fps=int(round(self.spec_task.control_hz)))
        self.camera_names = self._resolve_cameras(cameras)
        self._rig: CameraRig | None = None
        self.entities = tuple(self.spec_task.roles) + self.hooks.extra_entities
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

    @property
    def flat_layout(self) -> list[str]:
        """What each entry of a ``flat`` observation is: ``proprio_ee.<field>``,
        ``proprio_joint.<field>``, then :attr:`privileged_layout`."""
        names = []
        for key, mode in (("proprio_ee", "ee_pose"), ("proprio_joint", "joint_pos")):
            names += [f"{key}.{n}" for n in self.controller.layout_of(mode).names()]
        return names + self.privileged_layout

    def _make_observation_space(self) -> spaces.Space:
        ee = self.controller.layout_of("ee_pose")
        joint = self.controller.layout_of("joint_pos")
        if self.obs_mode == FLAT_MODE:
            size = ee.size + joint.size + len(self.privileged_layout)
            return spaces.Box(-np.inf, np.inf, (size,), np.float32)
        entries: dict[str, spaces.Space] = {
            "proprio_ee": spaces.Box(-np.inf, np.inf, (ee.size,), np.float64),
            "proprio_joint": spaces.Box(-np.inf, np.inf, (joint.size,), np.float64),
            "instruction": InstructionText(max_length=512, min_length=1, charset=INSTRUCTION_CHARSET),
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
    def steps_taken(self) -> int:
        """Control steps since the last :meth:`reset` (0 right after it)."""
        return self._steps

    @property
    def action_layout(self):
        """The control mode's :class:`~wallbench.control.layout.ActionLayout`: named fields, bounds, DoF mask."""
        return self.controller.layout

    @property
    def rig(self) -> CameraRig:
        global _RENDERING_PID
        if self._rig is None:
            if _RENDERING_PID not in (None, os.getpid()):
                raise ConfigError(FORKED_AFTER_RENDERING.format(gl=os.environ.get("MUJOCO_GL", "the default")))
            self._rig = CameraRig(self.sim.model, self.camera_names, *self.image_hw, self.render_preset)
            _RENDERING_PID = os.getpid()
        return self._rig

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Sample the episode of ``seed`` (``options`` is unused) and lay it out; (observation, info
        with the episode's JSON-able description under ``"episode"``)."""
        super().reset(seed=seed)
        self.episode = self.hooks.sample(self._context(self.np_random, seed))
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
        return self.hooks.sample(self.sample_context(seed))

    def _context(self, rng: np.random.Generator, seed: int | None) -> SampleContext:
        return SampleContext(
            spec=self.spec_task,
            variant=self.variant,
            rng=rng,
            seed=seed,
            layout=self.sim.layout,
            embodiment=self.sim.embodiment.map,
        )

    def step(self, action: ArrayLike) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """One control step (``1 / control_hz`` s): (observation, reward = progress gained,
        terminated = the task succeeded, truncated = a physics failure ended it, info)."""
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

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the cameras tiled side by side (H x W x 3 uint8); else None."""
        if self.render_mode != "rgb_array":
            return None
        images = self.rig.render(self.sim.data)
        return tile(list(images.values()))

    def close(self) -> None:
        if self._rig is not None:
            self._rig.close()
            self._rig = None

    # ------------------------------------------------------------------ helpers
    def _observation(self) -> dict[str, Any] | np.ndarray:
        ee, joint = self.controller.proprio()
        if self.obs_mode == FLAT_MODE:
            return np.concatenate([ee, joint, self.privileged_state()]).astype(np.float32)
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
