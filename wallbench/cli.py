"""The ``wallbench`` command line."""

from __future__ import annotations

import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help="wallbench: the WALL-OSS manipulation tasks in MuJoCo, with stage-wise progress rubrics, "
    "ID/OOD variants and scripted experts. Run 'wallbench COMMAND --help' for each command.",
    no_args_is_help=True,
    add_completion=False,
)
console = Console()


def _setup_rendering() -> None:
    """Offscreen rendering for the whole command (before anything imports mujoco)."""
    os.environ.setdefault("MUJOCO_GL", "egl")


def _make_config(policy: str, **options):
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


def _task_list(tasks: str) -> list[str]:
    from wallbench.registry import task_table

    known = [row["task"] for row in task_table()]
    if tasks == "all":
        return known
    chosen = [t.strip() for t in tasks.split(",") if t.strip()]
    unknown = [t for t in chosen if t not in known]
    if unknown:
        raise typer.BadParameter(f"unknown task {unknown[0]!r}; tasks: {', '.join(known)}")
    return chosen


def _store(url: str):
    """The results store, or a usage error naming the file and what is wrong (before anything runs)."""
    from wallbench.errors import ConfigError
    from wallbench.evaluation.store import ResultsStore

    try:
        return ResultsStore(url)
    except ConfigError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def _run_of(results, prefix: str) -> str:
    """A full run id from a unique prefix, or a usage error listing the candidates."""
    from wallbench.errors import ConfigError

    try:
        return results.resolve_run(prefix)
    except ConfigError as exc:
        raise typer.BadParameter(str(exc)) from None


def _verified(results, run_id: str):
    """The run's records after its hash chain checked out; exit 1 saying what was tampered with."""
    from wallbench.evaluation.records import load_records
    from wallbench.evaluation.store import TamperedRunError

    try:
        return load_records(results, run_id)
    except TamperedRunError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None


def _serve_help() -> str:
    from wallbench.evaluation.policies import ADAPTERS

    servable = "; ".join(f"{a.form}: {a.summary}" for a in ADAPTERS.values() if a.serve_refusal is None)
    refused = ", ".join(a.form for a in ADAPTERS.values() if a.serve_refusal is not None)
    return f"Spec of a policy wallbench loads itself. {servable}. Not servable: {refused}."


def _policy_help() -> str:
    from wallbench.evaluation.policies import spec_help

    return "Policy spec. " + spec_help() + "."


