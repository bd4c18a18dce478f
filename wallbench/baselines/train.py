"""Training a baseline on exported demonstrations (``wallbench train``).

One loop for every baseline: batches from :class:`~wallbench.baselines.data.DemoDataset` drawn
with a seeded numpy generator, the model's ``loss(batch, generator)`` with a seeded torch
generator, AdamW with a cosine schedule after a linear warm-up, an EMA of the weights (the
reference's power schedule: ``decay = 1 - (1 + step) ** -power``, at most 0.9999), checkpoints
every ``checkpoint_every`` steps and at the end. Everything that moves between steps is in the
checkpoint, so ``--resume`` continues bit for bit: the same seed, data and steps give the same
weights on CPU whether or not the run was interrupted.

The run folder gets ``log.jsonl`` (a line per ``log_every`` steps: step, loss, lr, samples/s),
``loss.png`` and, at the end, ``train.json`` (wall time, final loss, median samples/s, peak memory,
trained parameters).
"""

from __future__ import annotations

import json
import math
import resource
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from numpy.typing import NDArray

from wallbench.baselines import checkpoint as ckpt
from wallbench.baselines.card import BaselineCard, card_from_json
from wallbench.baselines.data import DemoDataset, Normalizer
from wallbench.errors import ConfigError


@dataclass(frozen=True)
class TrainResult:
    out: Path
    step: int
    loss: float
    wall_s: float
    samples_per_s: float
    peak_rss_mb: float
    checkpoint: Path


MODULES = ("wallbench.baselines.diffusion_policy", "wallbench.baselines.pi0", "wallbench.baselines.wallx")


def build_model(
    card: BaselineCard,
    state_dim: int,
    action_dim: int,
    texts: Mapping[str, Sequence[str]] | None = None,
    fast: Mapping[str, Any] | None = None,
) -> torch.nn.Module:
    """The card's model (fresh weights from the global torch RNG: seed it, or fork it, first).

    ``texts``: the training data's ``instructions`` and ``subtasks`` (index -> string), which the
    language-reading models turn a batch's indices into prompts with (and, for ``wallx`` with the
    curriculum, the VQA ``answers``); ``fast``: ``wallx``'s fitted FAST tokenizer."""
    if card.module == "wallbench.baselines.diffusion_policy":
        from wallbench.baselines.diffusion_policy import DiffusionPolicy

        return DiffusionPolicy(
            card.observation.cameras,
            state_dim,
            action_dim,
            card.observation.horizon,
            card.action.horizon,
            card.observation.crop,
            card.model,
            card.diffusion,
        )
    if card.module in ("wallbench.baselines.pi0", "wallbench.baselines.wallx"):
        if not card.observation.image_encoder:
            raise ConfigError(
                f"baseline card {card.source}: {card.module} reads frozen features: set observation.image_encoder"
            )
        if card.module.endswith("wallx"):
            from wallbench.baselines.wallx import WallX as Model

            extra: dict[str, Any] = {"fast": fast}
        else:
            from wallbench.baselines.pi0 import Pi0 as Model  # type: ignore[assignment]

            extra = {}
        return Model(
            card.observation.cameras,
            state_dim,
            action_dim,
            card.action.horizon,
            card.model,
            texts or {},
            card.observation.image_encoder,
            **extra,
        )
    raise ConfigError(
        f"baseline card {card.source}: unknown model module {card.module!r}; modules: {', '.join(MODULES)}"
    )


def lr_factor(step: int, warmup: int, total: int) -> float:
    """Linear warm-up over ``warmup`` steps, then cosine decay to 0 at ``total``."""
    if step < warmup:
        return (step + 1) / warmup
    progress = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))


def ema_decay(step: int, power: float) -> float:
    return 0.0 if step <= 0 else min(0.9999, max(0.0, 1 - (1 + step) ** -power))


def to_device(batch: Mapping[str, Any], device: torch.device) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in batch.items():
        if isinstance(value, Mapping):
            out[key] = {c: torch.from_numpy(v).to(device) for c, v in value.items()}
        else:
            out[key] = torch.from_numpy(np.asarray(value)).to(device)
    return out


