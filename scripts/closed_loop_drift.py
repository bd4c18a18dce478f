"""How far a baseline's hands drift from the demonstrations when it acts in closed loop from the
demonstrations' own initial states (their train-stream seeds), step by step.

    python scripts/closed_loop_drift.py --policy baseline:runs/dp-cpu-PickPlaceCup \
        --data data/demos-cpu --task PickPlaceCup --episodes 3 --steps 60

For each of the first ``--episodes`` demonstrations of ``--task`` in the dataset: reset the env
to the demonstration's seed, let the policy act for ``--steps`` control steps, and compare the
hand position targets it commands with the demonstration's at the same step (m, robot frame),
for the hand that moves more in the demonstration, every 6 steps; and the policy's gripper
commands (0 closed ... 1 open). A policy that fits the demonstrations but drifts here suffers
compounding error, not a data or pipeline fault (``wallbench sample-error`` measures the fit).

``--swap-at N`` says which input makes the drift: it builds the policy's observation history
twice up to step N, once executing the demonstration's actions (teacher-forced) and once the
policy's own (closed loop), and samples the chunk at step N from the four combinations of
images and state; each prints the hand's distance from the demonstration's target at step N.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

LEFT, RIGHT = slice(0, 3), slice(7, 10)
GRIPPERS = [6, 13]


def demonstrations(root: Path, task: str, count: int) -> list[tuple[int, np.ndarray]]:
    """``(seed, actions (T, 20))`` of the first ``count`` demonstrations of ``task``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    episodes = pa.concat_tables([pq.read_table(p) for p in sorted((root / "meta" / "episodes").glob("*/*.parquet"))])
    rows = [r for r in episodes.to_pylist() if r["wallbench/task"] == task][:count]
    if not rows:
        raise SystemExit(f"{root} has no demonstrations of {task}")
    data = pa.concat_tables(
        [pq.read_table(p, columns=["index", "action"]) for p in sorted((root / "data").glob("*/*.parquet"))]
    )
    index = data.column("index").to_numpy()
    actions = np.stack(data.column("action").to_numpy(zero_copy_only=False))[np.argsort(index)]
    return [
        (int(r["wallbench/seed"]), actions[r["dataset_from_index"] : r["dataset_to_index"]].astype(np.float64))
        for r in rows
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", required=True, help="a policy spec, e.g. baseline:runs/dp-cpu-PickPlaceCup")
    parser.add_argument("--data", required=True, type=Path, help="the LeRobotDataset the policy was trained on")
    parser.add_argument("--task", required=True)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--image-size", type=int, default=84)
    parser.add_argument("--swap-at", type=int, default=0, help="swap images and state between two histories at step N")
    args = parser.parse_args()

    import gymnasium as gym

    import wallbench  # noqa: F401 - registers the tasks
    from wallbench.engine.spec import load_task
    from wallbench.evaluation.policies import instantiate

    policy = instantiate(args.policy)
    env = gym.make(load_task(args.task).gym_id, image_size=args.image_size)
    if args.swap_at:
        for seed, demo in demonstrations(args.data, args.task, args.episodes):
            swap(policy, env, args.task, seed, demo, args.swap_at)
        env.close()
        return
    for seed, demo in demonstrations(args.data, args.task, args.episodes):
        obs, _ = env.reset(seed=seed)
        policy.reset({"task": args.task, "seed": seed, "control_mode": "ee_pose", "action_dim": 20})
        commanded = []
        for _ in range(min(args.steps, len(demo))):
            action = np.asarray(policy.act(obs), np.float64)[0]
            commanded.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        commanded = np.stack(commanded)
        steps = len(commanded)
        hand = max((LEFT, RIGHT), key=lambda s: np.ptp(demo[:steps, s], axis=0).max())
        error = np.linalg.norm(commanded[:, hand] - demo[:steps, hand], axis=1)
        every = range(0, steps, 6)
        print(f"seed {seed}, {'left' if hand == LEFT else 'right'} hand, steps {list(every)}")
        print("  off the demonstration (cm):", " ".join(f"{100 * error[t]:.1f}" for t in every))
        print(
            "  policy grippers:",
            " ".join(f"{commanded[t, GRIPPERS[0]]:.2f}/{commanded[t, GRIPPERS[1]]:.2f}" for t in every),
        )
    env.close()


def swap(policy, env, task: str, seed: int, demo: np.ndarray, at: int) -> None:
    """The chunk at step ``at`` from teacher-forced (tf) or closed-loop (cl) images and state."""
    import torch

    from wallbench.baselines.data import ee_from_model

    histories = {}
    for mode in ("tf", "cl"):
        obs, _ = env.reset(seed=seed)
        policy.reset({"task": task, "seed": seed, "control_mode": "ee_pose", "action_dim": 20})
        for t in range(at):
            action = np.asarray(policy.act(obs), np.float64)[0]
            obs, *_ = env.step(demo[t] if mode == "tf" else action)
        policy.history.append(policy._frame(obs))
        histories[mode] = list(policy.history)

    def first_target(images_from: str, state_from: str) -> float:
        images = {
            c: torch.from_numpy(np.stack([f["images"][c] for f in histories[images_from]])[None])
            for c in policy.card.observation.cameras
        }
        state = torch.from_numpy(np.stack([f["state"] for f in histories[state_from]])[None])
        chunk = policy.model.sample(images, state, torch.Generator().manual_seed(0))[0].numpy()
        action = ee_from_model(policy.normalizers["action"].unnormalize(chunk))[0]
        return max(np.linalg.norm(action[s] - demo[at, s]) for s in (LEFT, RIGHT))

    rows = [(i, s, first_target(i, s)) for i, s in (("tf", "tf"), ("cl", "cl"), ("cl", "tf"), ("tf", "cl"))]
    print(f"seed {seed}, step {at}: " + " | ".join(f"images {i}, state {s}: {100 * e:.1f} cm" for i, s, e in rows))


if __name__ == "__main__":
    main()
