"""The episode record: one frozen, typed value per finished episode, whatever ended it.

Every reader (the results store, statistics, dataset export, summaries) reads these fields and
nothing else. An episode that failed carries a ``failure_kind`` (:data:`FAILURE_KINDS`) and a
one-line ``failure`` reason; a harness problem (an env that cannot be created or reset) is never a
record: it raises :class:`~wallbench.errors.SetupError` and the run stops.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from wallbench.errors import ConfigError

FAILURE_KINDS: dict[str, str] = {
    "raised": "the policy raised an exception in reset() or act()",
    "bad_action": "act() returned something that is not real numbers",
    "bad_shape": "act() returned a chunk of the wrong shape or length",
    "non_finite": "act() returned NaN or infinity",
    "deadline": "one reset() or act() call ran past the deadline (its worker was stopped)",
    "worker_died": "the worker process died during the episode, and again on every retry",
    "planner": "the subtask planner (llm paradigm) failed",
    "physics": "the simulation became unstable (wallbench.sim.stability)",
}
"""Why an episode failed, by kind. ``physics`` is the simulator's; every other kind is the policy's side."""
PHYSICS = "physics"


def failure_side(kind: str | None) -> str | None:
    """``physics`` or ``policy`` for a failed episode's kind; None for an episode that did not fail."""
    if kind is None:
        return None
    return PHYSICS if kind == PHYSICS else "policy"


@dataclass(frozen=True)
class Latency:
    """Wall time of the policy's ``act()`` calls, in milliseconds (None without calls)."""

    calls: int = 0
    mean: float | None = None
    p50: float | None = None
    p95: float | None = None
    max: float | None = None

    @classmethod
    def of(cls, seconds: Sequence[float]) -> Latency:
        if not seconds:
            return cls()
        ms = np.asarray(seconds, dtype=np.float64) * 1000.0
        return cls(
            len(ms), float(ms.mean()), float(np.percentile(ms, 50)), float(np.percentile(ms, 95)), float(ms.max())
        )


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode of one policy: identity, outcome, and what happened on the way."""

    task: str
    split: str
    episode_index: int
    seed: int
    policy: str
    """The policy spec (secrets such as a server token removed)."""
    policy_hash: str
    control_mode: str
    obs_mode: str
    privileged: bool
    """The policy read the simulator or saw privileged state (:func:`~wallbench.evaluation.policies.is_privileged`)."""
    task_version: int
    asset_hash: str
    """SHA-256 of the task card the episode ran."""
    progress: float
    """Rubric progress reached, 0..1 (a failed episode keeps what it had reached)."""
    success: bool
    """Every stage reached, and the episode did not fail."""
    steps: int
    """Control steps executed."""
    max_steps: int
    wall_s: float
    """Seconds from reset to the end of the episode."""
    env_step_s: float
    """Seconds inside ``env.step`` (the environment's own cost)."""
    failure_kind: str | None
    failure: str | None
    """One-line reason, starting with the kind: ``"raised: RuntimeError: ..."``."""
    instruction: str
    stages: tuple[dict[str, Any], ...] = ()
    """The rubric's stages at the end: name, weight, applicable, reached, reached_step."""
    rubric_subtasks: tuple[tuple[int, str], ...] = ()
    """(step, text) each time the rubric's current subtask changed."""
    policy_subtasks: tuple[tuple[int, str], ...] = ()
    """(step, text) each time the policy's own ``subtask`` changed (cut to MAX_SUBTASK_CHARS)."""
    policy_subtasks_cut: int = 0
    policy_thoughts: tuple[tuple[int, str], ...] = ()
    """(step, text) each time the policy's ``thought`` (chain of thought) changed."""
    planned_subtasks: tuple[tuple[int, str], ...] = ()
    """(step, text) of the llm planner's subtasks."""
    first_touch: dict[str, Any] | None = None
    latency_ms: Latency = Latency()
    replan: int = 1
    instructions: str = "flat"
    initial_state: str = ""
    """SHA-256 of the sampled episode (object poses, colours, words...): equal initial states collide."""
    video: str | None = None
    rerun: str | None = None
    recording_errors: tuple[str, ...] = ()
    versions: dict[str, str] | None = None

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.task, self.split, self.episode_index)

    @property
    def failed(self) -> bool:
        return self.failure_kind is not None

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (tuples become lists)."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EpisodeRecord:
        """The record back from :meth:`to_json`'s output; a record missing fields (made by an older
        wallbench) or with unknown ones is refused by name."""
        names = {f.name for f in fields(cls)}
        missing = sorted(names - set(data))
        unknown = sorted(set(data) - names)
        if missing or unknown:
            what = f"missing {', '.join(missing)}" if missing else f"unknown {', '.join(unknown)}"
            raise ConfigError(
                f"episode record {data.get('task')}/{data.get('split')}#{data.get('episode_index')} has {what} "
                "(made by another wallbench version?)"
            )
        values = dict(data)
        for name in ("rubric_subtasks", "policy_subtasks", "policy_thoughts", "planned_subtasks"):
            values[name] = tuple((int(t), str(s)) for t, s in values[name])
        values["stages"] = tuple(dict(s) for s in values["stages"])
        values["recording_errors"] = tuple(values["recording_errors"])
        values["latency_ms"] = Latency(**values["latency_ms"])
        return cls(**values)


STORE_KEYS = ("seq", "chain")
"""Keys the results store adds to a record it returns (its position and hash in the run's chain)."""


def load_records(store: Any, run_id: str) -> list[EpisodeRecord]:
    """A run's records from a :class:`~wallbench.evaluation.store.ResultsStore`, verified (its
    ``records`` refuses a run whose chain does not check out), ordered by task, split and index."""
    return [
        EpisodeRecord.from_json({k: v for k, v in row.items() if k not in STORE_KEYS}) for row in store.records(run_id)
    ]
