"""The main job's first form: run a task's scripted expert and write an annotated video.

wallbench demo PickPlaceCup --split ood --seed 3 --video out.mp4
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from wallbench.embodiment.base import CANONICAL_CAMERAS
from wallbench.env import WallbenchEnv
from wallbench.evaluation.records import EpisodeRecord
from wallbench.evaluation.rollout import run_episode
from wallbench.sim.render import tile
from wallbench.video import VideoWriter, annotate

VIEWS: dict[str, tuple[str, ...]] = {"tiled": CANONICAL_CAMERAS, "face": ("face_view",), "overview": ("overview",)}


def run_demo(
    task: str,
    split: str = "id",
    seed: int = 0,
    video: str | Path | None = None,
    view: str = "tiled",
    image_size: int = 256,
    preset: str = "fast",
    ood_axes: Sequence[str] | None = None,
) -> EpisodeRecord:
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; views: {', '.join(VIEWS)}")
    cameras = VIEWS[view] if video else ()
    env = WallbenchEnv(
        task,
        split=split,
        ood_axes=ood_axes,
        obs_mode="rgb" if video else "state",
        control_mode="ee_pose",
        cameras=cameras,
        image_size=image_size,
        render_preset=preset,
    )
    writer = VideoWriter(video, fps=int(round(env.spec_task.control_hz))) if video else None

    def on_step(env: WallbenchEnv, obs, info, expert) -> None:
        if writer is None:
            return
        frame = tile([obs["images"][c] for c in cameras])
        lines = [
            f"{task} | split {split} | seed {seed} | step {info['step']} | progress {info['progress']:.2f}"
            + (" | SUCCESS" if info["success"] else ""),
            f"Instruction: {info['instruction']}",
            f"Subtask: {expert.subtask}",
        ]
        if expert.thought:
            lines.append(f"Thought: {expert.thought}")
        writer.add(annotate(frame, lines))

    try:
        return run_episode(env, "expert", seed, on_step=on_step)
    finally:
        if writer is not None:
            writer.close()
        env.close()
