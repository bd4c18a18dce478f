"""A run: the episodes of one configuration, executed by the job pool into the results store.

Seeds are ``wallbench.seeding.episode_seed(task, split, index)``. Each finished episode is
written at once (chained to the run's earlier records: :mod:`wallbench.evaluation.store`);
episodes already in the store for the run are skipped, so running the same command again after
an interruption (even ``kill -9``) completes the run with the same results. Each episode is
claimed in the store before it runs, so two evaluations of one configuration on one store share
the work and never run an episode twice: the second skips what the first claimed and, at the
end, waits for it (or takes over claims whose owner stopped renewing them).

What can fail an episode, and what stops the run instead, is :mod:`wallbench.evaluation.workers`'s.
"""

from __future__ import annotations

import datetime as _dt
import os
import socket
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Sequence

from wallbench.evaluation.jobs import (  # noqa: F401  (the run's vocabulary, re-exported)
    INSTRUCTION_PARADIGMS,
    EvalConfig,
    Job,
    jobs_for,
    make_config,
)
from wallbench.evaluation.records import EpisodeRecord, load_records
from wallbench.evaluation.store import ResultsStore
from wallbench.evaluation.workers import Runs, Supervisor, run_pool

BACKENDS = ("local", "ray")
CLAIM_STALE_S = 60.0
"""A claim whose owner has not renewed it for this long (s) may be taken over."""
HEARTBEAT_S = 10.0
WAIT_POLL_S = 2.0


def _runner_factory(config: EvalConfig, backend: str) -> tuple[Callable[[], Runs], Callable[[], None]]:
    """(a maker of runners, what to call when the run is over)."""
    if backend == "ray":
        from wallbench.evaluation.ray_backend import ray_runner_factory

        return ray_runner_factory(config)
    return (lambda: Supervisor(config)), (lambda: None)


def run_jobs(
    config: EvalConfig,
    jobs: Sequence[Job],
    store: ResultsStore,
    workers: int = 1,
    on_record: Callable[[EpisodeRecord], None] | None = None,
    backend: str = "local",
    on_resume: Callable[[int], None] | None = None,
    on_wait: Callable[[int], None] | None = None,
) -> int:
    """Run ``jobs`` not yet in the store (``backend``: ``local`` worker processes, or ``ray``);
    returns how many episodes this call recorded. ``on_resume`` is told, before anything runs, how
    many of ``jobs`` an earlier (interrupted) run already recorded; ``on_record`` gets each new
    record, this call's and those another evaluation writes while this one waits for it;
    ``on_wait`` how many episodes another evaluation still holds. A
    :class:`~wallbench.errors.SetupError` stops the run: what finished is recorded, the rest is
    not, and running the command again runs it."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; backends: {', '.join(BACKENDS)}")
    run_id = config.run_id()
    created = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    store.open_run(run_id, config.public(), created)
    store.plan(run_id, [j.key for j in jobs])
    _release_dead_local_owners(store, run_id)
    done = store.finished(run_id)
    wanted = [j for j in jobs if j.key not in done]
    if on_resume:
        on_resume(len(jobs) - len(wanted))
    owner = f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
    """Who holds this call's claims: host, process id, and a nonce (process ids are reused)."""
    lock = threading.Lock()
    pending: deque[Job] = deque(wanted)
    seen = set(done)
    written = 0

    def next_job() -> Job | None:
        with lock:
            while pending:
                job = pending.popleft()
                if store.claim(run_id, [job.key], owner, stale_s=CLAIM_STALE_S):
                    return job
            return None

    def write(record: EpisodeRecord) -> None:
        nonlocal written
        if store.write(run_id, record.to_json()):
            written += 1
        seen.add(record.key)
        if on_record:
            on_record(record)

    def heartbeat() -> None:
        store.heartbeat(run_id, owner)

    make_runner, finish = _runner_factory(config, backend)
    try:
        while True:
            run_pool(make_runner, next_job, write, min(workers, max(1, len(pending))), on_idle=heartbeat)
            finished = store.finished(run_id)
            for record in _new_records(store, run_id, finished - seen):
                seen.add(record.key)
                if on_record:
                    on_record(record)
            remaining = [j for j in wanted if j.key not in finished]
            if not remaining:
                return written
            # another evaluation holds them: wait, then take over any claim it stopped renewing
            if on_wait:
                on_wait(len(remaining))
            time.sleep(WAIT_POLL_S)
            with lock:
                pending.extend(remaining)
    finally:
        store.release(run_id, owner)
        finish()


def _release_dead_local_owners(store: ResultsStore, run_id: str) -> None:
    """Drop the claims of evaluations on this machine whose process is gone (a ``kill -9``): they
    would otherwise hold their episodes until their claims go stale."""
    host = socket.gethostname()
    for owner in store.claim_owners(run_id):
        owner_host, _, rest = owner.partition(":")
        pid = rest.partition(":")[0]
        if owner_host != host or not pid.isdigit():
            continue
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            store.release(run_id, owner)
        except PermissionError:  # alive, another user's
            pass


def _new_records(store: ResultsStore, run_id: str, keys: set[tuple[str, str, int]]) -> list[EpisodeRecord]:
    if not keys:
        return []
    return [r for r in load_records(store, run_id) if r.key in keys]
