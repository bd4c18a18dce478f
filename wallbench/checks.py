"""The expert check: success and progress of the scripted experts, of zero-action policies and,
for tasks whose expert makes instructed choices, of the random-choice control (the expert's
motions with the block or object picked at random, on the same seeds as the expert).

    wallbench expert-check --episodes 50 --workers 2

Episodes use :func:`wallbench.seeding.episode_seed`, so the numbers are the same with any number
of workers.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from wallbench.seeding import episode_seed


@dataclass(frozen=True)
class Job:
    task: str
    split: str
    policy: str
    index: int


_ENVS: dict[tuple[str, str, str], Any] = {}


def run_job(job: Job) -> dict[str, Any]:
    from wallbench.rollout import make_env, run_episode

    key = (job.task, job.split, job.policy)
    if key not in _ENVS:
        _ENVS[key] = make_env(job.task, job.split, job.policy)
    result = run_episode(_ENVS[key], job.policy, episode_seed(job.task, job.split, job.index))
    row = result.to_json()
    row["index"] = job.index
    return row


def chooses_from_instruction(task: str) -> bool:
    """Whether the task's expert makes choices the instruction decides (so the control applies)."""
    from wallbench.engine.spec import load_task
    from wallbench.tasks import hooks_for

    return bool(getattr(hooks_for(load_task(task)).module.Expert, "CHOOSES_FROM_INSTRUCTION", False))


def jobs_for(tasks: Iterable[str], splits: Iterable[str], episodes: int, zero_episodes: int) -> list[Job]:
    jobs = []
    for task in tasks:
        control = chooses_from_instruction(task)
        for split in splits:
            jobs += [Job(task, split, "expert", i) for i in range(episodes)]
            if control:
                jobs += [Job(task, split, "random_choice", i) for i in range(episodes)]
            for policy in ("zero_delta", "zero_joint"):
                jobs += [Job(task, split, policy, i) for i in range(zero_episodes)]
    return jobs


def run_jobs(
    jobs: list[Job], workers: int = 1, on_result: Callable[[dict[str, Any]], None] | None = None
) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    if workers <= 1:
        for job in jobs:
            rows.append(run_job(job))
            if on_result:
                on_result(rows[-1])
        return rows
    import multiprocessing

    with ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init
    ) as pool:
        for row in pool.map(run_job, jobs, chunksize=1):
            rows.append(row)
            if on_result:
                on_result(row)
    return rows


def _worker_init() -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")


def summarize(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (task, split, policy): episodes, success rate, mean progress, mean and max steps,
    how many episodes a physics instability ended, and for tasks with a first-touch measure its
    accuracy per category (e.g. letter / number blocks)."""
    from wallbench.engine.first_touch import first_touch_accuracy

    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["task"], row["split"], row["policy"]), []).append(row)
    out = []
    for (task, split, policy), items in sorted(groups.items()):
        steps = [r["steps"] for r in items]
        out.append(
            {
                "task": task,
                "split": split,
                "policy": policy,
                "episodes": len(items),
                "success_rate": float(np.mean([r["success"] for r in items])),
                "mean_progress": float(np.mean([r["progress"] for r in items])),
                "mean_steps": float(np.mean(steps)),
                "max_steps": int(max(steps)),
                "failed_seeds": [r["seed"] for r in items if policy == "expert" and not r["success"]],
                "physics_failures": sum(r.get("physics_failure") is not None for r in items),
                "first_touch": first_touch_accuracy([r["first_touch"] for r in items if r.get("first_touch")]),
            }
        )
    return out
