"""Policy specs: how ``--policy`` names a policy, and loading it in a worker.

=============================  ==========================================================
spec                           policy
=============================  ==========================================================
``expert``                     the task's scripted expert (privileged: reads the sim; an
                               upper bound and a protocol self-check), ``ee_pose`` control
``zero``                       all-zero ``ee_delta`` actions: holds still (a lower bound)
``package.module:Class``       an in-process class, constructed with no arguments
``path/to/file.py:Class``      the same, from a file
``ws://HOST:PORT[?map=...]``   an openpi-style websocket policy server (see
                               :mod:`wallbench.evaluation.websocket`)
``sb3:ALGO:model.zip``          a stable-baselines3 checkpoint, only with the trust flag (it
                               holds pickles; :mod:`wallbench.evaluation.sb3`)
``lerobot:PATH[?control=...]``  a LeRobot checkpoint folder: Diffusion Policy, ACT, pi0,
                               WALL-OSS, ... (:mod:`wallbench.evaluation.lerobot_policy`)
=============================  ==========================================================

A spec's *hash* identifies the code behind it (for in-process classes the SHA-256 of the
module's source file), so results record which policy produced them.

Only the built-in reference policies in :data:`SIMULATOR_ACCESS` are handed the live simulator
(the runner binds them to the env); no user policy ever is, whatever methods it has. A run is
*privileged* (:func:`is_privileged`, recorded in every episode and shown in every summary) when
its policy reads the simulator or asks for an observation mode with ``privileged`` state.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wallbench.errors import ConfigError

BUILTIN = {"expert": "ee_pose", "zero": "ee_delta"}
SIMULATOR_ACCESS = frozenset({"expert"})
"""Specs of the built-in policies that read the simulator itself (and only these are given it)."""


def is_privileged(spec: str, obs_mode: str) -> bool:
    """Whether a policy sees what a real robot could not: the simulator, or privileged state."""
    from wallbench.env import obs_mode_sees

    return spec in SIMULATOR_ACCESS or obs_mode_sees(obs_mode)[1]


@dataclass(frozen=True)
class PolicySpec:
    spec: str
    control_mode: str
    """What the env runs in for this policy: the policy's own ``control_mode`` if it has one."""
    obs_mode: str
    hash: str


class ExpertPolicy:
    """The task's scripted expert behind the protocol. Privileged: the runner binds it to the env
    (it is in :data:`SIMULATOR_ACCESS`)."""

    control_mode = "ee_pose"

    def __init__(self) -> None:
        self._expert: Any = None
        self._env: Any = None

    def bind_env(self, env: Any) -> None:
        self._env = env

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        from wallbench.tasks import hooks_for

        base = self._env.unwrapped
        self._expert = hooks_for(base.spec_task).expert(base)
        self._expert.reset()

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return self._expert.act()

    @property
    def subtask(self) -> str:
        return self._expert.subtask if self._expert is not None else ""


class ZeroPolicy:
    """All-zero ``ee_delta`` actions (hold still)."""

    control_mode = "ee_delta"

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        self._dim = int(episode_info["action_dim"])

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        return np.zeros((1, self._dim))


def map_entries(spec: str, values: list[str], form: str) -> list[tuple[str, str]]:
    """The ``A:B`` pairs of a spec's ``map=`` values (comma-separated, possibly repeated);
    ``form`` names the two sides for the error, e.g. ``CAMERA:FEATURE_KEY``."""
    pairs = []
    for item in ",".join(values).split(","):
        if not item:
            continue
        left, sep, right = item.partition(":")
        if not sep or not left or not right:
            raise ConfigError(f"policy {spec!r}: map entries are {form}, got {item!r}")
        pairs.append((left, right))
    return pairs


