"""Speed benchmark: env.step versus the raw physics it runs, reset time, rendered steps.

    wallbench bench                # all tasks, one core, fast render preset

Per task: ``env.step``/s in ``joint_pos`` control with state observations (a ``gym.make`` env,
wrappers included); ``mj_step`` throughput of the same model and data with the same substeps,
expressed as control steps/s; their ratio (the harness's overhead); median reset time;
``env.step``/s in ``ee_pose`` control holding still and over a whole expert episode (objects in
hand and in contact); and ``env.step``/s with three 224x224 cameras rendered. Timed blocks of
env and raw physics alternate (``reps`` pairs of ``steps`` steps, 15 of 200 by default) so that
drift in the machine's speed affects both alike; the overhead is the median of the per-pair
ratios, the rates are medians too.
"""

from __future__ import annotations

import os
import statistics
import time
from typing import Any

import numpy as np

CAMERAS = ("face_view", "left_wrist_view", "right_wrist_view")


def pin_to_one_core() -> int:
    """Run this process (and Mesa's llvmpipe rasteriser) on a single core; returns the core."""
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    os.environ["LP_NUM_THREADS"] = "1"
    return core


def _timed(fn, n: int) -> float:
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return time.perf_counter() - start


def bench_task(
    task: str, steps: int = 200, reps: int = 15, render_steps: int = 150, preset: str = "fast", image_size: int = 224
) -> dict[str, Any]:
    import gymnasium as gym
    import mujoco

    import wallbench  # noqa: F401  (registration)
    from wallbench.engine.spec import load_task

    gym_id = load_task(task).gym_id
    start = time.perf_counter()  # the task's first make in this process builds and compiles its scene
    env = gym.make(gym_id, obs_mode="state", control_mode="joint_pos")
    first_make_s = time.perf_counter() - start
    obs, _ = env.reset(seed=0)
    hold = obs["proprio_joint"].copy()
    base = env.unwrapped
    model, data, substeps = base.sim.model, base.sim.data, base.sim.substeps
    for _ in range(50):
        env.step(hold)

    def env_step() -> None:
        env.step(hold)

    def raw_step() -> None:
        mujoco.mj_step(model, data, nstep=substeps)

    env_rates, raw_rates = [], []
    for _ in range(reps):
        env_rates.append(steps / _timed(env_step, steps))
        raw_rates.append(steps / _timed(raw_step, steps))
    ratios = [r / e for e, r in zip(env_rates, raw_rates)]

    reset_ms = []
    for seed in range(1, 21):
        start = time.perf_counter()
        env.reset(seed=seed)
        reset_ms.append(1e3 * (time.perf_counter() - start))

    ee_env = gym.make(gym_id, obs_mode="state", control_mode="ee_pose")
    obs, _ = ee_env.reset(seed=0)
    ee_hold = obs["proprio_ee"].copy()
    ee_rate = steps / _timed(lambda: ee_env.step(ee_hold), steps)

    manipulation_rate = _manipulation_rate(gym.make(gym_id, obs_mode="state", control_mode="ee_pose"), task)

    rgb = gym.make(
        gym_id, obs_mode="rgb", control_mode="joint_pos", cameras=CAMERAS, image_size=image_size, render_preset=preset
    )
    obs, _ = rgb.reset(seed=0)
    rgb_hold = obs["proprio_joint"].copy()
    for _ in range(10):
        rgb.step(rgb_hold)
    render_rate = render_steps / _timed(lambda: rgb.step(rgb_hold), render_steps)
    for e in (env, ee_env, rgb):
        e.close()
    return {
        "task": task,
        "substeps": substeps,
        "env_steps_per_s": statistics.median(env_rates),
        "raw_steps_per_s": statistics.median(raw_rates),
        "raw_mj_steps_per_s": statistics.median(raw_rates) * substeps,
        "overhead_ratio": statistics.median(ratios),
        "reset_ms": statistics.median(reset_ms),
        "first_make_s": first_make_s,
        "ee_pose_steps_per_s": ee_rate,
        "manipulation_steps_per_s": manipulation_rate,
        "rendered_steps_per_s": render_rate,
        "render_preset": preset,
        "image_size": image_size,
        "cameras": len(CAMERAS),
    }


def _manipulation_rate(env, task: str) -> float:
    """``env.step``/s over one whole expert episode (first ID seed, ``ee_pose`` control): the rate
    while objects are carried, pushed and dropped, where contacts and awake bodies cost most. The
    expert's own planning time is not counted."""
    from wallbench.evaluation.rollout import run_episode
    from wallbench.seeding import episode_seed

    result = run_episode(env, "expert", episode_seed(task, "id", 0))
    env.close()
    return result.steps / result.env_step_s


def versions() -> dict[str, str]:
    import mujoco

    import wallbench

    return {"wallbench": wallbench.__version__, "mujoco": mujoco.__version__, "numpy": np.__version__}


def bench_transport(steps: int = 300, image_size: int = 224, port: int = 0) -> dict[str, Any]:
    """Per-step cost of the websocket policy adapter over an in-process call, on loopback: the same
    observation (three ``image_size``² cameras, proprioception, instruction) sent ``steps`` times to
    a ``wallbench serve-policy`` process serving an all-zero policy, against calling that policy
    directly. Returns medians (ms) and the observation's size."""
    import socket
    import subprocess
    import sys
    import urllib.request

    from wallbench.env import WallbenchEnv
    from wallbench.evaluation.websocket import WebsocketPolicy
    from wallbench.evaluation.wire import pack

    policy_spec = "wallbench.evaluation.reference:ZeroDeltaPolicy"
    if not port:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
    server = subprocess.Popen(
        [sys.executable, "-m", "wallbench.cli", "serve-policy", policy_spec, "--port", str(port)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        for _ in range(300):
            if server.poll() is not None:
                raise RuntimeError(f"the policy server exited (code {server.returncode}) before answering /healthz")
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1).close()
                break
            except OSError:
                time.sleep(0.1)
        else:
            raise RuntimeError(f"the policy server on port {port} did not answer /healthz within 30 s")
        env = WallbenchEnv("PickPlaceCup", obs_mode="rgb", control_mode="ee_delta", image_size=image_size)
        obs, _ = env.reset(seed=0)
        info = {"action_dim": 20, "instruction": obs["instruction"]}
        from wallbench.evaluation.reference import ZeroDeltaPolicy as ZeroPolicy

        local, remote = ZeroPolicy(), WebsocketPolicy(f"ws://127.0.0.1:{port}")
        local.reset(info)
        remote.reset(info)

        def per_call(policy, calls: int = steps) -> list[float]:
            times = []
            for _ in range(calls):
                t0 = time.perf_counter()
                policy.act(obs)
                times.append(time.perf_counter() - t0)
            return times

        per_call(remote, 10)  # warm up
        in_process = float(np.median(per_call(local))) * 1000
        over_ws = float(np.median(per_call(remote))) * 1000
        remote.close()
        env.close()
        return {
            "image_size": image_size,
            "cameras": 3,
            "frame_bytes": len(pack(obs)),
            "steps": steps,
            "in_process_ms": in_process,
            "websocket_ms": over_ws,
            "overhead_ms": over_ws - in_process,
        }
    finally:
        server.terminate()
        server.wait(timeout=10)
