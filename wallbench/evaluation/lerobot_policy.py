"""LeRobot checkpoint folders behind the policy protocol: ``lerobot:PATH[?control=&map=&device=]``.

``PATH`` is a folder as LeRobot saves a trained policy (``config.json``, ``model.safetensors``,
``policy_preprocessor.json`` / ``policy_postprocessor.json`` and their state files): Diffusion
Policy, ACT, pi0, pi0.5, SmolVLA, WALL-OSS (``wall_x``) and the other types LeRobot knows. Each
``act()`` builds LeRobot's batch from the wallbench observation, runs the checkpoint's own
pre-processor, ``select_action`` (which keeps the policy's action queue and observation history)
and post-processor; ``reset()`` calls the policy's ``reset()`` at every episode.

Observation mapping (the checkpoint's ``input_features`` say what it wants):

* ``observation.images.<camera>``: that camera's image, channels first, float in [0, 1], resized
  to the feature's size if the run renders another; ``map=face_view:observation.images.top,...``
  names other keys;
* ``observation.state``: 42 numbers, the measured ``ee_pose`` then ``joint_pos`` layouts (what
  ``wallbench demos export`` writes), or 20 (``ee_pose`` only) or 22 (``joint_pos`` only);
* ``task``: the subtask when the instruction paradigm gives one (``oracle``, ``llm``), else the
  task instruction.

``control=`` is the control mode the actions are in (default ``ee_pose``, that of the exported
demonstrations); ``device=`` defaults to ``cuda`` when available, else ``cpu``. Needs the
``lerobot`` package (``pip install 'wallbench[lerobot]'``, which brings LeRobot's own pins).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

import numpy as np

from wallbench.errors import ConfigError
from wallbench.evaluation.policies import map_entries

PREFIX = "lerobot:"
IMAGE_PREFIX = "observation.images."
STATE_SOURCES = {42: ("proprio_ee", "proprio_joint"), 20: ("proprio_ee",), 22: ("proprio_joint",)}
"""``observation.state`` size -> the wallbench observation entries it is made of, in order."""


@dataclass(frozen=True)
class LeRobotSpec:
    path: Path
    control_mode: str = "ee_pose"
    device: str = ""
    camera_of: dict[str, str] = field(default_factory=dict)
    """Image feature key -> wallbench camera, for keys that are not ``observation.images.<camera>``."""


def parse_spec(spec: str) -> LeRobotSpec:
    if not spec.startswith(PREFIX):
        raise ConfigError(f"policy {spec!r}: a LeRobot checkpoint spec is 'lerobot:PATH[?control=&map=&device=]'")
    body = spec[len(PREFIX) :]
    path_text, _, query = body.partition("?")
    params = parse_qs(query, keep_blank_values=False)
    unknown = sorted(set(params) - {"control", "map", "device"})
    if unknown:
        raise ConfigError(f"policy {spec!r}: unknown parameter {unknown[0]!r}; parameters: control, map, device")
    camera_of = {key: camera for camera, key in map_entries(spec, params.get("map", []), "CAMERA:FEATURE_KEY")}
    path = Path(path_text).expanduser()
    if not (path / "config.json").is_file():
        raise ConfigError(f"policy {spec!r}: {path} is not a LeRobot checkpoint folder (no config.json)")
    return LeRobotSpec(path, params.get("control", ["ee_pose"])[0], params.get("device", [""])[0], camera_of)


def checkpoint_hash(path: Path) -> str:
    """SHA-256 over the checkpoint's files (names and contents), so a record names its weights."""
    digest = hashlib.sha256()
    for file in sorted(p for p in path.rglob("*") if p.is_file()):
        digest.update(str(file.relative_to(path)).encode())
        with file.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def _import_lerobot():
    try:
        import torch
        from lerobot.configs.policies import PreTrainedConfig
        from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    except ImportError as exc:
        raise ConfigError(
            f"LeRobot checkpoints need the lerobot package ({exc}); install it with pip install 'wallbench[lerobot]'"
        ) from None
    return torch, PreTrainedConfig, get_policy_class, make_pre_post_processors


