"""The expert check: success and progress of the scripted experts, of zero-action policies and,
for tasks whose expert makes instructed choices, of the random-choice control (the expert's
motions with the block or object picked at random, on the same seeds as the expert).

    wallbench expert-check --episodes 50 --workers 2

The references are protocol policies (:mod:`wallbench.evaluation.reference`) run by the
evaluation's job pool, so the check exercises the path every evaluated policy takes. Episodes use
:func:`wallbench.seeding.episode_seed`, so the numbers are the same with any number of workers.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from wallbench.evaluation.jobs import Job, make_config
from wallbench.evaluation.records import EpisodeRecord
from wallbench.evaluation.workers import Supervisor, run_pool

CONTROLS = ("zero_delta", "zero_joint")


def chooses_from_instruction(task: str) -> bool:
    """Whether the task's expert makes choices the instruction decides (so the control applies)."""
    from wallbench.engine.spec import load_task
    from wallbench.tasks import hooks_for

    return hooks_for(load_task(task)).chooses_from_instruction


def plan(tasks: Iterable[str], splits: Iterable[str], episodes: int, zero_episodes: int) -> dict[str, list[Job]]:
    """Reference policy -> its jobs."""
    jobs: dict[str, list[Job]] = {"expert": [], "random_choice": [], **{p: [] for p in CONTROLS}}
    splits = list(splits)
    for task in tasks:
        control = chooses_from_instruction(task)
        for split in splits:
            jobs["expert"] += [Job(task, split, i) for i in range(episodes)]
            if control:
                jobs["random_choice"] += [Job(task, split, i) for i in range(episodes)]
            for policy in CONTROLS:
                jobs[policy] += [Job(task, split, i) for i in range(zero_episodes)]
    return {p: j for p, j in jobs.items() if j}


def run_checks(
    jobs: dict[str, list[Job]], workers: int = 1, on_record: Callable[[EpisodeRecord], None] | None = None
) -> list[EpisodeRecord]:
    """Run every reference's jobs in worker processes; the records, in no particular order."""
    records: list[EpisodeRecord] = []
    for policy, policy_jobs in jobs.items():
        config = make_config(policy)
        todo = deque(policy_jobs)
        lock = threading.Lock()

        def next_job(todo: deque[Job] = todo, lock: threading.Lock = lock) -> Job | None:
            with lock:
                return todo.popleft() if todo else None

        def collect(record: EpisodeRecord) -> None:
            records.append(record)
            if on_record:
                on_record(record)

        run_pool(lambda config=config: Supervisor(config), next_job, collect, min(workers, len(policy_jobs)))
    return records


def summarize(records: Iterable[EpisodeRecord]) -> list[dict[str, Any]]:
    """One row per (task, split, policy): episodes, success rate, mean progress, mean and max steps,
    how many episodes a physics instability ended, and for tasks with a first-touch measure its
    accuracy per category (e.g. letter / number blocks)."""
    from wallbench.engine.first_touch import first_touch_accuracy

    groups: dict[tuple[str, str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.task, r.split, r.policy), []).append(r)
    out = []
    for (task, split, policy), items in sorted(groups.items()):
        items.sort(key=lambda r: r.episode_index)
        steps = [r.steps for r in items]
        out.append(
            {
                "task": task,
                "split": split,
                "policy": policy,
                "episodes": len(items),
                "success_rate": float(np.mean([r.success for r in items])),
                "mean_progress": float(np.mean([r.progress for r in items])),
                "mean_steps": float(np.mean(steps)),
                "max_steps": int(max(steps)),
                "failed_seeds": [r.seed for r in items if policy == "expert" and not r.success],
                "physics_failures": sum(r.failure_kind == "physics" for r in items),
                "policy_failures": sum(r.failed and r.failure_kind != "physics" for r in items),
                "first_touch": first_touch_accuracy([r.first_touch for r in items if r.first_touch]),
            }
        )
    return out
