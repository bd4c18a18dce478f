"""A trained baseline checkpoint as a policy (``--policy baseline:PATH[?device=cuda]``).

The policy keeps the last ``observation.horizon`` observations and a queue of actions: when the
queue is empty it samples a chunk of ``action.horizon`` actions from the latest observations and
queues the first ``action.steps``; each ``act()`` returns the next queued action (one step), so
the observation history holds consecutive control steps, as in training. Evaluate it with the
default ``--replan 1``. ``reset()`` clears the history and the queue. A language-reading model
(``pi0``, ``wallx``) gets the episode's instruction and, under the Subtask paradigm, the given
subtask; ``wallx`` with Uni-CoT writes its own, which is this policy's :attr:`subtask`. Actions are absolute
``ee_pose`` (20 numbers); the model's 6D rotations are mapped back to roll-pitch-yaw.
"""

from __future__ import annotations

import collections
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

import numpy as np

from wallbench.errors import ConfigError

PREFIX = "baseline:"


MODES = ("cot", "flat")


@dataclass(frozen=True)
class BaselineSpec:
    path: Path
    device: str
    mode: str | None = None
    """``wallx``: ``cot`` writes the subtask before acting, ``flat`` acts directly (default: the card's)."""


def parse_spec(spec: str) -> BaselineSpec:
    """``baseline:PATH[?device=cpu|cuda][&mode=cot|flat]``; PATH is a training folder (its newest
    checkpoint) or a checkpoint folder; ``mode`` picks a Uni-CoT model's path (``wallx``)."""
    from wallbench.baselines.checkpoint import resolve_checkpoint

    body = spec.removeprefix(PREFIX)
    path, _, query = body.partition("?")
    params = {k: v[-1] for k, v in parse_qs(query, keep_blank_values=True).items()}
    unknown = sorted(set(params) - {"device", "mode"})
    if unknown:
        raise ConfigError(f"policy {spec!r}: unknown option {unknown[0]!r}; options: device, mode")
    mode = params.get("mode")
    if mode is not None and mode not in MODES:
        raise ConfigError(f"policy {spec!r}: mode {mode!r}; modes: {', '.join(MODES)} (wallx's Uni-CoT paths)")
    device = params.get("device", "cpu")
    if device not in ("cpu", "cuda") and not device.startswith("cuda:"):
        raise ConfigError(f"policy {spec!r}: device {device!r}; devices: cpu, cuda, cuda:N")
    if not path:
        raise ConfigError(f"policy {spec!r}: no path; write baseline:PATH (a wallbench train output folder)")
    return BaselineSpec(resolve_checkpoint(path), device, mode)


class BaselinePolicy:
    """A checkpoint of a baseline trained by ``wallbench train``."""

    control_mode = "ee_pose"
    obs_mode = "rgb"

    def __init__(self, spec: str) -> None:
        import torch

        from wallbench.baselines.train import load_policy_model, normalizers_of

        self._torch = torch
        self.spec = parse_spec(spec)
        self.model, self.card, self.config = load_policy_model(self.spec.path, self.spec.device)
        self.normalizers = normalizers_of(self.config)
        self.history: collections.deque[Mapping[str, Any]] = collections.deque(maxlen=self.card.observation.horizon)
        self.queue: collections.deque[np.ndarray] = collections.deque()
        self.generator = torch.Generator().manual_seed(0)
        self.reads_language = bool(getattr(self.model, "reads_language", False))
        if self.spec.mode is not None:
            if not hasattr(self.model, "write_subtask"):
                raise ConfigError(
                    f"{self.spec.path}: mode={self.spec.mode} is for Uni-CoT models (wallx); this is {self.card.id}"
                )
            if self.spec.mode == "cot" and not self.model.cot:
                raise ConfigError(f"{self.spec.path}: mode=cot, but this model was trained without Uni-CoT (model.cot)")
            self.model.inference = self.spec.mode
        self.instruction = ""
        self.subtask: str | None = None
        """The subtask the model wrote for its latest chunk (``wallx`` with Uni-CoT), else None."""
        self.thought: str | None = None
        """The chain of thought it wrote with it (``wallx`` trained on thoughts), else None."""

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        if episode_info.get("control_mode", "ee_pose") != "ee_pose":
            raise ConfigError(
                f"{self.spec.path} acts in ee_pose; this run's control mode is {episode_info['control_mode']}"
            )
        self.history.clear()
        self.queue.clear()
        self.instruction = str(episode_info.get("instruction", ""))
        self.subtask = self.thought = None
        self.generator.manual_seed(int(episode_info.get("seed", 0)))  # the same episode samples the same actions

    def _frame(self, observation: Mapping[str, Any]) -> dict[str, Any]:
        from wallbench.baselines.data import resize_frame, state_to_model

        size = self.card.observation.image_size
        images = observation.get("images", {})
        frame: dict[str, Any] = {"images": {}}
        for camera in self.card.observation.cameras:
            if camera not in images:
                raise ConfigError(
                    f"{self.spec.path} needs camera {camera!r}; "
                    f"this run renders {', '.join(images) or 'none'} (--cameras)"
                )
            frame["images"][camera] = resize_frame(np.asarray(images[camera], np.uint8), size)
        keys = self.card.observation.state
        if keys:
            frame["state"] = self.normalizers["state"].normalize(state_to_model(observation, keys))
        else:
            frame["state"] = np.zeros(0, np.float32)
        return frame

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        from wallbench.baselines.data import ee_from_model

        torch = self._torch
        self.history.append(self._frame(observation))
        if not self.queue:
            frames = list(self.history)
            frames = [frames[0]] * (self.card.observation.horizon - len(frames)) + frames  # pad at an episode's start
            device = self.spec.device
            images = {
                c: torch.from_numpy(np.stack([f["images"][c] for f in frames])[None]).to(device)
                for c in self.card.observation.cameras
            }
            state = torch.from_numpy(np.stack([f["state"] for f in frames])[None]).to(device)
            if self.reads_language:
                given = observation.get("subtask")  # the Subtask paradigm's (--instructions oracle / llm)
                chunk_t = self.model.sample(
                    images, state, self.generator, instruction=self.instruction, subtask=str(given) if given else None
                )
                self.subtask = getattr(self.model, "generated_subtask", None)
                self.thought = getattr(self.model, "generated_thought", None)
            else:
                chunk_t = self.model.sample(images, state, self.generator)
            chunk = chunk_t[0].cpu().numpy()
            actions = ee_from_model(self.normalizers["action"].unnormalize(chunk))
            self.queue.extend(actions[: self.card.action.steps])  # the chunk starts at the latest observation
        return self.queue.popleft()[None, :]
