"""Training data for the baselines: a LeRobotDataset (v3) written by ``wallbench demos export``,
turned into normalised (observation history, action chunk) windows.

* Frames: each episode's mp4s are decoded once, resized to the card's image size and kept as
  ``DATASET/.wallbench/cache/<size>px/<camera>/episode-NNNNNN.npy`` (uint8, ``(T, H, W, 3)``),
  memory-mapped while training; a later run at the same size reuses them.
* Rotations: each arm's roll-pitch-yaw (ee_pose fields ``left_ee_rot``, ``right_ee_rot``, in
  the state and the action) becomes the first two columns of its rotation matrix (the continuous
  6D representation of Zhou et al. 2019), so a 20-number ee_pose is 26 numbers to the model; the
  policy maps predictions back (:func:`from_rot6d`).
* Normalisation: every other number is scaled to [-1, 1] by the min and max in the dataset's
  ``meta/stats.json`` (a number that never changes is only centred); the 6D entries are in
  [-1, 1] already. Images go to [-1, 1] in the model.
* Windows: frame ``t`` gives the observations of frames ``t-To+1 .. t`` (the first frame repeated
  before an episode's start) and the actions of frames ``t .. t+H-1`` (the last action repeated
  after its end), as in the reference implementation's padding.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from wallbench.baselines.rows import ConcatenatedRows, rows_of
from wallbench.errors import ConfigError

if TYPE_CHECKING:
    from wallbench.baselines.card import BaselineCard

EE_ROT_SLICES = (slice(3, 6), slice(10, 13))
"""Where each arm's roll-pitch-yaw sits in the 20-number ee_pose layout."""
EE_SIZE, JOINT_SIZE = 20, 22
STATE_SLICES = {"proprio_ee": slice(0, EE_SIZE), "proprio_joint": slice(EE_SIZE, EE_SIZE + JOINT_SIZE)}
"""Where each observation key sits in a dataset's ``observation.state`` (ee_pose, then joint_pos)."""


