"""The Ray backend: the same episodes as the local backend, run by Ray actors (one
:class:`~wallbench.evaluation.runner.EpisodeRunner` each) on a local runtime or a cluster
(``ray.init(address=...)`` before, or ``RAY_ADDRESS``). Records are written by this process as
they finish, so resuming, fault records and results are the local backend's.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

from wallbench.evaluation.runner import EvalConfig, Job, crashed_record


def run_with_ray(
    config: EvalConfig,
    todo: deque[Job],
    write: Callable[[dict[str, Any]], None],
    workers: int,
) -> None:
    try:
        import ray
    except ImportError:
        from wallbench.errors import ConfigError

        raise ConfigError("the ray backend needs Ray: pip install 'wallbench[ray]' (or pip install ray)") from None
    started = False
    if not ray.is_initialized():
        ray.init(include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": {"MUJOCO_GL": "egl"}})
        started = True

    @ray.remote(num_cpus=1, max_restarts=0)
    class Worker:
        def __init__(self, cfg: EvalConfig) -> None:
            import os

            os.environ.setdefault("MUJOCO_GL", "egl")
            from wallbench.evaluation.runner import EpisodeRunner

            self.runner = EpisodeRunner(cfg)

        def run(self, job: Job) -> tuple[dict[str, Any], bool]:
            return self.runner.run(job), self.runner.poisoned

    actors = [Worker.remote(config) for _ in range(max(1, min(workers, len(todo))))]
    running: dict[Any, tuple[int, Job]] = {}

    def submit(slot: int) -> None:
        if todo:
            job = todo.popleft()
            running[actors[slot].run.remote(job)] = (slot, job)

    try:
        for slot in range(len(actors)):
            submit(slot)
        while running:
            ready, _ = ray.wait(list(running), num_returns=1)
            ref = ready[0]
            slot, job = running.pop(ref)
            try:
                record, poisoned = ray.get(ref)
            except ray.exceptions.RayActorError as exc:
                record, poisoned = crashed_record(config, job, None), True
                record["failure"] = f"worker died during the episode ({type(exc).__name__})"
            write(record)
            if poisoned:  # a hung act() thread, or a dead actor: replace it
                ray.kill(actors[slot])
                actors[slot] = Worker.remote(config)
            submit(slot)
    finally:
        for actor in actors:
            ray.kill(actor)
        if started:
            ray.shutdown()
