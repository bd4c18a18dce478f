"""The Ray backend: the same episodes as the local backend, each Ray actor holding one
:class:`~wallbench.evaluation.workers.Supervisor` (so deadlines, retries and setup failures are the
local backend's), on a local runtime or a cluster (``ray.init(address=...)`` before, or
``RAY_ADDRESS``). Records come back to this process, which writes them: resuming, fault records
and results are the local backend's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from wallbench.errors import ConfigError, SetupError
from wallbench.evaluation.jobs import EvalConfig, Job
from wallbench.evaluation.records import EpisodeRecord
from wallbench.evaluation.workers import RETRIES, Runs, failure_record


def _ray() -> tuple[Any, bool]:
    """Ray, initialized (a local runtime unless one is running); whether this call started it."""
    try:
        import ray
    except ImportError:
        raise ConfigError("the ray backend needs Ray: pip install 'wallbench[ray]' (or pip install ray)") from None
    if ray.is_initialized():
        return ray, False
    ray.init(include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": {"MUJOCO_GL": "egl"}})
    return ray, True


class _RayRunner:
    """A driver-side proxy of one actor; a dead actor is replaced and its episode retried."""

    def __init__(self, ray: Any, actor_class: Any, config: EvalConfig) -> None:
        self.ray, self.actor_class, self.config = ray, actor_class, config
        self.actor = actor_class.remote(config)

    def run(self, job: Job) -> EpisodeRecord:
        ray = self.ray
        for _ in range(RETRIES + 1):
            try:
                return ray.get(self.actor.run.remote(job))
            except ray.exceptions.RayTaskError as exc:
                cause = getattr(exc, "cause", None)
                if isinstance(cause, SetupError):
                    raise SetupError(str(cause)) from None
                raise
            except ray.exceptions.RayActorError as exc:
                why = type(exc).__name__
                ray.kill(self.actor)
                self.actor = self.actor_class.remote(self.config)
        reason = f"worker_died: the Ray actor died during the episode ({why}), on all {RETRIES + 1} tries"
        return failure_record(self.config, job, "worker_died", reason, 0, 0.0)

    def close(self) -> None:
        try:
            self.ray.get(self.actor.close.remote(), timeout=30)
        except Exception:  # noqa: BLE001 - it is killed next anyway
            pass
        self.ray.kill(self.actor)


def ray_runner_factory(config: EvalConfig) -> tuple[Callable[[], Runs], Callable[[], None]]:
    """(a maker of actor proxies, what to call when the run is over: shuts down a runtime it started)."""
    ray, started = _ray()

    @ray.remote(num_cpus=1, max_restarts=0)
    class Worker:
        def __init__(self, cfg: EvalConfig) -> None:
            from wallbench.evaluation.workers import Supervisor

            self.supervisor = Supervisor(cfg)

        def run(self, job: Job) -> EpisodeRecord:
            return self.supervisor.run(job)

        def close(self) -> None:
            self.supervisor.close()

    return (lambda: _RayRunner(ray, Worker, config)), (ray.shutdown if started else lambda: None)
