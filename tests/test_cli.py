"""The command line, run as a user would (separate processes)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import imageio.v2 as imageio


def wallbench(*args: str, timeout: int = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), COLUMNS="200")
    return subprocess.run(
        [sys.executable, "-m", "wallbench.cli", *args], capture_output=True, text=True, timeout=timeout, env=env
    )


def test_help_explains_the_commands():
    out = wallbench("--help")
    assert out.returncode == 0
    for command in ("tasks", "demo", "bench", "expert-check", "golden"):
        assert command in out.stdout


def test_tasks_json_lists_stages_and_variants():
    out = wallbench("tasks", "--json")
    assert out.returncode == 0, out.stderr
    rows = {r["task"]: r for r in json.loads(out.stdout)}
    assert {"PickPlaceCup", "PlaceByColor"} <= set(rows)
    assert [s["name"] for s in rows["PickPlaceCup"]["stages"]] == [
        "plate_centered",
        "cup_upright",
        "handle_right",
        "cup_on_plate",
    ]
    assert "objects" in rows["PickPlaceCup"]["ood_axes"] and "colors" in rows["PlaceByColor"]["ood_axes"]


def test_demo_writes_a_video_of_the_whole_episode(tmp_path):
    video = tmp_path / "demo.mp4"
    out = wallbench("demo", "PlaceByColor", "--split", "ood", "--seed", "2", "--video", str(video), "--size", "96")
    assert out.returncode == 0, out.stderr
    assert "success=True" in out.stdout
    steps = int(out.stdout.split("steps=")[1].split()[0])
    frames = imageio.mimread(str(video), memtest=False)
    assert len(frames) == steps
    assert frames[0].shape[1] == 96 + 48  # head view and the wrist column


def test_demo_rejects_an_unknown_task():
    out = wallbench("demo", "MakeCoffee")
    assert out.returncode != 0
    assert "unknown task 'MakeCoffee'" in (out.stderr + out.stdout)


def test_serve_policy_refuses_the_simulator_reading_expert_at_start():
    """It used to start, report healthy, and fail every reset: the expert needs the episode's simulator."""
    out = wallbench("serve-policy", "expert", "--port", "0", timeout=60)
    assert out.returncode == 2
    assert "reads the simulator" in out.stdout and "Traceback" not in out.stdout + out.stderr


def test_compare_help_promises_nothing_that_does_not_exist():
    out = wallbench("compare", "--help")
    assert out.returncode == 0 and "--list" not in out.stdout


def test_eval_and_serve_policy_help_list_every_policy_form_of_the_registry():
    from wallbench.evaluation.policies import ADAPTERS

    eval_help = " ".join(wallbench("eval", "--help").stdout.split())
    serve_help = " ".join(wallbench("serve-policy", "--help").stdout.split())
    for adapter in ADAPTERS.values():
        head = adapter.form.split("[")[0].split(" ")[0]
        assert head in eval_help and head in serve_help, head
    assert "Not servable: expert, random_choice" in serve_help


def test_tasks_fits_80_columns_with_whole_ids_and_marks_zero_shot_tasks():
    from wallbench.registry import task_table

    out = subprocess.run(
        [sys.executable, "-m", "wallbench.cli", "tasks"],
        capture_output=True,
        text=True,
        env=dict(os.environ, COLUMNS="80"),
    )
    assert out.returncode == 0, out.stderr
    assert max(len(line) for line in out.stdout.splitlines()) <= 80
    for row in task_table():
        name = row["gym_id"].removeprefix("wallbench/")
        assert (f"{name} *" if row["zero_shot"] else name) in out.stdout, name


def test_expert_check_table_fits_80_columns_with_every_figure_whole():
    from rich.console import Console

    from wallbench.cli.tools import expert_check_table
    from wallbench.registry import task_table

    summary = [
        dict(
            task=row["task"],
            split=split,
            policy=policy,
            episodes=50,
            success_rate=0.98,
            mean_progress=0.995,
            mean_steps=1215.4,
            max_steps=1386,
            physics_failures=0,
        )
        for row in task_table()
        for split in ("id", "ood")
        for policy in ("expert", "random_choice", "zero_delta", "zero_joint")
    ]
    console = Console(width=80, record=True)
    console.print(expert_check_table(summary))
    text = console.export_text()
    assert "…" not in text  # nothing cut
    assert max(len(line.rstrip()) for line in text.splitlines()) <= 80
    assert "InstructionPickPlace" in text and "random" in text and "99.5%" in text and "1215/1386" in text


def test_doctor_gallery_and_plot_commands(tmp_path):
    doctor = wallbench("doctor", "--no-timing", "--json")
    assert doctor.returncode == 0, doctor.stderr
    assert json.loads(doctor.stdout)["ok"] is True
    gallery = wallbench("gallery", "--tasks", "PickPlaceCup", "--size", "64", "--out", str(tmp_path / "g"))
    assert gallery.returncode == 0, gallery.stderr
    assert {"gallery.png", "gallery.md", "PickPlaceCup_ood_overview.png"} <= {
        p.name for p in (tmp_path / "g").iterdir()
    }
    store = f"sqlite:///{tmp_path / 'r.db'}"
    args = ("--policy", "zero", "--tasks", "InstructionPickPlace", "--episodes", "2", "--store", store)
    run = wallbench("eval", *args, "--plot", str(tmp_path / "eval.png"), "--json")
    assert run.returncode == 0, run.stderr
    run_id = json.loads(run.stdout)["run"]
    # not a terminal: a line per episode on stderr, so an unattended run's log shows how far it got
    for split in ("id", "ood"):
        for index in (0, 1):
            assert f"run {run_id}: InstructionPickPlace/{split} #{index}: progress 0.000, no success" in run.stderr
    plotted = wallbench("plot", run_id[:6], "--store", store, "--out", str(tmp_path / "runs.svg"))
    assert plotted.returncode == 0, plotted.stderr
    assert (tmp_path / "eval.png").stat().st_size > 1000 and "<svg" in (tmp_path / "runs.svg").read_text()