# ----------------------------------------------------------------------------- rotations
def rpy_to_rot6d(rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(..., 3)`` roll-pitch-yaw (fixed x, y, z; ``R = Rz Ry Rx``) -> ``(..., 6)``: R's first
    two columns, column-major."""
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    col0 = np.stack([cy * cp, sy * cp, -sp], axis=-1)
    col1 = np.stack([cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr], axis=-1)
    return np.concatenate([col0, col1], axis=-1)


def rot6d_to_rpy(rot6d: NDArray[np.float64]) -> NDArray[np.float64]:
    """The inverse of :func:`rpy_to_rot6d` for any ``(..., 6)`` input: the two columns are
    orthonormalised (Gram-Schmidt) first, so a network's output always maps to a rotation."""
    a, b = rot6d[..., 0:3], rot6d[..., 3:6]
    x = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-9)
    b = b - np.sum(x * b, axis=-1, keepdims=True) * x
    yv = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), 1e-9)
    z = np.cross(x, yv)
    # R = [x y z] (columns); R[2,0] = x[2], R[2,1] = y[2], R[2,2] = z[2], R[1,0] = x[1], R[0,0] = x[0]
    pitch = np.arcsin(np.clip(-x[..., 2], -1.0, 1.0))
    roll = np.arctan2(yv[..., 2], z[..., 2])
    yaw = np.arctan2(x[..., 1], x[..., 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def ee_to_model(ee: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(..., 20)`` ee_pose -> ``(..., 26)``: each arm's 3 angles replaced by its 6D rotation."""
    parts, start = [], 0
    for rot in EE_ROT_SLICES:
        parts += [ee[..., start : rot.start], rpy_to_rot6d(ee[..., rot])]
        start = rot.stop
    parts.append(ee[..., start:])
    return np.concatenate(parts, axis=-1)


def ee_from_model(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """The inverse of :func:`ee_to_model`: ``(..., 26)`` -> ``(..., 20)``."""
    parts, raw, model = [], 0, 0
    for rot in EE_ROT_SLICES:
        plain = rot.start - raw
        parts += [values[..., model : model + plain], rot6d_to_rpy(values[..., model + plain : model + plain + 6])]
        raw, model = rot.stop, model + plain + 6
    parts.append(values[..., model:])
    return np.concatenate(parts, axis=-1)


def rot6d_mask(model_size: int, ee_offset: int = 0) -> NDArray[np.bool_]:
    """True where a model vector of ``model_size`` numbers holds 6D-rotation entries (for the
    ee layout starting at ``ee_offset``)."""
    mask = np.zeros(model_size, bool)
    for i, rot in enumerate(EE_ROT_SLICES):
        start = ee_offset + rot.start + 3 * i
        mask[start : start + 6] = True
    return mask


# ----------------------------------------------------------------------------- normalisation
@dataclass(frozen=True)
class Normalizer:
    """``x_norm = (x - offset) / scale``, per number; 6D rotation entries pass through."""

    offset: NDArray[np.float64]
    scale: NDArray[np.float64]

    def normalize(self, x: NDArray[Any]) -> NDArray[np.float32]:
        return ((x - self.offset) / self.scale).astype(np.float32)

    def unnormalize(self, x: NDArray[Any]) -> NDArray[np.float64]:
        return np.asarray(x, np.float64) * self.scale + self.offset

    def to_json(self) -> dict[str, list[float]]:
        return {"offset": self.offset.tolist(), "scale": self.scale.tolist()}

    @classmethod
    def from_json(cls, data: Mapping[str, Sequence[float]]) -> Normalizer:
        return cls(np.asarray(data["offset"], np.float64), np.asarray(data["scale"], np.float64))


STATE_MIN_HALF_SPAN = 0.05
"""The smallest half-range (m, rad or gripper opening) a state number is normalised by.

A number the demonstrations barely move (the measured head pan, the torso lift: spans of
1e-5) would otherwise be divided by its jitter: in closed loop a 4 mm deviation read as 447,
the model's input left its training range at once, and its next chunk jumped 20-40 cm off.
Actions need no floor: the model's clipped samples stay in the demonstrated range."""


def _model_range(low: NDArray[np.float64], high: NDArray[np.float64], min_half_span: float = 0.0) -> Normalizer:
    """Min-max to [-1, 1] for a 20-number ee layout's min and max (as raw ee numbers), in model space;
    a half-range under ``min_half_span`` is widened to it around the middle."""
    keep = np.ones(EE_SIZE, bool)
    for rot in EE_ROT_SLICES:
        keep[rot] = False
    mask = rot6d_mask(EE_SIZE + 6)
    offset, scale = np.zeros(EE_SIZE + 6), np.ones(EE_SIZE + 6)
    span = (high - low)[keep]
    offset[~mask] = ((high + low) / 2)[keep]
    scale[~mask] = _half_span(span, min_half_span)
    return Normalizer(offset, scale)


def _plain_range(low: NDArray[np.float64], high: NDArray[np.float64], min_half_span: float = 0.0) -> Normalizer:
    return Normalizer((high + low) / 2, _half_span(high - low, min_half_span))


def _half_span(span: NDArray[np.float64], minimum: float) -> NDArray[np.float64]:
    half = np.where(span > 1e-6, span / 2, 1.0)
    return np.maximum(half, minimum) if minimum > 0 else half


def normalizers_from_stats(stats: Mapping[str, Any], state_keys: Sequence[str]) -> dict[str, Normalizer]:
    """The ``action`` and ``state`` normalizers of a dataset's ``meta/stats.json``, in model space."""
    action_low, action_high = (np.asarray(stats["action"][k], np.float64) for k in ("min", "max"))
    if action_low.shape != (EE_SIZE,):
        raise ConfigError(f"the dataset's actions have {action_low.shape[0]} numbers; ee_pose has {EE_SIZE}")
    out = {"action": _model_range(action_low, action_high)}
    state_low, state_high = (np.asarray(stats["observation.state"][k], np.float64) for k in ("min", "max"))
    parts = []
    for key in state_keys:
        low, high = state_low[STATE_SLICES[key]], state_high[STATE_SLICES[key]]
        make = _model_range if key == "proprio_ee" else _plain_range
        parts.append(make(low, high, STATE_MIN_HALF_SPAN))
    if parts:
        out["state"] = Normalizer(np.concatenate([p.offset for p in parts]), np.concatenate([p.scale for p in parts]))
    return out


def state_to_model(values: Mapping[str, NDArray[Any]], state_keys: Sequence[str]) -> NDArray[np.float64]:
    """Observation keys (``proprio_ee`` 20 numbers, ``proprio_joint`` 22) -> the model's state vector."""
    parts = []
    for key in state_keys:
        v = np.asarray(values[key], np.float64)
        parts.append(ee_to_model(v) if key == "proprio_ee" else v)
    return np.concatenate(parts, axis=-1)


# ----------------------------------------------------------------------------- the dataset
@dataclass(frozen=True)
class EpisodeSpan:
    episode: int
    task: str
    start: int
    """First frame's global index (in its dataset)."""
    length: int
    root: Path
    """The dataset folder the episode is in."""


@dataclass(frozen=True)
class EpisodeFrames:
    """One episode's frames of one camera, ``(T, size, size, 3)`` uint8, memory-mapped from the frame
    cache at ``path`` (decoded from ``video`` and written there first where missing). Picklable, so
    that worker processes computing image features can read the frames themselves."""

    path: Path
    video: Path
    size: int
    length: int

    def __call__(self) -> NDArray[np.uint8]:
        if not self.path.exists():
            frames = decode_video(self.video, self.size)
            if len(frames) != self.length:
                raise ConfigError(f"{self.video}: {len(frames)} frames, the episode has {self.length}")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # concurrent trainings may decode at once: each writes its own file, then renames it
            tmp = self.path.with_name(f"{self.path.stem}.{os.getpid()}.tmp.npy")
            np.save(tmp, frames)
            os.replace(tmp, self.path)
        return np.load(self.path, mmap_mode="r")


def read_episodes(root: Path) -> list[EpisodeSpan]:
    import pyarrow.parquet as pq

    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise ConfigError(f"{root} is not a LeRobotDataset v3 folder (no meta/episodes/*/*.parquet)")
    spans: list[EpisodeSpan] = []
    for path in files:
        table = pq.read_table(path, columns=["episode_index", "wallbench/task", "dataset_from_index", "length"])
        for row in table.to_pylist():
            spans.append(
                EpisodeSpan(row["episode_index"], row["wallbench/task"], row["dataset_from_index"], row["length"], root)
            )
    return sorted(spans, key=lambda s: s.episode)


def _strings(path: Path, column: str) -> list[str]:
    """Index -> string of a LeRobot v3 ``meta/tasks.parquet``-style table (the strings are its index)."""
    import pyarrow.parquet as pq

    if not path.is_file():
        return []
    frame = pq.read_table(path).to_pandas()
    out = [""] * (int(frame[column].max()) + 1 if len(frame) else 0)
    for text, index in zip(frame.index, frame[column]):
        out[int(index)] = str(text)
    return out


def resize_frame(image: NDArray[np.uint8], size: int) -> NDArray[np.uint8]:
    """An ``(H, W, 3)`` frame as ``size`` x ``size`` (area filter): the one resize training frames
    (:func:`decode_video`) and a policy's live observations both go through."""
    from PIL import Image

    if image.shape[:2] == (size, size):
        return image
    return np.asarray(Image.fromarray(image).resize((size, size), Image.Resampling.BOX))


def decode_video(path: Path, size: int) -> NDArray[np.uint8]:
    """Every frame of an mp4, resized to ``size`` x ``size`` (area filter), as ``(T, size, size, 3)``."""
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path), pix_fmt="rgb24")
    meta = next(reader)
    w, h = meta["size"]
    frames = []
    for raw in reader:
        frames.append(resize_frame(np.frombuffer(raw, np.uint8).reshape(h, w, 3), size))
    return np.stack(frames) if frames else np.zeros((0, size, size, 3), np.uint8)


def _read_info(root: Path, cameras: Sequence[str]) -> dict[str, Any]:
    """A dataset's ``meta/info.json``, checked: ee_pose actions of the right size, the cameras asked for."""
    info_path = root / "meta" / "info.json"
    if not info_path.is_file():
        raise ConfigError(
            f"{root} is not a LeRobotDataset folder (no meta/info.json); write one with wallbench demos export"
        )
    info = json.loads(info_path.read_text())
    control = info.get("wallbench", {}).get("control_mode")
    if control != "ee_pose":
        raise ConfigError(f"{root}: actions are in {control!r}; the baselines train on ee_pose")
    action_shape = info.get("features", {}).get("action", {}).get("shape")
    if action_shape != [EE_SIZE]:
        raise ConfigError(
            f"{root}: actions have shape {action_shape}; the baselines train on ee_pose actions of "
            f"shape [{EE_SIZE}] (as wallbench demos export writes them)"
        )
    missing = [c for c in cameras if f"observation.images.{c}" not in info["features"]]
    if missing:
        have = [k.removeprefix("observation.images.") for k in info["features"] if k.startswith("observation.images.")]
        raise ConfigError(f"{root} has no camera {missing[0]!r}; it has {', '.join(have)}")
    return info


def merged_stats(stats: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``action`` and ``observation.state`` min and max over several datasets' ``meta/stats.json``
    (what the normalisation reads; the other statistics are the first dataset's)."""
    out = dict(stats[0])
    for key in ("action", "observation.state"):
        lows = [np.asarray(s[key]["min"], np.float64) for s in stats]
        highs = [np.asarray(s[key]["max"], np.float64) for s in stats]
        if len({a.shape for a in lows}) != 1:
            raise ConfigError(f"the datasets' {key} sizes differ: {sorted({a.shape[0] for a in lows})}")
        out[key] = {**stats[0][key], "min": np.min(lows, axis=0).tolist(), "max": np.max(highs, axis=0).tolist()}
    return out


class _Strings:
    """Several datasets' string tables (instructions, subtasks, thoughts) merged into one list."""

    def __init__(self) -> None:
        self.texts: list[str] = []
        self._index: dict[str, int] = {}

    def remap(self, texts: Sequence[str]) -> NDArray[np.int64]:
        """A dataset's string table -> the merged index of each of its strings (by its own index)."""
        out = []
        for text in texts:
            if text not in self._index:
                self._index[text] = len(self.texts)
                self.texts.append(text)
            out.append(self._index[text])
        return np.asarray(out, np.int64)


def _remapped(values: NDArray[np.int64], table: NDArray[np.int64]) -> NDArray[np.int64]:
    """Indices into a dataset's strings -> indices into the merged ones (-1, none, stays -1)."""
    out = np.full(values.shape, -1, np.int64)
    known = values >= 0
    out[known] = table[values[known]]
    return out


class DemoDataset:
    """The (observation history, action chunk) windows of one or more datasets' episodes of some tasks.

    ``root`` is a dataset folder or several (demonstrations and, say, takeover demonstrations of the
    same tasks: ``wallbench demos export --lead-in``); their episodes are pooled, normalised by the
    min and max over all of them, and their instruction and subtask strings merged.
    ``episodes_per_task`` keeps each task's first N episodes of each dataset (all when a dataset has
    fewer; :attr:`counts` reports the totals). Batches come from :meth:`batch` with a caller-owned
    random generator (so training is deterministic and resumable). With an ``image_encoder``, the
    frozen features missing from the cache are computed first, in ``feature_workers`` processes
    (one torch thread each; 1: in this one)."""

    def __init__(
        self,
        root: str | Path | Sequence[str | Path],
        tasks: Sequence[str],
        cameras: Sequence[str],
        state_keys: Sequence[str],
        image_size: int,
        obs_horizon: int,
        action_horizon: int,
        episodes_per_task: Mapping[str, int] | None = None,
        on_decode: Any = None,
        image_encoder: str = "",
        on_encode: Any = None,
        subtask_labels: float = 1.0,
        seed: int = 0,
        feature_workers: int = 1,
    ) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        roots = [Path(root)] if isinstance(root, (str, Path)) else [Path(r) for r in root]
        if not roots:
            raise ConfigError("no dataset given")
        if len({r.resolve() for r in roots}) != len(roots):
            raise ConfigError(f"a dataset is given twice: {', '.join(map(str, roots))}")
        self.roots = tuple(roots)
        self.root = roots[0]
        self._infos = {r: _read_info(r, cameras) for r in roots}
        self.info = self._infos[self.root]
        fps = {r: i.get("fps") for r, i in self._infos.items()}
        if len(set(fps.values())) != 1:
            raise ConfigError(f"the datasets' frame rates differ: {', '.join(f'{r}: {v}' for r, v in fps.items())}")
        self.stats = merged_stats([json.loads((r / "meta" / "stats.json").read_text()) for r in roots])
        spans = {r: read_episodes(r) for r in roots}
        empty = [r for r, s in spans.items() if not s]
        if empty:
            raise ConfigError(f"{empty[0]} holds no episodes; export some with wallbench demos export")
        known = sorted({s.task for of_root in spans.values() for s in of_root})
        unknown = [t for t in tasks if t not in known]
        if unknown:
            where = self.root if len(roots) == 1 else "the datasets"
            raise ConfigError(f"{where} has no demonstrations of {unknown[0]}; it has {', '.join(known)}")
        chosen: list[EpisodeSpan] = []  # grouped by dataset, then by task
        self.counts = {task: 0 for task in tasks}
        for r in roots:
            for task in tasks:
                of_task = [s for s in spans[r] if s.task == task]
                if episodes_per_task and task in episodes_per_task:
                    of_task = of_task[: episodes_per_task[task]]
                self.counts[task] += len(of_task)
                chosen += of_task
        self.episodes = chosen
        self.cameras, self.state_keys = tuple(cameras), tuple(state_keys)
        self.image_size, self.obs_horizon, self.action_horizon = image_size, obs_horizon, action_horizon
        self.normalizers = normalizers_from_stats(self.stats, state_keys)

        with_thoughts = [r for r, i in self._infos.items() if "thought_index" in i["features"]]
        if with_thoughts and len(with_thoughts) != len(roots):
            without = next(r for r in roots if r not in with_thoughts)
            raise ConfigError(
                f"{with_thoughts[0]} has a chain of thought (thought_index) and {without} has none; pool datasets "
                "that both have it, or neither"
            )
        has_thoughts = bool(with_thoughts)
        columns = ["index", "observation.state", "action", "task_index", "subtask_index"] + (
            ["thought_index"] if has_thoughts else []
        )
        # each index column, with the meta table of its strings: merged over the datasets by text
        texts = {"task_index": ("tasks", _Strings()), "subtask_index": ("subtasks", _Strings())}
        if has_thoughts:
            texts["thought_index"] = ("thoughts", _Strings())
        indices: dict[str, list[NDArray[np.int64]]] = {column: [] for column in texts}
        states, actions = [], []
        for r in roots:
            rows = [np.arange(s.start, s.start + s.length) for s in chosen if s.root == r]
            if not rows:
                raise ConfigError(f"{r} has no demonstrations of {', '.join(tasks)}; it has {', '.join(known)}")
            table = pa.concat_tables(
                [pq.read_table(p, columns=columns) for p in sorted((r / "data").glob("chunk-*/file-*.parquet"))]
            )
            order = np.argsort(table.column("index").to_numpy())[np.concatenate(rows)]
            states.append(np.stack(table.column("observation.state").to_numpy(zero_copy_only=False)[order]))
            actions.append(np.stack(table.column("action").to_numpy(zero_copy_only=False)[order]))
            for column, (meta, strings) in texts.items():
                own = table.column(column).to_numpy()[order].astype(np.int64)
                indices[column].append(_remapped(own, strings.remap(_strings(r / "meta" / f"{meta}.parquet", column))))
        state_all = np.concatenate(states).astype(np.float64)
        self._state = (
            self.normalizers["state"].normalize(
                state_to_model({k: state_all[:, STATE_SLICES[k]] for k in state_keys}, state_keys)
            )
            if state_keys
            else np.zeros((len(state_all), 0), np.float32)
        )
        self._action = self.normalizers["action"].normalize(ee_to_model(np.concatenate(actions).astype(np.float64)))
        self.instructions, self.subtasks = texts["task_index"][1].texts, texts["subtask_index"][1].texts
        self.thoughts = texts["thought_index"][1].texts if has_thoughts else []
        """The datasets' instruction, subtask and chain-of-thought strings, by index (a frame's
        ``task_index``, ``subtask_index``, ``thought_index``; no thoughts: an empty list)."""
        self._task_index = np.concatenate(indices["task_index"])
        self._subtask_index = np.concatenate(indices["subtask_index"])
        self._thought_index = (
            np.concatenate(indices["thought_index"]) if has_thoughts else np.full(len(state_all), -1, np.int64)
        )
        lengths = np.array([s.length for s in chosen])
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        self._first = np.repeat(starts, lengths)
        self._last = np.repeat(starts + lengths - 1, lengths)
        self._labelled = self.labelled(subtask_labels, seed)
        self.image_encoder = image_encoder
        if image_encoder:  # frozen pretrained features instead of pixels
            from wallbench.baselines.backbone import FeatureJob, compute_features

            jobs = [
                FeatureJob(
                    self._frames_of(c, span),
                    self._feature_folder(span.root, c) / f"episode-{span.episode:06d}.npy",
                    image_encoder,
                    label=(c, span.episode),
                )
                for c in cameras
                for span in chosen
            ]
            compute_features(jobs, feature_workers, None if on_encode is None else (lambda job: on_encode(*job.label)))
            self._frames = {}
            self._features = {  # each camera's episodes in order, memory-mapped
                c: rows_of([np.load(job.path, mmap_mode="r") for job in jobs if job.label[0] == c]) for c in cameras
            }
        else:
            self._frames = {c: self._frame_cache(c, on_decode) for c in cameras}
            self._features = {}

    @classmethod
    def for_card(
        cls,
        card: BaselineCard,
        root: str | Path | Sequence[str | Path],
        tasks: Sequence[str],
        all_episodes: bool = False,
        on_decode: Any = None,
        on_encode: Any = None,
        feature_workers: int = 1,
    ) -> DemoDataset:
        """The windows ``card`` trains on: its cameras, state, sizes, horizons, image encoder, subtask
        labels (drawn with its seed) and demonstration counts (every episode with ``all_episodes``);
        ``feature_workers`` processes compute its missing image features."""
        return cls(
            root,
            tasks,
            card.observation.cameras,
            card.observation.state,
            card.observation.image_size,
            card.observation.horizon,
            card.action.horizon,
            episodes_per_task=None if all_episodes else card.episodes,
            on_decode=on_decode,
            image_encoder=card.observation.image_encoder,
            on_encode=on_encode,
            subtask_labels=card.subtask_labels,
            seed=card.train.seed,
            feature_workers=feature_workers,
        )

    def __len__(self) -> int:
        return len(self._first)

    @property
    def state_dim(self) -> int:
        return self._state.shape[1]

    @property
    def action_dim(self) -> int:
        return self._action.shape[1]

    def _feature_folder(self, root: Path, camera: str) -> Path:
        return root / ".wallbench" / "cache" / "features" / str(self.image_encoder) / camera

    def _frame_cache(self, camera: str, on_decode: Any) -> NDArray[np.uint8] | ConcatenatedRows:
        """This camera's frames of the chosen episodes, in order, from the cache (decoded where
        missing), read as one array whose episodes stay memory-mapped."""
        return rows_of([self._episode_frames(camera, span, on_decode) for span in self.episodes])

    def _episode_frames(self, camera: str, span: EpisodeSpan, on_decode: Any) -> NDArray[np.uint8]:
        """One episode's frames of a camera, memory-mapped from the cache (decoded first where missing)."""
        frames = self._frames_of(camera, span)
        decoded = not frames.path.exists()
        out = frames()
        if decoded and on_decode is not None:
            on_decode(camera, span.episode)
        return out

    def _frames_of(self, camera: str, span: EpisodeSpan) -> EpisodeFrames:
        folder = span.root / ".wallbench" / "cache" / f"{self.image_size}px" / camera
        return EpisodeFrames(
            folder / f"episode-{span.episode:06d}.npy", self._video_path(camera, span), self.image_size, span.length
        )

    def _video_path(self, camera: str, span: EpisodeSpan) -> Path:
        info = self._infos[span.root]
        chunk, file = divmod(span.episode, int(info.get("chunks_size", 1000)))
        key = f"observation.images.{camera}"
        return span.root / info["video_path"].format(video_key=key, chunk_index=chunk, file_index=file)

    def batch(self, rng: np.random.Generator, size: int) -> dict[str, NDArray[Any]]:
        """``size`` random windows: ``images`` ``{camera: (B, To, H, W, 3) uint8}`` (or, with an
        image encoder, ``features`` ``{camera: (B, To, 9, 1280) float16}``), ``state`` ``(B, To, S)``,
        ``action`` ``(B, H, A)`` (normalised float32), ``task_index``, ``subtask_index`` and
        ``thought_index`` ``(B,)`` (-1: no thought)
        (the latest frame's, into :attr:`instructions` and :attr:`subtasks`)."""
        return self.windows(rng.integers(0, len(self), size))

    def windows(self, t: NDArray[np.int64]) -> dict[str, NDArray[Any]]:
        """The windows ending (observations) and starting (actions) at frames ``t`` (indices into this dataset)."""
        obs_rows = np.maximum(t[:, None] + np.arange(-self.obs_horizon + 1, 1)[None, :], self._first[t][:, None])
        out: dict[str, Any] = {
            "images": {c: np.asarray(f[obs_rows]) for c, f in self._frames.items()},
            "state": self._state[obs_rows],
            "action": self._action[self._action_rows(t)],
            "task_index": self._task_index[t],
            "subtask_index": self._subtask_index[t],
            "thought_index": self._thought_index[t],
            "subtask_labelled": self._labelled[t],
        }
        if self._features:
            out["features"] = {c: np.asarray(f[obs_rows]) for c, f in self._features.items()}
        return out

    def _action_rows(self, t: NDArray[np.int64]) -> NDArray[np.int64]:
        """The frames of the action chunks starting at ``t``: ``(len(t), H)`` (past an episode's end,
        its last frame again)."""
        return np.minimum(t[:, None] + np.arange(self.action_horizon)[None, :], self._last[t][:, None])

    def action_chunks(self, rng: np.random.Generator, count: int) -> NDArray[np.float32]:
        """``count`` random windows' normalised action chunks ``(count, H, A)``, without their
        observations (what the FAST tokenizer is fitted on)."""
        return self._action[self._action_rows(rng.integers(0, len(self), count))]

    def labelled(self, fraction: float, seed: int) -> NDArray[np.bool_]:
        """Which frames carry a subtask label when only ``fraction`` of them do (as in the paper's
        1 %): a fixed random subset for a seed, the same on every run and resume."""
        chosen = np.zeros(len(self), bool)
        count = int(round(fraction * len(self)))
        chosen[np.random.default_rng(seed).permutation(len(self))[:count]] = True
        return chosen
