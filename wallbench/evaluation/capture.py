"""The LeRobot dataset capture: an episode recorder (:mod:`wallbench.evaluation.recording`) that
stages one episode in its own folder, in worker processes and resumably, for
:func:`wallbench.export.lerobot_v3.write_dataset` to assemble.

The staging format, one folder per episode:

    <camera>.mp4     one H.264 mp4 per camera, at the control rate
    frames.npz       per frame: ``state`` (``observation.state``), ``action``, ``reward``
                     (progress gained by the action), ``subtask`` and ``rubric_subtask``
                     (indices into the episode's ``subtasks``), ``thought`` (the policy's chain
                     of thought when the action was taken: an index into ``thoughts``, -1 none)
    episode.json     written last (its presence marks the capture complete): the episode's
                     description (task, split, index, seed, instruction, robot type, ...),
                     ``length``, ``fps``, ``cameras``, ``image_shapes``, ``state_names``,
                     ``action_names``, ``subtasks``, ``thoughts``, ``subtask_source``, ``policy_subtask_from``,
                     ``image_stats`` (per camera, LeRobot's statistics of a sample of frames) and
                     the record's ``success``, ``progress`` and ``failure``

Frame ``t`` holds the observation after ``t`` control steps and the action executed from it.
Besides the recorder protocol's ``observe``/``act``/``close``, :class:`EpisodeCapture` takes
``policy_subtask(t, text)`` and ``policy_thought(t, text)``, which the runner calls whenever the
policy's own ``subtask`` or ``thought`` changes (right after ``act()`` returned the chunk whose
first action is taken in state ``t``); the columns they feed are described in
:mod:`wallbench.export.lerobot_v3`.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wallbench.video import VideoWriter

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
"""The quantiles of LeRobot's per-feature statistics."""
IMAGE_STAT_SAMPLES = 100
"""Frames per episode whose pixels enter the image statistics (evenly spaced)."""
IMAGE_STAT_STRIDE = 4
"""Pixel stride for image statistics (every 4th row and column)."""


def state_vector(observation: Mapping[str, Any]) -> NDArray[np.float32]:
    """``observation.state`` of a wallbench observation: ``proprio_ee`` then ``proprio_joint``."""
    return np.concatenate([observation["proprio_ee"], observation["proprio_joint"]]).astype(np.float32)


def state_names(env: Any) -> list[str]:
    """One name per ``observation.state`` dimension (``ee.<field>`` then ``joint.<field>``)."""
    base = env.unwrapped
    ee = base.controller.layout_of("ee_pose").names()
    joint = base.controller.layout_of("joint_pos").names()
    return [f"ee.{n}" for n in ee] + [f"joint.{n}" for n in joint]


