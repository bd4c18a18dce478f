"""How closely a checkpoint reproduces the demonstrations: sampled action chunks against the
demonstrated ones on windows of a dataset (``wallbench sample-error``).

Cheaper and steadier than rollouts for comparing training settings: it needs no simulator, and
the same seed draws the same windows and the same noise. Reported per chunk step, averaged over
windows: the normalised mean squared error, the arms' position error (m, robot frame) and the
grippers' opening error (0..1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from wallbench.baselines.data import DemoDataset, ee_from_model
from wallbench.baselines.train import load_policy_model, normalizers_of

ARM_POSITIONS = (slice(0, 3), slice(7, 10))
GRIPPERS = (6, 13)


@dataclass(frozen=True)
class SampleError:
    windows: int
    method: str
    steps: int
    mse: float
    """Normalised mean squared error over the chunk (model space)."""
    position_m: float
    """Mean distance between sampled and demonstrated hand positions, both arms (m)."""
    gripper: float
    """Mean absolute gripper-opening error (0..1)."""
    first_step_position_m: float
    """The same distance for the chunk's first action only."""


def sample_error(
    checkpoint: Path,
    data: str | Path,
    tasks: Sequence[str] | None = None,
    windows: int = 256,
    seed: int = 0,
    method: str | None = None,
    steps: int | None = None,
    batch: int = 64,
) -> SampleError:
    """Sample ``windows`` random windows of the checkpoint's tasks (or ``tasks``) in ``data``."""
    model, card, config = load_policy_model(checkpoint)
    dataset = DemoDataset.for_card(card, data, list(tasks or config["tasks"]), all_episodes=True)
    dataset.normalizers = normalizers_of(config)  # the checkpoint's statistics, not this dataset's
    rng = np.random.default_rng(seed)
    generator = torch.Generator().manual_seed(seed)
    sq, pos, grip, first = [], [], [], []
    done = 0
    while done < windows:
        n = min(batch, windows - done)
        b = dataset.batch(rng, n)
        state = torch.from_numpy(b["state"])
        if getattr(model, "reads_language", False):  # frozen features from the cache; each row its instruction
            pred = np.zeros_like(b["action"])
            for task in np.unique(b["task_index"]):
                rows = np.flatnonzero(b["task_index"] == task)
                features = {"features": {c: torch.from_numpy(v[rows]) for c, v in b["features"].items()}}
                instruction = dataset.instructions[int(task)]
                pred[rows] = model.sample(
                    features, state[rows], generator, instruction=instruction, steps=steps
                ).numpy()
        else:
            images = {c: torch.from_numpy(v) for c, v in b["images"].items()}
            pred = model.sample(images, state, generator, method, steps).numpy()
        sq.append(((pred - b["action"]) ** 2).mean(axis=(1, 2)))
        action_norm = dataset.normalizers["action"]
        p = ee_from_model(action_norm.unnormalize(pred))
        t = ee_from_model(action_norm.unnormalize(b["action"]))
        dist = np.mean([np.linalg.norm(p[..., s] - t[..., s], axis=-1) for s in ARM_POSITIONS], axis=0)
        pos.append(dist.mean(axis=1))
        first.append(dist[:, 0])
        grip.append(np.mean([np.abs(p[..., g] - t[..., g]) for g in GRIPPERS], axis=0).mean(axis=1))
        done += n
    if getattr(model, "reads_language", False):
        mode = getattr(model, "inference", None)  # wallx: the Uni-CoT path
        method, steps = f"flow, {mode}" if mode else "flow", steps or model.flow_steps
    else:
        steps = steps or (
            model.inference_steps if (method or model.inference) == "ddim" else model.schedule.train_steps
        )
        method = method or model.inference
    return SampleError(
        windows,
        method,
        steps,
        float(np.concatenate(sq).mean()),
        float(np.concatenate(pos).mean()),
        float(np.concatenate(grip).mean()),
        float(np.concatenate(first).mean()),
    )