@app.command("tasks")
def tasks_cmd(as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table.")) -> None:
    """List the tasks with their Gymnasium ids, rubric stages and variant axes."""
    from wallbench.engine.spec import load_task
    from wallbench.registry import task_table

    rows = []
    for row in task_table():
        spec = load_task(row["task"])
        rows.append(
            {
                **row,
                "stages": [
                    {"name": s.name, "weight": s.weight, "hold_steps": s.hold_steps, "subtask": s.subtask}
                    for s in spec.rubric
                ],
                "axes": list(spec.axes),
                "ood_axes": list(spec.ood_axes),
            }
        )
    if as_json:
        print(json.dumps(rows, indent=2))
        return
    table = Table(title="wallbench tasks (split='id' | 'ood'; ood_axes= picks single OOD axes)")
    for col in ("gym id", "paper task", "stages (weight)", "OOD axes", "step limit"):
        table.add_column(col)
    for row in rows:
        stages = "\n".join(f"{s['name']} ({s['weight']:g})" for s in row["stages"])
        table.add_row(
            row["gym_id"] + (" [zero-shot]" if row["zero_shot"] else ""),
            row["paper_task"],
            stages,
            ", ".join(row["ood_axes"]),
            str(row["max_episode_steps"]),
        )
    console.print(table)


@app.command("demo")
def demo_cmd(
    task: str = typer.Argument(..., help="Task id, e.g. PickPlaceCup (see 'wallbench tasks')."),
    split: str = typer.Option("id", help="'id' or 'ood'."),
    ood_axes: str | None = typer.Option(None, help="Comma-separated OOD axes (with --split ood); default all."),
    seed: int = typer.Option(0, help="Episode seed."),
    video: Path | None = typer.Option(None, help="Write an annotated mp4 here."),
    view: str = typer.Option("tiled", help="tiled (head + both wrists), face or overview."),
    size: int = typer.Option(256, help="Camera image size in pixels."),
    preset: str = typer.Option("fast", help="Render preset: fast (CPU) or quality (shadows, reflections)."),
) -> None:
    """Run a task's scripted expert for one episode; optionally write a video."""
    _setup_rendering()
    from wallbench.demo import run_demo

    _task_list(task)
    axes = [a.strip() for a in ood_axes.split(",")] if ood_axes else None
    result = run_demo(
        task, split=split, seed=seed, video=video, view=view, image_size=size, preset=preset, ood_axes=axes
    )
    for step, text in result.policy_subtasks:
        console.print(f"  step {step:4d}  {text}")
    reached = ", ".join(
        f"{s['name']}@{s['reached_step']}"
        if s["reached"]
        else (f"{s['name']} (n/a)" if not s["applicable"] else f"{s['name']} (not reached)")
        for s in result.stages
    )
    console.print(
        f"{task} split={split} seed={seed}: success={result.success} progress={result.progress:.2f} "
        f"steps={result.steps} wall={result.wall_s:.1f}s"
    )
    console.print(f"stages: {reached}")
    if video:
        console.print(f"video: {video}")


@app.command("bench")
def bench_cmd(
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all'."),
    steps: int = typer.Option(200, help="Control steps per timed block."),
    reps: int = typer.Option(15, help="Alternating env/raw-physics block pairs; rates and overhead are their medians."),
    preset: str = typer.Option("fast", help="Render preset of the rendered-step figure."),
    one_core: bool = typer.Option(True, help="Pin to one core (and one llvmpipe thread)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Time env.step against raw physics, resets, and rendered steps (three 224x224 cameras)."""
    _setup_rendering()
    core = None
    if one_core:
        from wallbench.bench import pin_to_one_core

        core = pin_to_one_core()
    from wallbench.bench import bench_task, versions

    rows = [bench_task(t, steps=steps, reps=reps, preset=preset) for t in _task_list(tasks)]
    if as_json:
        print(json.dumps({"versions": versions(), "core": core, "rows": rows}, indent=2))
        return
    table = Table(title=f"wallbench bench ({'one core' if one_core else 'all cores'}, render preset {preset})")
    for col in (
        "task",
        "env.step/s",
        "raw physics steps/s",
        "mj_step/s",
        "overhead",
        "reset ms",
        "ee_pose step/s",
        "expert episode step/s",
        "3x224² rendered step/s",
    ):
        table.add_column(col, justify="right")
    for r in rows:
        table.add_row(
            r["task"],
            f"{r['env_steps_per_s']:.0f}",
            f"{r['raw_steps_per_s']:.0f}",
            f"{r['raw_mj_steps_per_s']:.0f}",
            f"{r['overhead_ratio']:.2f}x",
            f"{r['reset_ms']:.1f}",
            f"{r['ee_pose_steps_per_s']:.0f}",
            f"{r['manipulation_steps_per_s']:.0f}",
            f"{r['rendered_steps_per_s']:.0f}",
        )
    console.print(table)
    console.print(f"versions: {versions()}; physics substeps per control step: {rows[0]['substeps']}")


@app.command("bench-transport")
def bench_transport_cmd(
    steps: int = typer.Option(300, help="Round trips timed."),
    image_size: int = typer.Option(224, help="Camera image size (three cameras)."),
) -> None:
    """Per-step overhead of the websocket policy adapter over an in-process policy, on loopback."""
    _setup_rendering()
    from wallbench.bench import bench_transport

    print(json.dumps(bench_transport(steps=steps, image_size=image_size), indent=2))


@app.command("expert-check")
def expert_check_cmd(
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all'."),
    splits: str = typer.Option("id,ood", help="Comma-separated splits."),
    episodes: int = typer.Option(50, help="Expert episodes per task and split."),
    zero_episodes: int = typer.Option(20, help="Zero-action episodes per task, split and zero policy."),
    workers: int = typer.Option(1, help="Worker processes."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Success rate and mean progress of the scripted experts, and of zero-action policies."""
    _setup_rendering()
    from rich.progress import Progress

    from wallbench.checks import plan, run_checks, summarize

    jobs = plan(_task_list(tasks), [s.strip() for s in splits.split(",")], episodes, zero_episodes)
    with Progress(console=console, transient=True) as bar:
        handle = bar.add_task("episodes", total=sum(len(j) for j in jobs.values()))
        records = run_checks(jobs, workers=workers, on_record=lambda _r: bar.advance(handle))
    summary = summarize(records)
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    table = Table(title="expert check (seeds: wallbench.seeding.episode_seed(task, split, index))")
    columns = ("task", "split", "policy", "episodes", "success", "mean progress", "mean steps", "max steps", "physics")
    for col in (*columns, "first touch right"):
        table.add_column(col, justify="right")
    for r in summary:
        touch = " ".join(f"{k} {100 * v['accuracy']:.0f}%" for k, v in r["first_touch"].items()) or "-"
        table.add_row(
            r["task"],
            r["split"],
            r["policy"],
            str(r["episodes"]),
            f"{100 * r['success_rate']:.0f}%",
            f"{100 * r['mean_progress']:.1f}%",
            f"{r['mean_steps']:.0f}",
            str(r["max_steps"]),
            str(r["physics_failures"]),
            touch,
        )
    console.print(table)
    failed = [(r["task"], r["split"], r["failed_seeds"]) for r in summary if r["failed_seeds"]]
    for task, split, seeds in failed:
        console.print(f"expert failures {task}/{split}: seeds {seeds}")


@app.command("eval")
def eval_cmd(
    policy: str = typer.Option(..., help=_policy_help()),
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all'."),
    splits: str = typer.Option("id,ood", help="Comma-separated splits."),
    episodes: int = typer.Option(10, help="Episodes per task and split (indices 0..N-1; seeds episode_seed)."),
    workers: int = typer.Option(1, help="Worker processes (or Ray actors)."),
    backend: str = typer.Option("local", help="local (worker processes) or ray (a local Ray runtime, or RAY_ADDRESS)."),
    store: str = typer.Option("sqlite:///wallbench_results.db", help="Results store: an SQLAlchemy URL."),
    replan: int = typer.Option(1, help="Actions executed from each chunk before asking the policy again."),
    deadline: float = typer.Option(
        30.0, help="Longest one reset() or act() call may take (s); longer stops its worker and fails the episode."
    ),
    obs_mode: str = typer.Option(
        "rgb",
        help=(
            "Observations for in-process policies: rgb, state (proprioception), rgb+state, or "
            "state+privileged / rgb+state+privileged (object poses too: the run is marked privileged)."
        ),
    ),
    image_size: int = typer.Option(224, help="Camera image size (px)."),
    cameras: str = typer.Option("face_view,left_wrist_view,right_wrist_view", help="Comma-separated cameras."),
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
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Evaluate a policy: episodes in worker processes, one record each in the results store.

    Running the same command again resumes: episodes already recorded are skipped."""
    _setup_rendering()
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from wallbench.errors import SetupError
    from wallbench.evaluation.runner import jobs_for, run_jobs
    from wallbench.evaluation.stats import failures_by_kind, summarize

    config = _make_config(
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
    )
    from wallbench.errors import ConfigError
    from wallbench.export.dataset import check_new_dataset, staging_for

    results = _store(store)
    if export_dataset is not None:
        try:
            check_new_dataset(export_dataset)
        except ConfigError as exc:
            raise typer.BadParameter(str(exc)) from None
    jobs = jobs_for(
        _task_list(tasks),
        [s.strip() for s in splits.split(",")],
        episodes,
        video_dir=str(video_dir) if video_dir else None,
        videos=videos,
        rerun_dir=str(rerun_dir) if rerun_dir else None,
        capture_dir=str(staging_for(export_dataset)[0]) if export_dataset else None,
    )
    run_id = config.run_id()
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"))
    try:
        with Progress(*columns, TimeElapsedColumn(), TimeRemainingColumn(), console=console, transient=True) as bar:
            handle = bar.add_task(f"run {run_id}", total=len(jobs))
            written = run_jobs(
                config,
                jobs,
                results,
                workers=workers,
                on_record=lambda _r: bar.advance(handle),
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
    records = [r for r in _verified(results, run_id) if r.key in wanted]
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
    title = f"run {run_id} ({policy}{', PRIVILEGED' if privileged else ''}) in {store}; resumed {resumed} episode(s)"
    table = Table(title=title)
    columns = ("task", "split", "episodes", "mean progress [95% CI]", "success [95% CI]", "failed (in means)")
    for col in (*columns, "latency"):
        table.add_column(col, justify="right")
    for r in summary:
        lo, hi = r["progress_ci95"]
        slo, shi = r["success_ci95"]
        table.add_row(
            r["task"],
            r["split"],
            str(r["episodes"]),
            f"{100 * r['mean_progress']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}]",
            f"{100 * r['success_rate']:.0f}% [{100 * slo:.0f}, {100 * shi:.0f}]",
            ", ".join(f"{k} {v['count']}" for k, v in r["failures"].items()) or "0",
            f"{r['mean_latency_ms']:.2f} ms" if r["mean_latency_ms"] is not None else "-",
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
        _print_export(export_dataset, exported)
    for c in checks:
        console.print(f"{'ok  ' if c.ok else 'WARN'} {c.name}: {c.detail}", style=None if c.ok else "bold yellow")


@app.command("compare")
def compare_cmd(
    run_a: str = typer.Argument(..., help="Run id or a unique prefix of one (see 'wallbench runs')."),
    run_b: str = typer.Argument(..., help="Run id (or prefix) compared against RUN_A (differences are B - A)."),
    store: str = typer.Option("sqlite:///wallbench_results.db", help="Results store: an SQLAlchemy URL."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
) -> None:
    """Paired differences of two runs on identical seeds, with 95 % bootstrap intervals (verified records only)."""
    from wallbench.evaluation.stats import paired

    results = _store(store)
    run_a, run_b = _run_of(results, run_a), _run_of(results, run_b)
    known = {run.run_id: run.config for run in results.runs()}
    rows = paired(_verified(results, run_a), _verified(results, run_b))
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


def _print_export(out: Path, exported: dict) -> None:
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


runs_app = typer.Typer(
    help="Runs in a results store: list them, show one, verify its hash chain. Run ids may be unique prefixes.",
    invoke_without_command=True,
)
app.add_typer(runs_app, name="runs")
STORE_OPTION = typer.Option("sqlite:///wallbench_results.db", "--store", help="Results store: an SQLAlchemy URL.")


@runs_app.callback()
def runs_main(ctx: typer.Context, store: str = STORE_OPTION) -> None:
    """With no command: the list of runs."""
    if ctx.invoked_subcommand is None:
        runs_list_cmd(store=store, as_json=False)


@runs_app.command("list")
def runs_list_cmd(
    store: str = STORE_OPTION, as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table.")
) -> None:
    """Every run: id, policy, tasks, episodes recorded of those asked for, when it was created."""
    results = _store(store)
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
    store: str = STORE_OPTION,
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of text."),
) -> None:
    """A run's configuration, its chain's state, and its summary (verified records only)."""
    from wallbench.evaluation.stats import failures_by_kind, summarize

    results = _store(store)
    run_id = _run_of(results, run)
    info = next(r for r in results.runs() if r.run_id == run_id)
    check = results.verify(run_id)
    records = _verified(results, run_id)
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
    store: str = STORE_OPTION,
) -> None:
    """Recompute the run's hash chain; exit 1 on any edited, deleted, inserted or reordered record."""
    results = _store(store)
    run_id = _run_of(results, run)
    check = results.verify(run_id)
    if not check.ok:
        console.print(f"run {run_id}: FAILED verification ({len(check.problems)} problem(s))", style="bold red")
        for problem in check.problems:
            console.print(f"  {problem}", highlight=False)
        raise typer.Exit(1)
    console.print(f"run {run_id}: {check.episodes} episode(s) verified; chain head {check.head}")


demos_app = typer.Typer(help="Expert demonstrations.", no_args_is_help=True)
app.add_typer(demos_app, name="demos")


@demos_app.command("export")
def demos_export_cmd(
    out: Path = typer.Option(..., "--out", help="A new folder for the LeRobotDataset (v3)."),
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all' (zero-shot tasks are skipped)."),
    splits: str = typer.Option("id", help="Comma-separated splits."),
    episodes: int = typer.Option(50, help="Episodes per task and split (indices 0..N-1; seeds episode_seed)."),
    workers: int = typer.Option(1, help="Worker processes (or Ray actors)."),
    backend: str = typer.Option("local", help="local (worker processes) or ray."),
    image_size: int = typer.Option(224, help="Camera image size (px)."),
    cameras: str = typer.Option("face_view,left_wrist_view,right_wrist_view", help="Comma-separated cameras."),
    include_failures: bool = typer.Option(False, "--include-failures", help="Keep episodes the expert failed."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of text."),
) -> None:
    """Export scripted-expert demonstrations, with subtask annotations, as a LeRobotDataset (v3).

    Actions are in the expert's ee_pose control mode. Interrupted? Run the same command again: the
    episodes already captured are kept."""
    _setup_rendering()
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from wallbench.errors import ConfigError
    from wallbench.export.dataset import check_new_dataset, demonstration_tasks, export_episodes

    try:
        check_new_dataset(out)
        chosen, skipped = demonstration_tasks(_task_list(tasks), named=tasks != "all")
    except ConfigError as exc:
        raise typer.BadParameter(str(exc)) from None
    if not chosen:
        raise typer.BadParameter("no task with demonstrations chosen")
    split_list = [s.strip() for s in splits.split(",")]
    config = _make_config("expert", image_size=image_size, cameras=[c.strip() for c in cameras.split(",")])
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
            source={"kind": "demonstrations"},
            on_resume=lambda already: bar.update(handle, completed=already),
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
    _print_export(out, exported)


@app.command("serve-policy")
def serve_policy_cmd(
    policy: str = typer.Argument(..., help=_serve_help()),
    host: str = typer.Option("127.0.0.1", help="Interface to listen on (0.0.0.0: every interface; then set --token)."),
    port: int = typer.Option(8000, help="TCP port (0: any free port, printed at start)."),
    action_dim: int = typer.Option(20, help="Action size told to the policy when a client sends no reset frame."),
    max_connections: int = typer.Option(
        4, help="Connections served at once (each has its own policy); more are refused with HTTP 503."
    ),
    handshake_timeout: float = typer.Option(
        10.0, help="Seconds a client has to complete the websocket opening handshake before it is dropped."
    ),
    idle_timeout: float = typer.Option(
        300.0,
        help="Seconds the server waits for a client's next complete frame; a client silent longer is disconnected.",
    ),
    max_frame_mb: float = typer.Option(
        2.0,
        help="Largest request frame, MiB. Three 224x224x3 uint8 images are 3 x 150,528 B = 441 KiB, state and "
        "framing under 1 KiB: 2 MiB is a 4.6x margin. A larger frame closes its connection with code 1009 "
        "(message too big); other clients are served on.",
    ),
    token: str | None = typer.Option(
        None,
        envvar="WALLBENCH_POLICY_TOKEN",
        help="Shared token clients must send as 'Authorization: Api-Key TOKEN' (or 'Bearer TOKEN'); without it "
        "HTTP 401, a wrong one HTTP 403. Prefer the environment variable: a command-line argument is visible "
        "to other users in ps. Unset: no authentication.",
        show_default=False,
    ),
    allow_origin: list[str] = typer.Option(
        [],
        "--allow-origin",
        help="A browser Origin allowed to connect, e.g. http://localhost:3000 (repeatable). Connections carrying "
        "any other Origin header are refused with HTTP 403; non-browser clients send none.",
        show_default=False,
    ),
    debug: bool = typer.Option(
        False, "--debug", help="Send clients (and print) full tracebacks instead of one-line errors."
    ),
) -> None:
    """Serve a wallbench policy over the openpi websocket protocol (msgpack-numpy; GET /healthz)."""
    from wallbench.errors import ConfigError
    from wallbench.evaluation.policies import serve_refusal
    from wallbench.evaluation.websocket import serve

    refusal = serve_refusal(policy)
    if refusal is not None:
        console.print(refusal, style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(2)

    def ready(server) -> None:
        bound_host, bound_port = server.socket.getsockname()[:2]
        auth = "token required" if token else "no token: anyone who can reach the port can use the policy"
        console.print(
            f"serving {policy} on ws://{bound_host}:{bound_port} (health: http://{bound_host}:{bound_port}/healthz; "
            f"{auth}; at most {max_connections} connections)",
            markup=False,
            soft_wrap=True,
        )
        if not token and bound_host not in ("127.0.0.1", "::1", "localhost"):
            console.print(f"warning: listening on {bound_host} without --token", style="bold yellow")

    try:
        serve(
            policy,
            host=host,
            port=port,
            action_dim=action_dim,
            ready=ready,
            max_connections=max_connections,
            handshake_timeout=handshake_timeout,
            idle_timeout=idle_timeout,
            max_frame_bytes=int(max_frame_mb * (1 << 20)),
            token=token or None,
            allow_origins=allow_origin,
            debug=debug,
        )
    except ConfigError as exc:
        console.print(str(exc), style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(2) from None
    except OSError as exc:
        console.print(f"cannot serve {policy} on {host}:{port}: {exc}", style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(1) from None
    except KeyboardInterrupt:
        console.print("stopped")


@app.command("golden")
def golden_cmd(
    tasks: str = typer.Option("all", help="Comma-separated task ids, or 'all'."),
    write: Path | None = typer.Option(None, help="Write the checksums to this JSON file."),
) -> None:
    """Print (or write) the golden trajectory checksums the test suite checks against."""
    import mujoco

    from wallbench.golden import SEED, STEPS, compute_all

    data = {"mujoco": mujoco.__version__, "seed": SEED, "steps": STEPS, "checksums": compute_all(_task_list(tasks))}
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    if write:
        write.parent.mkdir(parents=True, exist_ok=True)
        write.write_text(text)
        console.print(f"wrote {write}")
    else:
        sys.stdout.write(text)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