# ----------------------------------------------------------------------------- capture (per episode)
class EpisodeCapture:
    """Stages one episode for :func:`~wallbench.export.lerobot_v3.write_dataset` in ``directory``
    (replaced if present)."""

    def __init__(
        self,
        directory: str | Path,
        episode_info: Mapping[str, Any],
        state_names: Sequence[str],
        action_names: Sequence[str],
        fps: int,
    ) -> None:
        self.directory = Path(directory)
        if self.directory.exists():
            shutil.rmtree(self.directory)
        self.directory.mkdir(parents=True)
        self.info = dict(episode_info)
        self.state_names, self.action_names, self.fps = list(state_names), list(action_names), fps
        self._writers: dict[str, Any] = {}
        self._pending: tuple[dict[str, NDArray[np.uint8]], NDArray[np.float32], float, str] | None = None
        self._action: NDArray[np.float64] | None = None
        self._policy_subtask: str | None = None
        """The policy's latest subtask text (None before its first)."""
        self._action_subtask: str | None = None
        """The policy's subtask when the pending action was taken."""
        self._policy_thought = ""
        self._action_thought = ""
        self._thoughts: list[str] = []
        self._thought_of_frame: list[int] = []
        self._states: list[NDArray[np.float32]] = []
        self._actions: list[NDArray[np.float32]] = []
        self._rewards: list[float] = []
        self._subtask_of_frame: list[int] = []
        self._rubric_subtask_of_frame: list[int] = []
        self._policy_subtask_from = -1
        """The first frame labelled with the policy's own subtask (-1: none yet)."""
        self._subtasks: list[str] = []
        self._stride = max(1, int(episode_info.get("max_steps", IMAGE_STAT_SAMPLES)) // IMAGE_STAT_SAMPLES)
        self._pixels: dict[str, list[NDArray[np.uint8]]] = {}
        self._shapes: dict[str, list[int]] = {}

    def observe(
        self, t: int, obs: Mapping[str, Any], images: Mapping[str, NDArray[np.uint8]], info: Mapping[str, Any]
    ) -> None:
        progress = float(info["progress"])
        if self._pending is not None and self._action is not None:
            self._commit(progress)
        # copies: a renderer or a policy may reuse its buffers before this state is committed
        self._pending = ({k: np.array(v) for k, v in images.items()}, state_vector(obs), progress, info["subtask"])
        self._action = None

    def policy_subtask(self, t: int, text: str) -> None:
        """The policy's own subtask from the action taken in state ``t`` on (until the next call)."""
        self._policy_subtask = str(text)

    def policy_thought(self, t: int, text: str) -> None:
        """The policy's chain of thought from the action taken in state ``t`` on (until the next call)."""
        self._policy_thought = str(text)

    def act(self, t: int, action: NDArray[np.float64]) -> None:
        self._action = np.asarray(action, dtype=np.float64)
        self._action_subtask = self._policy_subtask
        self._action_thought = self._policy_thought

    def _index_of(self, text: str) -> int:
        if text not in self._subtasks:
            self._subtasks.append(text)
        return self._subtasks.index(text)

    def _commit(self, next_progress: float) -> None:
        assert self._pending is not None and self._action is not None
        images, state, progress, rubric_subtask = self._pending
        frame = len(self._states)
        for camera, image in images.items():
            if camera not in self._writers:
                self._writers[camera] = VideoWriter(self.directory / f"{camera}.mp4", fps=self.fps)
                self._shapes[camera] = [int(d) for d in image.shape]
            self._writers[camera].add(image)
            if frame % self._stride == 0:
                self._pixels.setdefault(camera, []).append(image[::IMAGE_STAT_STRIDE, ::IMAGE_STAT_STRIDE])
        if self._action_subtask is not None and self._policy_subtask_from < 0:
            self._policy_subtask_from = frame
        own = self._action_subtask if self._action_subtask is not None else rubric_subtask
        self._subtask_of_frame.append(self._index_of(own))
        self._rubric_subtask_of_frame.append(self._index_of(rubric_subtask))
        if self._action_thought and self._action_thought not in self._thoughts:
            self._thoughts.append(self._action_thought)
        self._thought_of_frame.append(self._thoughts.index(self._action_thought) if self._action_thought else -1)
        self._states.append(state)
        self._actions.append(self._action.astype(np.float32))
        self._rewards.append(next_progress - progress)

    def close(self, record: Mapping[str, Any]) -> None:
        """Write the staged episode (an action with no state after it, e.g. a fault, is dropped)."""
        for writer in self._writers.values():
            writer.close()
        n = len(self._states)
        np.savez(
            self.directory / "frames.npz",
            state=np.asarray(self._states, np.float32).reshape(n, len(self.state_names)),
            action=np.asarray(self._actions, np.float32).reshape(n, len(self.action_names)),
            reward=np.asarray(self._rewards, np.float32),
            subtask=np.asarray(self._subtask_of_frame, np.int64),
            rubric_subtask=np.asarray(self._rubric_subtask_of_frame, np.int64),
            thought=np.asarray(self._thought_of_frame, np.int64),
        )
        if self._policy_subtask_from < 0:
            source = "rubric"
        else:
            source = "policy" if self._policy_subtask_from == 0 else "mixed"
        image_stats = {camera: _image_stats(np.stack(frames)) for camera, frames in self._pixels.items()}
        meta = {
            **self.info,
            "length": n,
            "fps": self.fps,
            "cameras": list(self._writers),
            "image_shapes": self._shapes,
            "state_names": self.state_names,
            "action_names": self.action_names,
            "subtasks": self._subtasks,
            "thoughts": self._thoughts,
            "subtask_source": source,
            "policy_subtask_from": self._policy_subtask_from,
            "image_stats": image_stats,
            "success": bool(record.get("success", False)),
            "progress": float(record.get("progress", 0.0)),
            "failure": record.get("failure"),
        }
        (self.directory / "episode.json").write_text(json.dumps(meta))


def staged_episode(directory: str | Path) -> dict[str, Any] | None:
    """The staged episode's metadata, or None if its capture did not complete."""
    path = Path(directory) / "episode.json"
    return json.loads(path.read_text()) if path.is_file() else None


# ----------------------------------------------------------------------------- statistics
def feature_stats(values: NDArray[Any]) -> dict[str, list[Any]]:
    """LeRobot's per-feature statistics of ``values`` (frames along axis 0)."""
    v = np.asarray(values, dtype=np.float64)
    integer = np.issubdtype(np.asarray(values).dtype, np.integer)
    out: dict[str, list[Any]] = {
        "min": (v.min(axis=0).astype(np.int64) if integer else v.min(axis=0)).tolist(),
        "max": (v.max(axis=0).astype(np.int64) if integer else v.max(axis=0)).tolist(),
        "mean": v.mean(axis=0).tolist(),
        "std": v.std(axis=0).tolist(),
        "count": [len(v)],
    }
    for q in QUANTILES:
        out[f"q{round(q * 100):02d}"] = np.quantile(v, q, axis=0).tolist()
    return out


def _image_stats(frames: NDArray[np.uint8]) -> dict[str, list[Any]]:
    """Per-channel statistics of (N, H, W, 3) uint8 frames, in [0, 1], shaped (3, 1, 1) as LeRobot keeps them."""
    pixels = frames.reshape(-1, 3).astype(np.float64) / 255.0
    stats = feature_stats(pixels)
    shaped = {k: [[[x]] for x in vals] for k, vals in stats.items() if k != "count"}
    shaped["count"] = [int(frames.shape[0])]
    return shaped
