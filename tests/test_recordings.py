"""Recordings and dataset export, read back with the real tools: rerun's own CLI reads the
``.rrd`` files, pyarrow and pandas read the LeRobotDataset files (LeRobot's own loader is tested
in tests/test_lerobot.py, in LeRobot's environment)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wallbench.evaluation.runner import jobs_for, make_config, run_jobs
from wallbench.evaluation.store import ResultsStore
from wallbench.export.dataset import demonstration_tasks, export_episodes

TASK = "InstructionPickPlace"  # short episodes
DEMO_TASK = "PickPlaceCup"
POLICIES = Path(__file__).parent / "eval_policies.py"


def _rerun_cli() -> str:
    pytest.importorskip("rerun", reason="rerun recordings need rerun-sdk (pip install 'wallbench[rerun]')")
    found = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if found is None:
        pytest.skip("rerun-sdk is installed without its 'rerun' command")
    return found


def test_rerun_recording_holds_cameras_actions_progress_and_events(tmp_path):
    rerun = _rerun_cli()
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    config = make_config("expert", image_size=64)
    run_jobs(config, jobs_for([TASK], ["id"], 2, rerun_dir=str(tmp_path / "rrd"), videos=1), store)
    first, second = store.records(config.run_id())
    assert second["rerun"] is None and sorted(p.name for p in (tmp_path / "rrd").iterdir()) == [f"{TASK}_id_0000.rrd"]
    path = first["rerun"]
    verified = subprocess.run([rerun, "rrd", "verify", path], capture_output=True, text=True)
    assert verified.returncode == 0, verified.stderr

    summary = subprocess.run([rerun, "rrd", "print", "-v", path], capture_output=True, text=True, check=True).stdout
    rows: dict[str, int] = {}
    for n, entity in re.findall(r"with (\d+) rows .*? - (/\S+) - data columns", summary):
        rows[entity] = rows.get(entity, 0) + int(n)
    steps = first["steps"]
    for camera in ("face_view", "left_wrist_view", "right_wrist_view"):
        assert rows[f"/cameras/{camera}"] == steps + 1  # every state, the initial one included
    assert rows["/progress"] == steps + 1
    assert rows["/action/left_ee_pos.x"] == rows["/action/right_gripper"] == steps

    table = subprocess.run([rerun, "rrd", "print", "-vvv", path], capture_output=True, text=True, check=True).stdout
    events = {text: int(step) for step, text in re.findall(r"┆\s*(\d+)\s*┆\s*\[(reached [^\]]+)\]", table)}
    reached = {s["name"]: s["reached_step"] for s in first["stages"] if s["reached"]}
    assert reached and events == {f"reached {name}": step for name, step in reached.items()}
    for _, subtask in first["rubric_subtasks"]:
        assert f"[{subtask}]" in table
    assert "[success, progress 1.000]" in table


def test_demonstrations_export_as_a_lerobot_v3_dataset(tmp_path):
    import pandas as pd
    import pyarrow.parquet as pq

    out = tmp_path / "demos"
    config = make_config("expert", image_size=48, cameras=("face_view",))
    exported = export_episodes(config, [DEMO_TASK], ["id", "ood"], 1, out, workers=2, source={"kind": "demonstrations"})
    info = exported["info"]
    assert exported["episodes"] == 2 and not (out / ".wallbench" / "episodes").exists()
    assert json.loads((out / "meta" / "info.json").read_text()) == info
    assert info["codebase_version"] == "v3.0" and info["fps"] == 20 and info["total_episodes"] == 2
    assert info["features"]["observation.images.face_view"]["shape"] == [48, 48, 3]
    assert info["features"]["observation.state"]["names"][:3] == [
        "ee.left_ee_pos.x",
        "ee.left_ee_pos.y",
        "ee.left_ee_pos.z",
    ]
    assert len(info["features"]["action"]["names"]) == 20 and info["wallbench"]["control_mode"] == "ee_pose"

    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    episodes = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert len(data["index"]) == info["total_frames"] == sum(e["length"] for e in episodes)
    assert data["index"] == list(range(info["total_frames"]))
    for e in episodes:
        sl = slice(e["dataset_from_index"], e["dataset_to_index"])
        assert set(data["episode_index"][sl]) == {e["episode_index"]}
        assert data["frame_index"][sl] == list(range(e["length"]))
        assert sum(data["next.reward"][sl]) == pytest.approx(e["wallbench/progress"], abs=1e-5)
        assert e["wallbench/success"] and e["wallbench/task"] == DEMO_TASK
        assert e["videos/observation.images.face_view/to_timestamp"] == pytest.approx(e["length"] / 20)
        video = out / "videos" / "observation.images.face_view" / "chunk-000" / f"file-{e['episode_index']:03d}.mp4"
        import imageio.v3 as iio

        assert iio.imread(video, index=None).shape == (e["length"], 48, 48, 3)
    assert [e["wallbench/split"] for e in episodes] == ["id", "ood"]

    tasks = pd.read_parquet(out / "meta" / "tasks.parquet")
    subtasks = pd.read_parquet(out / "meta" / "subtasks.parquet")
    assert list(tasks.index) == list(dict.fromkeys(e["tasks"][0] for e in episodes))
    used = set(data["subtask_index"]) | set(data["rubric_subtask_index"])  # one table for both columns
    assert len(subtasks) >= 2 and used == set(subtasks["subtask_index"])
    stats = json.loads((out / "meta" / "stats.json").read_text())
    state = np.asarray(data["observation.state"])
    np.testing.assert_allclose(stats["observation.state"]["mean"], state.mean(axis=0), rtol=1e-5, atol=1e-6)
    assert np.shape(stats["observation.images.face_view"]["mean"]) == (3, 1, 1)
    assert (
        0.0
        <= np.min(stats["observation.images.face_view"]["min"])
        < np.max(stats["observation.images.face_view"]["max"])
        <= 1.0
    )

    with pytest.raises(Exception, match="already holds a dataset"):
        export_episodes(config, [DEMO_TASK], ["id"], 1, out)


def test_unknown_cameras_are_refused_before_anything_runs():
    with pytest.raises(ValueError, match="unknown camera 'top'; cameras: face_view"):
        make_config("expert", cameras=("face_view", "top"))


def test_zero_shot_tasks_have_no_demonstrations():
    chosen, skipped = demonstration_tasks(["PickPlaceCup", "InstructionPickPlace"], named=False)
    assert chosen == ["PickPlaceCup"] and skipped == ["InstructionPickPlace"]
    with pytest.raises(Exception, match="InstructionPickPlace is a zero-shot task"):
        demonstration_tasks(["InstructionPickPlace"], named=True)


def test_eval_exports_rollouts_failures_included(tmp_path):
    from test_cli import wallbench

    out = tmp_path / "rollouts"
    args = (
        "eval",
        "--policy",
        f"{POLICIES}:Still",
        "--tasks",
        TASK,
        "--splits",
        "id",
        "--episodes",
        "2",
        "--store",
        f"sqlite:///{tmp_path / 'r.db'}",
        "--image-size",
        "32",
        "--export-dataset",
        str(out),
        "--json",
    )
    result = wallbench(*args)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["dataset"]["episodes"] == 2 and report["dataset"]["left_out"] == []
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["wallbench"]["kind"] == "rollouts" and info["wallbench"]["zero_shot_tasks"] == [TASK]
    assert info["wallbench"]["control_mode"] == "ee_delta"
    assert info["total_frames"] == 2 * 220  # a still policy runs to the step limit
    assert not (out / ".wallbench" / "episodes").exists()


def test_demos_export_command_refuses_a_named_zero_shot_task(tmp_path):
    from test_cli import wallbench

    result = wallbench("demos", "export", "--out", str(tmp_path / "d"), "--tasks", "InstructionPickPlace")
    assert result.returncode != 0
    assert "zero-shot task" in result.stderr + result.stdout and not (tmp_path / "d").exists()


def test_an_interrupted_export_resumes(tmp_path):
    from wallbench.export.dataset import staging_for

    out = tmp_path / "demos"
    config = make_config("expert", image_size=32, cameras=("face_view",))
    capture_dir, store_url = staging_for(out)
    capture_dir.mkdir(parents=True)
    first_only = jobs_for([DEMO_TASK], ["id"], 1, capture_dir=str(capture_dir))
    run_jobs(config, first_only, ResultsStore(store_url))  # the part done before the interruption
    seen, resumed = [], []
    exported = export_episodes(config, [DEMO_TASK], ["id"], 2, out, on_record=seen.append, on_resume=resumed.append)
    assert resumed == [1]  # told up front (the progress bar starts at 1 of 2)
    assert [r.episode_index for r in seen] == [1]  # episode 0 was not run again
    assert exported["episodes"] == 2 and exported["info"]["total_episodes"] == 2


def test_a_failing_recording_does_not_change_the_result(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("a file where the videos folder should go")
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    config = make_config("expert", image_size=32)
    run_jobs(config, jobs_for([TASK], ["id"], 1, video_dir=str(blocker / "videos"), videos=1), store)
    (record,) = store.records(config.run_id())
    assert record["success"] and record["failure"] is None
    assert len(record["recording_errors"]) == 1 and record["recording_errors"][0].startswith("mp4: ")


def test_an_episode_without_frames_is_left_out_of_the_dataset_with_its_reason(tmp_path):
    from wallbench.errors import ConfigError
    from wallbench.export.dataset import assemble

    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    config = make_config(f"{POLICIES}:RaisesAtOnce", image_size=32)
    jobs = jobs_for([TASK], ["id"], 1, capture_dir=str(tmp_path / "captures"))
    run_jobs(config, jobs, store)
    from wallbench.evaluation.records import load_records

    records = {r.key: r for r in load_records(store, config.run_id())}
    with pytest.raises(ConfigError, match="no frames: failed before its first action .raised: RuntimeError"):
        assemble(jobs, records, tmp_path / "dataset", config, successes_only=False, source={})
    assert not (tmp_path / "dataset").exists()


EXPERT_SUBTASKS = ("Move the plate to the center of the table", "Turn the cup upright", "Put the cup on the plate")
"""PickPlaceCup's scripted expert names its subtasks with these texts (wallbench/tasks/pick_place_cup.py)."""


