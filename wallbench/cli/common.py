"""What the commands share: the app, the console, the option definitions, and the helpers that
turn bad input into usage errors."""

from __future__ import annotations

import os
from pathlib import Path

import typer
from rich.console import Console

app = typer.Typer(
    help="wallbench: the WALL-OSS manipulation tasks in MuJoCo, with stage-wise progress rubrics, "
    "ID/OOD variants and scripted experts. Run 'wallbench COMMAND --help' for each command.",
    no_args_is_help=True,
    add_completion=False,
)
console = Console()
DEFAULT_STORE = "sqlite:///wallbench_results.db"
DEFAULT_CAMERAS = "face_view,left_wrist_view,right_wrist_view"


# ----------------------------------------------------------------------------- shared options
def tasks_option(extra: str = "") -> typer.models.OptionInfo:
    return typer.Option("all", help=f"Comma-separated task ids, or 'all'{extra}.")


def splits_option(default: str) -> typer.models.OptionInfo:
    return typer.Option(default, help="Comma-separated splits: id, ood.")


def episodes_option(default: int) -> typer.models.OptionInfo:
    return typer.Option(default, help="Episodes per task and split (indices 0..N-1; seeds episode_seed).")


def workers_option() -> typer.models.OptionInfo:
    return typer.Option(1, help="Worker processes (or Ray actors).")


def backend_option() -> typer.models.OptionInfo:
    return typer.Option("local", help="local (worker processes) or ray (a local Ray runtime, or RAY_ADDRESS).")


def image_size_option() -> typer.models.OptionInfo:
    return typer.Option(224, help="Camera image size (px).")


def cameras_option() -> typer.models.OptionInfo:
    return typer.Option(DEFAULT_CAMERAS, help="Comma-separated cameras.")


def store_option() -> typer.models.OptionInfo:
    return typer.Option(DEFAULT_STORE, "--store", help="Results store: an SQLAlchemy URL.")


def json_option(what: str = "a table") -> typer.models.OptionInfo:
    return typer.Option(False, "--json", help=f"Print JSON instead of {what}.")


def names(text: str) -> list[str]:
    """A comma-separated option as a list (blanks dropped)."""
    return [part.strip() for part in text.split(",") if part.strip()]


# ----------------------------------------------------------------------------- helpers
def setup_rendering() -> None:
    """Offscreen rendering for the whole command (before anything imports mujoco)."""
    os.environ.setdefault("MUJOCO_GL", "egl")


def make_config(policy: str, **options):
    """The run's configuration; a bad option or policy spec is a usage error, not a traceback."""
    from wallbench.errors import ConfigError
    from wallbench.evaluation.runner import make_config

    try:
        return make_config(policy, **options)
    except (ConfigError, ValueError) as exc:
        raise typer.BadParameter(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - e.g. MuJoCo refusing a MUJOCO_GL value at import
        typer.echo(f"error: the run cannot be set up: {type(exc).__name__}: {exc}", err=True)
        raise typer.Exit(1) from None


def task_list(tasks: str) -> list[str]:
    from wallbench.registry import task_table

    known = [row["task"] for row in task_table()]
    if tasks == "all":
        return known
    chosen = [t.strip() for t in tasks.split(",") if t.strip()]
    unknown = [t for t in chosen if t not in known]
    if unknown:
        raise typer.BadParameter(f"unknown task {unknown[0]!r}; tasks: {', '.join(known)}")
    return chosen


def ood_axes_list(text: str, tasks: list[str], splits: list[str]) -> tuple[str, ...]:
    """``--ood-axes`` as names (empty: all of each task's), or a usage error: without the ood
    split, or naming an axis one of ``tasks`` does not define (the env's own check)."""
    from wallbench.engine.spec import load_task
    from wallbench.engine.variant import Variant
    from wallbench.errors import WallbenchError

    axes = tuple(names(text))
    if not axes:
        return ()
    if "ood" not in splits:
        raise typer.BadParameter(
            f"--ood-axes chooses the axes the ood split varies, and --splits {','.join(splits)} has no ood "
            "split (the id split has every axis at its ID value); add ood to --splits or drop --ood-axes"
        )
    for task in tasks:
        try:
            Variant.make(load_task(task), "ood", axes)
        except WallbenchError as exc:
            raise typer.BadParameter(f"--ood-axes: {exc}") from None
    return axes


def open_store(url: str):
    """The results store, or a usage error naming the file and what is wrong (before anything runs)."""
    from wallbench.errors import ConfigError
    from wallbench.evaluation.store import ResultsStore

    try:
        return ResultsStore(url)
    except ConfigError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def run_of(results, prefix: str) -> str:
    """A full run id from a unique prefix, or a usage error listing the candidates."""
    from wallbench.errors import ConfigError

    try:
        return results.resolve_run(prefix)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc)) from None


def verified(results, run_id: str):
    """The run's records after its hash chain checked out; exit 1 saying what was tampered with."""
    from wallbench.evaluation.records import load_records
    from wallbench.evaluation.store import TamperedRunError

    try:
        return load_records(results, run_id)
    except TamperedRunError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None


def serve_help() -> str:
    from wallbench.evaluation.policies import ADAPTERS

    servable = "; ".join(f"{a.form}: {a.summary}" for a in ADAPTERS.values() if a.serve_refusal is None)
    refused = ", ".join(a.form for a in ADAPTERS.values() if a.serve_refusal is not None)
    return f"Spec of a policy wallbench loads itself. {servable}. Not servable: {refused}."


def policy_help() -> str:
    from wallbench.evaluation.policies import spec_help

    return "Policy spec. " + spec_help() + "."


def print_export(out: Path, exported: dict) -> None:
    info = exported["info"]
    console.print(
        f"LeRobotDataset v3 in {out}: {exported['episodes']} episode(s), {info['total_frames']} frames, "
        f"{info['total_tasks']} instruction(s), {info['fps']} fps"
    )
    for task, split, index, why in exported["left_out"]:
        console.print(f"  left out {task} {split} #{index}: {why}")
    zero_shot = info["wallbench"].get("zero_shot_tasks") or []
    if zero_shot and info["wallbench"].get("kind") == "rollouts":
        console.print(
            f"  note: holds zero-shot task(s) {', '.join(zero_shot)}: training on them voids their protocol",
            style="yellow",
        )
