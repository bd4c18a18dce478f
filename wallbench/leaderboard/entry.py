"""One leaderboard entry: the scores of one scored submission to one blind round, as a frozen,
typed value read from (and written back to) its JSON file.

The format (``wallbench-leaderboard-entry/1``) is fixed: the scoring rounds write it, the
leaderboard reads it. :meth:`Entry.from_json` checks every field and names the file and the field
of what is wrong. Progress, success and accuracy are fractions in [0, 1] (the tables show them in
per cent). ``name`` and ``spec`` are the submitter's own text: whoever shows them escapes them.

A split is ``id``, ``ood`` (every OOD axis of the task varied) or ``ood:AXIS`` (that one axis
varied, the others at their ID values).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import PurePosixPath
from typing import Any, NoReturn

from wallbench.errors import ConfigError
from wallbench.evaluation.records import FAILURE_KINDS

FORMAT = "wallbench-leaderboard-entry/1"
ROUND_PATTERN = re.compile(r"[a-z0-9][a-z0-9-]{0,39}")
CODE_PATTERN = re.compile(r"[A-HJ-NP-Z2-9]{6}")
"""Six characters of A-Z and 2-9 without the look-alikes 0, O, 1 and I."""
SPLIT_PATTERN = re.compile(r"id|ood|ood:[a-z][a-z0-9_]*")
HEX64 = re.compile(r"[0-9a-f]{64}")
HEX16 = re.compile(r"[0-9a-f]{16}")
VIDEO_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._:+-]*(/[A-Za-z0-9_][A-Za-z0-9._:+-]*)*")
"""A video path: relative, POSIX separators, no ``..``, no leading dot (it names a file under the
entry's own video folder and nothing outside it)."""
OVERALL_SPLITS = ("id", "ood")
"""The splits the overall score averages (the per-axis rows ``ood:AXIS`` are shown, not averaged)."""

ENTRY_KEYS = (
    "format", "round", "code", "revealed", "name", "spec", "privileged", "policy_hash", "scored_at",
    "manifest", "runs", "scores", "first_touch", "episodes",
)  # fmt: skip
MANIFEST_KEYS = (
    "name", "tasks", "splits", "episodes", "task_versions", "card_hashes", "wallbench", "mujoco",
    "salt_commitment", "opened_at",
)  # fmt: skip
MANIFEST_CONDITIONS = ("image_size", "cameras", "deadline_s", "max_submissions", "max_per_name")
"""Optional manifest keys: the conditions a round's submissions ran under, as the scoring rounds
record them (image size in px, the cameras, the per-call deadline in s, the submission limits)."""
RUN_KEYS = ("run_id", "ood_axes", "head_chain", "records")
SCORE_KEYS = ("task", "split", "episodes", "progress", "progress_ci", "success", "success_ci")
FIRST_TOUCH_KEYS = ("episodes", "touched", "accuracy")
EPISODE_KEYS = (
    "task", "split", "index", "progress", "success", "steps", "failure_kind", "record_sha256", "video",
)  # fmt: skip


# ----------------------------------------------------------------------------- the parts
@dataclass(frozen=True)
class Manifest:
    """What the round fixed before anyone submitted: its tasks (at these card versions and
    hashes), splits, episodes per task and split, the software versions, and the commitment to
    the secret salt its sealed seeds derive from. Every entry of a round carries the same one."""

    name: str
    tasks: tuple[str, ...]
    splits: tuple[str, ...]
    episodes: int
    task_versions: Mapping[str, int]
    card_hashes: Mapping[str, str]
    wallbench: str
    mujoco: str
    salt_commitment: str
    opened_at: str
    image_size: int | None = None
    """Camera images, px (square); None where the manifest does not say (as for every condition)."""
    cameras: tuple[str, ...] | None = None
    deadline_s: float | None = None
    """The longest one reset() or act() call of a submission may take (s)."""
    max_submissions: int | None = None
    max_per_name: int | None = None

    @classmethod
    def from_json(cls, data: Any, source: str = "manifest") -> Manifest:
        """A manifest read and checked as an entry's is (a ConfigError names the bad field)."""
        return _Reader(source).manifest(data)

    def conditions(self) -> dict[str, Any]:
        """The optional conditions the manifest states ({} for none)."""
        values = {key: getattr(self, key) for key in MANIFEST_CONDITIONS}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items() if v is not None}

    def to_json(self) -> dict[str, Any]:
        return {
            **self.conditions(),
            "name": self.name,
            "tasks": list(self.tasks),
            "splits": list(self.splits),
            "episodes": self.episodes,
            "task_versions": dict(self.task_versions),
            "card_hashes": dict(self.card_hashes),
            "wallbench": self.wallbench,
            "mujoco": self.mujoco,
            "salt_commitment": self.salt_commitment,
            "opened_at": self.opened_at,
        }


