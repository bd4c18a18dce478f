"""The policy registry: how ``--policy`` names a policy, checked cheaply where the run starts
(:func:`resolve`: spec -> hash, control and observation modes) and loaded lazily where it runs
(:func:`instantiate`, in a worker). One table, :data:`ADAPTERS`, first match wins:

=============================  ==========================================================
spec                           policy
=============================  ==========================================================
``expert``                     the task's scripted expert (privileged: reads the sim)
``random_choice``              the expert's motions, instructed choices at random
``zero`` / ``zero_delta``      all-zero ``ee_delta`` actions: holds still (a lower bound)
``zero_joint``                 all-zero ``joint_pos`` targets
``ws://HOST:PORT[?...]``       an openpi-style websocket policy server
                               (:mod:`wallbench.evaluation.websocket`)
``lerobot:PATH[?...]``         a LeRobot checkpoint folder: Diffusion Policy, ACT, pi0,
                               WALL-OSS, ... (:mod:`wallbench.evaluation.lerobot_policy`)
``baseline:PATH[?device=]``    a baseline trained by ``wallbench train`` (a training folder
                               or one of its checkpoints; :mod:`wallbench.baselines.policy`)
``sb3:ALGO:model.zip[?...]``   a stable-baselines3 checkpoint, only with the trust flag (it
                               holds pickles; :mod:`wallbench.evaluation.sb3`)
``path/to/file.py:Class``      an in-process class from a file, constructed with no arguments
``package.module:Class``       the same, from an importable module
=============================  ==========================================================

A spec's *hash* identifies the code or weights behind it (for in-process classes the SHA-256 of
the module's source file and the class's name, so two classes of one file differ; for checkpoints
of their files), so results record which policy
produced them. Only the built-in references in :data:`SIMULATOR_ACCESS` are handed the live
simulator (the runner binds them to the env); no user policy ever is, whatever methods it has. A
run is *privileged* (:func:`is_privileged`, recorded in every episode and shown in every summary)
when its policy reads the simulator or asks for an observation mode with ``privileged`` state.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError
from wallbench.evaluation.specs import map_entries  # noqa: F401  (re-exported)

SIMULATOR_ACCESS = frozenset({"expert", "random_choice"})
"""Specs of the built-in policies that read the simulator itself (and only these are given it)."""


@dataclass(frozen=True)
class PolicySpec:
    spec: str
    """The spec as it is recorded (a server token removed)."""
    control_mode: str
    """What the env runs in for this policy: the policy's own ``control_mode`` if it has one."""
    obs_mode: str
    hash: str
    token: str | None = field(default=None, repr=False)
    """A policy server's shared token (kept out of records)."""


@dataclass(frozen=True)
class Adapter:
    """One kind of policy spec."""

    form: str
    """How the spec is written, for help texts."""
    summary: str
    matches: Callable[[str], bool]
    resolve: Callable[[str, str, bool], PolicySpec]
    """(spec, obs_mode asked for, trust_pickles) -> what the run records; cheap: loads no weights."""
    load: Callable[[str, bool, str | None], Any]
    """(spec, trust_pickles, token) -> a fresh policy object (in a worker)."""
    serve_refusal: str | None = None
    """Why ``serve-policy`` cannot serve this kind (None: it can)."""


# ----------------------------------------------------------------------------- built-in references
_REFERENCE_CLASSES = {
    "expert": "ExpertPolicy",
    "random_choice": "RandomChoicePolicy",
    "zero": "ZeroDeltaPolicy",
    "zero_delta": "ZeroDeltaPolicy",
    "zero_joint": "ZeroJointPolicy",
}


def _reference_class(spec: str) -> type:
    from wallbench.evaluation import reference

    return getattr(reference, _REFERENCE_CLASSES[spec])


def _resolve_reference(spec: str, obs_mode: str, trust_pickles: bool) -> PolicySpec:
    cls = _reference_class(spec)
    code = Path(sys.modules[cls.__module__].__file__).read_bytes()
    # none looks at images (the experts read the sim; zeros ignore their input): nothing is rendered
    return PolicySpec(spec, cls.control_mode, cls.obs_mode, _class_digest(code, cls))


