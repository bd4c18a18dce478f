"""``wallbench runs``: list, show and verify the runs of a results store."""

from __future__ import annotations

import json

import typer
from rich.table import Table

from wallbench.cli.common import (
    app,
    console,
    json_option,
    open_store,
    run_of,
    store_option,
    verified,
)

runs_app = typer.Typer(
    help="Runs in a results store: list them, show one, verify its hash chain. Run ids may be unique prefixes.",
    invoke_without_command=True,
)
app.add_typer(runs_app, name="runs")


@runs_app.callback()
def runs_main(ctx: typer.Context, store: str = store_option()) -> None:
    """With no command: the list of runs."""
    if ctx.invoked_subcommand is None:
        runs_list_cmd(store=store, as_json=False)


@runs_app.command("list")
def runs_list_cmd(
    store: str = store_option(), as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table.")
) -> None:
    """Every run: id, policy, tasks, episodes recorded of those asked for, when it was created."""
    results = open_store(store)
    rows = []
    for run in results.runs():
        planned = results.planned(run.run_id)
        rows.append(
            {
                "run": run.run_id,
                "policy": run.config.get("policy", "?"),
                "tasks": sorted({t for t, _, _ in planned}),
                "episodes": run.episodes,
                "planned": len(planned),
                "created": run.created,
            }
        )
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table(title=f"runs in {store}")
    for col in ("run", "policy", "tasks", "episodes", "created"):
        table.add_column(col)
    for r in rows:
        table.add_row(
            r["run"][:8], r["policy"], ", ".join(r["tasks"]) or "-", f"{r['episodes']}/{r['planned']}", r["created"]
        )
    console.print(table)


@runs_app.command("show")
def runs_show_cmd(
    run: str = typer.Argument(..., help="Run id or a unique prefix."),
    store: str = store_option(),
    as_json: bool = json_option("text"),
) -> None:
    """A run's configuration, its chain's state, and its summary (verified records only)."""
    from wallbench.evaluation.stats import failures_by_kind, summarize

    results = open_store(store)
    run_id = run_of(results, run)
    info = next(r for r in results.runs() if r.run_id == run_id)
    check = results.verify(run_id)
    records = verified(results, run_id)
    out = {
        "run": run_id,
        "created": info.created,
        "config": info.config,
        "verified": check.ok,
        "head": check.head,
        "summary": summarize(records),
        "failures": failures_by_kind(records),
    }
    if as_json:
        print(json.dumps(out, indent=2))
        return
    console.print(f"run {run_id} created {info.created}: {len(records)} episode(s), chain head {check.head}")
    for key, value in info.config.items():
        if key != "harness":
            console.print(f"  {key}: {value}", highlight=False)
    for row in out["summary"]:
        console.print(
            f"  {row['task']}/{row['split']}: {row['episodes']} episode(s), "
            f"progress {100 * row['mean_progress']:.1f}%, success {100 * row['success_rate']:.0f}%, "
            f"failed {row['failed']}",
            highlight=False,
        )
    for kind, entry in out["failures"].items():
        ex = entry["example"]
        console.print(
            f"  {kind}: {entry['count']}, e.g. {ex['task']}/{ex['split']} #{ex['episode_index']}: {ex['reason']}"
        )


@runs_app.command("verify")
def runs_verify_cmd(
    run: str = typer.Argument(..., help="Run id or a unique prefix."),
    store: str = store_option(),
) -> None:
    """Recompute the run's hash chain; exit 1 on any edited, deleted, inserted or reordered record."""
    results = open_store(store)
    run_id = run_of(results, run)
    check = results.verify(run_id)
    if not check.ok:
        console.print(f"run {run_id}: FAILED verification ({len(check.problems)} problem(s))", style="bold red")
        for problem in check.problems:
            console.print(f"  {problem}", highlight=False)
        raise typer.Exit(1)
    console.print(f"run {run_id}: {check.episodes} episode(s) verified; chain head {check.head}")
