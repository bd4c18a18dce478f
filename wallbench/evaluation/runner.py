"""The runner: episodes of a policy over tasks and splits, in worker processes, into the store.

Seeds are ``wallbench.seeding.episode_seed(task, split, index)``. Each finished episode is
written at once; episodes already in the store for the run are skipped, so running the same
command again after an interruption (even ``kill -9``) completes the run with the same results.
A policy that raises, returns a bad chunk or NaN, or takes longer than ``deadline_s`` for one
``act()`` fails that episode only (recorded with its reason); a worker that hangs or dies is
replaced.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import multiprocessing
import os
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

import numpy as np

from wallbench.evaluation.planner import ChatPlanner, PlannerError
from wallbench.evaluation.policies import SIMULATOR_ACCESS, is_privileged, resolve
from wallbench.evaluation.protocol import MAX_SUBTASK_CHARS, PolicyFault, check_chunk
from wallbench.evaluation.store import ResultsStore
from wallbench.seeding import episode_seed


@dataclass(frozen=True)
class EvalConfig:
    policy: str
    policy_hash: str
    control_mode: str
    obs_mode: str
    replan: int = 1
    """Actions executed from each chunk before the policy is asked again."""
    deadline_s: float = 30.0
    """Longest one ``act()`` call may take (s); longer fails the episode."""
    image_size: int = 224
    cameras: tuple[str, ...] = ("face_view", "left_wrist_view", "right_wrist_view")
    trust_pickles: bool = False
    """Allow policies whose files hold pickles (stable-baselines3 zips)."""
    instructions: str = "flat"
    """The paper's instruction paradigms: ``flat`` (the task instruction only), ``oracle`` (also
    ``observation["subtask"]``: the rubric's current subtask, an upper bound of a subtask planner),
    ``llm`` (``observation["subtask"]`` from a chat-model planner, the paper's GPT4-Subtask) or
    ``self`` (the policy plans its own; its ``subtask`` attribute is recorded, as always)."""
    planner_url: str = ""
    """``llm``: the OpenAI-compatible endpoint, e.g. ``http://localhost:8000/v1``."""
    planner_model: str = ""
    plan_every: int = 40
    """``llm``: control steps between planner calls."""

    def run_id(self) -> str:
        """Same configuration, same run: what makes re-running a command resume it."""
        text = repr(sorted(asdict(self).items()))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Job:
    task: str
    split: str
    index: int
    video: str | None = None
    """Write this episode's mp4 here (recordings do not change results, so they are no part of the run)."""
    rerun: str | None = None
    """Write this episode's rerun recording (``.rrd``) here."""
    capture: str | None = None
    """Stage this episode for a LeRobot dataset in this folder (:mod:`wallbench.export.lerobot_v3`)."""

    @property
    def seed(self) -> int:
        return episode_seed(self.task, self.split, self.index)


INSTRUCTION_PARADIGMS = ("flat", "oracle", "llm", "self")


def make_config(
    policy: str,
    replan: int = 1,
    deadline_s: float = 30.0,
    obs_mode: str = "rgb",
    image_size: int = 224,
    instructions: str = "flat",
    trust_pickles: bool = False,
    planner_url: str = "",
    planner_model: str = "",
    plan_every: int = 40,
    cameras: Sequence[str] = ("face_view", "left_wrist_view", "right_wrist_view"),
) -> EvalConfig:
    if replan < 1:
        raise ValueError(f"replan must be >= 1, got {replan}")
    if instructions not in INSTRUCTION_PARADIGMS:
        raise ValueError(
            f"unknown instruction paradigm {instructions!r}; paradigms: {', '.join(INSTRUCTION_PARADIGMS)}"
        )
    if instructions == "llm" and not (planner_url and planner_model):
        raise ValueError("the llm paradigm needs planner_url (--planner-url) and planner_model (--planner-model)")
    if plan_every < 1:
        raise ValueError(f"plan_every must be >= 1, got {plan_every}")
    from wallbench.embodiment.base import CAMERA_ALIASES, CANONICAL_CAMERAS
    from wallbench.env import EXTRA_CAMERAS

    allowed = (*CANONICAL_CAMERAS, *CAMERA_ALIASES, *EXTRA_CAMERAS)
    unknown = [c for c in cameras if c not in allowed]
    if unknown or not cameras:
        what = f"unknown camera {unknown[0]!r}" if unknown else "no camera named"
        raise ValueError(f"{what}; cameras: {', '.join(allowed)}")
    spec = resolve(policy, obs_mode, trust_pickles)
    return EvalConfig(
        policy,
        spec.hash,
        spec.control_mode,
        spec.obs_mode,
        replan,
        deadline_s,
        image_size,
        tuple(cameras),
        trust_pickles=trust_pickles,
        instructions=instructions,
        planner_url=planner_url if instructions == "llm" else "",
        planner_model=planner_model if instructions == "llm" else "",
        plan_every=plan_every,
    )


# ----------------------------------------------------------------------------- one episode
class _Timeout(Exception):
    pass


def _call_with_deadline(fn: Callable[[], Any], deadline_s: float) -> Any:
    """Run ``fn`` in a helper thread; raise :class:`_Timeout` if it does not return in time (the
    thread is abandoned: the worker must then be replaced)."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - reported to the caller
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(deadline_s)
    if thread.is_alive():
        raise _Timeout
    if "error" in box:
        raise box["error"]
    return box.get("value")


class EpisodeRunner:
    """Runs episodes of one policy in this process (a worker), one env per (task, split)."""

    def __init__(self, config: EvalConfig) -> None:
        from wallbench.evaluation.policies import instantiate

        self.config = config
        self.policy = instantiate(config.policy, config.trust_pickles)
        self.envs: dict[tuple[str, str], Any] = {}
        self.poisoned = False
        """A hung ``act()`` thread is still running: this worker should stop after reporting."""

    def _planner(self):
        if self.config.instructions != "llm":
            return None
        if getattr(self, "_chat", None) is None:
            self._chat = ChatPlanner(self.config.planner_url, self.config.planner_model)
        self._chat.reset()
        return self._chat

    def _env(self, task: str, split: str):
        from wallbench.env import WallbenchEnv

        key = (task, split)
        if key not in self.envs:
            self.envs[key] = WallbenchEnv(
                task,
                split=split,
                obs_mode=self.config.obs_mode,
                control_mode=self.config.control_mode,
                image_size=self.config.image_size,
                cameras=self.config.cameras,
            )
        return self.envs[key]

    def run(self, job: Job) -> dict[str, Any]:
        import mujoco

        import wallbench

        cfg = self.config
        env = self._env(job.task, job.split)
        start = time.perf_counter()
        latencies: list[float] = []
        subtasks: list[tuple[int, str]] = []
        policy_subtasks: list[tuple[int, str]] = []
        cut_subtasks = 0
        failure = None
        steps = 0
        obs, info = env.reset(seed=job.seed)
        initial_state = hashlib.sha256(json.dumps(info["episode"], sort_keys=True).encode()).hexdigest()
        oracle = cfg.instructions == "oracle"
        planner = self._planner()
        planned: list[tuple[int, str]] = []
        if oracle:
            obs["subtask"] = info["subtask"]
        limit = env.spec_task.max_episode_steps
        episode_info = {
            "task": job.task,
            "split": job.split,
            "seed": job.seed,
            "instruction": env.episode.instruction,
            "control_mode": cfg.control_mode,
            "obs_mode": cfg.obs_mode,
            "action_dim": int(env.action_space.shape[0]),
            "max_steps": limit,
        }
        recorders = _Recorders(job, env, episode_info)
        recorders.observe(0, obs, info)
        try:
            if cfg.policy in SIMULATOR_ACCESS:  # built-in references only: a user policy never gets the env
                self.policy.bind_env(env)
            _call_with_deadline(lambda: self.policy.reset(episode_info), cfg.deadline_s)
            done = False
            while not done and steps < limit:
                if planner is not None and (not planned or steps - planned[-1][0] >= cfg.plan_every):
                    text = planner.plan(env.episode.instruction, obs)
                    planned.append((steps, text))
                    obs["subtask"] = text
                t0 = time.perf_counter()
                chunk = _call_with_deadline(lambda o=obs: self.policy.act(o), cfg.deadline_s)
                latencies.append(time.perf_counter() - t0)
                chunk = check_chunk(chunk, episode_info["action_dim"])
                own = getattr(self.policy, "subtask", None)
                if own:
                    own = str(own)
                    if len(own) > MAX_SUBTASK_CHARS:  # kept, cut, and counted in the record
                        own = own[:MAX_SUBTASK_CHARS]
                        cut_subtasks += 1
                if own and (not policy_subtasks or policy_subtasks[-1][1] != own):
                    policy_subtasks.append((steps, own))
                    recorders.policy_subtask(steps, own)
                for action in chunk[: cfg.replan]:
                    if not subtasks or subtasks[-1][1] != info["subtask"]:
                        subtasks.append((steps, info["subtask"]))
                    recorders.act(steps, action)
                    obs, _, terminated, truncated, info = env.step(action)
                    steps += 1
                    if oracle:
                        obs["subtask"] = info["subtask"]
                    elif planner is not None:
                        obs["subtask"] = planned[-1][1]
                    recorders.observe(steps, obs, info)
                    if info.get("physics_failure"):
                        failure = info["physics_failure"]
                    if terminated or truncated or steps >= limit:
                        done = True
                        break
        except _Timeout:
            failure = f"timeout: act() or reset() took longer than the {cfg.deadline_s} s deadline"
            self.poisoned = True
        except PolicyFault as fault:
            failure = fault.reason
        except PlannerError as exc:
            failure = f"planner: {exc}"
        except Exception as exc:  # noqa: BLE001 - a policy's own error fails its episode, not the run
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            failure = f"raised: {tb}"
        lat = np.asarray(latencies) * 1000.0
        record = {
            "task": job.task,
            "split": job.split,
            "episode_index": job.index,
            "seed": job.seed,
            "policy": cfg.policy,
            "policy_hash": cfg.policy_hash,
            "obs_mode": cfg.obs_mode,
            "privileged": is_privileged(cfg.policy, cfg.obs_mode),
            "asset_hash": env.spec_task.fingerprint,
            "task_version": env.spec_task.version,
            "progress": float(info.get("progress", 0.0)),
            "success": bool(info.get("success", False)) and failure is None,
            "steps": steps,
            "wall_s": time.perf_counter() - start,
            "failure": failure,
            "stages": info.get("stages", []),
            "instruction": env.episode.instruction,
            "oracle_subtasks": subtasks,
            "policy_subtasks": policy_subtasks,
            "policy_subtasks_cut": cut_subtasks,
            "first_touch": info.get("first_touch"),
            "latency_ms": {
                "calls": len(lat),
                "mean": float(lat.mean()) if len(lat) else None,
                "p50": float(np.percentile(lat, 50)) if len(lat) else None,
                "p95": float(np.percentile(lat, 95)) if len(lat) else None,
                "max": float(lat.max()) if len(lat) else None,
            },
            "replan": cfg.replan,
            "instructions": cfg.instructions,
            "planned_subtasks": planned,
            "initial_state": initial_state,
            "video": job.video,
            "rerun": job.rerun,
            "versions": {"wallbench": wallbench.__version__, "mujoco": mujoco.__version__, "numpy": np.__version__},
        }
        recorders.close(record)
        record["recording_errors"] = recorders.errors
        return record


class _Recorders:
    """The episode's recorders (:mod:`wallbench.evaluation.recording`), as the job asks for them.

    A recorder that fails (a full disk, a missing package) is dropped and its error kept in
    ``errors``: recordings never change an episode's result."""

    def __init__(self, job: Job, env: Any, episode_info: dict[str, Any]) -> None:
        self.env = env
        self.errors: list[str] = []
        self.active: list[Any] = []
        fps = int(round(env.spec_task.control_hz))
        described = {**episode_info, "episode_index": job.index}
        action_names = env.action_layout.names()
        makers: list[tuple[str, Callable[[], Any]]] = []
        if job.video is not None:
            from wallbench.evaluation.recording import Mp4Recorder

            makers.append(("mp4", lambda: Mp4Recorder(job.video, described, fps)))
        if job.rerun is not None:
            from wallbench.evaluation.recording import RerunRecorder

            makers.append(("rerun", lambda: RerunRecorder(job.rerun, described, action_names)))
        if job.capture is not None:
            from wallbench.export.lerobot_v3 import EpisodeCapture, state_names

            captured = {**described, "robot_type": env.sim.embodiment.map.name}
            makers.append(
                ("dataset", lambda: EpisodeCapture(job.capture, captured, state_names(env), action_names, fps))
            )
        for name, make in makers:
            try:
                self.active.append(make())
            except Exception as exc:  # noqa: BLE001 - reported in the record
                self.errors.append(f"{name}: {type(exc).__name__}: {exc}")

    def _each(self, method: str, *args: Any) -> None:
        for recorder in list(self.active):
            call = getattr(recorder, method, None)
            if call is None:
                continue
            try:
                call(*args)
            except Exception as exc:  # noqa: BLE001 - reported in the record
                self.active.remove(recorder)
                self.errors.append(f"{type(recorder).__name__}.{method}: {type(exc).__name__}: {exc}")

    def observe(self, t: int, obs: dict[str, Any], info: dict[str, Any]) -> None:
        """State ``t``; the camera images are the policy's own when it sees them, else rendered
        for the recording (only when there is a recorder)."""
        if self.active:
            images = obs.get("images") or self.env.rig.render(self.env.sim.data)
            self._each("observe", t, obs, images, info)

    def act(self, t: int, action: np.ndarray) -> None:
        self._each("act", t, action)

    def policy_subtask(self, t: int, text: str) -> None:
        self._each("policy_subtask", t, text)

    def close(self, record: dict[str, Any]) -> None:
        self._each("close", record)


# ----------------------------------------------------------------------------- worker processes
def _worker_main(config: EvalConfig, conn: Connection) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        runner = EpisodeRunner(config)
    except Exception as exc:  # noqa: BLE001 - reported, then the worker stops
        conn.send(("fatal", f"policy could not be created: {type(exc).__name__}: {exc}", False))
        return
    while True:
        job = conn.recv()
        if job is None:
            return
        record = runner.run(job)
        conn.send(("record", record, runner.poisoned))
        if runner.poisoned:
            os._exit(0)  # a hung act() thread cannot be stopped: leave, and be replaced


class _Worker:
    def __init__(self, ctx: Any, config: EvalConfig) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(config, child), daemon=True)
        self.process.start()
        child.close()
        self.job: Job | None = None

    def give(self, job: Job | None) -> None:
        self.job = job
        if job is not None:
            self.conn.send(job)

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()


