"""``wallbench demos export``."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from wallbench.cli.common import (
    app,
    backend_option,
    cameras_option,
    console,
    episodes_option,
    image_size_option,
    json_option,
    make_config,
    print_export,
    setup_rendering,
    splits_option,
    task_list,
    tasks_option,
    workers_option,
)

demos_app = typer.Typer(help="Expert demonstrations.", no_args_is_help=True)
app.add_typer(demos_app, name="demos")


@demos_app.command("export")
def demos_export_cmd(
    out: Path = typer.Option(..., "--out", help="A new folder for the LeRobotDataset (v3)."),
    tasks: str = tasks_option(" (zero-shot tasks are skipped)"),
    splits: str = splits_option("id"),
    episodes: int = episodes_option(50),
    workers: int = workers_option(),
    backend: str = backend_option(),
    image_size: int = image_size_option(),
    cameras: str = cameras_option(),
    include_failures: bool = typer.Option(False, "--include-failures", help="Keep episodes the expert failed."),
    action_noise: float = typer.Option(
        0.0,
        "--action-noise",
        help="Noise injection (DART): std (m) of Gaussian noise on the executed hand position targets; "
        "the expert's own actions are recorded, so the data holds its corrections. 0: none.",
    ),
    lead_in: str = typer.Option(
        "",
        "--lead-in",
        help="Takeover episodes (DAgger-style): this policy (e.g. baseline:RUN) acts first, unrecorded, for "
        "--lead-in-steps control steps; the expert then plans from the state it left, and only the expert "
        "is recorded. Empty: none.",
    ),
    lead_in_steps: str = typer.Option(
        "0:200",
        "--lead-in-steps",
        help="LOW:HIGH: the lead-in's length in control steps, uniform per episode (seeded by its seed).",
    ),
    as_json: bool = json_option("text"),
) -> None:
    """Export scripted-expert demonstrations, with subtask annotations, as a LeRobotDataset (v3).

    Actions are in the expert's ee_pose control mode. Seeds come from the train stream
    (episode_seed(task, split, i, "train")), disjoint from the evaluation seeds. Interrupted? Run
    the same command again: the episodes already captured are kept."""
    setup_rendering()
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from wallbench.errors import ConfigError
    from wallbench.export.dataset import check_new_dataset, demonstration_tasks, export_episodes

    try:
        check_new_dataset(out)
        chosen, skipped = demonstration_tasks(task_list(tasks), named=tasks != "all")
    except ConfigError as exc:
        raise typer.BadParameter(str(exc)) from None
    if not chosen:
        raise typer.BadParameter("no task with demonstrations chosen")
    split_list = [s.strip() for s in splits.split(",")]
    try:
        low, _, high = lead_in_steps.partition(":")
        steps_range = (int(low), int(high or low))
    except ValueError:
        raise typer.BadParameter(
            f"expected LOW:HIGH control steps, e.g. 0:200, got {lead_in_steps!r}", param_hint="--lead-in-steps"
        ) from None
    try:
        config = make_config(
            "expert",
            image_size=image_size,
            cameras=[c.strip() for c in cameras.split(",")],
            action_noise_m=action_noise,
            lead_in=lead_in,
            lead_in_steps=steps_range,
        )
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None
    for task in skipped:
        console.print(f"skipping {task}: zero-shot task (no demonstrations)")
    total = len(chosen) * len(split_list) * episodes
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"))
    with Progress(*columns, TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
        handle = bar.add_task("demonstrations", total=total)
        exported = export_episodes(
            config,
            chosen,
            split_list,
            episodes,
            out,
            workers=workers,
            backend=backend,
            successes_only=not include_failures,
            on_record=lambda _r: bar.advance(handle),
            source={"kind": "takeover demonstrations" if lead_in else "demonstrations"},
            on_resume=lambda already: bar.update(handle, completed=already),
            stream="train",
        )
    if as_json:
        print(
            json.dumps(
                {
                    "path": str(out),
                    "episodes": exported["episodes"],
                    "left_out": exported["left_out"],
                    "info": exported["info"],
                },
                indent=2,
            )
        )
        return
    print_export(out, exported)
