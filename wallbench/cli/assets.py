"""``wallbench assets``: the shipped object meshes — list them, rebuild them from their sources,
check that a rebuild gives the shipped bytes."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from wallbench.cli.common import app, console, json_option

assets_app = typer.Typer(help="The object meshes: list, build from their source packages, check a rebuild.")
app.add_typer(assets_app, name="assets")


def _models(models: str | None) -> list[str] | None:
    return [m.strip() for m in models.split(",") if m.strip()] if models else None


models_option = typer.Option(None, "--models", help="Comma-separated model ids (default: every selected model).")
source_option = typer.Option(
    None, "--source", help="Folder of the source archives (default: where the source package installs them)."
)


@assets_app.command("list")
def assets_list_cmd(as_json: bool = json_option()) -> None:
    """Every shipped model: id, category, size (m), mass (kg), triangles, author and license."""
    from wallbench.assets.meshes import mesh_ids, mesh_model

    rows = [mesh_model(i).manifest for i in mesh_ids()]
    if as_json:
        print(json.dumps(rows, indent=1))
        return
    table = Table(title="object meshes (wallbench/assets/meshes; ATTRIBUTION.md there)", title_justify="left")
    for col, justify in (
        ("id", "left"),
        ("category", "left"),
        ("size (m)", "right"),
        ("kg", "right"),
        ("tris", "right"),
        ("license", "left"),
        ("author", "left"),
    ):
        table.add_column(col, justify=justify)  # type: ignore[arg-type]
    for m in rows:
        table.add_row(
            m["id"],
            m["category"],
            " x ".join(f"{v:.2f}" for v in m["size"]),
            f"{m['mass']:g}",
            str(m["triangles"]["shipped"]),
            m["license"],
            m["author"],
        )
    console.print(table)


@assets_app.command("build")
def assets_build_cmd(
    models: str | None = models_option,
    source: Path | None = source_option,
    out: Path | None = typer.Option(None, help="Write here instead of wallbench/assets/meshes."),
) -> None:
    """Convert the selected models (wallbench/assets/mesh_sources.toml) into shipped meshes."""
    from wallbench.tools.asset_pipeline import OUTPUT, build

    for b in build(_models(models), out or OUTPUT, source):
        console.print(f"{b.model}: {b.source_triangles} → {b.triangles} triangles in {b.folder}")


@assets_app.command("check")
def assets_check_cmd(models: str | None = models_option, source: Path | None = source_option) -> None:
    """Rebuild into a scratch folder and compare with the shipped files, byte for byte."""
    from wallbench.tools.asset_pipeline import check

    problems = check(_models(models), source_folder=source)
    for p in problems:
        console.print(f"[red]{p}[/red]")
    if problems:
        raise typer.Exit(1)
    console.print("rebuilt assets are identical to the shipped ones")


@assets_app.command("picture")
def assets_picture_cmd(
    out: Path = typer.Option(Path("docs/meshes.png"), help="PNG to write (relative to this directory)."),
    size: int = typer.Option(192, help="Pixels a side per model."),
) -> None:
    """A contact sheet of every shipped model at rest, with its id."""
    from wallbench.cli.common import setup_rendering
    from wallbench.tools.mesh_sheet import mesh_sheet

    setup_rendering()
    console.print(f"wrote {mesh_sheet(out, size)}")