def run_jobs(
    config: EvalConfig,
    jobs: Sequence[Job],
    store: ResultsStore,
    workers: int = 1,
    on_record: Callable[[dict[str, Any]], None] | None = None,
    backend: str = "local",
    on_resume: Callable[[int], None] | None = None,
) -> int:
    """Run ``jobs`` not yet in the store (``backend``: ``local`` worker processes, or ``ray``);
    returns how many episodes were recorded now. ``on_resume`` is told, before anything runs, how
    many of ``jobs`` an earlier (interrupted) run already recorded; ``on_record`` gets each new one."""
    if backend not in ("local", "ray"):
        raise ValueError(f"unknown backend {backend!r}; backends: local, ray")
    run_id = config.run_id()
    created = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    store.open_run(run_id, asdict(config), created)
    done = store.finished(run_id)
    todo = deque(j for j in jobs if (j.task, j.split, j.index) not in done)
    if on_resume:
        on_resume(len(jobs) - len(todo))
    if not todo:
        return 0
    written = 0

    def write(rec: dict[str, Any]) -> None:
        nonlocal written
        store.write(run_id, rec)
        written += 1
        if on_record:
            on_record(rec)

    if backend == "ray":
        from wallbench.evaluation.ray_backend import run_with_ray

        run_with_ray(config, todo, write, workers)
        return written
    _run_local(config, todo, write, workers)
    return written