def _optimizer_tensors(opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    state = opt.state_dict()
    tensors = {f"optim.{i}.{k}": v for i, s in state["state"].items() for k, v in s.items()}
    return tensors, {"param_groups": state["param_groups"], "indices": sorted(state["state"])}


def _restore_optimizer(
    opt: torch.optim.Optimizer, tensors: Mapping[str, torch.Tensor], meta: Mapping[str, Any]
) -> None:
    state: dict[int, dict[str, torch.Tensor]] = {i: {} for i in meta["indices"]}
    for key, value in tensors.items():
        if key.startswith("optim."):
            _, index, name = key.split(".", 2)
            state[int(index)][name] = value
    opt.load_state_dict({"state": state, "param_groups": meta["param_groups"]})


def train(
    card: BaselineCard,
    data: str | Path | Sequence[str | Path],
    tasks: Sequence[str],
    out: str | Path,
    steps: int | None = None,
    resume: bool = False,
    device: str | None = None,
    on_step: Callable[[int, int, float, float], None] | None = None,
    on_decode: Callable[[str, int], None] | None = None,
    on_encode: Callable[[str, int], None] | None = None,
    vqa: QuestionSet | None = None,
    feature_workers: int = 1,
) -> TrainResult:
    """Train ``card`` on the demonstrations of ``tasks`` in ``data`` (a dataset folder, or several
    pooled: :class:`~wallbench.baselines.data.DemoDataset`) into the run folder ``out``.

    ``vqa``: embodied-VQA questions on the training scenes (:class:`wallbench.vqa.training.VQATrainingSet`),
    which a card with WALL-OSS's curriculum needs (its Inspiration stage, its interleaved VQA).

    ``steps`` overrides the card's step count. ``resume`` continues from the folder's newest
    checkpoint, whose card and data must match. ``on_step(step, total, loss, samples_per_s)`` is
    called after every step (a progress bar). ``feature_workers``: processes that compute the
    demonstrations' missing frozen image features before training (a card with an image encoder)."""
    out = Path(out)
    total = steps if steps is not None else card.train.steps
    if total < 1:
        raise ConfigError(f"steps must be >= 1, got {total}")
    previous = ckpt.latest(out) if out.is_dir() else None
    if previous is not None and not resume:
        raise ConfigError(
            f"{out} already holds a training run (checkpoint {previous.name}); "
            "pass --resume to continue it, or choose a new folder"
        )
    if resume and previous is None:
        raise ConfigError(f"--resume: {out} has no checkpoint to continue")
    dev = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    if card.train.uses_vqa and vqa is None:
        raise ConfigError(
            f"the {card.id} preset {card.preset!r} trains with embodied VQA (train.inspiration_steps, vqa_every): "
            "pass --vqa DIR, a set from wallbench vqa generate --seed-stream train"
        )
    dataset = DemoDataset.for_card(
        card, data, tasks, on_decode=on_decode, on_encode=on_encode, feature_workers=feature_workers
    )
    vqa_set = vqa if card.train.uses_vqa else None
    config = {
        "card": card.to_json(),
        "tasks": list(tasks),
        "episodes": dataset.counts,
        "frames": len(dataset),
        "dataset": {"codebase_version": dataset.info.get("codebase_version"), "fps": dataset.info.get("fps")},
        **({"datasets": [str(r) for r in dataset.roots]} if len(dataset.roots) > 1 else {}),
        "state_dim": dataset.state_dim,
        "action_dim": dataset.action_dim,
        "texts": {"instructions": dataset.instructions, "subtasks": dataset.subtasks},
        "normalizers": {k: v.to_json() for k, v in dataset.normalizers.items()},
        "total_steps": total,
    }
    if dataset.thoughts:
        config["texts"]["thoughts"] = dataset.thoughts
    if vqa_set is not None:
        config["texts"]["answers"] = sorted(set(vqa_set.answers))
        config["vqa"] = {"questions": len(vqa_set), "planning_questions": int(vqa_set.planning.sum())}
    if card.model.get("inspiration"):  # the FAST tokenizer, fitted on the demonstrations' chunks
        from wallbench.baselines.fast import FastTokenizer

        fast = FastTokenizer(card.action.horizon, dataset.action_dim, float(card.model.get("fast_scale", 10.0)))
        chunks = dataset.action_chunks(
            np.random.default_rng(card.train.seed + 2), int(card.model.get("fast_fit_chunks", 4096))
        )
        config["fast"] = fast.fit(chunks, int(card.model.get("fast_vocab", 1024))).to_json()
    if previous is not None:
        saved = ckpt.load_config(previous)
        same = {k: saved.get(k) for k in ("card", "tasks", "episodes", "frames")}
        now = json.loads(json.dumps({k: config[k] for k in ("card", "tasks", "episodes", "frames")}))
        if same != now:
            changed = [k for k in same if same[k] != now[k]]
            raise ConfigError(
                f"--resume: the run in {out} was trained with another {', '.join(changed)}; use a new folder"
            )
        if saved.get("vqa") != config.get("vqa") or saved["texts"].get("answers") != config["texts"].get("answers"):
            raise ConfigError(f"--resume: the run in {out} was trained with another --vqa set; pass the same one")
        if "fast" in saved:
            config["fast"] = saved["fast"]  # the tokenizer the saved head was built for

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(card.train.seed)
        model = build_model(card, dataset.state_dim, dataset.action_dim, config["texts"], config.get("fast")).to(dev)
    ema = {k: v.detach().clone() for k, v in model.state_dict().items()}
    opt = torch.optim.AdamW(
        model.parameters(), lr=card.train.lr, weight_decay=card.train.weight_decay, betas=(0.95, 0.999)
    )
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_factor(s, card.train.warmup_steps, total))
    rng = np.random.default_rng(card.train.seed)
    gen = torch.Generator().manual_seed(card.train.seed + 1)
    step = 0
    if previous is not None:
        tensors, state = ckpt.load_train_state(previous)
        model.load_state_dict({k.removeprefix("model."): v for k, v in tensors.items() if k.startswith("model.")})
        ema = {k.removeprefix("ema."): v.to(dev) for k, v in tensors.items() if k.startswith("ema.")}
        _restore_optimizer(opt, tensors, state["optimizer"])
        sched.load_state_dict(state["scheduler"])
        rng.bit_generator.state = state["numpy_rng"]
        gen.set_state(tensors["torch_generator"])
        step = int(state["step"])

    log_path = out / "log.jsonl"
    out.mkdir(parents=True, exist_ok=True)
    if previous is not None and log_path.exists():  # drop lines logged after the checkpoint we resume from
        kept = [line for line in log_path.read_text().splitlines() if json.loads(line)["step"] <= step]
        log_path.write_text("".join(line + "\n" for line in kept))

    def save_checkpoint() -> Path:
        opt_tensors, opt_meta = _optimizer_tensors(opt)
        tensors = {
            **{f"model.{k}": v for k, v in model.state_dict().items()},
            **{f"ema.{k}": v for k, v in ema.items()},
            **opt_tensors,
            "torch_generator": gen.get_state(),
        }
        state = {
            "step": step,
            "optimizer": opt_meta,
            "scheduler": sched.state_dict(),
            "numpy_rng": rng.bit_generator.state,
        }
        return ckpt.save(out, step, config, ema, tensors, state)

    started = time.perf_counter()
    window: list[float] = []
    rates: list[float] = []
    loss_value = float("nan")
    last: Path | None = previous
    model.train()
    stage = ""
    while step < total:
        tick = time.perf_counter()
        if card.train.stage(step) != stage:
            stage = card.train.stage(step)
            if hasattr(model, "vision_language_parameters"):  # Integration 1 freezes the VL side
                for p in model.vision_language_parameters():
                    p.requires_grad_(stage != "integration1")
        batch = to_device(dataset.batch(rng, card.train.batch_size), dev)
        if vqa_set is None:
            loss = model.loss(batch, gen)
        else:
            loss = model.loss(batch, gen, stage=stage, vqa=_vqa_batch(vqa_set, card, stage, rng, dev))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        step += 1
        decay = ema_decay(step, card.train.ema_power)
        with torch.no_grad():
            for k, v in model.state_dict().items():
                if v.dtype.is_floating_point:
                    ema[k].mul_(decay).add_(v.detach(), alpha=1 - decay)
                else:
                    ema[k].copy_(v)
        loss_value = float(loss.detach())
        rate = card.train.batch_size / max(time.perf_counter() - tick, 1e-9)
        window.append(loss_value)
        rates.append(rate)
        if on_step is not None:
            on_step(step, total, loss_value, rate)
        if step % card.train.log_every == 0 or step == total:
            line = {
                "step": step,
                "loss": float(np.mean(window)),
                "lr": sched.get_last_lr()[0],
                "samples_per_s": float(np.median(rates[-len(window) :])),
                "stage": stage,
                "elapsed_s": time.perf_counter() - started,
            }
            with open(log_path, "a") as f:
                f.write(json.dumps(line) + "\n")
            window = []
        if step % card.train.checkpoint_every == 0 or step == total:
            last = save_checkpoint()
    assert last is not None
    wall = time.perf_counter() - started
    result = TrainResult(
        out,
        step,
        loss_value,
        wall,
        float(np.median(rates)) if rates else 0.0,
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        last,
    )
    (out / "train.json").write_text(
        json.dumps(
            {
                "step": result.step,
                "final_loss": result.loss,
                "wall_s_this_process": result.wall_s,
                "median_samples_per_s": result.samples_per_s,
                "peak_rss_mb": result.peak_rss_mb,
                "device": str(dev),
                "torch_threads": torch.get_num_threads(),
                "parameters": sum(p.numel() for p in model.parameters() if p.requires_grad),
                "checkpoint": result.checkpoint.name,
            },
            indent=2,
        )
    )
    plot_losses(log_path, out / "loss.png")
    return result