def _load_class(spec: str) -> tuple[type, str]:
    target, sep, name = spec.rpartition(":")
    if not sep or not target or not name:
        raise ConfigError(f"policy {spec!r}: use 'expert', 'zero', 'package.module:Class' or 'path/to/file.py:Class'")
    if target.endswith(".py"):
        path = Path(target).resolve()
        if not path.is_file():
            raise ConfigError(f"policy {spec!r}: no file {path}")
        module_name = f"wallbench_policy_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
        loader_spec = importlib.util.spec_from_file_location(module_name, path)
        assert loader_spec is not None and loader_spec.loader is not None
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[module_name] = module
        loader_spec.loader.exec_module(module)
        source = path
    else:
        try:
            module = importlib.import_module(target)
        except ImportError as exc:
            raise ConfigError(f"policy {spec!r}: module {target!r} cannot be imported ({exc})") from None
        source = Path(module.__file__) if getattr(module, "__file__", None) else None
    cls = getattr(module, name, None)
    if not isinstance(cls, type):
        raise ConfigError(f"policy {spec!r}: {target!r} has no class {name!r}")
    for method in ("reset", "act"):
        if not callable(getattr(cls, method, None)):
            raise ConfigError(
                f"policy {spec!r}: class {name} has no {method}() (the protocol: reset(episode_info), act(observation))"
            )
    digest = hashlib.sha256(source.read_bytes()).hexdigest() if source else hashlib.sha256(spec.encode()).hexdigest()
    return cls, digest


def resolve(spec: str, obs_mode: str = "rgb", trust_pickles: bool = False) -> PolicySpec:
    """Check a spec (in the calling process) and say how to run it."""
    if spec.startswith("sb3:"):
        from wallbench.evaluation.sb3 import SB3Policy
        from wallbench.evaluation.sb3 import parse_spec as parse_sb3

        _, path, control, sb3_obs = parse_sb3(spec)
        SB3Policy(spec, trust_pickles)  # refuses without trust; checks the file loads
        return PolicySpec(spec, control, sb3_obs, hashlib.sha256(path.read_bytes()).hexdigest())
    if spec.startswith("lerobot:"):
        import json

        from wallbench.evaluation.lerobot_policy import checkpoint_hash
        from wallbench.evaluation.lerobot_policy import parse_spec as parse_lerobot

        parsed = parse_lerobot(spec)
        features = json.loads((parsed.path / "config.json").read_text()).get("input_features", {})
        sees = any(f.get("type") == "VISUAL" for f in features.values())
        return PolicySpec(spec, parsed.control_mode, "rgb" if sees else "state", checkpoint_hash(parsed.path))
    if spec.startswith(("ws://", "wss://")):
        from wallbench.evaluation.websocket import parse_spec, server_metadata, spec_hash

        _, _, control = parse_spec(spec)
        meta = server_metadata(spec)
        return PolicySpec(
            spec, control or meta.get("control_mode", "ee_pose"), meta.get("obs_mode", obs_mode), spec_hash(spec, meta)
        )
    if spec in BUILTIN:
        code = Path(__file__).read_bytes()
        # neither looks at images (the expert reads the sim; zero ignores its input): no rendering
        return PolicySpec(spec, BUILTIN[spec], "state", hashlib.sha256(code).hexdigest())
    cls, digest = _load_class(spec)
    control = getattr(cls, "control_mode", "ee_pose")
    return PolicySpec(spec, control, getattr(cls, "obs_mode", obs_mode), digest)


def instantiate(spec: str, trust_pickles: bool = False) -> Any:
    """A fresh policy object for ``spec`` (in a worker)."""
    if spec.startswith("sb3:"):
        from wallbench.evaluation.sb3 import SB3Policy

        return SB3Policy(spec, trust_pickles)
    if spec.startswith("lerobot:"):
        from wallbench.evaluation.lerobot_policy import LeRobotPolicy

        return LeRobotPolicy(spec)
    if spec == "expert":
        return ExpertPolicy()
    if spec == "zero":
        return ZeroPolicy()
    if spec.startswith(("ws://", "wss://")):
        from wallbench.evaluation.websocket import WebsocketPolicy

        return WebsocketPolicy(spec)
    cls, _ = _load_class(spec)
    return cls()
