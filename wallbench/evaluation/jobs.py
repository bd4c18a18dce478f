"""What a run is: its configuration (:class:`EvalConfig`, whose hash is the run id) and its
episodes (:class:`Job`, keyed by task, split and index; seeds from
:func:`wallbench.seeding.episode_seed`).

The run id covers everything that changes results: the evaluation settings, the policy's hash,
every task card's fingerprint, a hash of wallbench's own code, and the wallbench and MuJoCo
versions. Re-running a command resumes its run; a changed card, task code or MuJoCo starts a new
run instead of mixing into the old one.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from wallbench.seeding import episode_seed

INSTRUCTION_PARADIGMS = ("flat", "oracle", "llm", "self")
DEFAULT_CAMERAS = ("face_view", "left_wrist_view", "right_wrist_view")


def provenance() -> tuple[tuple[str, str], ...]:
    """What the harness is, as sorted ``(name, value)`` pairs: ``card:<Task>`` -> SHA-256 of each
    task card on the search path, ``code`` -> SHA-256 over wallbench's Python sources, and the
    ``wallbench`` and ``mujoco`` versions."""
    import mujoco

    import wallbench
    from wallbench.engine.spec import card_paths

    items = {f"card:{task}": hashlib.sha256(Path(path).read_bytes()).hexdigest() for task, path in card_paths().items()}
    code = hashlib.sha256()
    root = Path(wallbench.__file__).parent
    for source in sorted(root.rglob("*.py")):
        code.update(str(source.relative_to(root)).encode())
        code.update(source.read_bytes())
    items["code"] = code.hexdigest()
    items["wallbench"] = wallbench.__version__
    items["mujoco"] = mujoco.__version__
    return tuple(sorted(items.items()))


@dataclass(frozen=True)
class EvalConfig:
    policy: str
    """The policy spec as recorded (secrets such as a server token removed)."""
    policy_hash: str
    control_mode: str
    obs_mode: str
    replan: int = 1
    """Actions executed from each chunk before the policy is asked again."""
    deadline_s: float = 30.0
    """Longest one ``reset()`` or ``act()`` call may take (s); longer stops its worker and fails the episode."""
    image_size: int = 224
    cameras: tuple[str, ...] = DEFAULT_CAMERAS
    trust_pickles: bool = False
    """Allow policies whose files hold pickles (stable-baselines3 zips)."""
    instructions: str = "flat"
    """The paper's instruction paradigms: ``flat`` (the task instruction only), ``oracle`` (also
    ``observation["subtask"]``: the rubric's current subtask, an upper bound of a subtask planner),
    ``llm`` (``observation["subtask"]`` from a chat-model planner, the paper's GPT4-Subtask) or
    ``self`` (the policy plans its own; its ``subtask`` attribute is recorded, as always)."""
    planner_url: str = ""
    """``llm``: the OpenAI-compatible endpoint, e.g. ``http://localhost:8000/v1``."""
    planner_model: str = ""
    plan_every: int = 40
    """``llm``: control steps between planner calls."""
    ood_axes: tuple[str, ...] = ()
    """The OOD axes the ``ood`` split varies (sorted), the others keeping their ID value; empty:
    every axis the task defines an OOD value for. The ``id`` split ignores it."""
    action_noise_m: float = 0.0
    """Demonstrations with noise injected (DART, Laskey et al. 2017): the standard deviation (m) of
    a correlated offset (:func:`wallbench.evaluation.loop._action_noise`) added to each arm's
    position target of the ``ee_pose`` action the env executes; recorders record the policy's own
    action, so an expert's labels are its corrections back to its plan from states it would not
    visit on its own. 0: none (evaluation)."""
    lead_in: str = ""
    """Takeover episodes (DAgger-style data, Ross et al. 2011; the expert takes over from a learner,
    as in HG-DAgger): this policy spec acts first, for a number of control steps drawn per episode
    from :attr:`lead_in_steps` (:func:`lead_in_length`), unrecorded; then ``policy`` is reset and
    the episode is recorded from the state the lead-in left. An expert so labels the states a
    learner visits, not only its own. Empty: none (evaluation)."""
    lead_in_hash: str = ""
    """The lead-in policy's hash (as :attr:`policy_hash`): which learner's states were labelled."""
    lead_in_steps: tuple[int, int] = (0, 0)
    """The lead-in's length in control steps: uniform over ``[low, high]``, both included."""
    blind: bool = False
    """The policy is told no seed: ``episode_info`` has no ``seed`` (a sealed round's episodes,
    :mod:`wallbench.scoring`, whose seeds stay secret until the round closes)."""
    harness: tuple[tuple[str, str], ...] = ()
    """:func:`provenance` when the configuration was made."""
    policy_token: str | None = field(default=None, repr=False, compare=False)
    """A policy server's shared token: handed to the worker, never recorded nor part of the run id."""
    policy_address: str | None = field(default=None, repr=False, compare=False)
    """Where the workers reach the policy when that is not ``policy`` itself: a sealed round's
    submission, recorded under its anonymous label, served from its sandbox at this ``ws://``
    address (:mod:`wallbench.scoring.sandbox`). Never recorded nor part of the run id."""

    def public(self) -> dict[str, Any]:
        """The configuration as recorded in the store (no secrets)."""
        out = asdict(self)
        out.pop("policy_token")
        out.pop("policy_address")
        for key in (
            "ood_axes",
            "action_noise_m",
            "lead_in",
            "lead_in_hash",
            "blind",
        ):  # defaults leave the run ids of older configurations as they were
            if not out[key]:
                out.pop(key)
        if not self.lead_in:
            out.pop("lead_in_steps")
        return out

    def run_id(self) -> str:
        """Same configuration on the same harness, same run: what makes re-running a command resume it."""
        text = json.dumps(self.public(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def card_fingerprint(self, task: str) -> str | None:
        return dict(self.harness).get(f"card:{task}")


def lead_in_length(seed: int, steps: tuple[int, int]) -> int:
    """An episode's lead-in length (control steps), uniform over ``steps`` (both ends included),
    from a generator of its own seeded by the episode seed (the env's draws are untouched)."""
    import numpy as np

    low, high = steps
    return int(np.random.default_rng([int(seed), LEAD_IN_STREAM]).integers(low, high + 1))


LEAD_IN_STREAM = 0x1EAD
"""Mixed with the episode seed for the lead-in length's generator."""


@dataclass(frozen=True)
class Job:
    task: str
    split: str
    index: int
    video: str | None = None
    """Write this episode's mp4 here (recordings do not change results, so they are no part of the run)."""
    rerun: str | None = None
    """Write this episode's rerun recording (``.rrd``) here."""
    capture: str | None = None
    """Stage this episode for a LeRobot dataset in this folder (:mod:`wallbench.evaluation.capture`)."""
    fixed_seed: int | None = None
    """A seed of one's own (interactive use); runs use ``episode_seed(task, split, index, stream)``."""
    stream: str = "eval"
    """The seed stream (:data:`wallbench.seeding.SEED_STREAMS`): ``train`` for demonstrations."""

    @property
    def seed(self) -> int:
        if self.fixed_seed is not None:
            return self.fixed_seed
        return episode_seed(self.task, self.split, self.index, self.stream)

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.task, self.split, self.index)


def make_config(
    policy: str,
    replan: int = 1,
    deadline_s: float = 30.0,
    obs_mode: str = "rgb",
    image_size: int = 224,
    instructions: str = "flat",
    trust_pickles: bool = False,
    planner_url: str = "",
    planner_model: str = "",
    plan_every: int = 40,
    cameras: Sequence[str] = DEFAULT_CAMERAS,
    ood_axes: Sequence[str] = (),
    action_noise_m: float = 0.0,
    lead_in: str = "",
    lead_in_steps: tuple[int, int] = (0, 0),
) -> EvalConfig:
    """Check every option and the policy spec (cheaply: :func:`~wallbench.evaluation.policies.resolve`).

    ``ood_axes`` names are checked against the OOD axes wallbench knows
    (:data:`~wallbench.engine.spec.AXES`); whether each task evaluated defines them is for the
    caller, who knows the tasks, to check (``Variant.make(spec, "ood", ood_axes)``; the CLI does).

    ``lead_in`` (a policy spec) and ``lead_in_steps`` make takeover episodes
    (:attr:`EvalConfig.lead_in`): the lead-in must act in the policy's control mode, and the env
    renders what the lead-in observes (``policy`` then is a privileged expert, which reads the
    simulator whatever the observation mode)."""
    from wallbench.embodiment.base import CAMERA_ALIASES, CANONICAL_CAMERAS
    from wallbench.engine.spec import AXES
    from wallbench.engine.variant import axis_names
    from wallbench.env import EXTRA_CAMERAS
    from wallbench.evaluation.policies import SIMULATOR_ACCESS, resolve

    if replan < 1:
        raise ValueError(f"replan must be >= 1, got {replan}")
    if not deadline_s > 0:
        raise ValueError(f"the deadline must be > 0 seconds, got {deadline_s}")
    if instructions not in INSTRUCTION_PARADIGMS:
        raise ValueError(
            f"unknown instruction paradigm {instructions!r}; paradigms: {', '.join(INSTRUCTION_PARADIGMS)}"
        )
    if instructions == "llm" and not (planner_url and planner_model):
        raise ValueError("the llm paradigm needs planner_url (--planner-url) and planner_model (--planner-model)")
    if plan_every < 1:
        raise ValueError(f"plan_every must be >= 1, got {plan_every}")
    allowed = (*CANONICAL_CAMERAS, *CAMERA_ALIASES, *EXTRA_CAMERAS)
    unknown = [c for c in cameras if c not in allowed]
    if unknown or not cameras:
        what = f"unknown camera {unknown[0]!r}" if unknown else "no camera named"
        raise ValueError(f"{what}; cameras: {', '.join(allowed)}")
    axes = axis_names(ood_axes) or ()  # a VariantError (a ValueError) unless names
    unknown = [a for a in axes if a not in AXES]
    if unknown:
        raise ValueError(f"unknown OOD axis {unknown[0]!r}; OOD axes: {', '.join(AXES)}")
    if not (math.isfinite(action_noise_m) and 0.0 <= action_noise_m <= 0.05):
        raise ValueError(f"the action noise must be between 0 and 0.05 m, got {action_noise_m}")
    spec = resolve(policy, obs_mode, trust_pickles)
    lead = None
    if lead_in:
        low, high = (int(v) for v in lead_in_steps)
        if not 0 <= low <= high:
            raise ValueError(f"the lead-in's steps must be a range LOW:HIGH with 0 <= LOW <= HIGH, got {low}:{high}")
        if spec.spec not in SIMULATOR_ACCESS:
            raise ValueError(
                f"a lead-in hands over to a policy that plans from whatever state it finds: the scripted expert "
                f"(expert, random_choice), not {policy}"
            )
        lead = resolve(lead_in, obs_mode, trust_pickles)
        if lead.control_mode != spec.control_mode:
            raise ValueError(
                f"the lead-in {lead_in} acts in {lead.control_mode}, {policy} in {spec.control_mode}; "
                "one episode runs in one control mode"
            )
    if action_noise_m and spec.control_mode != "ee_pose":
        raise ValueError(f"action noise perturbs ee_pose position targets; {policy} acts in {spec.control_mode}")
    if instructions in ("oracle", "llm") and spec.obs_mode == "flat":
        raise ValueError(
            f"the {instructions} paradigm gives the policy observation['subtask'], which a flat observation "
            "(one vector) has no room for; use another obs_mode, or the flat or self paradigm"
        )
    return EvalConfig(
        spec.spec,
        spec.hash,
        spec.control_mode,
        lead.obs_mode if lead is not None else spec.obs_mode,
        replan,
        deadline_s,
        image_size,
        tuple(cameras),
        trust_pickles=trust_pickles,
        instructions=instructions,
        planner_url=planner_url if instructions == "llm" else "",
        planner_model=planner_model if instructions == "llm" else "",
        plan_every=plan_every,
        ood_axes=tuple(sorted(set(axes))),
        action_noise_m=float(action_noise_m),
        lead_in=lead.spec if lead is not None else "",
        lead_in_hash=lead.hash if lead is not None else "",
        lead_in_steps=(int(lead_in_steps[0]), int(lead_in_steps[1])) if lead is not None else (0, 0),
        harness=provenance(),
        policy_token=spec.token,
    )


def jobs_for(
    tasks: Sequence[str],
    splits: Sequence[str],
    episodes: int,
    video_dir: str | None = None,
    videos: int = 0,
    rerun_dir: str | None = None,
    capture_dir: str | None = None,
    stream: str = "eval",
) -> list[Job]:
    """Episodes ``0..episodes-1`` of every task and split, seeded from ``stream``. The first
    ``videos`` of each (all, if negative) are recorded into ``video_dir`` (mp4) and ``rerun_dir``
    (``.rrd``); with ``capture_dir``, every episode is staged there for a LeRobot dataset."""

    def recorded(folder: str | None, t: str, s: str, i: int, suffix: str) -> str | None:
        if folder is None or not (videos < 0 or i < videos):
            return None
        return str(Path(folder) / f"{t}_{s}_{i:04d}{suffix}")

    return [
        Job(
            t,
            s,
            i,
            video=recorded(video_dir, t, s, i, ".mp4"),
            rerun=recorded(rerun_dir, t, s, i, ".rrd"),
            capture=str(Path(capture_dir) / f"{t}_{s}_{i:04d}") if capture_dir is not None else None,
            stream=stream,
        )
        for t in tasks
        for s in splits
        for i in range(episodes)
    ]
