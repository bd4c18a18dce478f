"""The episode loop: one policy, one episode, one :class:`~wallbench.evaluation.records.EpisodeRecord`.

Everything that runs episodes (``wallbench eval``, the expert check, demonstration export, the
demo, the speed benchmark, the tests) runs them here. The loop resets the env with the job's
seed, resets the policy with the episode's description, then asks the policy for action chunks
(:func:`~wallbench.evaluation.protocol.check_chunk`) and executes up to ``replan`` actions of each
until the task terminates, the step limit is reached or something fails:

* the policy raising, returning a bad chunk, or (under a worker's watch) missing its deadline,
  and the subtask planner failing, fail the episode: a record with that ``failure_kind``;
* a physics instability ends it with kind ``physics``;
* the env failing (it cannot be reset, a broken renderer, an error inside ``env.step``) is the
  harness's problem, not the policy's: :class:`~wallbench.errors.SetupError`, no record.

Policy calls go through a :class:`Watch`. Without one they are plain calls; a worker process
(:mod:`wallbench.evaluation.workers`) passes one that publishes when each call started and how far
the episode got, so that its supervisor can stop a call that holds the GIL or hangs in native
code.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
import traceback
from collections.abc import Callable, Sequence
from typing import Any, Protocol, TypeVar

from wallbench.errors import SetupError
from wallbench.evaluation.jobs import EvalConfig, Job
from wallbench.evaluation.planner import PlannerError
from wallbench.evaluation.policies import SIMULATOR_ACCESS, is_privileged
from wallbench.evaluation.protocol import MAX_SUBTASK_CHARS, PolicyFault, check_chunk
from wallbench.evaluation.recording import Recorders
from wallbench.evaluation.records import EpisodeRecord, Latency

T = TypeVar("T")

#: The ee_pose fields that action noise (:attr:`EvalConfig.action_noise_m`) perturbs.
ARM_POSITIONS = ("left_ee_pos", "right_ee_pos")
#: Step-to-step correlation of the action noise's offset (a time constant of 20 steps, 1 s at 20 Hz).
NOISE_CORRELATION = 0.95


class Watch(Protocol):
    """What the loop tells whoever supervises it."""

    def call(self, fn: Callable[[], T]) -> T:
        """Run one policy call (``reset`` or ``act``)."""
        ...

    def progressed(self, steps: int, progress: float) -> None:
        """The episode is at ``steps`` control steps with this rubric progress."""
        ...


class Unwatched:
    """Plain calls: no deadline (in-process runs)."""

    def call(self, fn: Callable[[], T]) -> T:
        return fn()

    def progressed(self, steps: int, progress: float) -> None:
        pass


def make_env(config: EvalConfig, task: str, split: str) -> Any:
    """The env a run's episodes of ``task``/``split`` use (the ``ood`` split varying the
    configuration's ``ood_axes``, all the task's if none); a failure is a :class:`SetupError`."""
    from wallbench.env import WallbenchEnv

    try:
        env = WallbenchEnv(
            task,
            split=split,
            ood_axes=config.ood_axes if split == "ood" and config.ood_axes else None,
            obs_mode=config.obs_mode,
            control_mode=config.control_mode,
            image_size=config.image_size,
            cameras=config.cameras,
        )
    except Exception as exc:  # noqa: BLE001 - the harness's problem: the run stops with the cause
        raise SetupError(f"the {task}/{split} environment cannot be created: {_one_line(exc)}") from exc
    expected = config.card_fingerprint(task)
    if expected is not None and env.spec_task.fingerprint != expected:
        raise SetupError(
            f"the {task} card changed since the run was configured ({env.spec_task.path}); run the command again "
            "to start the run of the new card"
        )
    return env


def _one_line(exc: BaseException) -> str:
    return traceback.format_exception_only(type(exc), exc)[-1].strip()


def _cut(text: Any) -> tuple[str, bool]:
    text = str(text)
    if len(text) > MAX_SUBTASK_CHARS:
        return text[:MAX_SUBTASK_CHARS], True
    return text, False


def _action_noise(base: Any, seed: int, sigma_m: float) -> Any:
    """``action -> executed action``: the identity, or (``sigma_m`` > 0, ``ee_pose``) the action
    with an offset on each arm's position target: a first-order autoregressive process (correlated
    over about a second, :data:`NOISE_CORRELATION` per 50 ms step) whose standard deviation is
    ``sigma_m`` metres, so the hands really leave the path (white noise at 20 Hz would be filtered
    away by the arm). Drawn from a generator of its own, seeded by the episode seed."""
    if not sigma_m:
        return lambda action: action
    import numpy as np

    layout = base.controller.layout
    rows = np.concatenate([np.arange(layout.field(f).start, layout.field(f).start + 3) for f in ARM_POSITIONS])
    rng = np.random.default_rng([seed, 0xDA27])
    offset = rng.normal(0.0, sigma_m, rows.shape[0])
    innovation = sigma_m * math.sqrt(1.0 - NOISE_CORRELATION**2)

    def perturb(action: Any) -> Any:
        nonlocal offset
        executed = np.array(action, dtype=np.float64, copy=True)
        executed[rows] += offset
        offset = NOISE_CORRELATION * offset + rng.normal(0.0, innovation, rows.shape[0])
        return executed.astype(np.asarray(action).dtype)

    return perturb


def run_episode(
    env: Any,
    policy: Any,
    job: Job,
    *,
    config: EvalConfig,
    watch: Watch | None = None,
    observers: Sequence[Any] = (),
    planner: Any = None,
    max_steps: int | None = None,
    lead_in: Any = None,
) -> EpisodeRecord:
    """Run one episode of ``policy`` in ``env`` (bare or ``gym.make``-wrapped) and record it.

    ``config`` says how (replanning, instruction paradigm, what to record as the policy);
    ``observers`` are recorders (:mod:`wallbench.evaluation.recording`) besides those the job asks
    for; ``planner`` is the llm paradigm's :class:`~wallbench.evaluation.planner.ChatPlanner`;
    ``max_steps`` cuts the episode shorter than the task's limit; ``lead_in`` is the policy that
    acts first, unrecorded (:attr:`EvalConfig.lead_in`; the record and the recorders count the
    steps after it, and ``max_steps`` in the episode description is what it leaves)."""
    import mujoco
    import numpy as np

    import wallbench

    watch = watch or Unwatched()
    base = env.unwrapped
    start = time.perf_counter()
    try:
        obs, info = env.reset(seed=job.seed)
    except Exception as exc:  # noqa: BLE001 - the harness's problem
        raise SetupError(f"the {job.task}/{job.split} environment cannot be reset: {_one_line(exc)}") from exc
    initial_state = hashlib.sha256(json.dumps(info["episode"], sort_keys=True).encode()).hexdigest()
    limit = min(max_steps or base.spec_task.max_episode_steps, base.spec_task.max_episode_steps)
    if config.policy in SIMULATOR_ACCESS:  # built-in references only: a user policy never gets the env
        policy.bind_env(env)  # right after the reset: a lead-in's expert rests its hands where they start
    lead_ended, lead_kind, lead_reason = False, None, None
    if lead_in is not None:
        obs, info, lead_steps, lead_ended, lead_kind, lead_reason = _run_lead_in(
            env, lead_in, job, config, watch, obs, info, limit
        )
        limit -= lead_steps
    episode_info = describe_episode(env, job, config, limit)
    if config.blind:  # a sealed round: the policy is told neither the seed nor whether the episode is OOD
        del episode_info["seed"], episode_info["split"]
    oracle = config.instructions == "oracle"
    if oracle:
        obs["subtask"] = info["subtask"]
    if planner is not None:
        planner.reset()
    recorders = Recorders(job, env, episode_info, observers)
    recorders.observe(0, obs, info)
    latencies: list[float] = []
    rubric_subtasks: list[tuple[int, str]] = []
    policy_subtasks: list[tuple[int, str]] = []
    policy_thoughts: list[tuple[int, str]] = []
    planned: list[tuple[int, str]] = []
    cut = 0
    kind: str | None = None
    reason: str | None = None
    steps, in_step = 0, 0.0
    perturb = _action_noise(base, job.seed, config.action_noise_m)
    try:
        done = lead_ended or lead_kind is not None  # the lead-in ended the task or failed: nothing to record
        kind, reason = lead_kind, lead_reason
        if not done:
            watch.call(lambda: policy.reset(episode_info))
        while not done and steps < limit:
            if planner is not None and (not planned or steps - planned[-1][0] >= config.plan_every):
                text = planner.plan(base.episode.instruction, obs)
                planned.append((steps, text))
                obs["subtask"] = text
            t0 = time.perf_counter()
            chunk = watch.call(lambda o=obs: policy.act(o))
            latencies.append(time.perf_counter() - t0)
            chunk = check_chunk(chunk, episode_info["action_dim"])
            for attribute, history, event in (
                ("subtask", policy_subtasks, recorders.policy_subtask),
                ("thought", policy_thoughts, recorders.policy_thought),
            ):
                own = getattr(policy, attribute, None)
                if not own:
                    continue
                own, was_cut = _cut(own)
                cut += was_cut
                if not history or history[-1][1] != own:
                    history.append((steps, own))
                    event(steps, own)
            for action in chunk[: config.replan]:
                if not rubric_subtasks or rubric_subtasks[-1][1] != info["subtask"]:
                    rubric_subtasks.append((steps, info["subtask"]))
                recorders.act(steps, action)
                t1 = time.perf_counter()
                obs, terminated, truncated, info = _step(env, perturb(action), job, steps)
                in_step += time.perf_counter() - t1
                steps += 1
                if oracle:
                    obs["subtask"] = info["subtask"]
                elif planner is not None:
                    obs["subtask"] = planned[-1][1]
                recorders.observe(steps, obs, info)
                watch.progressed(steps, float(info["progress"]))
                if info.get("physics_failure"):
                    kind, reason = "physics", str(info["physics_failure"])
                if terminated or truncated or steps >= limit:
                    done = True
                    break
    except SetupError:
        raise
    except PolicyFault as fault:
        kind, reason = fault.kind, fault.reason
    except PlannerError as exc:
        kind, reason = "planner", f"planner: {exc}"
    except Exception as exc:  # noqa: BLE001 - a policy's own error fails its episode, not the run
        kind, reason = "raised", f"raised: {_one_line(exc)}"
    record = EpisodeRecord(
        **identity(config, job, base.spec_task),
        progress=float(info["progress"]),
        success=bool(info["success"]) and kind is None,
        steps=steps,
        max_steps=limit,
        wall_s=time.perf_counter() - start,
        env_step_s=in_step,
        failure_kind=kind,
        failure=reason,
        instruction=base.episode.instruction,
        stages=tuple(info["stages"]),
        rubric_subtasks=tuple(rubric_subtasks),
        policy_subtasks=tuple(policy_subtasks),
        policy_subtasks_cut=cut,
        policy_thoughts=tuple(policy_thoughts),
        planned_subtasks=tuple(planned),
        first_touch=info.get("first_touch"),
        latency_ms=Latency.of(latencies),
        initial_state=initial_state,
        versions={"wallbench": wallbench.__version__, "mujoco": mujoco.__version__, "numpy": np.__version__},
    )
    recorders.close(record.to_json())
    if recorders.errors:
        record = dataclasses.replace(record, recording_errors=tuple(recorders.errors))
    return record


def _step(env: Any, action: Any, job: Job, steps: int, phase: str = "") -> tuple[Any, bool, bool, Any]:
    """``env.step`` of a checked action: (observation, terminated, truncated, info); the env
    failing is the harness's problem, a :class:`SetupError` that says at which (``phase``) step."""
    try:
        obs, _, terminated, truncated, info = env.step(action)
    except Exception as exc:  # noqa: BLE001 - checked actions: the env itself failed
        where = f"{job.task}/{job.split} environment failed at {phase}step {steps}"
        raise SetupError(f"the {where}: {_one_line(exc)}") from exc
    return obs, terminated, truncated, info