def _load_reference(spec: str, trust_pickles: bool, token: str | None) -> Any:
    return _reference_class(spec)()


# ----------------------------------------------------------------------------- in-process classes
def _load_class(spec: str) -> tuple[type, str]:
    target, sep, name = spec.rpartition(":")
    if not sep or not target or not name:
        raise ConfigError(f"policy {spec!r}: {_usage()}")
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
        source: Path | None = path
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
    return cls, _class_digest(source.read_bytes() if source else spec.encode(), cls)


def _class_digest(source: bytes, cls: type) -> str:
    """SHA-256 of a class's module source and its qualified name (one module holds several policies)."""
    return hashlib.sha256(source + b"\0" + cls.__qualname__.encode()).hexdigest()


def _resolve_class(spec: str, obs_mode: str, trust_pickles: bool) -> PolicySpec:
    cls, digest = _load_class(spec)
    return PolicySpec(spec, getattr(cls, "control_mode", "ee_pose"), getattr(cls, "obs_mode", obs_mode), digest)


def _load_class_instance(spec: str, trust_pickles: bool, token: str | None) -> Any:
    return _load_class(spec)[0]()


# ----------------------------------------------------------------------------- adapters with their own modules
def _resolve_websocket(spec: str, obs_mode: str, trust_pickles: bool) -> PolicySpec:
    from wallbench.evaluation.websocket import parse_spec, redact, server_metadata, spec_hash, spec_token

    _, _, control = parse_spec(spec)
    token = spec_token(spec)
    meta = server_metadata(spec, token=token)
    return PolicySpec(
        redact(spec),
        control or meta.get("control_mode", "ee_pose"),
        meta.get("obs_mode", obs_mode),
        spec_hash(spec, meta),
        token,
    )


def _load_websocket(spec: str, trust_pickles: bool, token: str | None) -> Any:
    from wallbench.evaluation.websocket import WebsocketPolicy

    return WebsocketPolicy(spec, token=token)


def _resolve_lerobot(spec: str, obs_mode: str, trust_pickles: bool) -> PolicySpec:
    import json

    from wallbench.evaluation.lerobot_policy import checkpoint_hash, parse_spec

    parsed = parse_spec(spec)
    features = json.loads((parsed.path / "config.json").read_text()).get("input_features", {})
    sees = any(f.get("type") == "VISUAL" for f in features.values())
    return PolicySpec(spec, parsed.control_mode, "rgb" if sees else "state", checkpoint_hash(parsed.path))


def _load_lerobot(spec: str, trust_pickles: bool, token: str | None) -> Any:
    from wallbench.evaluation.lerobot_policy import LeRobotPolicy

    return LeRobotPolicy(spec)


def _resolve_baseline(spec: str, obs_mode: str, trust_pickles: bool) -> PolicySpec:
    from wallbench.baselines.checkpoint import folder_hash
    from wallbench.baselines.policy import BaselinePolicy, parse_spec

    parsed = parse_spec(spec)
    return PolicySpec(spec, BaselinePolicy.control_mode, BaselinePolicy.obs_mode, folder_hash(parsed.path))


def _load_baseline(spec: str, trust_pickles: bool, token: str | None) -> Any:
    from wallbench.baselines.policy import BaselinePolicy

    return BaselinePolicy(spec)


def _resolve_sb3(spec: str, obs_mode: str, trust_pickles: bool) -> PolicySpec:
    from wallbench.evaluation.sb3 import parse_spec, refuse_untrusted

    _, path, control, sb3_obs = parse_spec(spec)
    refuse_untrusted(spec, trust_pickles)
    if not zipfile.is_zipfile(path):
        raise ConfigError(f"policy {spec!r}: {path} is not a stable-baselines3 zip")
    return PolicySpec(spec, control, sb3_obs, hashlib.sha256(path.read_bytes()).hexdigest())


def _load_sb3(spec: str, trust_pickles: bool, token: str | None) -> Any:
    from wallbench.evaluation.sb3 import SB3Policy

    return SB3Policy(spec, trust_pickles)