class QuestionSet(Protocol):
    """Embodied-VQA questions a curriculum trains on: reference ``answers`` (strings), which of them
    are ``planning`` (subtask) questions, random ``draw``s of indices and their ``batch``
    (``features``: one ``(B, 9, 1280)`` float16 array per camera slot; ``prompts``, ``answers``)."""

    answers: Sequence[str]
    planning: NDArray[np.bool_]

    def __len__(self) -> int: ...

    def draw(self, rng: np.random.Generator, count: int, planning: bool | None = None) -> NDArray[np.int64]: ...

    def batch(self, indices: NDArray[np.int64]) -> dict[str, Any]: ...


def _vqa_batch(
    vqa_set: QuestionSet, card: BaselineCard, stage: str, rng: np.random.Generator, device: torch.device
) -> dict[str, Any]:
    """The VQA samples of one step: a batch of them in the Inspiration stage; none in Integration
    1; in the joint stage, on average one non-planning question per ``vqa_every`` action samples
    and one planning question per ``vqa_every_subtask`` (binomial counts)."""
    size = card.train.batch_size
    if stage == "inspiration":
        indices = vqa_set.draw(rng, size)
    elif stage == "integration1":
        indices = vqa_set.draw(rng, 0)
    else:
        every, every_subtask = card.train.vqa_every, card.train.vqa_every_subtask
        others = vqa_set.draw(rng, int(rng.binomial(size, 1 / every)) if every else 0, planning=False)
        planning = vqa_set.draw(rng, int(rng.binomial(size, 1 / every_subtask)) if every_subtask else 0, planning=True)
        indices = np.concatenate([others, planning])
    out = vqa_set.batch(indices)
    out["features"] = [torch.from_numpy(f).to(device) for f in out["features"]]
    return out


def plot_losses(log_path: Path, target: Path) -> Path | None:
    """The loss curve of a run's ``log.jsonl`` as a PNG (None when matplotlib is not installed)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    rows = [json.loads(line) for line in log_path.read_text().splitlines() if line.strip()]
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    ax.plot([r["step"] for r in rows], [r["loss"] for r in rows])
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("training loss (MSE)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(target)
    plt.close(fig)
    return target


def load_policy_model(checkpoint: Path, device: str = "cpu") -> tuple[torch.nn.Module, BaselineCard, dict[str, Any]]:
    """The EMA model of a checkpoint folder, in eval mode, with its card and config."""
    config = ckpt.load_config(checkpoint)
    card = card_from_json(config["card"])
    with torch.random.fork_rng(devices=[]):
        model = build_model(
            card, int(config["state_dim"]), int(config["action_dim"]), config.get("texts"), config.get("fast")
        )
    model.load_state_dict(ckpt.load_weights(checkpoint))
    return model.to(device).eval(), card, config


def normalizers_of(config: Mapping[str, Any]) -> dict[str, Normalizer]:
    return {k: Normalizer.from_json(v) for k, v in config["normalizers"].items()}
