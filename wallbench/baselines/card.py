"""Baseline cards (``policies/*.toml``): a baseline's architecture, observation, action and
training settings, with named presets (``cpu``, ``gpu``) that override single keys.

A card is data; the model code lives in the module its ``[policy] module`` names. A preset is a
table of ``"section.key" = value`` overrides applied on top of the card as written, so the card
reads as the reference configuration and each preset says only what it changes. A preset may
start from another (``extends = "cpu"``), which then applies first.
"""

from __future__ import annotations

import copy
import json
import math
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from wallbench.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SECTIONS = ("policy", "observation", "action", "model", "diffusion", "train", "data")
STATE_SOURCES = ("proprio_ee", "proprio_joint")
IMAGE_ENCODERS = ("efficientnet-lite0",)
"""Frozen pretrained image encoders a card may name (``observation.image_encoder``; none: the
model encodes pixels itself)."""


@dataclass(frozen=True)
class ObservationSettings:
    cameras: tuple[str, ...]
    state: tuple[str, ...]
    """Observation keys concatenated into the state vector (``proprio_ee``, ``proprio_joint``)."""
    image_size: int
    """Square image side (px) the frames are decoded and rendered at."""
    crop: int
    """Random-crop side (px) in training; centre crop at inference."""
    horizon: int
    """Observation steps the policy conditions on (the latest ``horizon``)."""
    image_encoder: str = ""
    """A frozen pretrained encoder whose features the model reads instead of pixels (cached for
    the demonstrations), or empty."""


@dataclass(frozen=True)
class ActionSettings:
    control_mode: str
    horizon: int
    """Steps predicted per inference."""
    steps: int
    """Steps executed from each prediction before the next one."""


@dataclass(frozen=True)
class TrainSettings:
    batch_size: int
    steps: int
    lr: float
    weight_decay: float
    warmup_steps: int
    ema_power: float
    checkpoint_every: int
    log_every: int
    seed: int
    inspiration_steps: int = 0
    """WALL-OSS's curriculum, first stage: steps of embodied VQA and FAST next-token training only
    (no flow loss). 0: no Inspiration stage."""
    integration1_steps: int = 0
    """Second stage: steps of flow training with the vision-language weights frozen."""
    vqa_every: int = 0
    """The joint stage mixes in one embodied-VQA sample other than a planning (subtask) question
    per this many action samples, on average (the paper's 1:15 for non-subtask VQA); 0: none."""
    vqa_every_subtask: int = 0
    """... and one planning (subtask) question per this many (the paper's 1:100); 0: none."""

    @property
    def uses_vqa(self) -> bool:
        return self.inspiration_steps > 0 or self.vqa_every > 0 or self.vqa_every_subtask > 0

    def stage(self, step: int) -> str:
        """The curriculum stage of (0-based) ``step``: ``inspiration``, ``integration1`` or ``joint``."""
        if step < self.inspiration_steps:
            return "inspiration"
        if step < self.inspiration_steps + self.integration1_steps:
            return "integration1"
        return "joint"


@dataclass(frozen=True)
class BaselineCard:
    """A card with one preset applied."""

    id: str
    name: str
    module: str
    preset: str
    observation: ObservationSettings
    action: ActionSettings
    train: TrainSettings
    model: Mapping[str, Any]
    """Architecture keyword arguments of the baseline's model."""
    diffusion: Mapping[str, Any]
    episodes: Mapping[str, int]
    """Demonstrations per task this preset trains on."""
    source: str
    """The card file."""
    subtask_labels: float = 1.0
    """The fraction of demonstration frames whose subtask label the model may read (WALL-OSS: 1 %)."""

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["model"], out["diffusion"], out["episodes"] = dict(self.model), dict(self.diffusion), dict(self.episodes)
        return out


def policies_dir() -> Path:
    """The cards that ship with wallbench (inside the wheel, or ``policies/`` of a source checkout)."""
    packaged = Path(__file__).resolve().parent.parent / "policy_cards"
    source = Path(__file__).resolve().parent.parent.parent / "policies"
    return packaged if packaged.is_dir() else source


