"""``wallbench leaderboard``: add scored entries, show the ranked table, build the static site."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from wallbench.cli.common import app, console, json_option

if TYPE_CHECKING:
    from wallbench.leaderboard.entry import Entry

leaderboard_app = typer.Typer(
    help="The leaderboard: one entry per scored submission of a blind round, in a folder whose "
    "SHA256SUMS vouches for them. Show it ranked, or build its static site.",
    no_args_is_help=True,
)
app.add_typer(leaderboard_app, name="leaderboard")


def root_option() -> typer.models.OptionInfo:
    return typer.Option(None, "--root", help="The leaderboard folder (default: leaderboard/ of the checkout).")


def _root(root: Path | None) -> Path:
    from wallbench.leaderboard.board import default_root

    return root if root is not None else default_root()


def _fail(exc: Exception) -> typer.Exit:
    """Print a ConfigError in red (as text: it may quote user text) and exit 2."""
    Console(stderr=True).print(f"error: {exc}", style="red", markup=False, highlight=False, soft_wrap=True)
    return typer.Exit(2)


def _entries(root: Path, round_: str | None) -> list[Entry]:
    from wallbench.errors import ConfigError
    from wallbench.leaderboard.board import load_board

    try:
        entries = load_board(root)
    except ConfigError as exc:
        raise _fail(exc) from None
    if round_ is not None:
        rounds = sorted({e.round for e in entries})
        if round_ not in rounds:
            raise _fail(
                ConfigError(f"--round {round_!r}: no entry of that round; rounds: {', '.join(rounds) or 'none'}")
            )
        entries = [e for e in entries if e.round == round_]
    return entries


@leaderboard_app.command("add")
def add_cmd(
    files: list[Path] = typer.Argument(..., help="Entry JSON files, as the scoring rounds write them."),
    root: Path | None = root_option(),
) -> None:
    """Add entries (or replace those of the same round and code) and rewrite SHA256SUMS."""
    from wallbench.errors import ConfigError
    from wallbench.leaderboard.board import add_entry

    for file in files:
        try:
            data = json.loads(file.read_text(encoding="utf-8"))
            path = add_entry(_root(root), data, str(file))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise _fail(ConfigError(f"{file}: cannot be read as JSON: {exc}")) from None
        except ConfigError as exc:
            raise _fail(exc) from None
        console.print(Text(f"added {path}"), soft_wrap=True)


@leaderboard_app.command("show")
def show_cmd(
    root: Path | None = root_option(),
    round_: str | None = typer.Option(None, "--round", help="Only this round's entries."),
    as_json: bool = json_option(),
) -> None:
    """The entries ranked by overall progress, shown as a table.

    Per task, ID and OOD progress (mean ±half-width of its 95 % interval), the overall score, and
    the paired difference with the row above (same round only)."""
    from wallbench.leaderboard.table import board_rows, columns, fmt_paired, fmt_score, pct, row_json

    entries = _entries(_root(root), round_)
    rows = board_rows(entries)
    if as_json:
        print(json.dumps([row_json(r) for r in rows], indent=2, ensure_ascii=False))
        return
    if not rows:
        console.print(Text(f"no entries in {_root(root)}"))
        return
    cols = columns(entries)
    table = Table(
        title=Text(f"leaderboard {_root(root)}"),
        caption=Text(
            "progress: mean % ±half-width of the 95 % interval; vs. above: paired difference in points "
            "[95 % interval] and sign-test p; (privileged): read the simulator, an upper bound"
        ),
    )
    table.add_column("#", justify="right")
    table.add_column("entry")
    table.add_column("round")
    for col in cols:
        table.add_column(Text(col.label), justify="right")
    table.add_column("overall", justify="right")
    table.add_column("vs. above", justify="right")
    for row in rows:
        e = row.entry
        label = Text(e.label, style="" if e.revealed else "dim")
        if e.privileged:
            label.append(" (privileged)", style="yellow")
        table.add_row(
            str(row.rank),
            label,
            Text(e.round),
            *(Text(fmt_score(e.score(c.task, c.split))) for c in cols),
            Text(f"{pct(e.overall)} %"),
            Text(fmt_paired(row)),
        )
    console.print(table)


@leaderboard_app.command("build")
def build_cmd(
    out: Path = typer.Option(..., "--out", help="The site's folder (created; its files are overwritten)."),
    root: Path | None = root_option(),
    videos: Path | None = typer.Option(
        None,
        "--videos",
        help="The rounds folder (scoring/rounds): the videos of closed rounds' entries, DIR/<round>/videos/<code>/, "
        "are copied into the site and linked (an open round's never are).",
    ),
) -> None:
    """A static site (index.html and one page per entry) that works offline: no server, nothing fetched."""
    from wallbench.errors import ConfigError
    from wallbench.leaderboard.site import build_site

    entries = _entries(_root(root), None)
    try:
        index = build_site(entries, out, videos)
    except ConfigError as exc:
        raise _fail(exc) from None
    console.print(Text(f"{len(entries)} entries: {index}"), soft_wrap=True)
