"""Golden trajectory checksums: a hash of the state trajectory of a fixed seed and a fixed action
sequence, per task and split. Any change of physics, assets or sampling that alters episodes
changes it; the test suite compares against ``tests/golden/trajectories.json`` (regenerate with
``wallbench golden --write tests/golden/trajectories.json`` and bump the task's version)."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np

from wallbench.env import WallbenchEnv

STEPS = 60
SEED = 0
DECIMALS = 6


def fixed_actions(env: WallbenchEnv, steps: int = STEPS) -> np.ndarray:
    """A smooth, deterministic ``joint_pos`` action sequence around the home posture.

    Built from the embodiment's rest pose and sine waves only, so it never depends on the episode.
    """
    emap = env.sim.embodiment.map
    lay = env.controller.layout
    actions = np.zeros((steps, lay.size))
    for t in range(steps):
        a = np.zeros(lay.size)
        for k, side in enumerate(("left", "right")):
            rest = np.asarray(emap.arms[side].rest_pose)
            phase = np.arange(rest.size) * 0.7 + k
            a[lay.field(f"{side}_arm").slice] = rest + 0.3 * np.sin(2 * math.pi * t / 40 + phase)
            a[lay.field(f"{side}_gripper").start] = 1.0 if (t // 15) % 2 == 0 else 0.0
        a[lay.field("head").slice] = (0.2 * math.sin(t / 10), emap.home_head[1])
        a[lay.field("torso").start] = emap.home_torso + 0.05 * math.sin(t / 12)
        x, y, yaw = env.spec_task.scene.robot_start
        a[lay.field("base").slice] = (x + 0.03 * math.sin(t / 15), y, yaw + 0.05 * math.sin(t / 20))
        actions[t] = a
    return actions


def trajectory_checksum(task: str, split: str, seed: int = SEED, steps: int = STEPS) -> str:
    env = WallbenchEnv(task, split=split, obs_mode="state", control_mode="joint_pos")
    env.reset(seed=seed)
    # The sampled initial state; optional fields left empty are skipped, so that adding one to the
    # Episode record does not change the checksum of tasks that do not use it.
    episode = {k: v for k, v in env.episode.to_json().items() if v not in ({}, [], None, "")}
    digest = hashlib.sha256(json.dumps(episode, sort_keys=True).encode())
    for action in fixed_actions(env, steps):
        env.step(action)
        digest.update((np.round(env.sim.data.qpos, DECIMALS) + 0.0).tobytes())  # + 0.0 folds -0.0 into 0.0
    env.close()
    return digest.hexdigest()


def compute_all(tasks: list[str]) -> dict[str, str]:
    from wallbench.engine.spec import load_task

    out = {}
    for task in tasks:
        spec = load_task(task)
        for split in ("id", "ood"):
            out[f"{spec.id}-v{spec.version}/{split}"] = trajectory_checksum(task, split)
    return out
