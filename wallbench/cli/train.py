"""``wallbench train``: a baseline on exported demonstrations."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from wallbench.cli.common import app, console, json_option, names


@app.command("train")
def train_cmd(
    policy: str = typer.Option(
        ..., "--policy", help="A baseline id (dp, pi0, wallx) or a baseline card .toml (policies/)."
    ),
    data: list[Path] = typer.Option(
        ...,
        "--data",
        help="A LeRobotDataset (v3) folder written by wallbench demos export; repeat it to pool several "
        "(e.g. demonstrations and takeover demonstrations, demos export --lead-in).",
    ),
    tasks: str = typer.Option(..., "--tasks", help="Comma-separated task ids to train on (one model for them all)."),
    preset: str = typer.Option(
        "cpu", "--preset", help="The card's preset: cpu (trains on a laptop) or gpu (the reference settings)."
    ),
    out: Path = typer.Option(..., "--out", help="The run folder: checkpoints, log.jsonl, loss.png, train.json."),
    steps: int = typer.Option(None, "--steps", help="Training steps (default: the preset's)."),
    resume: bool = typer.Option(
        False, "--resume", help="Continue the run in --out from its newest checkpoint, bit for bit."
    ),
    device: str = typer.Option(None, "--device", help="cpu or cuda (default: cuda when present)."),
    vqa: Path = typer.Option(
        None,
        "--vqa",
        help="Embodied-VQA training set (wallbench vqa generate --seed-stream train) for wallx's curriculum presets.",
    ),
    feature_workers: int = typer.Option(
        1,
        "--feature-workers",
        min=1,
        help="Processes (one thread each) that compute the demonstrations' missing frozen image features "
        "first (pi0, wallx); training itself runs in this process.",
    ),
    as_json: bool = json_option("text"),
) -> None:
    """Train a baseline (the card's preset) on the demonstrations of --tasks. Interrupted? Run the
    same command with --resume. The result is a policy: --policy baseline:OUT in eval,
    serve-policy and compare."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    try:
        from wallbench.baselines.card import load_card
        from wallbench.baselines.train import train
    except ImportError as exc:
        raise typer.BadParameter(
            f"training needs torch and the train extra (pip install 'wallbench[train]'; pi0 and wallx: "
            f"'wallbench[vla]'): {exc}"
        ) from None
    from wallbench.errors import ConfigError

    try:
        card = load_card(policy, preset)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc), param_hint="--policy/--preset") from None
    task_names = names(tasks)
    if vqa is not None and not card.train.uses_vqa:
        raise typer.BadParameter(
            f"the {card.id} preset {preset!r} does not train on VQA (wallx's curriculum presets do)", param_hint="--vqa"
        )
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TextColumn("loss {task.fields[loss]:.4f}"),
        TextColumn("{task.fields[rate]:.0f} samples/s"),
    )
    with Progress(*columns, TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
        decode = bar.add_task("decoding frames", total=None, loss=float("nan"), rate=0.0)
        encode = bar.add_task("image features", total=None, loss=float("nan"), rate=0.0)
        handle = bar.add_task("training", total=steps or card.train.steps, loss=float("nan"), rate=0.0)

        def on_step(step: int, total: int, loss: float, rate: float) -> None:
            bar.update(handle, completed=step, total=total, loss=loss, rate=rate)

        questions = None
        if vqa is not None:
            from wallbench.vqa.training import VQATrainingSet

            vqa_features = bar.add_task("VQA image features", total=None, loss=float("nan"), rate=0.0)
            try:
                questions = VQATrainingSet(
                    vqa,
                    card.observation.image_encoder,
                    card.observation.image_size,
                    card.observation.cameras,
                    on_encode=lambda done, total: bar.update(vqa_features, completed=done, total=total),
                )
            except ConfigError as exc:
                raise typer.BadParameter(str(exc), param_hint="--vqa") from None
        try:
            result = train(
                card,
                data,
                task_names,
                out,
                steps=steps,
                resume=resume,
                device=device,
                on_step=on_step,
                on_decode=lambda camera, episode: bar.advance(decode),
                on_encode=lambda camera, episode: bar.advance(encode),
                vqa=questions,
                feature_workers=feature_workers,
            )
        except ConfigError as exc:
            raise typer.BadParameter(str(exc)) from None
    summary = {
        "out": str(result.out),
        "step": result.step,
        "final_loss": result.loss,
        "wall_s": round(result.wall_s, 1),
        "median_samples_per_s": round(result.samples_per_s, 1),
        "peak_rss_mb": round(result.peak_rss_mb),
        "checkpoint": str(result.checkpoint),
    }
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    console.print(
        f"trained {card.id} ({preset}) on {', '.join(task_names)} to step {result.step}: loss {result.loss:.4f}, "
        f"{result.wall_s:.0f} s in this process (since the start or --resume), "
        f"{result.samples_per_s:.0f} samples/s (median), peak memory "
        f"{result.peak_rss_mb:.0f} MB\ncheckpoint {result.checkpoint}\n"
        f"evaluate it: wallbench eval --policy baseline:{out}"
    )


@app.command("sample-error")
def sample_error_cmd(
    policy: str = typer.Option(..., "--policy", help="baseline:PATH (a wallbench train folder or checkpoint)."),
    data: Path = typer.Option(..., "--data", help="A LeRobotDataset (v3) folder (demonstrations)."),
    tasks: str = typer.Option("", "--tasks", help="Comma-separated task ids (default: the checkpoint's)."),
    windows: int = typer.Option(256, "--windows", help="Random windows to sample."),
    seed: int = typer.Option(0, "--seed", help="Seed of the windows and the sampling noise."),
    method: str = typer.Option(None, "--method", help="ddim or ddpm (default: the card's)."),
    steps: int = typer.Option(None, "--steps", help="Denoising steps (default: the card's)."),
    as_json: bool = json_option("text"),
) -> None:
    """How closely a checkpoint's sampled action chunks match the demonstrated ones (no simulator):
    normalised MSE, hand position error (m) and gripper error, averaged over random windows."""
    from dataclasses import asdict

    from wallbench.errors import ConfigError

    if not policy.startswith("baseline:"):
        raise typer.BadParameter("sample-error takes baseline:PATH policies", param_hint="--policy")
    try:
        from wallbench.baselines.diagnostics import sample_error
        from wallbench.baselines.policy import parse_spec

        result = sample_error(parse_spec(policy).path, data, names(tasks) or None, windows, seed, method, steps)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc)) from None
    if as_json:
        print(json.dumps(asdict(result), indent=2))
        return
    console.print(
        f"{result.windows} windows, {result.method} with {result.steps} steps: normalised MSE {result.mse:.4f}, "
        f"hand position error {100 * result.position_m:.1f} cm "
        f"(first action {100 * result.first_step_position_m:.1f} cm), "
        f"gripper error {result.gripper:.3f}"
    )