def _runs(labels: list[str]) -> list[str]:
    """Consecutive repeats collapsed: the order in which the labels come."""
    return [text for i, text in enumerate(labels) if i == 0 or labels[i - 1] != text]


def _frame_labels(changes, n: int) -> list[str]:
    """Per frame, the text of the latest ``(t, text)`` change at or before it."""
    labels, changes = [], [(int(t), text) for t, text in changes]
    for frame in range(n):
        labels.append([text for t, text in changes if t <= frame][-1])
    return labels


def test_subtask_index_is_the_experts_own_subtask_and_the_rubrics_has_its_own_column(tmp_path):
    import pandas as pd
    import pyarrow.parquet as pq

    from wallbench.evaluation.records import load_records
    from wallbench.export.dataset import staging_for

    out = tmp_path / "demos"
    config = make_config("expert", image_size=32, cameras=("face_view",))
    exported = export_episodes(config, [DEMO_TASK], ["id"], 1, out, source={"kind": "demonstrations"})
    (record,) = load_records(ResultsStore(staging_for(out)[1]), config.run_id())
    info = exported["info"]
    assert info["wallbench"]["subtask_source"] == "policy"
    assert info["features"]["rubric_subtask_index"] == {"dtype": "int64", "shape": [1], "names": None}

    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    (episode,) = pq.read_table(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert episode["wallbench/subtask_source"] == "policy" and episode["wallbench/policy_subtask_from"] == 0
    texts = list(pd.read_parquet(out / "meta" / "subtasks.parquet").index)
    own = [texts[i] for i in data["subtask_index"]]
    rubric = [texts[i] for i in data["rubric_subtask_index"]]
    n = len(own)

    # subtask_index: what the expert says it is doing, in the order it says it, from the step it says it
    said = [text for _, text in record.policy_subtasks]
    assert _runs(own) == said and set(said) <= set(EXPERT_SUBTASKS)
    assert said[-2:] == ["Turn the cup upright", "Put the cup on the plate"]  # this episode's cup starts inverted
    assert own == _frame_labels(record.policy_subtasks, n)
    # rubric_subtask_index: the rubric's subtask of each state, as the record has it
    assert rubric == _frame_labels(record.rubric_subtasks, n)
    assert "Turn the cup so that its handle points to the right" in rubric
    assert own != rubric


def test_a_chunked_policys_subtask_labels_every_action_of_its_chunk(tmp_path):
    import pandas as pd
    import pyarrow.parquet as pq

    out = tmp_path / "rollouts"
    config = make_config(f"{POLICIES}:Chunked", image_size=32, cameras=("face_view",), replan=4)  # whole chunks
    exported = export_episodes(config, [TASK], ["id"], 1, out, successes_only=False)
    info = exported["info"]
    assert exported["episodes"] == 1 and info["wallbench"]["subtask_source"] == "policy"
    data = pq.read_table(out / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    texts = list(pd.read_parquet(out / "meta" / "subtasks.parquet").index)
    own = [texts[i] for i in data["subtask_index"]]
    assert len(own) == info["total_frames"] == 220  # a still policy runs to the step limit
    assert own == [f"chunk {t // 4 + 1}" for t in range(len(own))]
    assert {texts[i] for i in data["rubric_subtask_index"]}.isdisjoint(own)


def test_frames_before_the_policys_first_subtask_fall_back_to_the_rubrics(tmp_path):
    """The capture on its own, fed as the runner feeds it: a policy that names its first subtask at
    step 2, and a second episode from a policy that names none."""
    import pandas as pd
    import pyarrow.parquet as pq

    from wallbench.evaluation.capture import EpisodeCapture
    from wallbench.export.lerobot_v3 import write_dataset

    def capture(name: str, own: dict[int, str]) -> Path:
        info = {"task": DEMO_TASK, "split": "id", "seed": 1, "episode_index": 0, "instruction": "Do it"}
        rec = EpisodeCapture(tmp_path / name, {**info, "max_steps": 5}, ["s0", "s1"], ["a0"], fps=20)
        rubric = ["Reach", "Reach", "Grasp", "Grasp", "Lift", "Lift"]
        obs = {"proprio_ee": np.zeros(1), "proprio_joint": np.ones(1)}
        for t in range(6):
            rec.observe(t, obs, {}, {"progress": t / 5, "subtask": rubric[t]})
            if t == 5:
                break
            if t in own:
                rec.policy_subtask(t, own[t])
            rec.act(t, np.array([float(t)]))
        rec.close({"success": True, "progress": 1.0, "failure": None})
        return tmp_path / name

    staged = [capture("late", {2: "Open the hand", 3: "Close the hand"}), capture("none", {})]
    info = write_dataset(staged, tmp_path / "ds", robot_type="r", control_mode="ee_pose", source={})
    assert info["wallbench"]["subtask_source"] == "mixed" and info["total_frames"] == 10
    data = pq.read_table(tmp_path / "ds" / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    texts = list(pd.read_parquet(tmp_path / "ds" / "meta" / "subtasks.parquet").index)
    own = [texts[i] for i in data["subtask_index"]]
    rubric = [texts[i] for i in data["rubric_subtask_index"]]
    assert own == ["Reach", "Reach", "Open the hand", "Close the hand", "Close the hand", *rubric[5:]]
    assert rubric == ["Reach", "Reach", "Grasp", "Grasp", "Lift"] * 2
    episodes = pq.read_table(tmp_path / "ds" / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [(e["wallbench/subtask_source"], e["wallbench/policy_subtask_from"]) for e in episodes] == [
        ("mixed", 2),
        ("rubric", -1),
    ]
