"""Scoring a round: each submission's episodes on the sealed seeds, then its leaderboard entry.

One run per set of OOD axes the round's splits name (``id`` and ``ood`` share one, ``ood:AXIS``
gets its own), every run in the round's results store, so scoring again after an interruption
resumes where it stopped. The configuration comes from the manifest (image size, cameras,
deadline) and is ``blind``: the policy is told no seed. A sandboxed or remote submission is
recorded under its anonymous label ``round:NAME/CODE``, so the round's records name no one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wallbench.errors import ConfigError, SetupError
from wallbench.evaluation.jobs import EvalConfig, Job, make_config
from wallbench.evaluation.records import EpisodeRecord
from wallbench.evaluation.store import ResultsStore, canonical_json
from wallbench.scoring.rounds import Identity, Manifest, Round, Submission, now, split_axes
from wallbench.scoring.sandbox import Isolation, probe, sandboxed_policy
from wallbench.scoring.seeds import round_seed

ENTRY_FORMAT = "wallbench-leaderboard-entry/1"


@dataclass(frozen=True)
class RunPlan:
    """The episodes of one run of a submission: the OOD axes it varies and its jobs."""

    ood_axes: tuple[str, ...]
    jobs: tuple[Job, ...]
    labels: dict[str, str]
    """The env's split (``id``/``ood``) -> the round's split label in this run."""


def video_name(task: str, label: str, index: int) -> str:
    return f"{task}_{label.replace(':', '-')}_{index:04d}.mp4"


def plan(manifest: Manifest, salt: bytes, episodes: int | None = None, video_dir: Path | None = None,
         videos: int = 0) -> list[RunPlan]:  # fmt: skip
    """The runs of one submission: the first ``episodes`` (all) of every task and split label,
    seeded from the salt; the first ``videos`` of each recorded into ``video_dir``."""
    count = manifest.episodes if episodes is None else min(episodes, manifest.episodes)
    groups: dict[tuple[str, ...], dict[str, str]] = {}
    for label in manifest.splits:
        base, axes = split_axes(label)
        groups.setdefault(axes, {})[base] = label
    plans = []
    for axes, labels in groups.items():
        jobs = tuple(
            Job(
                task,
                base,
                index,
                fixed_seed=round_seed(salt, task, label, index),
                # relative to where the scorer runs: the record keeps the path, and the round is published
                video=os.path.relpath(video_dir / video_name(task, label, index))
                if video_dir and index < videos
                else None,
            )
            for task in manifest.tasks
            for base, label in labels.items()
            for index in range(count)
        )
        plans.append(RunPlan(axes, jobs, labels))
    return plans


def check_harness(manifest: Manifest) -> None:
    """Refuse to score on another harness than the round's: the task cards, wallbench, MuJoCo."""
    import mujoco

    import wallbench
    from wallbench.engine.spec import load_task

    found = {"wallbench": wallbench.__version__, "mujoco": mujoco.__version__}
    for key, value in found.items():
        if getattr(manifest, key) != value:
            raise ConfigError(f"round {manifest.name} was opened with {key} {getattr(manifest, key)}; this is {value}")
    for task, fingerprint in manifest.card_hashes.items():
        if load_task(task).fingerprint != fingerprint:
            raise ConfigError(
                f"the {task} card changed since round {manifest.name} opened: its scores would not compare"
            )


def label(round_name: str, code: str) -> str:
    return f"round:{round_name}/{code}"


@contextmanager
def submission_config(
    rnd: Round, submission: Submission, identity: Identity, isolation: Isolation | None, workers: int
) -> Iterator[Callable[[tuple[str, ...]], EvalConfig]]:
    """For the length of the block (a sandbox serving the policy, where it needs one): the
    configuration of the submission's run for a set of OOD axes."""
    m = rnd.manifest

    def settings(spec: str, axes: tuple[str, ...]) -> EvalConfig:
        config = make_config(spec, image_size=m.image_size, cameras=m.cameras, deadline_s=m.deadline_s, ood_axes=axes)
        return dataclasses.replace(config, blind=True)

    if submission.kind == "harness":
        yield lambda axes: dataclasses.replace(settings(identity.run_spec, axes), policy_hash=submission.policy_hash)
        return
    if submission.kind == "remote":
        address = identity.run_spec
        with_hash = settings(address, ())
        if with_hash.policy_hash != submission.policy_hash:
            raise ConfigError(f"{submission.code}: its server now reports another policy than the one submitted")
    else:
        if isolation is None:
            raise ConfigError("a sandboxed submission needs the machine's isolation (sandbox.probe)")
        log = rnd.folder / "entries" / f"{submission.code}.host.log"
        context = sandboxed_policy(
            identity.run_spec, rnd.frozen(submission.code), submission.policy_hash, identity.trust_pickles,
            rnd.folder.parent, isolation, log, connections=max(workers, 1) + 1,
        )  # fmt: skip
        address = context.__enter__()
    try:
        yield lambda axes: dataclasses.replace(
            settings(address, axes),
            policy=label(rnd.name, submission.code),
            policy_hash=submission.policy_hash,
            policy_address=address,
        )
    finally:
        if submission.kind == "sandboxed":
            context.__exit__(None, None, None)


