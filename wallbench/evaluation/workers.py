"""Worker processes and the job pool: every run's episodes are executed here.

A :class:`Supervisor` owns one worker process (spawned) that loads the policy once and runs
episodes with :func:`~wallbench.evaluation.loop.run_episode`, publishing in shared memory when
each policy call started and how far the episode got. The supervisor never waits without a
timeout and enforces, from outside the worker:

* **deadlines** — a ``reset()`` or ``act()`` call running past ``deadline_s`` (holding the GIL,
  or hung in native code) gets its worker killed and replaced; the episode is recorded as
  ``deadline`` with the steps and progress it had reached;
* **deaths** — a worker killed from outside (the OOM killer, a segfault) is replaced and the
  episode retried, up to ``retries`` times, then recorded as ``worker_died``;
* **setup failures** — a policy that cannot be constructed, an env that cannot be created or
  reset: :class:`~wallbench.errors.SetupError`, nothing recorded.

Workers die with their parent (``PR_SET_PDEATHSIG`` on Linux, and a watchdog thread elsewhere).
:func:`run_pool` drives several supervisors (or Ray actors: :mod:`wallbench.evaluation.ray_backend`),
one thread each, and hands their records to the caller's thread.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from wallbench.errors import SetupError
from wallbench.evaluation.jobs import EvalConfig, Job
from wallbench.evaluation.records import EpisodeRecord

POLL_S = 0.05
"""How often a supervisor looks at its worker (s): the precision of deadline enforcement."""
RETRIES = 2
"""Times an episode whose worker died is run again before it is recorded as ``worker_died``."""
LOAD_TIMEOUT_S = 900.0
"""Longest a worker may take to construct the policy (s)."""

_CALL_STARTED, _STEPS, _PROGRESS = 0, 1, 2


# ----------------------------------------------------------------------------- inside the worker
class SharedWatch:
    """The loop's :class:`~wallbench.evaluation.loop.Watch` in a worker: writes the start time
    (``time.monotonic``, shared by all processes of the machine) of the current policy call, 0
    between calls, and the episode's steps and progress, into the supervisor's shared array."""

    def __init__(self, shared: Any) -> None:
        self.shared = shared

    def call(self, fn: Callable[[], Any]) -> Any:
        self.shared[_CALL_STARTED] = time.monotonic()
        try:
            return fn()
        finally:
            self.shared[_CALL_STARTED] = 0.0

    def progressed(self, steps: int, progress: float) -> None:
        self.shared[_STEPS] = steps
        self.shared[_PROGRESS] = progress


def _die_with_parent() -> None:
    """Exit when the process that started this one goes (it cannot clean up after a ``kill -9``)."""
    parent = os.getppid()
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass

    def watchdog() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(1.0)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watchdog, daemon=True, name="wallbench-watchdog").start()


def _worker_main(config: EvalConfig, conn: Any, shared: Any) -> None:
    _die_with_parent()
    os.environ.setdefault("MUJOCO_GL", "egl")
    from wallbench.evaluation.loop import _one_line, make_env, run_episode
    from wallbench.evaluation.planner import ChatPlanner
    from wallbench.evaluation.policies import instantiate

    try:
        policy = instantiate(config.policy_address or config.policy, config.trust_pickles, config.policy_token)
    except Exception as exc:  # noqa: BLE001 - reported: the run stops
        conn.send(("setup", f"the policy {config.policy} cannot be created: {_one_line(exc)}"))
        return
    try:
        lead_in = instantiate(config.lead_in, config.trust_pickles) if config.lead_in else None
    except Exception as exc:  # noqa: BLE001 - reported: the run stops
        conn.send(("setup", f"the lead-in policy {config.lead_in} cannot be created: {_one_line(exc)}"))
        return
    planner = ChatPlanner(config.planner_url, config.planner_model) if config.instructions == "llm" else None
    conn.send(("ready", None))
    envs: dict[tuple[str, str], Any] = {}
    watch = SharedWatch(shared)
    while True:
        job = conn.recv()
        if job is None:
            return
        try:
            if (job.task, job.split) not in envs:
                envs[job.task, job.split] = make_env(config, job.task, job.split)
            record = run_episode(
                envs[job.task, job.split], policy, job, config=config, watch=watch, planner=planner, lead_in=lead_in
            )
        except SetupError as exc:
            conn.send(("setup", str(exc)))
            return
        conn.send(("record", record))


# ----------------------------------------------------------------------------- the supervisor
def failure_record(config: EvalConfig, job: Job, kind: str, reason: str, steps: int, progress: float) -> EpisodeRecord:
    """The record of an episode its worker did not finish (stopped at the deadline, or died)."""
    from wallbench.engine.spec import load_task
    from wallbench.evaluation.loop import identity

    spec = load_task(job.task)
    return EpisodeRecord(
        **identity(config, job, spec),
        progress=progress,
        success=False,
        steps=steps,
        max_steps=spec.max_episode_steps,
        wall_s=0.0,
        env_step_s=0.0,
        failure_kind=kind,
        failure=reason,
        instruction="",
        versions=dict((k, v) for k, v in config.harness if k in ("wallbench", "mujoco")),
    )


class Supervisor:
    """One worker process, started on the first job and replaced when it has to be."""

    def __init__(self, config: EvalConfig, retries: int = RETRIES) -> None:
        self.config = config
        self.retries = retries
        self._ctx = multiprocessing.get_context("spawn")
        self._process: Any = None
        self._conn: Any = None
        self._shared: Any = None

    def _start(self) -> None:
        self._shared = self._ctx.Array("d", 3, lock=False)
        self._conn, child = self._ctx.Pipe()
        self._process = self._ctx.Process(
            target=_worker_main, args=(self.config, child, self._shared), daemon=True, name="wallbench-worker"
        )
        self._process.start()
        child.close()
        kind, detail = self._receive(LOAD_TIMEOUT_S, what="construct the policy")
        if kind != "ready":
            self._discard()
            raise SetupError(detail if kind == "setup" else f"the worker {detail} while constructing the policy")

    def _receive(self, timeout_s: float, what: str) -> tuple[str, Any]:
        """The worker's next message, ("died", why) if it died first; SetupError past ``timeout_s``."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                if self._conn.poll(POLL_S):
                    return self._conn.recv()
            except (EOFError, OSError):
                pass
            if not self._process.is_alive():
                return "died", f"died (exit code {self._process.exitcode})"
        self._discard()
        raise SetupError(f"the worker took longer than {timeout_s:.0f} s to {what}")

    def _discard(self) -> None:
        if self._process is not None:
            if self._process.is_alive():
                self._process.kill()
            self._process.join(timeout=10)
            self._conn.close()
        self._process = self._conn = None

    def run(self, job: Job) -> EpisodeRecord:
        """The job's record; SetupError if the harness cannot run it."""
        deaths = 0
        while True:
            if self._process is None:
                self._start()
            self._shared[:] = [0.0, 0.0, 0.0]
            try:
                self._conn.send(job)
            except (BrokenPipeError, OSError):
                pass  # it died: seen below
            outcome = self._await()
            if isinstance(outcome, EpisodeRecord):
                return outcome
            kind, detail = outcome
            steps, progress = int(self._shared[_STEPS]), float(self._shared[_PROGRESS])
            self._discard()
            if kind == "setup":
                raise SetupError(detail)
            if kind == "deadline":
                return failure_record(self.config, job, "deadline", detail, steps, progress)
            deaths += 1
            if deaths > self.retries:
                reason = f"worker_died: the worker {detail} during the episode, on all {deaths} tries"
                return failure_record(self.config, job, "worker_died", reason, steps, progress)

    def _await(self) -> EpisodeRecord | tuple[str, str]:
        deadline = self.config.deadline_s
        while True:
            try:
                if self._conn.poll(POLL_S):
                    kind, payload = self._conn.recv()
                    return payload if kind == "record" else (kind, payload)
            except (EOFError, OSError):
                pass
            if not self._process.is_alive():
                return "died", f"died (exit code {self._process.exitcode})"
            started = self._shared[_CALL_STARTED]
            if started and time.monotonic() - started > deadline:
                return "deadline", (
                    f"deadline: a reset() or act() call ran past the {deadline:g} s deadline; its worker was stopped"
                )

    def close(self) -> None:
        if self._process is not None:
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._process.join(timeout=5)
        self._discard()