def describe_episode(env: Any, job: Job, config: EvalConfig, max_steps: int) -> dict[str, Any]:
    """The ``episode_info`` a policy's ``reset`` gets: the task, split, seed, instruction, control
    and observation modes, action size and the steps it has."""
    return {
        "task": job.task,
        "split": job.split,
        "seed": job.seed,
        "instruction": env.unwrapped.episode.instruction,
        "control_mode": config.control_mode,
        "obs_mode": config.obs_mode,
        "action_dim": int(env.action_space.shape[0]),
        "max_steps": max_steps,
    }


def _run_lead_in(
    env: Any, lead_in: Any, job: Job, config: EvalConfig, watch: Watch, obs: Any, info: Any, limit: int
) -> tuple[Any, Any, int, bool, str | None, str | None]:
    """Let ``lead_in`` act for the episode's lead-in length (:func:`lead_in_length`, at most
    ``limit`` - 1 steps, so that the recorded policy gets at least one), executing ``replan``
    actions of each chunk. Returns the last observation and info, the steps taken, whether the
    task ended during it, and the failure kind and reason where the lead-in faulted (None, None
    otherwise)."""
    from wallbench.evaluation.jobs import lead_in_length

    length = min(lead_in_length(job.seed, config.lead_in_steps), limit - 1)
    lead_info = describe_episode(env, job, config, limit)
    action_dim = lead_info["action_dim"]
    if config.lead_in in SIMULATOR_ACCESS:
        lead_in.bind_env(env)
    steps = 0
    try:
        watch.call(lambda: lead_in.reset(lead_info))
        while steps < length:
            chunk = check_chunk(watch.call(lambda o=obs: lead_in.act(o)), action_dim)
            for action in chunk[: config.replan]:
                obs, terminated, truncated, info = _step(env, action, job, steps, "lead-in ")
                steps += 1
                watch.progressed(steps, float(info["progress"]))
                if info.get("physics_failure"):
                    return obs, info, steps, True, "physics", f"lead-in: {info['physics_failure']}"
                if terminated or truncated:
                    return obs, info, steps, True, None, None
                if steps >= length:
                    break
    except SetupError:
        raise
    except PolicyFault as fault:
        return obs, info, steps, False, fault.kind, f"lead-in: {fault.reason}"
    except Exception as exc:  # noqa: BLE001 - the lead-in's own error fails the episode
        return obs, info, steps, False, "raised", f"lead-in raised: {_one_line(exc)}"
    return obs, info, steps, False, None, None


def identity(config: EvalConfig, job: Job, spec_task: Any) -> dict[str, Any]:
    """The fields of a record that say which episode of which run it is (however it ended)."""
    return {
        "task": job.task,
        "split": job.split,
        "episode_index": job.index,
        "seed": job.seed,
        "policy": config.policy,
        "policy_hash": config.policy_hash,
        "control_mode": config.control_mode,
        "obs_mode": config.obs_mode,
        "privileged": is_privileged(config.policy, config.obs_mode),
        "task_version": int(spec_task.version),
        "asset_hash": spec_task.fingerprint,
        "replan": config.replan,
        "instructions": config.instructions,
        "video": job.video,
        "rerun": job.rerun,
    }