_READS_SIM = (
    "reads the simulator of the episode it acts in, which a served policy does not have; serve a policy "
    "that acts on its observations (package.module:Class, file.py:Class, lerobot:PATH)"
)
ADAPTERS: dict[str, Adapter] = {
    "expert": Adapter(
        "expert", "the task's scripted expert (privileged: reads the simulator)", lambda s: s == "expert",
        _resolve_reference, _load_reference, _READS_SIM,
    ),
    "random_choice": Adapter(
        "random_choice", "the expert's motions, the instructed block or object chosen at random (privileged)",
        lambda s: s == "random_choice", _resolve_reference, _load_reference, _READS_SIM,
    ),
    "zero": Adapter(
        "zero | zero_delta", "all-zero ee_delta actions: holds still", lambda s: s in ("zero", "zero_delta"),
        _resolve_reference, _load_reference,
    ),
    "zero_joint": Adapter(
        "zero_joint", "all-zero joint_pos targets", lambda s: s == "zero_joint", _resolve_reference, _load_reference
    ),
    "ws://": Adapter(
        "ws://HOST:PORT[?map=...&control=...&token=...]", "an openpi-style websocket policy server",
        lambda s: s.startswith(("ws://", "wss://")), _resolve_websocket, _load_websocket,
        "it is a policy server itself; serve the policy behind it instead",
    ),
    "lerobot:": Adapter(
        "lerobot:PATH[?control=&map=&device=]", "a LeRobot checkpoint folder (Diffusion Policy, ACT, pi0...)",
        lambda s: s.startswith("lerobot:"), _resolve_lerobot, _load_lerobot,
    ),
    "baseline:": Adapter(
        "baseline:PATH[?device=]",
        "a baseline trained by wallbench train (its newest checkpoint, or a checkpoint folder)",
        lambda s: s.startswith("baseline:"),
        _resolve_baseline,
        _load_baseline,
    ),
    "sb3:": Adapter(
        "sb3:ALGO:model.zip[?control=...&obs=...]", "a stable-baselines3 checkpoint (pickles: needs --trust-pickles)",
        lambda s: s.startswith("sb3:"), _resolve_sb3, _load_sb3,
        "holds pickles, and a server has no trust flag; evaluate it in-process with --trust-pickles",
    ),
    "file.py:Class": Adapter(
        "path/to/file.py:Class", "a class from a Python file, constructed with no arguments",
        lambda s: s.rpartition(":")[0].endswith(".py"), _resolve_class, _load_class_instance,
    ),
    "module:Class": Adapter(
        "package.module:Class", "a class from an importable module, constructed with no arguments",
        lambda s: ":" in s, _resolve_class, _load_class_instance,
    ),
}  # fmt: skip


def _usage() -> str:
    return "a policy spec is one of: " + ", ".join(a.form for a in ADAPTERS.values())


def adapter_for(spec: str) -> Adapter:
    for adapter in ADAPTERS.values():
        if adapter.matches(spec):
            return adapter
    raise ConfigError(f"policy {spec!r}: {_usage()}")


def spec_help() -> str:
    """Every spec form with what it is, one per line (for ``--help`` texts)."""
    return "; ".join(f"{a.form}: {a.summary}" for a in ADAPTERS.values())


def resolve(spec: str, obs_mode: str = "rgb", trust_pickles: bool = False) -> PolicySpec:
    """Check a spec (in the calling process, without loading weights) and say how to run it."""
    return adapter_for(spec).resolve(spec, obs_mode, trust_pickles)


def instantiate(spec: str, trust_pickles: bool = False, token: str | None = None) -> Any:
    """A fresh policy object for ``spec`` (in a worker)."""
    return adapter_for(spec).load(spec, trust_pickles, token)


def serve_refusal(spec: str) -> str | None:
    """Why ``wallbench serve-policy`` cannot serve ``spec`` (None if it can): a served policy
    sees only the frames its clients send."""
    reason = adapter_for(spec).serve_refusal
    return f"{spec!r} {reason}" if reason else None


def is_privileged(spec: str, obs_mode: str) -> bool:
    """Whether a policy sees what a real robot could not: the simulator, or privileged state."""
    from wallbench.env import obs_mode_sees

    return spec in SIMULATOR_ACCESS or obs_mode_sees(obs_mode)[1]
