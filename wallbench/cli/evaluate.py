"""``wallbench eval`` and ``wallbench compare``."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.table import Table

from wallbench.cli.common import (
    app,
    backend_option,
    cameras_option,
    console,
    episodes_option,
    image_size_option,
    json_option,
    make_config,
    ood_axes_list,
    open_store,
    policy_help,
    print_export,
    run_of,
    setup_rendering,
    splits_option,
    store_option,
    task_list,
    tasks_option,
    verified,
    workers_option,
)

if TYPE_CHECKING:
    from wallbench.evaluation.records import EpisodeRecord


def _episode_line(record: EpisodeRecord) -> str:
    """One recorded episode in a line, for a log: where it is, its progress, how it ended."""
    ended = f", {record.failure_kind}" if record.failure_kind else ""
    outcome = "success" if record.success else "no success"
    return (
        f"{record.task}/{record.split} #{record.episode_index}: progress {record.progress:.3f}, "
        f"{outcome}, {record.steps} steps{ended}"
    )


@app.command("eval")
def eval_cmd(
    policy: str = typer.Option(..., help=policy_help()),
    tasks: str = tasks_option(),
    splits: str = splits_option("id,ood"),
    ood_axes: str = typer.Option(
        "",
        help="Comma-separated OOD axes the ood split varies (the others keep their ID value; see "
        "'wallbench tasks'); default: all of each task's.",
    ),
    episodes: int = episodes_option(10),
    workers: int = workers_option(),
    backend: str = backend_option(),
    store: str = store_option(),
    replan: int = typer.Option(1, help="Actions executed from each chunk before asking the policy again."),
    deadline: float = typer.Option(
        30.0, help="Longest one reset() or act() call may take (s); longer stops its worker and fails the episode."
    ),
    obs_mode: str = typer.Option(
        "rgb",
        help=(
            "Observations for in-process policies: rgb, state (proprioception), rgb+state, "
            "state+privileged / rgb+state+privileged (object poses too: the run is marked privileged), or "
            "flat (one float32 vector of proprioception and object poses, instruction in the episode info; "
            "privileged)."
        ),
    ),
    image_size: int = image_size_option(),
    cameras: str = cameras_option(),
    video_dir: Path | None = typer.Option(None, help="Write annotated mp4s of episodes here."),
    videos: int = typer.Option(
        1, help="With --video-dir / --rerun-dir: the first N episodes of each task and split (-1: all)."
    ),
    rerun_dir: Path | None = typer.Option(
        None, help="Write rerun recordings (.rrd: cameras, actions, progress, stage and subtask events) here."
    ),
    export_dataset: Path | None = typer.Option(
        None, help="Also write every episode of the run as a LeRobotDataset (v3) into this new folder."
    ),
    planner_url: str = typer.Option(
        "", help="--instructions llm: OpenAI-compatible endpoint (e.g. http://host:8000/v1)."
    ),
    planner_model: str = typer.Option("", help="--instructions llm: the chat model's name."),
    plan_every: int = typer.Option(40, help="--instructions llm: control steps between planner calls."),
    instructions: str = typer.Option(
        "flat", help="Instruction paradigm: flat, oracle, llm (a chat-model planner) or self."
    ),
    trust_pickles: bool = typer.Option(False, "--trust-pickles", help="Allow pickle-holding policy files (sb3: zips)."),
    check: bool = typer.Option(
        False, "--check", help="Protocol self-checks: instruction, diverse initial states, references."
    ),
    plot: Path | None = typer.Option(None, help="Also draw the run's per-task ID/OOD progress to this .png/.svg."),
    as_json: bool = json_option(),
) -> None:
    """Evaluate a policy: episodes in worker processes, one record each in the results store.

    Running the same command again resumes: episodes already recorded are skipped."""
    setup_rendering()
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from wallbench.errors import SetupError
    from wallbench.evaluation.runner import jobs_for, run_jobs
    from wallbench.evaluation.stats import failures_by_kind, summarize

    task_names = task_list(tasks)
    split_names = [s.strip() for s in splits.split(",")]
    axes = ood_axes_list(ood_axes, task_names, split_names)
    config = make_config(
        policy,
        replan=replan,
        deadline_s=deadline,
        obs_mode=obs_mode,
        image_size=image_size,
        instructions=instructions,
        trust_pickles=trust_pickles,
        planner_url=planner_url,
        planner_model=planner_model,
        plan_every=plan_every,
        cameras=[c.strip() for c in cameras.split(",") if c.strip()],
        ood_axes=axes,
    )
    from wallbench.errors import ConfigError
    from wallbench.export.dataset import check_new_dataset, staging_for

    results = open_store(store)
    if export_dataset is not None:
        try:
            check_new_dataset(export_dataset)
        except ConfigError as exc:
            raise typer.BadParameter(str(exc)) from None
    jobs = jobs_for(
        task_names,
        split_names,
        episodes,
        video_dir=str(video_dir) if video_dir else None,
        videos=videos,
        rerun_dir=str(rerun_dir) if rerun_dir else None,
        capture_dir=str(staging_for(export_dataset)[0]) if export_dataset else None,
    )
    run_id = config.run_id()
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"))
    unattended = not console.is_terminal  # no live bar (a log file, a pipe): a line per episode on stderr
    try:
        with Progress(*columns, TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
            handle = bar.add_task(f"run {run_id}", total=len(jobs))

            def on_record(record: EpisodeRecord) -> None:
                bar.advance(handle)
                if unattended:
                    typer.echo(f"run {run_id}: {_episode_line(record)}", err=True)

            written = run_jobs(
                config,
                jobs,
                results,
                workers=workers,
                on_record=on_record,
                backend=backend,
                on_resume=lambda already: bar.update(handle, completed=already),
                on_wait=lambda n: bar.update(
                    handle, description=f"run {run_id}: waiting for {n} episode(s) another eval holds"
                ),
            )
    except SetupError as exc:
        done = len(results.finished(run_id))
        typer.echo(
            f"error: {exc}\nthe run {run_id} stopped: no episode was recorded for this ({done} recorded before); "
            "fix the cause and run the same command again to go on",
            err=True,
        )
        raise typer.Exit(1) from None
    wanted = {j.key for j in jobs}
    records = [r for r in verified(results, run_id) if r.key in wanted]
    resumed = len(records) - written
    summary = summarize(records)
    exported = None
    if export_dataset is not None:
        from wallbench.export.dataset import assemble

        by_key = {r.key: r for r in records}
        try:
            exported = assemble(jobs, by_key, export_dataset, config, successes_only=False, source={"kind": "rollouts"})
        except ConfigError as exc:  # the run's records are in the store; only the dataset is not written
            console.print(f"run {run_id}: no dataset written: {exc}", style="bold red")
            raise typer.Exit(1) from None
    if plot is not None:
        from wallbench.tools.plot import plot_runs

        try:
            plot_runs([(policy, summary)], plot, title=f"run {run_id}")
        except ImportError as exc:  # the records are in the store; only the figure is not drawn
            typer.echo(f"error: run {run_id}: no figure drawn: {exc}", err=True)
            raise typer.Exit(1) from None
    checks = []
    if check:
        from wallbench.evaluation.checks import diversity_check, instruction_check, reference_checks

        checks = [instruction_check(config), diversity_check(records), *reference_checks(jobs, results, workers)]
    if as_json:
        out = {
            "run": run_id,
            "store": store,
            "config": config.public(),
            "summary": summary,
            "failures": failures_by_kind(records),
        }
        if check:
            out["checks"] = [asdict(c) for c in checks]
        if exported is not None:
            out["dataset"] = {
                "path": str(export_dataset),
                "episodes": exported["episodes"],
                "left_out": exported["left_out"],
            }
        print(json.dumps(out, indent=2))
        return
    privileged = any(r["privileged"] for r in summary)
    only = f", ood varies only {','.join(config.ood_axes)}" if config.ood_axes else ""
    title = (
        f"run {run_id} ({policy}{', PRIVILEGED' if privileged else ''}{only}) in {store}; resumed {resumed} episode(s)"
    )
    table = Table(title=title)
    table.add_column("task", no_wrap=True)
    table.add_column("split", no_wrap=True)
    for col in ("n", "progress\n[95% CI]", "success\n[95% CI]"):
        table.add_column(col, justify="right", no_wrap=True)
    table.add_column("failed\n(in means)", justify="right")
    table.add_column("act()", justify="right", no_wrap=True)
    for r in summary:
        lo, hi = r["progress_ci95"]
        slo, shi = r["success_ci95"]
        table.add_row(
            r["task"],
            r["split"],
            str(r["episodes"]),
            f"{100 * r['mean_progress']:.1f}%\n[{100 * lo:.0f}, {100 * hi:.0f}]",
            f"{100 * r['success_rate']:.0f}%\n[{100 * slo:.0f}, {100 * shi:.0f}]",
            "\n".join(f"{k} {v['count']}" for k, v in r["failures"].items()) or "0",
            f"{r['mean_latency_ms']:.1f} ms" if r["mean_latency_ms"] is not None else "-",
        )
    console.print(table)
    if privileged:
        console.print(
            "PRIVILEGED: the policy saw simulator state a real robot does not have (object poses, or the "
            "simulator itself); not comparable with image-and-proprioception policies.",
            style="bold yellow",
        )
    failures = failures_by_kind(records)
    if failures:
        total = sum(v["count"] for v in failures.values())
        console.print(
            f"{total} failed episode(s), in the means with the progress they had reached:", style="bold yellow"
        )
        for kind, entry in failures.items():
            ex = entry["example"]
            console.print(
                f"  {kind}: {entry['count']}, e.g. {ex['task']}/{ex['split']} #{ex['episode_index']}: {ex['reason']}",
                highlight=False,
            )
    if exported is not None:
        print_export(export_dataset, exported)
    for c in checks:
        console.print(f"{'ok  ' if c.ok else 'WARN'} {c.name}: {c.detail}", style=None if c.ok else "bold yellow")


@app.command("compare")
def compare_cmd(
    run_a: str = typer.Argument(..., help="Run id or a unique prefix of one (see 'wallbench runs')."),
    run_b: str = typer.Argument(..., help="Run id (or prefix) compared against RUN_A (differences are B - A)."),
    store: str = store_option(),
    as_json: bool = json_option(),
) -> None:
    """Paired differences of two runs on identical seeds, with 95 % bootstrap intervals (verified records only)."""
    from wallbench.evaluation.stats import paired

    results = open_store(store)
    run_a, run_b = run_of(results, run_a), run_of(results, run_b)
    known = {run.run_id: run.config for run in results.runs()}
    rows = paired(verified(results, run_a), verified(results, run_b))
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table(title=f"{known[run_b]['policy']} ({run_b}) minus {known[run_a]['policy']} ({run_a})")
    for col in ("task", "split", "pairs", "progress diff [95% CI]", "success diff [95% CI]", "B better / A better"):
        table.add_column(col, justify="right")
    for r in rows:
        (plo, phi), (slo, shi) = r["progress_diff_ci95"], r["success_diff_ci95"]
        table.add_row(
            r["task"],
            r["split"],
            str(r["pairs"]),
            f"{100 * r['progress_diff']:+.1f} [{100 * plo:+.1f}, {100 * phi:+.1f}]",
            f"{100 * r['success_diff']:+.0f} [{100 * slo:+.0f}, {100 * shi:+.0f}]",
            f"{r['b_better']} / {r['a_better']}",
        )
    console.print(table)