def card_files() -> dict[str, Path]:
    """Baseline id -> card file, for the shipped cards."""
    out = {}
    for path in sorted(policies_dir().glob("*.toml")):
        with open(path, "rb") as f:
            policy_id = tomllib.load(f).get("policy", {}).get("id")
        if isinstance(policy_id, str):
            out[policy_id] = path
    return out


def find_card(name: str) -> Path:
    """A baseline id (``dp``) or the path of a card file."""
    if name.endswith(".toml"):
        path = Path(name)
        if not path.is_file():
            raise ConfigError(f"no baseline card {path}")
        return path
    files = card_files()
    if name not in files:
        raise ConfigError(
            f"unknown baseline {name!r}; baselines: {', '.join(sorted(files)) or 'none'} (or a card .toml)"
        )
    return files[name]


def load_card(name: str, preset: str) -> BaselineCard:
    """The card ``name`` (an id or a path) with ``preset`` applied, checked."""
    path = find_card(name)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"baseline card {path}: {exc}") from None
    return card_from_data(data, preset, str(path))


def apply_preset(data: Mapping[str, Any], preset: str, source: str, _chain: tuple[str, ...] = ()) -> dict[str, Any]:
    """The card's settings with ``preset`` applied; a preset may ``extends`` another (a chain, no cycles)."""
    presets = data.get("presets", {})
    if preset not in presets:
        raise ConfigError(f"baseline card {source}: no preset {preset!r}; presets: {', '.join(sorted(presets))}")
    overrides = dict(presets[preset])
    base = overrides.pop("extends", None)  # another preset applied first
    if base is not None:
        chain = (*_chain, preset)
        if base in chain or base not in presets:
            raise ConfigError(
                f"baseline card {source}: preset {preset!r} extends {base!r}, which is not another preset of the "
                f"card or extends it in a loop ({' -> '.join((*chain, base))}); presets: {', '.join(sorted(presets))}"
            )
        out = apply_preset(data, base, source, chain)
    else:
        out = {k: copy.deepcopy(v) for k, v in data.items() if k != "presets"}
    for dotted, value in overrides.items():
        section, _, key = dotted.partition(".")
        if section not in SECTIONS or not key or key not in out.get(section, {}):
            raise ConfigError(
                f"baseline card {source}: preset {preset!r} overrides {dotted!r}, which the card does not have "
                "(a preset may only change keys the card sets, as 'section.key')"
            )
        out[section][key] = value
    return out


