"""``wallbench doctor``, ``wallbench gallery`` and ``wallbench plot``."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from wallbench.cli.common import (
    app,
    console,
    json_option,
    open_store,
    run_of,
    setup_rendering,
    store_option,
    task_list,
    verified,
)


@app.command("doctor")
def doctor_cmd(
    timing: bool = typer.Option(True, help="Also time rendered steps (three 224x224 cameras)."),
    as_json: bool = json_option("text"),
) -> None:
    """What this machine has: versions, which offscreen backend works (and what to install if none
    does), the optional extras, a three-camera render timing. Exit 1 if no backend works."""
    from wallbench.tools.doctor import diagnose, format_report

    report = diagnose(timing=timing)
    if as_json:
        print(json.dumps(report, indent=2))
    else:
        for line in format_report(report):
            typer.echo(line)
    if not report["ok"]:
        raise typer.Exit(1)


@app.command("gallery")
def gallery_cmd(
    out: Path = typer.Option(Path("docs/gallery"), help="Folder for the PNGs, gallery.png and gallery.md."),
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all'."),
    size: int = typer.Option(256, help="Image size (px)."),
    seed: int = typer.Option(0, help="Episode index (seed: episode_seed(task, split, index))."),
    preset: str = typer.Option("fast", help="Render preset: fast or quality."),
    link_prefix: str = typer.Option("", help="Put in front of every file name in gallery.md (e.g. docs/gallery/)."),
) -> None:
    """One head-camera and one overview frame per task, ID and OOD, a contact sheet and a Markdown table."""
    setup_rendering()
    from wallbench.tools.gallery import make_gallery

    files = make_gallery(out, task_list(tasks), size=size, seed=seed, preset=preset, link_prefix=link_prefix)
    console.print(f"wrote {len(files)} files to {out} (contact sheet {out / 'gallery.png'})")


@app.command("plot")
def plot_cmd(
    runs: list[str] = typer.Argument(..., help="Run ids or unique prefixes (see 'wallbench runs')."),
    out: Path = typer.Option(Path("results.png"), help="The figure (.png or .svg)."),
    store: str = store_option(),
    title: str | None = typer.Option(None, help="Figure title."),
) -> None:
    """Per-task ID / OOD mean progress with 95 % intervals, one bar per run (the paper's Figure 7 layout)."""
    from wallbench.evaluation.stats import summarize
    from wallbench.tools.plot import plot_runs

    results = open_store(store)
    known = {run.run_id: run.config for run in results.runs()}
    series = []
    for prefix in runs:
        run_id = run_of(results, prefix)
        series.append((f"{known[run_id].get('policy', '?')} ({run_id[:8]})", summarize(verified(results, run_id))))
    try:
        path = plot_runs(series, out, title=title)
    except ImportError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    console.print(f"wrote {path}")
