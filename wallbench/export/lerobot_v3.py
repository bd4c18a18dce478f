"""Episodes as a LeRobotDataset (format v3.0), written without LeRobot itself.

Two halves, so that episodes can be captured in parallel worker processes and resumed:

* :class:`~wallbench.evaluation.capture.EpisodeCapture`, an episode recorder that the evaluation
  runs (:mod:`wallbench.evaluation.capture`, where the staging format is described), stages one
  episode in its own folder: one H.264 mp4 per camera, the per-frame arrays, the subtask texts and
  the image statistics; ``episode.json`` is written last and marks the capture complete.
* :func:`write_dataset` assembles staged episodes into the dataset folder::

      meta/info.json                 codebase_version v3.0, fps, features, paths, totals
      meta/stats.json                per feature: min max mean std count q01 q10 q50 q90 q99
      meta/tasks.parquet             instruction text -> task_index
      meta/subtasks.parquet          subtask text -> subtask_index (the texts of both subtask
                                     columns below, in one table)
      meta/thoughts.parquet          chain-of-thought text -> thought_index (only when a policy
                                     had one: BlockSpell's expert)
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

Where a policy writes a chain of thought (its ``thought`` attribute; BlockSpell's expert writes
the paper's Figure 6 line), a ``thought_index`` column holds each frame's, an index into
``meta/thoughts.parquet`` (-1: none); datasets without any have neither.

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

from wallbench.evaluation.capture import QUANTILES, feature_stats, staged_episode

CODEBASE_VERSION = "v3.0"
CHUNK_SIZE = 1000
"""Files per chunk folder (LeRobot's default)."""
DATA_FILE_FRAMES = 200_000
"""Most frames per data parquet file (a few tens of MB, under LeRobot's 100 MB); episodes are not split."""
IMAGE_KEY = "observation.images.{camera}"
STATE_KEY = "observation.state"


# ----------------------------------------------------------------------------- statistics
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
    thoughts: list[str] = []
    any_thought = any(staged.get("thoughts") for _, staged in metas)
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
        for text in meta.get("thoughts", []):
            if text not in thoughts:
                thoughts.append(text)
        to_thought = np.asarray([thoughts.index(text) for text in meta.get("thoughts", [])] + [-1], np.int64)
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
        if any_thought:  # -1 (none) indexes the appended -1
            own = arrays["thought"] if "thought" in arrays.files else np.full(n, -1, np.int64)
            episode_columns["thought_index"] = to_thought[own][:, None]
        stats = {key: feature_stats(values) for key, values in episode_columns.items()}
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
    if any_thought:
        pd.DataFrame({"thought_index": range(len(thoughts))}, index=thoughts).to_parquet(meta_dir / "thoughts.parquet")
    stats = {key: feature_stats(values) for key, values in frames.items()}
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
                **(
                    {"thought_index": "the policy's chain of thought (meta/thoughts.parquet), -1 none"}
                    if any_thought
                    else {}
                ),
            },
        },
    }
    (meta_dir / "info.json").write_text(json.dumps(info, indent=4))
    return info
