"""Runs that cannot silently go wrong: setup failures are not episodes, a changed card is a new
run, concurrent evaluations share one store, stored records are tamper-evident, and `wallbench
runs` finds runs by id prefix. Real SQLite files, real worker processes, the real CLI."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from wallbench.errors import SetupError
from wallbench.evaluation.jobs import jobs_for, make_config
from wallbench.evaluation.records import load_records
from wallbench.evaluation.runner import run_jobs
from wallbench.evaluation.store import ResultsStore

POLICIES = Path(__file__).parent / "eval_policies.py"
TASK = "InstructionPickPlace"
CARD = Path(__file__).parent.parent / "tasks" / "instruction_pick_place.toml"


def cli(*args: str, env: dict[str, str] | None = None, timeout: int = 300) -> subprocess.CompletedProcess:
    base = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), COLUMNS="200")
    return subprocess.run(
        [sys.executable, "-m", "wallbench.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**base, **(env or {})},
    )


def _count(db: Path) -> int:
    with sqlite3.connect(db) as conn:
        return conn.execute("select count(*) from episodes").fetchone()[0]


def test_a_broken_renderer_stops_eval_with_nothing_recorded_then_a_rerun_runs_it(tmp_path):
    db = tmp_path / "r.db"
    args = ("eval", "--policy", f"{POLICIES}:SeesImages", "--tasks", TASK, "--splits", "id", "--episodes", "2")
    args += ("--image-size", "64", "--store", f"sqlite:///{db}")
    broken = cli(*args, env={"MUJOCO_GL": "egl", "MUJOCO_EGL_DEVICE_ID": "99"})  # no such GPU: EGL fails
    assert broken.returncode == 1, broken.stderr
    first = broken.stderr.strip().splitlines()[0]
    assert first.startswith("error: the InstructionPickPlace/id environment") and "rendering failed" in first, first
    assert "Traceback" not in broken.stderr
    assert _count(db) == 0
    fixed = cli(*args, "--json")
    assert fixed.returncode == 0, fixed.stderr
    out = json.loads(fixed.stdout)
    assert out["summary"][0]["episodes"] == 2 and out["failures"] == {}
    assert _count(db) == 2


def test_a_policy_that_cannot_be_constructed_is_a_setup_failure(tmp_path):
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    config = make_config(f"{POLICIES}:NeedsAnArgument")
    with pytest.raises(SetupError, match="cannot be created: TypeError"):
        run_jobs(config, jobs_for([TASK], ["id"], 2), store)
    assert store.finished(config.run_id()) == set()


def test_a_changed_card_is_a_new_run_and_never_mixes_into_the_old_one(tmp_path, monkeypatch):
    before = make_config(f"{POLICIES}:Still")
    cards = tmp_path / "cards"
    cards.mkdir()
    shutil.copy(CARD, cards / CARD.name)
    with (cards / CARD.name).open("a") as fh:
        fh.write("\n# a comment is a change too: the card's bytes are what is hashed\n")
    monkeypatch.setenv("WALLBENCH_TASK_PATH", str(cards))
    after = make_config(f"{POLICIES}:Still")
    assert after.run_id() != before.run_id()
    assert after.card_fingerprint(TASK) != before.card_fingerprint(TASK)
    assert after.card_fingerprint("PickPlaceCup") == before.card_fingerprint("PickPlaceCup")
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    with pytest.raises(SetupError, match="card changed since the run was configured"):
        run_jobs(before, jobs_for([TASK], ["id"], 1), store)  # the old run, on the new card: refused
    assert store.finished(before.run_id()) == set()
    assert run_jobs(after, jobs_for([TASK], ["id"], 1), store) == 1
    (record,) = load_records(store, after.run_id())
    assert record.asset_hash == after.card_fingerprint(TASK)


def test_two_concurrent_evals_on_one_store_run_each_episode_once(tmp_path):
    db, log = tmp_path / "shared.db", tmp_path / "resets.log"
    args = ("eval", "--policy", f"{POLICIES}:CountsResets", "--tasks", TASK, "--splits", "id,ood")
    args += ("--episodes", "6", "--store", f"sqlite:///{db}", "--json")
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), WALLBENCH_TEST_RESET_LOG=str(log))
    cmd = [sys.executable, "-m", "wallbench.cli", *args]
    procs = [subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in "ab"]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (stdout, stderr) in zip(procs, outs):
        assert p.returncode == 0 and "Traceback" not in stderr, stderr
        summary = json.loads(stdout)["summary"]
        assert sum(row["episodes"] for row in summary) == 12  # each sees the whole run at the end
    seeds = log.read_text().split()
    assert len(seeds) == 12 and len(set(seeds)) == 12, "an episode ran twice"
    store = ResultsStore(f"sqlite:///{db}")
    (run,) = store.runs()
    assert run.episodes == 12 and store.verify(run.run_id).ok


def test_an_edited_record_fails_verification_and_every_reader(tmp_path):
    db = tmp_path / "r.db"
    store = ResultsStore(f"sqlite:///{db}")
    config = make_config(f"{POLICIES}:Still")
    run_jobs(config, jobs_for([TASK], ["id"], 3), store)
    run_id = config.run_id()
    ok = cli("runs", "verify", run_id[:6], "--store", f"sqlite:///{db}")
    assert ok.returncode == 0 and "3 episode(s) verified" in ok.stdout, ok.stdout + ok.stderr
    with sqlite3.connect(db) as conn:
        (text,) = conn.execute("select record from episodes where episode_index = 1").fetchone()
        record = json.loads(text)
        record["progress"], record["success"] = 1.0, True
        conn.execute("update episodes set record = ? where episode_index = 1", (json.dumps(record),))
        conn.execute("update episodes set progress = 1.0, success = 1 where episode_index = 1")
    bad = cli("runs", "verify", run_id[:6], "--store", f"sqlite:///{db}")
    assert bad.returncode == 1 and "FAILED" in bad.stdout and f"{TASK}" in bad.stdout, bad.stdout
    shown = cli("runs", "show", run_id, "--store", f"sqlite:///{db}")
    assert shown.returncode == 1 and shown.stderr.startswith("error: "), shown.stderr
    compared = cli("compare", run_id[:8], run_id[:8], "--store", f"sqlite:///{db}")
    assert compared.returncode == 1


def test_runs_are_listed_and_found_by_unique_prefix(tmp_path):
    db = tmp_path / "r.db"
    store = ResultsStore(f"sqlite:///{db}")
    configs = [make_config(f"{POLICIES}:Still"), make_config("zero")]
    for config in configs:
        run_jobs(config, jobs_for([TASK], ["id"], 2), store)
    listed = cli("runs", "list", "--store", f"sqlite:///{db}", "--json")
    assert listed.returncode == 0, listed.stderr
    rows = {r["run"]: r for r in json.loads(listed.stdout)}
    assert set(rows) == {c.run_id() for c in configs}
    assert all(r["episodes"] == 2 and r["planned"] == 2 and r["tasks"] == [TASK] for r in rows.values())
    table = cli("runs", "--store", f"sqlite:///{db}")
    assert table.returncode == 0 and configs[1].run_id()[:8] in table.stdout
    a, b = (c.run_id() for c in configs)
    compared = cli("compare", a[:6], b[:6], "--store", f"sqlite:///{db}", "--json")
    assert compared.returncode == 0 and json.loads(compared.stdout)[0]["pairs"] == 2, compared.stderr
    unknown = cli("runs", "show", "ffffffff", "--store", f"sqlite:///{db}")
    assert unknown.returncode == 2 and "ffffffff" in unknown.stderr


def test_a_corrupted_store_fails_before_any_episode_runs(tmp_path):
    db = tmp_path / "broken.db"
    db.write_bytes(b"this is not a database" * 100)
    out = cli("eval", "--policy", "zero", "--tasks", TASK, "--episodes", "1", "--store", f"sqlite:///{db}")
    assert out.returncode == 2 and str(db) in out.stderr.splitlines()[0], out.stderr
    assert "Traceback" not in out.stderr


def test_the_expert_check_runs_its_references_through_the_job_pool():
    out = cli("expert-check", "--tasks", TASK, "--splits", "id", "--episodes", "2", "--zero-episodes", "1", "--json")
    assert out.returncode == 0, out.stderr
    rows = {r["policy"]: r for r in json.loads(out.stdout)}
    assert set(rows) == {"expert", "random_choice", "zero_delta", "zero_joint"}
    assert rows["expert"]["success_rate"] == 1.0 and rows["zero_delta"]["mean_progress"] == 0.0
    assert all(r["policy_failures"] == 0 and r["physics_failures"] == 0 for r in rows.values())


def _odd_and_even(n: int = 6):
    jobs = jobs_for([TASK], ["id"], n)
    odd = next(j for j in jobs if j.seed % 2 == 1)
    even = next(j for j in jobs if j.seed % 2 == 0)
    return [odd, even]


def test_a_worker_killed_from_outside_is_retried_then_recorded(tmp_path, monkeypatch):
    monkeypatch.setenv("WALLBENCH_TEST_MARKER", str(tmp_path / "killed"))
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    once = make_config(f"{POLICIES}:KilledOnce")
    assert run_jobs(once, _odd_and_even(), store) == 2
    assert (tmp_path / "killed").exists()
    assert all(r.failure is None and r.steps == 220 for r in load_records(store, once.run_id()))  # the retry ran it
    always = make_config(f"{POLICIES}:AlwaysKilled")
    assert run_jobs(always, _odd_and_even(), store) == 2
    died, fine = sorted(load_records(store, always.run_id()), key=lambda r: r.seed % 2 == 0)
    assert died.failure_kind == "worker_died" and "on all 3 tries" in died.failure and "exit code -9" in died.failure
    assert fine.failure is None


def _children(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return {int(p) for p in out.stdout.split()}


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="ignore")
    except FileNotFoundError:
        return ""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_main_process_is_killed(tmp_path):
    import time

    db = tmp_path / "r.db"
    cmd = [sys.executable, "-m", "wallbench.cli", "eval", "--policy", f"{POLICIES}:Sleeps", "--tasks", TASK]
    cmd += ["--splits", "id", "--episodes", "4", "--workers", "2", "--store", f"sqlite:///{db}"]
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    main = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: set[int] = set()
    end = time.time() + 120
    while time.time() < end and len(workers) < 2:  # the two workers, busy in their first episodes
        time.sleep(0.2)
        workers = {p for p in _children(main.pid) if _alive(p) and "spawn_main" in _cmdline(p)}
    assert len(workers) >= 2, "the workers did not start"
    main.kill()  # the main process alone: its workers are not told
    main.wait()
    end = time.time() + 10
    while time.time() < end and any(_alive(p) for p in workers):
        time.sleep(0.1)
    assert not any(_alive(p) for p in workers), "orphaned workers kept running"


def test_the_readme_example_policy_runs_in_process(tmp_path):
    example = Path(__file__).parent.parent / "examples" / "my_policy.py"
    store = ResultsStore(f"sqlite:///{tmp_path / 'r.db'}")
    config = make_config(f"{example}:HoldPose")
    assert config.control_mode == "ee_pose" and config.obs_mode == "state"
    assert run_jobs(config, jobs_for(["PickPlaceCup"], ["id"], 1), store) == 1
    (record,) = load_records(store, config.run_id())
    assert record.failure is None and record.progress == 0.0 and record.policy_subtasks == ((0, "hold still"),)
