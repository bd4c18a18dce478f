"""``wallbench docs``."""

from __future__ import annotations

from pathlib import Path

import typer

from wallbench.cli.common import app, console, setup_rendering


@app.command("docs")
def docs_cmd(
    task: str = typer.Argument(..., metavar="TASK|all", help="A task id (or a card's path), or 'all'."),
    out: Path = typer.Option(..., "--out", help="Folder for <Task>.md, <Task>.html, the frames and index.md/.html."),
    image_size: int = typer.Option(256, help="Side of the example head-camera frames (px)."),
    no_images: bool = typer.Option(False, "--no-images", help="Skip rendering the example frames (fast)."),
) -> None:
    """Each task's testing document, for scoring runs blind: set-up (robot, cameras, control modes,
    physics, card SHA-256), initial states per split and OOD axis, instructions, rubric (stages,
    weights, hold times, success, step limit), example ID/OOD frames, scoring and records; all from
    the card and the engine."""
    setup_rendering()
    from wallbench.errors import CardError, ConfigError, UnknownTaskError
    from wallbench.tools.testing_docs import resolve_tasks, write_docs

    try:
        specs = resolve_tasks(task)
    except (UnknownTaskError, CardError) as exc:  # no such task, or its card does not load
        raise typer.BadParameter(str(exc), param_hint="TASK") from None
    try:
        files = write_docs(specs, out, image_size=image_size, images=not no_images)
    except ConfigError as exc:  # the env's own check of the image size
        raise typer.BadParameter(str(exc), param_hint="--image-size") from None
    for spec in specs:
        console.print(f"{spec.id}: {out / (spec.id + '.md')} and .html")
    console.print(f"wrote {len(files)} files to {out} (index {out / 'index.html'})")
