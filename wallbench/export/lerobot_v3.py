"""Episodes as a LeRobotDataset (format v3.0), written without LeRobot itself.

Two halves, so that episodes can be captured in parallel worker processes and resumed:

* :class:`EpisodeCapture`, an episode recorder (:mod:`wallbench.evaluation.recording`), stages one
  episode in its own folder: one H.264 mp4 per camera, the per-frame arrays, the subtask texts and
  the image statistics; ``episode.json`` is written last and marks the capture complete. Besides
  the recorder protocol's ``observe``/``act``/``close`` it takes ``policy_subtask(t, text)``, which
  the runner calls whenever the policy's own ``subtask`` changes (right after ``act()`` returned
  the chunk whose first action is taken in state ``t``).
* :func:`write_dataset` assembles staged episodes into the dataset folder::

      meta/info.json                 codebase_version v3.0, fps, features, paths, totals
      meta/stats.json                per feature: min max mean std count q01 q10 q50 q90 q99
      meta/tasks.parquet             instruction text -> task_index
      meta/subtasks.parquet          subtask text -> subtask_index (the texts of both subtask
                                     columns below, in one table)
      meta/episodes/chunk-000/file-000.parquet   per episode: length, tasks, data and video
                                     locations, per-episode stats, wallbench/* (task, split, index,
                                     seed, success, progress, failure, subtask_source,
                                     policy_subtask_from)
      data/chunk-000/file-000.parquet            per frame: observation.state, action,
                                     next.reward, subtask_index, rubric_subtask_index, timestamp,
                                     frame_index, episode_index, index, task_index
      videos/observation.images.<camera>/chunk-CCC/file-FFF.mp4   one file per episode

Frame ``t`` holds the observation after ``t`` control steps and the action executed from it;
``next.reward`` is the progress gained by that action (so an episode's rewards sum to its final
progress).

Two subtask columns, both indices into ``meta/subtasks.parquet`` (so LeRobot's loader turns
``subtask_index`` into the item's ``subtask`` text, and ``rubric_subtask_index`` loads as a plain
integer feature):

* ``subtask_index``: what the policy itself says it is doing when it takes the frame's action (its
  ``subtask`` attribute, e.g. the scripted expert's "Turn the cup upright"). Frames before the
  policy's first subtask, and every frame of a policy that has none, fall back to the rubric's
  subtask (below). Per episode, ``wallbench/subtask_source`` says which: ``policy`` (every frame
  labelled by the policy), ``rubric`` (no frame) or ``mixed`` (the frames before
  ``wallbench/policy_subtask_from``, the first one the policy labels, -1 for none, fall back);
  ``info.json``'s ``wallbench`` section has ``subtask_source``, the episodes' common value, or
  ``mixed`` when they differ.
* ``rubric_subtask_index``: the rubric's subtask at that state, the first applicable stage not yet
  reached (the oracle subtask, ``info["subtask"]``): what is still to do, not what is being done.

``observation.state`` is the measured ``ee_pose`` layout followed by the measured
``joint_pos`` layout (names in ``info.json``); ``action`` is in the control mode named under
``info.json``'s ``wallbench`` key. Needs ``pyarrow`` and ``pandas`` (``pip install 'wallbench[export]'``).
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

CODEBASE_VERSION = "v3.0"
CHUNK_SIZE = 1000
"""Files per chunk folder (LeRobot's default)."""
DATA_FILE_FRAMES = 200_000
"""Most frames per data parquet file (a few tens of MB, under LeRobot's 100 MB); episodes are not split."""
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
IMAGE_STAT_SAMPLES = 100
"""Frames per episode whose pixels enter the image statistics (evenly spaced)."""
IMAGE_STAT_STRIDE = 4
"""Pixel stride for image statistics (every 4th row and column)."""
IMAGE_KEY = "observation.images.{camera}"
STATE_KEY = "observation.state"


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
    """Stages one episode for :func:`write_dataset` in ``directory`` (replaced if present)."""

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

    def act(self, t: int, action: NDArray[np.float64]) -> None:
        self._action = np.asarray(action, dtype=np.float64)
        self._action_subtask = self._policy_subtask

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
def _stats(values: NDArray[Any]) -> dict[str, list[Any]]:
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
    stats = _stats(pixels)
    shaped = {k: [[[x]] for x in vals] for k, vals in stats.items() if k != "count"}
    shaped["count"] = [int(frames.shape[0])]
    return shaped


def _aggregate_image_stats(parts: Sequence[Mapping[str, list[Any]]]) -> dict[str, list[Any]]:
    """Combine per-episode image statistics: exact mean and std; min, max; count-weighted quantiles."""
    counts = np.array([p["count"][0] for p in parts], dtype=np.float64)
    w = counts / counts.sum()

    def arr(key: str) -> NDArray[np.float64]:
        return np.array([p[key] for p in parts], dtype=np.float64)

    means, stds = arr("mean"), arr("std")
    mean = np.tensordot(w, means, axes=1)
    var = np.tensordot(w, stds**2 + (means - mean) ** 2, axes=1)
    out = {
        "min": arr("min").min(axis=0).tolist(),
        "max": arr("max").max(axis=0).tolist(),
        "mean": mean.tolist(),
        "std": np.sqrt(var).tolist(),
        "count": [int(counts.sum())],
    }
    for q in QUANTILES:
        key = f"q{round(q * 100):02d}"
        out[key] = np.tensordot(w, arr(key), axes=1).tolist()
    return out


# ----------------------------------------------------------------------------- assembly
def _feature(dtype: str, shape: Sequence[int], names: Any) -> dict[str, Any]:
    return {"dtype": dtype, "shape": list(shape), "names": names}


def _hf_feature(feature: Mapping[str, Any]) -> dict[str, Any]:
    value = {"dtype": feature["dtype"], "_type": "Value"}
    if list(feature["shape"]) == [1]:
        return value
    return {"feature": value, "length": feature["shape"][0], "_type": "List"}


def _column(values: NDArray[Any]):
    """A (frames, size) array as a parquet column: plain values for size 1, else fixed-size lists."""
    import pyarrow as pa

    pa_type = pa.float32() if values.dtype == np.float32 else pa.int64()
    if values.shape[1] == 1:
        return pa.array(values[:, 0], type=pa_type)
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), type=pa_type), values.shape[1])


