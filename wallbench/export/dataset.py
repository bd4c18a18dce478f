"""Demonstrations and rollouts as LeRobot datasets: episodes run through the evaluation runner
with their capture on (:mod:`wallbench.evaluation.capture`), then assembled
(:mod:`wallbench.export.lerobot_v3`).

Demonstrations come from the scripted expert; zero-shot tasks (InstructionPickPlace) have none,
since training on them would void their zero-shot protocol.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError
from wallbench.evaluation.capture import staged_episode
from wallbench.evaluation.jobs import EvalConfig, Job, jobs_for
from wallbench.evaluation.records import EpisodeRecord, load_records
from wallbench.evaluation.runner import run_jobs
from wallbench.evaluation.store import ResultsStore
from wallbench.export.lerobot_v3 import write_dataset

STAGING = ".wallbench"
"""Inside a dataset folder being made: ``runs.db`` (the results store) and ``episodes/`` (captures)."""


def demonstration_tasks(tasks: Sequence[str], named: bool) -> tuple[list[str], list[str]]:
    """(tasks to export, zero-shot tasks left out). Naming a zero-shot task explicitly is an error."""
    from wallbench.registry import task_table

    zero_shot = {row["task"] for row in task_table() if row["zero_shot"]}
    skipped = [t for t in tasks if t in zero_shot]
    if skipped and named:
        raise ConfigError(
            f"{', '.join(skipped)} is a zero-shot task: it has no demonstrations (training on it would void "
            "its zero-shot protocol); leave it out, or use --tasks all, which skips it"
        )
    return [t for t in tasks if t not in zero_shot], skipped


def staging_for(out: str | Path) -> tuple[Path, str]:
    """The capture folder and the results-store URL used while making the dataset ``out``."""
    root = Path(out) / STAGING
    return root / "episodes", f"sqlite:///{root / 'runs.db'}"


def check_new_dataset(out: str | Path) -> None:
    """Refuse, before any episode runs, a folder that already holds a dataset."""
    if (Path(out) / "meta" / "info.json").exists():
        raise ConfigError(f"{out} already holds a dataset; choose a new folder")


def export_episodes(
    config: EvalConfig,
    tasks: Sequence[str],
    splits: Sequence[str],
    episodes: int,
    out: str | Path,
    workers: int = 1,
    backend: str = "local",
    successes_only: bool = True,
    on_record: Callable[[EpisodeRecord], None] | None = None,
    source: Mapping[str, Any] | None = None,
    on_resume: Callable[[int], None] | None = None,
    stream: str = "eval",
) -> dict[str, Any]:
    """Run (or resume) the episodes with capture on and write the dataset to ``out``.

    ``stream`` is the seed stream (:func:`wallbench.seeding.episode_seed`): ``train`` for
    demonstrations, ``eval`` for an evaluation's own episodes (``wallbench eval --export-dataset``).

    ``on_resume`` and ``on_record`` are :func:`run_jobs`'s (episodes an interrupted export already
    recorded are not run again).
    Returns ``{"info": info.json, "episodes": written, "left_out": [(task, split, index, why)]}``."""
    check_new_dataset(out)
    capture_dir, store_url = staging_for(out)
    capture_dir.mkdir(parents=True, exist_ok=True)
    jobs = jobs_for(tasks, splits, episodes, capture_dir=str(capture_dir), stream=stream)
    store = ResultsStore(store_url)
    run_jobs(config, jobs, store, workers=workers, on_record=on_record, backend=backend, on_resume=on_resume)
    records = {r.key: r for r in load_records(store, config.run_id())}
    return assemble(jobs, records, out, config, successes_only, {**(source or {}), "seed_stream": stream})


def assemble(
    jobs: Sequence[Job],
    records: Mapping[tuple[str, str, int], EpisodeRecord],
    out: str | Path,
    config: EvalConfig,
    successes_only: bool,
    source: Mapping[str, Any],
) -> dict[str, Any]:
    """Write the captured episodes of ``jobs`` (failed ones only if not ``successes_only``) into
    ``out``, then remove the captures staged there (the results store stays, for provenance)."""
    from wallbench.registry import task_table

    kept, left_out = [], []
    for job in jobs:
        record = records.get((job.task, job.split, job.index))
        if record is None:
            left_out.append((job.task, job.split, job.index, "not run"))
        elif job.capture is None or (staged := staged_episode(job.capture)) is None:
            left_out.append((job.task, job.split, job.index, "no capture (recorded before capture was asked for)"))
        elif staged["length"] == 0:
            why = record.failure or "no action"
            left_out.append((job.task, job.split, job.index, f"no frames: failed before its first action ({why})"))
        elif successes_only and not record.success:
            left_out.append((job.task, job.split, job.index, f"failed: {record.failure or 'not solved'}"))
        else:
            kept.append(job)
    if not kept:
        raise ConfigError(f"no episode to export; left out: {left_out}")
    zero_shot = sorted({row["task"] for row in task_table() if row["zero_shot"]} & {j.task for j in kept})
    info = write_dataset(
        [j.capture for j in kept],
        out,
        robot_type=str(staged_episode(kept[0].capture)["robot_type"]),
        control_mode=config.control_mode,
        source={
            **source,
            "policy": config.policy,
            "policy_hash": config.policy_hash,
            "run": config.run_id(),
            "tasks": sorted({j.task for j in kept}),
            "splits": sorted({j.split for j in kept}),
            "zero_shot_tasks": zero_shot,
            "successes_only": successes_only,
            "action_noise_m": config.action_noise_m,
            **(
                {
                    "lead_in": config.lead_in,
                    "lead_in_hash": config.lead_in_hash,
                    "lead_in_steps": list(config.lead_in_steps),
                }
                if config.lead_in
                else {}
            ),
        },
    )
    shutil.rmtree(staging_for(out)[0], ignore_errors=True)
    return {"info": info, "episodes": len(kept), "left_out": left_out}