def _run_local(config: EvalConfig, todo: deque[Job], write: Callable[[dict[str, Any]], None], workers: int) -> None:
    ctx = multiprocessing.get_context("spawn")
    pool = [_Worker(ctx, config) for _ in range(max(1, min(workers, len(todo))))]
    for w in pool:
        w.give(todo.popleft() if todo else None)
    try:
        while any(w.job is not None for w in pool):
            busy = [w for w in pool if w.job is not None]
            wait([w.conn for w in busy] + [w.process.sentinel for w in busy])
            for i, w in enumerate(pool):
                if w.job is None:
                    continue
                message = None
                try:
                    if w.conn.poll():
                        message = w.conn.recv()
                except (EOFError, OSError):
                    message = None
                if message is None and w.process.is_alive():
                    continue  # still working
                if message is not None and message[0] == "fatal":
                    raise RuntimeError(message[1])
                write(message[1] if message is not None else crashed_record(config, w.job, w.process.exitcode))
                if message is None or message[2]:  # died, or left after a timeout: replace it
                    w.process.join(timeout=10)
                    pool[i] = w = _Worker(ctx, config)
                w.give(todo.popleft() if todo else None)
    finally:
        for w in pool:
            w.stop()


def crashed_record(config: EvalConfig, job: Job, exitcode: int | None) -> dict[str, Any]:
    """The record of an episode whose worker died under it (a segfault, an abort in native code)."""
    return {
        "task": job.task,
        "split": job.split,
        "episode_index": job.index,
        "seed": job.seed,
        "policy": config.policy,
        "policy_hash": config.policy_hash,
        "obs_mode": config.obs_mode,
        "privileged": is_privileged(config.policy, config.obs_mode),
        "asset_hash": "",
        "progress": 0.0,
        "success": False,
        "steps": 0,
        "wall_s": 0.0,
        "failure": f"worker died (exit code {exitcode}) during the episode",
    }


def jobs_for(
    tasks: Sequence[str],
    splits: Sequence[str],
    episodes: int,
    video_dir: str | None = None,
    videos: int = 0,
    rerun_dir: str | None = None,
    capture_dir: str | None = None,
) -> list[Job]:
    """Episodes ``0..episodes-1`` of every task and split. The first ``videos`` of each (all, if
    negative) are recorded into ``video_dir`` (mp4) and ``rerun_dir`` (``.rrd``); with
    ``capture_dir``, every episode is staged there for a LeRobot dataset."""

    def recorded(folder: str | None, t: str, s: str, i: int, suffix: str) -> str | None:
        if folder is None or not (videos < 0 or i < videos):
            return None
        return str(Path(folder) / f"{t}_{s}_{i:04d}{suffix}")

    return [
        Job(
            t,
            s,
            i,
            video=recorded(video_dir, t, s, i, ".mp4"),
            rerun=recorded(rerun_dir, t, s, i, ".rrd"),
            capture=str(Path(capture_dir) / f"{t}_{s}_{i:04d}") if capture_dir is not None else None,
        )
        for t in tasks
        for s in splits
        for i in range(episodes)
    ]