class LeRobotPolicy:
    """A LeRobot checkpoint folder as a wallbench policy (see the module docstring)."""

    obs_mode = "rgb"

    def __init__(self, spec: str) -> None:
        torch, PreTrainedConfig, get_policy_class, make_pre_post_processors = _import_lerobot()
        self._torch = torch
        self.spec = parse_spec(spec)
        self.control_mode = self.spec.control_mode
        device = self.spec.device or ("cuda" if torch.cuda.is_available() else "cpu")
        config = PreTrainedConfig.from_pretrained(self.spec.path)
        config.device = device
        self.config = config
        self.policy = get_policy_class(config.type).from_pretrained(self.spec.path, config=config)
        self.policy.eval()
        self.preprocess, self.postprocess = make_pre_post_processors(
            config, pretrained_path=str(self.spec.path), preprocessor_overrides={"device_processor": {"device": device}}
        )
        self.device = device
        self.images: dict[str, tuple[str, tuple[int, int]]] = {}
        """Feature key -> (wallbench camera, (height, width) the policy wants)."""
        self.state: tuple[str, tuple[str, ...]] | None = None
        """(feature key, the wallbench observation entries it is made of), if the policy takes a state."""
        for key, feature in config.input_features.items():
            kind = getattr(feature.type, "value", str(feature.type))
            if kind == "VISUAL":
                camera = self.spec.camera_of.get(key) or (
                    key[len(IMAGE_PREFIX) :] if key.startswith(IMAGE_PREFIX) else ""
                )
                if not camera:
                    raise ConfigError(
                        f"policy {spec!r}: image input {key!r} has no camera; name one with map=CAMERA:KEY"
                    )
                self.images[key] = (camera, (int(feature.shape[-2]), int(feature.shape[-1])))
            elif kind == "STATE":
                size = int(feature.shape[0])
                if size not in STATE_SOURCES:
                    raise ConfigError(
                        f"policy {spec!r}: {key} has {size} numbers; wallbench gives 42 (ee_pose then joint_pos), "
                        "20 (ee_pose) or 22 (joint_pos)"
                    )
                self.state = (key, STATE_SOURCES[size])
            else:
                raise ConfigError(f"policy {spec!r}: input {key!r} of type {kind} has no wallbench source")
        self.action_dim = int(config.output_features["action"].shape[0])

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        if int(episode_info["action_dim"]) != self.action_dim:
            raise ConfigError(
                f"checkpoint {self.spec.path} outputs {self.action_dim} numbers per action; the "
                f"{episode_info['control_mode']} control mode takes {episode_info['action_dim']} (set control=)"
            )
        self.policy.reset()

    def batch(self, observation: Mapping[str, Any]) -> dict[str, Any]:
        """LeRobot's batch (batch size 1) for a wallbench observation, before the pre-processor."""
        torch = self._torch
        out: dict[str, Any] = {}
        images = observation.get("images", {})
        for key, (camera, (h, w)) in self.images.items():
            if camera not in images:
                raise ConfigError(
                    f"checkpoint input {key!r} wants camera {camera!r}; this run renders {', '.join(images) or 'none'}"
                    " (name another with map=CAMERA:KEY)"
                )
            image = torch.from_numpy(np.ascontiguousarray(images[camera])).permute(2, 0, 1)
            image = image.unsqueeze(0).to(torch.float32) / 255.0
            if image.shape[-2:] != (h, w):
                image = torch.nn.functional.interpolate(image, size=(h, w), mode="bilinear", antialias=True)
            out[key] = image
        if self.state is not None:
            key, sources = self.state
            state = np.concatenate([np.asarray(observation[name], np.float32) for name in sources])
            out[key] = torch.from_numpy(state).unsqueeze(0)
        out["task"] = [str(observation.get("subtask") or observation["instruction"])]
        return out

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        torch = self._torch
        batch = self.preprocess(self.batch(observation))
        with torch.inference_mode():
            action = self.policy.select_action(batch)
        action = self.postprocess(action)
        return action.to("cpu").to(torch.float64).numpy().reshape(1, -1)