# ----------------------------------------------------------------------------- the pool
class Runs(Protocol):
    """Something that runs jobs one at a time: a :class:`Supervisor`, or a Ray actor's proxy."""

    def run(self, job: Job) -> EpisodeRecord: ...

    def close(self) -> None: ...


def run_pool(
    make_runner: Callable[[], Runs],
    next_job: Callable[[], Job | None],
    on_record: Callable[[EpisodeRecord], None],
    workers: int,
    on_idle: Callable[[], None] | None = None,
    idle_s: float = 5.0,
) -> None:
    """Run jobs from ``next_job`` (called from the pool's threads; None: no more) on ``workers``
    runners, handing each record to ``on_record`` in the calling thread, and calling ``on_idle``
    there at least every ``idle_s`` seconds. A :class:`SetupError` stops the pool (episodes
    already running finish and are handed over first) and is raised here."""
    results: queue.Queue[tuple[str, Any]] = queue.Queue()
    stop = threading.Event()

    def work() -> None:
        runner: Runs | None = None
        try:
            while not stop.is_set():
                job = next_job()
                if job is None:
                    break
                if runner is None:
                    runner = make_runner()
                results.put(("record", runner.run(job)))
        except BaseException as exc:  # noqa: BLE001 - handed to the calling thread
            stop.set()
            results.put(("error", exc))
        finally:
            if runner is not None:
                runner.close()
            results.put(("done", None))

    threads = [threading.Thread(target=work, daemon=True, name=f"wallbench-pool-{i}") for i in range(max(1, workers))]
    for thread in threads:
        thread.start()
    running, error = len(threads), None
    last_idle = time.monotonic()
    try:
        while running:
            try:
                kind, payload = results.get(timeout=idle_s)
            except queue.Empty:
                kind, payload = "idle", None
            if kind == "record":
                on_record(payload)
            elif kind == "error":
                error = error or payload
            elif kind == "done":
                running -= 1
            if on_idle is not None and time.monotonic() - last_idle >= idle_s:
                on_idle()
                last_idle = time.monotonic()
    finally:
        stop.set()
    for thread in threads:
        thread.join(timeout=30)
    if error is not None:
        raise error
