"""The harness's own commands: tasks, demo, bench, bench-transport, expert-check, golden."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import typer
from rich.table import Table

from wallbench.cli.common import (
    app,
    console,
    json_option,
    setup_rendering,
    splits_option,
    task_list,
    tasks_option,
)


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
    table = Table(
        title="gym id: wallbench/<task>-v<N>;  * zero-shot (no demonstrations)",
        title_justify="left",
    )
    table.add_column("task", no_wrap=True)
    table.add_column("stages (weight)", no_wrap=True)
    table.add_column("OOD axes")
    table.add_column("steps", justify="right", no_wrap=True)
    for row in rows:
        name = row["gym_id"].removeprefix("wallbench/") + (" *" if row["zero_shot"] else "")
        table.add_row(
            f"{name}\n[dim]{row['paper_task']}[/dim]",
            "\n".join(f"{s['name']} ({s['weight']:g})" for s in row["stages"]),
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
    setup_rendering()
    from wallbench.tools.demo import run_demo

    task_list(task)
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
    tasks: str = tasks_option(),
    steps: int = typer.Option(200, help="Control steps per timed block."),
    reps: int = typer.Option(15, help="Alternating env/raw-physics block pairs; rates and overhead are their medians."),
    preset: str = typer.Option("fast", help="Render preset of the rendered-step figure."),
    one_core: bool = typer.Option(True, help="Pin to one core (and one llvmpipe thread)."),
    as_json: bool = json_option(),
) -> None:
    """Time env.step against raw physics, resets, a task's first make (its scene built and compiled),
    and rendered steps (three 224x224 cameras)."""
    setup_rendering()
    core = None
    if one_core:
        from wallbench.tools.bench import pin_to_one_core

        core = pin_to_one_core()
    from wallbench.tools.bench import bench_task, versions

    rows = [bench_task(t, steps=steps, reps=reps, preset=preset) for t in task_list(tasks)]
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
        "first make s",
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
            f"{r['first_make_s']:.2f}",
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
    setup_rendering()
    from wallbench.tools.bench import bench_transport

    print(json.dumps(bench_transport(steps=steps, image_size=image_size), indent=2))


@app.command("expert-check")
def expert_check_cmd(
    tasks: str = tasks_option(),
    splits: str = splits_option("id,ood"),
    episodes: int = typer.Option(50, help="Expert episodes per task and split."),
    zero_episodes: int = typer.Option(20, help="Zero-action episodes per task, split and zero policy."),
    workers: int = typer.Option(1, help="Worker processes."),
    as_json: bool = json_option(),
) -> None:
    """Success rate and mean progress of the scripted experts, and of zero-action policies."""
    setup_rendering()
    from rich.progress import Progress

    from wallbench.tools.expert_check import plan, run_checks, summarize

    jobs = plan(task_list(tasks), [s.strip() for s in splits.split(",")], episodes, zero_episodes)
    with Progress(console=console, transient=True) as bar:
        handle = bar.add_task("episodes", total=sum(len(j) for j in jobs.values()))
        records = run_checks(jobs, workers=workers, on_record=lambda _r: bar.advance(handle))
    summary = summarize(records)
    if as_json:
        print(json.dumps(summary, indent=2))
        return
    console.print(expert_check_table(summary))
    for r in summary:
        if r["first_touch"]:
            touch = ", ".join(f"{k} {100 * v['accuracy']:.0f} %" for k, v in r["first_touch"].items())
            console.print(f"first touch right, {r['task']} {r['split']} {r['policy']}: {touch}")
    for r in summary:
        if r["failed_seeds"]:
            console.print(f"expert failures {r['task']}/{r['split']}: seeds {r['failed_seeds']}")


def expert_check_table(summary: list[dict]) -> Table:
    """The expert check as one row per task and split and a column per policy (its success rate
    over its mean progress): readable at 80 columns, what a log or a pipe gets."""
    from rich import box

    known = ("expert", "random_choice", "zero_delta", "zero_joint")
    present = {r["policy"] for r in summary}
    policies = [p for p in known if p in present] + sorted(present - set(known))
    by_key = {(r["task"], r["split"], r["policy"]): r for r in summary}
    table = Table(
        title="expert check: success rate over mean progress; (n) episodes per task and split",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
        collapse_padding=True,
    )
    table.add_column("task", no_wrap=True)
    table.add_column("split", no_wrap=True)
    for policy in policies:
        n = max(r["episodes"] for r in summary if r["policy"] == policy)
        table.add_column(policy.replace("_", "\n") + f"\n({n})", justify="right", no_wrap=True)
    table.add_column("expert\nsteps\nmean/max", justify="right", no_wrap=True)
    table.add_column("physics\nfails", justify="right", no_wrap=True)
    previous = None
    for task, split in dict.fromkeys((r["task"], r["split"]) for r in summary):
        rows = {p: by_key.get((task, split, p)) for p in policies}
        cells = [
            "-" if r is None else f"{100 * r['success_rate']:.0f}%\n{100 * r['mean_progress']:.1f}%"
            for r in rows.values()
        ]
        expert = rows.get("expert")
        steps = "-" if expert is None else f"{expert['mean_steps']:.0f}/{expert['max_steps']}"
        physics = sum(r["physics_failures"] for r in rows.values() if r is not None)
        table.add_row(task if task != previous else "", split, *cells, steps, str(physics))
        previous = task
    return table


@app.command("golden")
def golden_cmd(
    tasks: str = tasks_option(),
    write: Path | None = typer.Option(None, help="Write the checksums to this JSON file."),
) -> None:
    """Print (or write) the golden trajectory checksums the test suite checks against."""
    import mujoco

    from wallbench.tools.golden import SEED, STEPS, compute_all

    data = {"mujoco": mujoco.__version__, "seed": SEED, "steps": STEPS, "checksums": compute_all(task_list(tasks))}
    text = json.dumps(data, indent=2, sort_keys=True) + "\n"
    if write:
        write.parent.mkdir(parents=True, exist_ok=True)
        write.write_text(text)
        console.print(f"wrote {write}")
    else:
        sys.stdout.write(text)