def _location(index: int) -> tuple[int, int]:
    return index // CHUNK_SIZE, index % CHUNK_SIZE


def write_dataset(
    staged: Sequence[str | Path],
    out: str | Path,
    robot_type: str,
    control_mode: str,
    source: Mapping[str, Any],
) -> dict[str, Any]:
    """Assemble staged episodes (in this order: episode indices 0..N-1) into a LeRobotDataset v3
    folder ``out`` (which must not hold a dataset already). ``source`` goes into ``info.json``
    under ``wallbench`` (what produced the episodes). Returns ``info.json``'s content."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    if (out / "meta" / "info.json").exists():
        raise FileExistsError(f"{out} already holds a dataset; choose a new folder")
    metas = []
    for directory in staged:
        meta = staged_episode(directory)
        if meta is None:
            raise FileNotFoundError(f"{directory}: the episode's capture is incomplete (no episode.json)")
        metas.append((Path(directory), meta))
    if not metas:
        raise ValueError("no episodes to write")
    first = metas[0][1]
    fps, cameras = first["fps"], first["cameras"]
    for directory, meta in metas:
        if meta["fps"] != fps or meta["cameras"] != cameras or meta["action_names"] != first["action_names"]:
            raise ValueError(f"{directory}: fps, cameras or action layout differ from the first episode's")

    tasks: list[str] = []
    subtasks: list[str] = []
    columns: dict[str, list[NDArray[Any]]] = {}
    """Per frame feature (non-video): one (frames, size) array per episode."""
    episode_rows: list[dict[str, Any]] = []
    video_keys = [IMAGE_KEY.format(camera=c) for c in cameras]
    index = 0
    data_file, file_frames, file_starts = 0, 0, [0]
    for ep, (directory, meta) in enumerate(metas):
        arrays = np.load(directory / "frames.npz")
        n = int(meta["length"])
        if meta["instruction"] not in tasks:
            tasks.append(meta["instruction"])
        for text in meta["subtasks"]:
            if text not in subtasks:
                subtasks.append(text)
        to_global = np.asarray([subtasks.index(text) for text in meta["subtasks"]], np.int64)
        if file_frames and file_frames + n > DATA_FILE_FRAMES:  # an episode stays in one data file
            data_file, file_frames = data_file + 1, 0
            file_starts.append(index)
        file_frames += n
        frame_index = np.arange(n, dtype=np.int64)
        episode_columns = {
            STATE_KEY: arrays["state"],
            "action": arrays["action"],
            "next.reward": arrays["reward"][:, None],
            "subtask_index": to_global[arrays["subtask"]][:, None],
            "rubric_subtask_index": to_global[arrays["rubric_subtask"]][:, None],
            "timestamp": (frame_index / fps).astype(np.float32)[:, None],
            "frame_index": frame_index[:, None],
            "episode_index": np.full((n, 1), ep, np.int64),
            "index": (index + frame_index)[:, None],
            "task_index": np.full((n, 1), tasks.index(meta["instruction"]), np.int64),
        }
        stats = {key: _stats(values) for key, values in episode_columns.items()}
        for key, values in episode_columns.items():
            columns.setdefault(key, []).append(values)
        for camera, key in zip(cameras, video_keys):
            stats[key] = meta["image_stats"][camera]
        row: dict[str, Any] = {
            "episode_index": ep,
            "tasks": [meta["instruction"]],
            "length": n,
            "data/chunk_index": _location(data_file)[0],
            "data/file_index": _location(data_file)[1],
            "dataset_from_index": index,
            "dataset_to_index": index + n,
        }
        chunk, file = _location(ep)
        for camera, key in zip(cameras, video_keys):
            row[f"videos/{key}/chunk_index"] = chunk
            row[f"videos/{key}/file_index"] = file
            row[f"videos/{key}/from_timestamp"] = 0.0
            row[f"videos/{key}/to_timestamp"] = n / fps
            target = out / "videos" / key / f"chunk-{chunk:03d}" / f"file-{file:03d}.mp4"
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(directory / f"{camera}.mp4", target)
        for feature, values in stats.items():
            for stat, value in values.items():
                row[f"stats/{feature}/{stat}"] = value
        row["meta/episodes/chunk_index"] = 0
        row["meta/episodes/file_index"] = 0
        row["wallbench/task"] = meta["task"]
        row["wallbench/split"] = meta["split"]
        row["wallbench/index"] = int(meta["episode_index"])
        row["wallbench/seed"] = int(meta["seed"])
        row["wallbench/success"] = bool(meta["success"])
        row["wallbench/progress"] = float(meta["progress"])
        row["wallbench/failure"] = meta["failure"] or ""
        row["wallbench/subtask_source"] = meta["subtask_source"]
        row["wallbench/policy_subtask_from"] = int(meta["policy_subtask_from"])
        episode_rows.append(row)
        index += n
    frames = {key: np.concatenate(parts) for key, parts in columns.items()}

    features: dict[str, Any] = {}
    for camera, key in zip(cameras, video_keys):
        h, w, c = first["image_shapes"][camera]
        features[key] = {
            **_feature("video", (h, w, c), ["height", "width", "channels"]),
            "info": {
                "video.height": h,
                "video.width": w,
                "video.codec": "h264",
                "video.pix_fmt": "yuv420p",
                "video.is_depth_map": False,
                "video.fps": fps,
                "video.channels": c,
                "has_audio": False,
            },
        }
    names = {STATE_KEY: first["state_names"], "action": first["action_names"]}
    for key, values in frames.items():
        dtype = "float32" if values.dtype == np.float32 else "int64"
        features[key] = _feature(dtype, (values.shape[1],), names.get(key))

    # data files
    hf_meta = json.dumps({"info": {"features": {k: _hf_feature(features[k]) for k in frames}}})
    for file_number, (start, stop) in enumerate(zip(file_starts, [*file_starts[1:], index])):
        table = pa.table({key: _column(values[start:stop]) for key, values in frames.items()})
        chunk, file = _location(file_number)
        path = out / "data" / f"chunk-{chunk:03d}" / f"file-{file:03d}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table.replace_schema_metadata({"huggingface": hf_meta}), path, compression="snappy")

    # metadata
    meta_dir = out / "meta"
    (meta_dir / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(episode_rows), meta_dir / "episodes" / "chunk-000" / "file-000.parquet")
    pd.DataFrame({"task_index": range(len(tasks))}, index=tasks).to_parquet(meta_dir / "tasks.parquet")
    pd.DataFrame({"subtask_index": range(len(subtasks))}, index=subtasks).to_parquet(meta_dir / "subtasks.parquet")
    stats = {key: _stats(values) for key, values in frames.items()}
    for camera, key in zip(cameras, video_keys):
        stats[key] = _aggregate_image_stats([m["image_stats"][camera] for _, m in metas])
    (meta_dir / "stats.json").write_text(json.dumps(stats, indent=2))
    sources = {m["subtask_source"] for _, m in metas}
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "total_episodes": len(metas),
        "total_frames": index,
        "total_tasks": len(tasks),
        "chunks_size": CHUNK_SIZE,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": fps,
        "splits": {"train": f"0:{len(metas)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
        "features": features,
        "wallbench": {
            **source,
            "control_mode": control_mode,
            "state": "ee_pose then joint_pos, measured",
            "subtask_source": sources.pop() if len(sources) == 1 else "mixed",
            "subtask_columns": {
                "subtask_index": "the policy's own subtask, else the rubric's (see subtask_source)",
                "rubric_subtask_index": "the rubric's subtask: the first applicable stage not yet reached",
            },
        },
    }
    (meta_dir / "info.json").write_text(json.dumps(info, indent=4))
    return info