def card_from_data(data: Mapping[str, Any], preset: str, source: str) -> BaselineCard:
    """Build and check a card from parsed TOML (or from a checkpoint's saved JSON, ``preset`` applied already)."""
    merged = apply_preset(data, preset, source) if "presets" in data else dict(data)

    def section(name: str) -> dict[str, Any]:
        value = merged.get(name)
        if not isinstance(value, dict):
            raise ConfigError(f"baseline card {source}: missing [{name}] table")
        return value

    def number(name: str, key: str, kind: type, low: float) -> Any:
        value = section(name).get(key)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not ok or (kind is int and not float(value).is_integer()) or not math.isfinite(value) or value < low:
            want = "an integer" if kind is int else "a number"
            raise ConfigError(f"baseline card {source}: {name}.{key} must be {want} >= {low}, got {value!r}")
        return kind(value)

    def optional(name: str, key: str, default: int) -> int:
        return number(name, key, int, 0) if key in section(name) else default

    policy = section("policy")
    obs = section("observation")
    cameras, state = tuple(obs.get("cameras", ())), tuple(obs.get("state", ()))
    if not cameras and not state:
        raise ConfigError(f"baseline card {source}: observation.cameras and observation.state are both empty")
    unknown = [s for s in state if s not in STATE_SOURCES]
    if unknown:
        raise ConfigError(
            f"baseline card {source}: observation.state {unknown[0]!r}; allowed: {', '.join(STATE_SOURCES)}"
        )
    observation = ObservationSettings(
        cameras,
        state,
        number("observation", "image_size", int, 8),
        number("observation", "crop", int, 8),
        number("observation", "horizon", int, 1),
        str(obs.get("image_encoder", "")),
    )
    if observation.image_encoder and observation.image_encoder not in IMAGE_ENCODERS:
        raise ConfigError(
            f"baseline card {source}: observation.image_encoder {observation.image_encoder!r}; "
            f"encoders: {', '.join(IMAGE_ENCODERS)} (or leave it out)"
        )
    if observation.crop > observation.image_size:
        raise ConfigError(
            f"baseline card {source}: observation.crop {observation.crop} is larger than "
            f"image_size {observation.image_size}"
        )
    action = ActionSettings(
        str(section("action").get("control_mode", "")),
        number("action", "horizon", int, 1),
        number("action", "steps", int, 1),
    )
    if action.control_mode != "ee_pose":
        raise ConfigError(f"baseline card {source}: action.control_mode {action.control_mode!r}; supported: ee_pose")
    if action.steps > action.horizon:
        raise ConfigError(
            f"baseline card {source}: action.steps {action.steps} exceeds action.horizon {action.horizon}"
        )
    train = TrainSettings(
        number("train", "batch_size", int, 1),
        number("train", "steps", int, 1),
        number("train", "lr", float, 0.0),
        number("train", "weight_decay", float, 0.0),
        number("train", "warmup_steps", int, 0),
        number("train", "ema_power", float, 0.0),
        number("train", "checkpoint_every", int, 1),
        number("train", "log_every", int, 1),
        number("train", "seed", int, 0),
        optional("train", "inspiration_steps", 0),
        optional("train", "integration1_steps", 0),
        optional("train", "vqa_every", 0),
        optional("train", "vqa_every_subtask", 0),
    )
    if train.inspiration_steps + train.integration1_steps >= train.steps:
        raise ConfigError(
            f"baseline card {source}: train.inspiration_steps + train.integration1_steps "
            f"({train.inspiration_steps} + {train.integration1_steps}) must leave steps of train.steps "
            f"({train.steps}) for the joint stage"
        )
    if (train.uses_vqa or train.integration1_steps) and not str(policy.get("module", "")).endswith(".wallx"):
        raise ConfigError(
            f"baseline card {source}: the curriculum (train.inspiration_steps, integration1_steps, vqa_every, "
            "vqa_every_subtask) is WALL-OSS's; only the wallx model trains with it"
        )
    if train.uses_vqa != bool(section("model").get("inspiration", False)):
        raise ConfigError(
            f"baseline card {source}: model.inspiration (the FAST embedding and the VQA answers in the head) "
            "and the VQA training (train.inspiration_steps, vqa_every, vqa_every_subtask) go together: "
            "set both or neither"
        )
    episodes = section("data").get("episodes", {})
    if not isinstance(episodes, dict) or not all(isinstance(v, int) and v > 0 for v in episodes.values()):
        raise ConfigError(f"baseline card {source}: data.episodes must map task ids to positive counts")
    labels = section("data").get("subtask_labels", 1.0)
    if isinstance(labels, bool) or not isinstance(labels, (int, float)) or not 0.0 <= labels <= 1.0:
        raise ConfigError(f"baseline card {source}: data.subtask_labels must be a fraction in [0, 1], got {labels!r}")
    return BaselineCard(
        str(policy.get("id", "")),
        str(policy.get("name", "")),
        str(policy.get("module", "")),
        preset,
        observation,
        action,
        train,
        dict(section("model")),
        dict(merged.get("diffusion", {})),
        dict(episodes),
        source,
        float(labels),
    )


def card_from_json(saved: Mapping[str, Any]) -> BaselineCard:
    """The card a checkpoint saved (:meth:`BaselineCard.to_json`)."""
    data = {
        "policy": {"id": saved["id"], "name": saved["name"], "module": saved["module"]},
        "observation": saved["observation"],
        "action": saved["action"],
        "model": saved["model"],
        "diffusion": saved["diffusion"],
        "train": saved["train"],
        "data": {"episodes": saved["episodes"], "subtask_labels": saved.get("subtask_labels", 1.0)},
    }
    return card_from_data(json.loads(json.dumps(data)), saved["preset"], saved["source"])
