"""Baseline checkpoints: ``safetensors`` weights and JSON, no pickles.

A training run's folder ``OUT`` holds ``checkpoints/step-NNNNNNN/`` folders, each with

* ``model.safetensors`` — the EMA weights (what the policy runs);
* ``config.json`` — the card as trained (preset applied), the normalisers, the dataset, the
  tasks and the step;
* ``train_state.safetensors`` + ``train_state.json`` — the raw weights, the optimiser's moments,
  the torch generator; the step, learning-rate schedule, optimiser hyper-parameters, the batch
  sampler's numpy state and the EMA's step: what ``--resume`` needs to continue bit for bit.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from wallbench.errors import ConfigError

CHECKPOINTS = "checkpoints"


def step_dir(out: Path, step: int) -> Path:
    return out / CHECKPOINTS / f"step-{step:07d}"


def latest(out: Path) -> Path | None:
    """The newest complete checkpoint folder of a run folder (None when there is none)."""
    done = [p for p in (out / CHECKPOINTS).glob("step-*") if (p / "config.json").is_file()]
    return max(done, key=lambda p: int(p.name.removeprefix("step-")), default=None)


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint folder, or a run folder (its newest checkpoint)."""
    path = Path(path)
    if (path / "config.json").is_file() and (path / "model.safetensors").is_file():
        return path
    found = latest(path) if path.is_dir() else None
    if found is None:
        raise ConfigError(
            f"{path} is neither a baseline checkpoint (config.json + model.safetensors) nor a training "
            "folder with one (checkpoints/step-*); train one with wallbench train"
        )
    return found


def save(
    out: Path,
    step: int,
    config: Mapping[str, Any],
    ema_weights: Mapping[str, torch.Tensor],
    train_tensors: Mapping[str, torch.Tensor],
    train_json: Mapping[str, Any],
) -> Path:
    """Write a checkpoint folder atomically (a temporary folder renamed into place)."""
    from safetensors.torch import save_file

    target = step_dir(out, step)
    tmp = target.with_name(target.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    save_file({k: v.detach().cpu().contiguous() for k, v in ema_weights.items()}, str(tmp / "model.safetensors"))
    save_file(
        {k: v.detach().cpu().contiguous() for k, v in train_tensors.items()}, str(tmp / "train_state.safetensors")
    )
    (tmp / "train_state.json").write_text(json.dumps(train_json))
    (tmp / "config.json").write_text(json.dumps({**config, "step": step}, indent=2))  # last: marks it complete
    shutil.rmtree(target, ignore_errors=True)
    os.replace(tmp, target)
    return target


def load_config(checkpoint: Path) -> dict[str, Any]:
    return json.loads((checkpoint / "config.json").read_text())


def load_weights(checkpoint: Path, name: str = "model.safetensors") -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    return load_file(str(checkpoint / name))


def load_train_state(checkpoint: Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    return load_weights(checkpoint, "train_state.safetensors"), json.loads(
        (checkpoint / "train_state.json").read_text()
    )


def folder_hash(checkpoint: Path) -> str:
    """SHA-256 over the checkpoint's policy files (weights and config), for run records."""
    import hashlib

    digest = hashlib.sha256()
    for name in ("config.json", "model.safetensors"):
        digest.update(name.encode())
        with open(checkpoint / name, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()