@dataclass(frozen=True)
class Run:
    """One evaluation run behind the entry: its id, the OOD axes it varied (empty: all of them or
    none), the head of its record hash chain and how many records the chain holds."""

    run_id: str
    ood_axes: tuple[str, ...]
    head_chain: str
    records: int

    def to_json(self) -> dict[str, Any]:
        return {
            "run_id": self.run_id,
            "ood_axes": list(self.ood_axes),
            "head_chain": self.head_chain,
            "records": self.records,
        }


@dataclass(frozen=True)
class Score:
    """One (task, split): mean progress with its 95 % bootstrap interval, success rate with its
    95 % Wilson interval, over ``episodes`` episodes (fractions in [0, 1])."""

    task: str
    split: str
    episodes: int
    progress: float
    progress_ci: tuple[float, float]
    success: float
    success_ci: tuple[float, float]

    def to_json(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "split": self.split,
            "episodes": self.episodes,
            "progress": self.progress,
            "progress_ci": list(self.progress_ci),
            "success": self.success,
            "success_ci": list(self.success_ci),
        }


@dataclass(frozen=True)
class FirstTouch:
    """A reasoning task's first-touch score on one split: of ``episodes`` episodes, in how many the
    robot touched an object at all, and the share of episodes whose first touch was the right one."""

    task: str
    split: str
    episodes: int
    touched: int
    accuracy: float


@dataclass(frozen=True)
class Episode:
    """One scored episode. (task, split, index) names its sealed seed: two entries of one round
    share it. ``video`` is a path under the entry's video folder, or None."""

    task: str
    split: str
    index: int
    progress: float
    success: bool
    steps: int
    failure_kind: str | None
    record_sha256: str
    video: str | None

    @property
    def key(self) -> tuple[str, str, int]:
        return self.task, self.split, self.index

    def to_json(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "split": self.split,
            "index": self.index,
            "progress": self.progress,
            "success": self.success,
            "steps": self.steps,
            "failure_kind": self.failure_kind,
            "record_sha256": self.record_sha256,
            "video": self.video,
        }


@dataclass(frozen=True)
class Entry:
    """One scored submission to one round. While the round is open the entry is anonymous
    (``revealed`` false, ``name`` and ``spec`` None): it is known by its ``code``. A
    ``privileged`` entry's policy read the simulator's state (the scripted expert): an upper bound,
    shown marked, not a competitor."""

    round: str
    code: str
    revealed: bool
    name: str | None
    spec: str | None
    privileged: bool
    policy_hash: str
    scored_at: str
    manifest: Manifest
    runs: tuple[Run, ...]
    scores: tuple[Score, ...]
    first_touch: tuple[FirstTouch, ...]
    episodes: tuple[Episode, ...]

    @property
    def key(self) -> str:
        """``<round>--<code>``: the entry's file and page name."""
        return f"{self.round}--{self.code}"

    @property
    def label(self) -> str:
        """What the tables call the entry: the submitter's name once revealed, else the code."""
        return self.name if self.revealed and self.name else self.code

    @property
    def overall(self) -> float:
        """Mean progress (0..1) over the score rows of split ``id`` or ``ood``, one weight per
        (task, split); the per-axis rows are left out (they re-measure parts of ``ood``)."""
        rows = [s.progress for s in self.scores if s.split in OVERALL_SPLITS]
        return sum(rows) / len(rows)

    def score(self, task: str, split: str) -> Score | None:
        return next((s for s in self.scores if s.task == task and s.split == split), None)

    @classmethod
    def from_json(cls, data: Any, source: str = "entry") -> Entry:
        """The entry in ``data`` (parsed JSON), checked; a :class:`ConfigError` that names
        ``source`` (the file) and the field otherwise."""
        return _Reader(source).entry(data)

    def to_json(self) -> dict[str, Any]:
        """The JSON object :meth:`from_json` reads back into an equal entry."""
        first_touch: dict[str, dict[str, Any]] = {}
        for f in self.first_touch:
            first_touch.setdefault(f.task, {})[f.split] = {
                "episodes": f.episodes,
                "touched": f.touched,
                "accuracy": f.accuracy,
            }
        return {
            "format": FORMAT,
            "round": self.round,
            "code": self.code,
            "revealed": self.revealed,
            "name": self.name,
            "spec": self.spec,
            "privileged": self.privileged,
            "policy_hash": self.policy_hash,
            "scored_at": self.scored_at,
            "manifest": self.manifest.to_json(),
            "runs": [r.to_json() for r in self.runs],
            "scores": [s.to_json() for s in self.scores],
            "first_touch": first_touch,
            "episodes": [e.to_json() for e in self.episodes],
        }