def score_round(
    rnd: Round,
    leaderboard: Path | None,
    codes: Sequence[str] = (),
    workers: int = 1,
    videos: int = 0,
    allow_unsandboxed: bool = False,
    on_record: Callable[[EpisodeRecord], None] | None = None,
) -> tuple[list[Path], dict[str, str]]:
    """Score the round's submissions (or those in ``codes``); returns their entry files, and why
    each submission that could not be scored was not (code -> reason: its policy cannot be set
    up, its sandbox did not start, its frozen copy changed): the others are scored all the same,
    and scoring again retries it. Each entry also goes to the ``leaderboard`` folder (None: not)."""
    if rnd.closed:
        raise ConfigError(f"round {rnd.name} is closed: its seeds are public, it can no longer be scored blind")
    check_harness(rnd.manifest)
    submissions = [rnd.submission(c) for c in codes] if codes else rnd.submissions()
    if not submissions:
        raise ConfigError(f"round {rnd.name} has no submissions yet ('wallbench round submit')")
    isolation = None
    if any(s.kind == "sandboxed" for s in submissions):
        isolation = probe(rnd.folder.parent, allow_unsandboxed)
    (rnd.folder / "entries").mkdir(mode=0o700, exist_ok=True)
    written, refused = [], {}
    with ResultsStore(rnd.store_url) as store:
        for submission in submissions:
            try:
                written.append(_score_one(rnd, submission, store, isolation, workers, videos, leaderboard, on_record))
            except (ConfigError, SetupError) as exc:
                refused[submission.code] = str(exc)
    return written, refused


def _score_one(
    rnd: Round,
    submission: Submission,
    store: ResultsStore,
    isolation: Isolation | None,
    workers: int,
    videos: int,
    leaderboard: Path | None,
    on_record: Callable[[EpisodeRecord], None] | None,
) -> Path:
    from wallbench.evaluation.runner import run_jobs

    identity = rnd.identity(submission.code)
    video_dir = rnd.folder / "videos" / submission.code
    if videos:
        video_dir.mkdir(parents=True, exist_ok=True)
    runs = []
    with submission_config(rnd, submission, identity, isolation, workers) as config_for:
        for run_plan in plan(rnd.manifest, rnd.salt(), video_dir=video_dir, videos=videos):
            config = config_for(run_plan.ood_axes)
            run_jobs(config, run_plan.jobs, store, workers=workers, on_record=on_record)
            runs.append((run_plan, config.run_id()))
    entry = build_entry(rnd, submission, store, runs)
    return write_entry(rnd, entry, leaderboard)


def write_entry(rnd: Round, entry: dict[str, Any], leaderboard: Path | None) -> Path:
    import json

    path = rnd.entry_path(entry["code"])
    path.write_text(json.dumps(entry, indent=1, sort_keys=True) + "\n")
    if leaderboard is not None:
        from wallbench.leaderboard.board import add_entry

        add_entry(leaderboard, entry)
    return path


def record_digest(record: dict[str, Any]) -> str:
    """SHA-256 of a stored record's canonical JSON (the text the results store chains)."""
    return hashlib.sha256(canonical_json(record).encode()).hexdigest()


def build_entry(
    rnd: Round,
    submission: Submission,
    store: ResultsStore,
    runs: Sequence[tuple[RunPlan, str]],
) -> dict[str, Any]:
    """The leaderboard entry of a scored submission, from its verified records."""
    from wallbench.evaluation.stats import bootstrap_mean, wilson

    manifest = rnd.manifest
    by_label: dict[tuple[str, str], list[dict[str, Any]]] = {}
    run_rows, episodes = [], []
    privileged = False
    for run_plan, run_id in runs:
        check = store.verify(run_id)
        if not check.ok:
            raise ConfigError(f"run {run_id} of {submission.code} fails verification: {'; '.join(check.problems[:3])}")
        records = store.records(run_id)
        run_rows.append(
            {"run_id": run_id, "ood_axes": list(run_plan.ood_axes), "head_chain": check.head, "records": len(records)}
        )
        for rec in records:
            split = run_plan.labels[rec["split"]]
            by_label.setdefault((rec["task"], split), []).append(rec)
            privileged = privileged or bool(rec["privileged"])
            episodes.append(
                {
                    "task": rec["task"],
                    "split": split,
                    "index": rec["episode_index"],
                    "progress": rec["progress"],
                    "success": rec["success"],
                    "steps": rec["steps"],
                    "failure_kind": rec["failure_kind"],
                    "record_sha256": record_digest(rec),
                    "video": Path(rec["video"]).name if rec.get("video") else None,
                }
            )
    scores, first_touch = [], {}
    for task in manifest.tasks:
        for split in manifest.splits:
            recs = by_label.get((task, split), [])
            if not recs:
                continue
            progress = [r["progress"] for r in recs]
            wins = sum(bool(r["success"]) for r in recs)
            scores.append(
                {
                    "task": task,
                    "split": split,
                    "episodes": len(recs),
                    "progress": float(np.mean(progress)),
                    "progress_ci": list(bootstrap_mean(progress)),
                    "success": wins / len(recs),
                    "success_ci": list(wilson(wins, len(recs))),
                }
            )
            touches = [r["first_touch"] for r in recs if r.get("first_touch")]
            if touches:
                first_touch.setdefault(task, {})[split] = {
                    "episodes": len(touches),
                    "touched": sum(t["touched"] is not None for t in touches),
                    "accuracy": float(np.mean([bool(t["correct"]) for t in touches])),
                }
    episodes.sort(key=lambda e: (e["task"], e["split"], e["index"]))
    return {
        "format": ENTRY_FORMAT,
        "round": rnd.name,
        "code": submission.code,
        "revealed": False,
        "name": None,
        "spec": None,
        "privileged": privileged,
        "policy_hash": submission.policy_hash,
        "scored_at": now(),
        "manifest": manifest.to_json(),
        "runs": run_rows,
        "scores": scores,
        "first_touch": first_touch,
        "episodes": episodes,
    }