# ----------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class _Reader:
    """Typed getters over parsed JSON; every error names the source and the field's path."""

    source: str

    def fail(self, field: str, problem: str) -> NoReturn:
        raise ConfigError(f"{self.source}: [{field}] {problem}")

    def obj(self, value: Any, field: str, keys: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(field, f"must be a JSON object with keys {', '.join(keys)}; got {type(value).__name__}")
        missing = [k for k in keys if k not in value]
        if missing:
            self.fail(field, f"missing key(s) {', '.join(missing)}; an object here has {', '.join(keys)}")
        unknown = sorted(str(k) for k in value if k not in keys and k not in optional)
        if unknown:
            self.fail(field, f"unknown key(s) {', '.join(unknown)}; allowed: {', '.join(keys + optional)}")
        return value

    def items(self, value: Any, field: str, nonempty: bool = False) -> list[Any]:
        if not isinstance(value, (list, tuple)):
            self.fail(field, f"must be a list; got {type(value).__name__}")
        if nonempty and not value:
            self.fail(field, "must not be empty")
        return list(value)

    def text(self, value: Any, field: str, pattern: re.Pattern[str] | None = None, what: str = "") -> str:
        if not isinstance(value, str) or not value:
            self.fail(field, f"must be a non-empty string; got {value!r}")
        if pattern is not None and not pattern.fullmatch(value):
            self.fail(field, f"{value!r} is not {what or 'of the form ' + pattern.pattern}")
        return value

    def optional_text(self, value: Any, field: str) -> str | None:
        return None if value is None else self.text(value, field)

    def flag(self, value: Any, field: str) -> bool:
        if not isinstance(value, bool):
            self.fail(field, f"must be true or false; got {value!r}")
        return value

    def count(self, value: Any, field: str, minimum: int = 0) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(field, f"must be an integer >= {minimum}; got {value!r}")
        return value

    def fraction(self, value: Any, field: str) -> float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        if not ok or not 0.0 <= value <= 1.0:
            self.fail(field, f"must be a number in [0, 1] (a fraction, not per cent); got {value!r}")
        return float(value)

    def interval(self, value: Any, field: str) -> tuple[float, float]:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            self.fail(field, f"must be a [low, high] pair of numbers in [0, 1]; got {value!r}")
        lo, hi = self.fraction(value[0], f"{field}[0]"), self.fraction(value[1], f"{field}[1]")
        if lo > hi:
            self.fail(field, f"low {lo} is above high {hi}")
        return lo, hi

    def time(self, value: Any, field: str) -> str:
        text = self.text(value, field)
        try:
            moment = datetime.fromisoformat(text)
        except ValueError:
            self.fail(field, f"{text!r} is not an ISO 8601 time (e.g. 2026-12-23T18:00:00+00:00)")
        if moment.tzinfo is None:
            self.fail(field, f"{text!r} has no time zone (write +00:00 for UTC)")
        return text

    def member(self, value: Any, field: str, allowed: tuple[str, ...], what: str) -> str:
        if value not in allowed:
            self.fail(field, f"{value!r} is not one of the {what} ({', '.join(allowed)})")
        return value

    # ------------------------------------------------------------------------- the format
    def entry(self, data: Any) -> Entry:
        if isinstance(data, dict) and "format" in data and data["format"] != FORMAT:
            self.fail("format", f"unknown format {data['format']!r}; this wallbench reads {FORMAT!r}")
        d = self.obj(data, "entry", ENTRY_KEYS)
        round_ = self.text(d["round"], "round", ROUND_PATTERN, "a round name ([a-z0-9][a-z0-9-]{0,39})")
        code = self.text(d["code"], "code", CODE_PATTERN, "a submission code (6 of A-Z, 2-9 without 0, O, 1, I)")
        revealed = self.flag(d["revealed"], "revealed")
        name, spec = self.optional_text(d["name"], "name"), self.optional_text(d["spec"], "spec")
        if not revealed and (name is not None or spec is not None):
            self.fail("name" if name is not None else "spec", "must be null while the entry is not revealed")
        if revealed and name is None:
            self.fail("name", "a revealed entry names its submitter (a non-empty string)")
        manifest = self.manifest(d["manifest"])
        if manifest.name != round_:
            self.fail("manifest.name", f"{manifest.name!r} is not the entry's round {round_!r}")
        scores = tuple(self.score(s, f"scores[{i}]", manifest) for i, s in enumerate(self.items(d["scores"], "scores")))
        self.unique([(s.task, s.split) for s in scores], "scores", "(task, split)")
        if not any(s.split in OVERALL_SPLITS for s in scores):
            self.fail("scores", "no row of split id or ood: the entry has no overall score")
        episodes = tuple(
            self.episode(e, f"episodes[{i}]", manifest) for i, e in enumerate(self.items(d["episodes"], "episodes"))
        )
        self.unique([e.key for e in episodes], "episodes", "(task, split, index)")
        self.episodes_match(scores, episodes)
        return Entry(
            round=round_,
            code=code,
            revealed=revealed,
            name=name,
            spec=spec,
            privileged=self.flag(d["privileged"], "privileged"),
            policy_hash=self.text(d["policy_hash"], "policy_hash", HEX64, "64 lowercase hex digits"),
            scored_at=self.time(d["scored_at"], "scored_at"),
            manifest=manifest,
            runs=tuple(self.run(r, f"runs[{i}]") for i, r in enumerate(self.items(d["runs"], "runs", nonempty=True))),
            scores=scores,
            first_touch=self.first_touch(d["first_touch"], manifest),
            episodes=episodes,
        )

    def unique(self, keys: list[Any], field: str, what: str) -> None:
        seen: set[Any] = set()
        for i, key in enumerate(keys):
            if key in seen:
                self.fail(f"{field}[{i}]", f"a second row for {what} {key}")
            seen.add(key)

    def manifest(self, value: Any) -> Manifest:
        m = self.obj(value, "manifest", MANIFEST_KEYS, MANIFEST_CONDITIONS)
        tasks = tuple(
            self.text(t, f"manifest.tasks[{i}]") for i, t in enumerate(self.items(m["tasks"], "manifest.tasks", True))
        )
        splits = tuple(
            self.text(s, f"manifest.splits[{i}]", SPLIT_PATTERN, "a split (id, ood or ood:AXIS)")
            for i, s in enumerate(self.items(m["splits"], "manifest.splits", True))
        )
        self.unique(list(tasks), "manifest.tasks", "task")
        self.unique(list(splits), "manifest.splits", "split")
        return Manifest(
            name=self.text(m["name"], "manifest.name"),
            tasks=tasks,
            splits=splits,
            episodes=self.count(m["episodes"], "manifest.episodes", 1),
            task_versions=self.per_task(
                m["task_versions"], "manifest.task_versions", tasks, lambda v, f: self.count(v, f, 0)
            ),
            card_hashes=self.per_task(
                m["card_hashes"],
                "manifest.card_hashes",
                tasks,
                lambda v, f: self.text(v, f, HEX64, "64 lowercase hex digits"),
            ),
            wallbench=self.text(m["wallbench"], "manifest.wallbench"),
            mujoco=self.text(m["mujoco"], "manifest.mujoco"),
            salt_commitment=self.text(
                m["salt_commitment"], "manifest.salt_commitment", HEX64, "64 lowercase hex digits"
            ),
            opened_at=self.time(m["opened_at"], "manifest.opened_at"),
            **self.conditions(m),
        )

    def conditions(self, m: dict[str, Any]) -> dict[str, Any]:
        """The optional manifest keys present in ``m``, checked."""
        out: dict[str, Any] = {}
        for key in ("image_size", "max_submissions", "max_per_name"):
            if key in m:
                out[key] = self.count(m[key], f"manifest.{key}", 1)
        if "cameras" in m:
            cameras = self.items(m["cameras"], "manifest.cameras", nonempty=True)
            out["cameras"] = tuple(self.text(c, f"manifest.cameras[{i}]") for i, c in enumerate(cameras))
        if "deadline_s" in m:
            d = m["deadline_s"]
            if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
                self.fail("manifest.deadline_s", f"must be a number of seconds > 0; got {d!r}")
            out["deadline_s"] = float(d)
        return out

    def per_task(
        self, value: Any, field: str, tasks: tuple[str, ...], read: Callable[[Any, str], Any]
    ) -> dict[str, Any]:
        d = self.obj(value, field, tasks)
        return {task: read(d[task], f"{field}.{task}") for task in tasks}

    def run(self, value: Any, field: str) -> Run:
        r = self.obj(value, field, RUN_KEYS)
        return Run(
            run_id=self.text(r["run_id"], f"{field}.run_id", HEX16, "16 lowercase hex digits"),
            ood_axes=tuple(
                self.text(a, f"{field}.ood_axes[{i}]")
                for i, a in enumerate(self.items(r["ood_axes"], f"{field}.ood_axes"))
            ),
            head_chain=self.text(r["head_chain"], f"{field}.head_chain", HEX64, "64 lowercase hex digits"),
            records=self.count(r["records"], f"{field}.records"),
        )

    def score(self, value: Any, field: str, manifest: Manifest) -> Score:
        s = self.obj(value, field, SCORE_KEYS)
        return Score(
            task=self.member(s["task"], f"{field}.task", manifest.tasks, "manifest's tasks"),
            split=self.member(s["split"], f"{field}.split", manifest.splits, "manifest's splits"),
            episodes=self.count(s["episodes"], f"{field}.episodes", 1),
            progress=self.fraction(s["progress"], f"{field}.progress"),
            progress_ci=self.interval(s["progress_ci"], f"{field}.progress_ci"),
            success=self.fraction(s["success"], f"{field}.success"),
            success_ci=self.interval(s["success_ci"], f"{field}.success_ci"),
        )

    def first_touch(self, value: Any, manifest: Manifest) -> tuple[FirstTouch, ...]:
        if not isinstance(value, dict):
            self.fail("first_touch", f"must be an object (task -> split -> score), or {{}}; got {type(value).__name__}")
        out = []
        for task, per_split in value.items():
            self.member(task, f"first_touch.{task}", manifest.tasks, "manifest's tasks")
            if not isinstance(per_split, dict):
                self.fail(f"first_touch.{task}", "must be an object (split -> score)")
            for split, row in per_split.items():
                field = f"first_touch.{task}.{split}"
                self.member(split, field, manifest.splits, "manifest's splits")
                r = self.obj(row, field, FIRST_TOUCH_KEYS)
                episodes = self.count(r["episodes"], f"{field}.episodes", 1)
                touched = self.count(r["touched"], f"{field}.touched")
                if touched > episodes:
                    self.fail(f"{field}.touched", f"{touched} touched of {episodes} episodes")
                out.append(
                    FirstTouch(task, split, episodes, touched, self.fraction(r["accuracy"], f"{field}.accuracy"))
                )
        return tuple(out)

    def episode(self, value: Any, field: str, manifest: Manifest) -> Episode:
        e = self.obj(value, field, EPISODE_KEYS)
        index = self.count(e["index"], f"{field}.index")
        if index >= manifest.episodes:
            self.fail(f"{field}.index", f"{index} is past the round's {manifest.episodes} episodes per task and split")
        kind = e["failure_kind"]
        if kind is not None:
            self.member(kind, f"{field}.failure_kind", tuple(FAILURE_KINDS), "failure kinds (or null)")
        video = e["video"]
        if video is not None:
            self.text(video, f"{field}.video", VIDEO_PATTERN, "a relative path under the entry's video folder")
            if ".." in PurePosixPath(video).parts:
                self.fail(f"{field}.video", f"{video!r} leaves the entry's video folder")
        return Episode(
            task=self.member(e["task"], f"{field}.task", manifest.tasks, "manifest's tasks"),
            split=self.member(e["split"], f"{field}.split", manifest.splits, "manifest's splits"),
            index=index,
            progress=self.fraction(e["progress"], f"{field}.progress"),
            success=self.flag(e["success"], f"{field}.success"),
            steps=self.count(e["steps"], f"{field}.steps"),
            failure_kind=kind,
            record_sha256=self.text(e["record_sha256"], f"{field}.record_sha256", HEX64, "64 lowercase hex digits"),
            video=video,
        )

    def episodes_match(self, scores: tuple[Score, ...], episodes: tuple[Episode, ...]) -> None:
        """Each score row summarises the episode rows of its (task, split), when the entry lists them."""
        counts: dict[tuple[str, str], int] = {}
        for e in episodes:
            counts[(e.task, e.split)] = counts.get((e.task, e.split), 0) + 1
        summarised = {(s.task, s.split) for s in scores}
        for i, e in enumerate(episodes):
            if (e.task, e.split) not in summarised:
                self.fail(f"episodes[{i}]", f"no score row summarises {e.task} {e.split}")
        for i, s in enumerate(scores):
            listed = counts.get((s.task, s.split), 0)
            if listed and listed != s.episodes:
                self.fail(
                    f"scores[{i}].episodes", f"{s.episodes}, but the entry lists {listed} {s.task} {s.split} episode(s)"
                )
