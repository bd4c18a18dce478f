"""The results store against real SQLite files: round trip, resume, tamper evidence, concurrent
writers in real processes, claims, and stores that must be refused before anything runs."""

from __future__ import annotations

import json
import multiprocessing
import os
import pickle
import sqlite3
import stat
import time
from pathlib import Path

import pytest

from wallbench.errors import ConfigError
from wallbench.evaluation.store import (
    COLUMNS,
    SCHEMA_VERSION,
    ResultsStore,
    RunInfo,
    TamperedRunError,
    canonical_json,
    link,
)

RUN = "0123456789abcdef"
CONFIG = {"policy": "zero", "policy_hash": "p" * 64, "control_mode": "joint_pos", "deadline_s": 30.0, "cameras": ["a"]}
CREATED = "2025-01-01T00:00:00+00:00"


def record(task: str = "pick_place_cup", split: str = "id", index: int = 0, **extra) -> dict:
    rec = {
        "task": task,
        "split": split,
        "episode_index": index,
        "seed": 1000 + index,
        "policy": "zero",
        "policy_hash": "p" * 64,
        "asset_hash": "a" * 64,
        "progress": 0.25 * (index % 5),
        "success": index % 3 == 0,
        "steps": 10 + index,
        "wall_s": 0.5 + index / 7,
        "failure": None,
        "failure_kind": None,
        "stages": [{"name": "grasp", "reached": index % 2 == 0, "reached_step": None}],
        "latency_ms": {"calls": 3, "mean": 1.5, "p50": 1.0, "p95": 2.0, "max": 2.5},
        "versions": {"wallbench": "0.1.0"},
    }
    rec.update(extra)
    return rec


def url(path: Path) -> str:
    return f"sqlite:///{path}"


def filled(tmp_path: Path, n: int = 5) -> tuple[Path, ResultsStore, list[dict]]:
    path = tmp_path / "results.db"
    store = ResultsStore(url(path))
    store.open_run(RUN, CONFIG, CREATED)
    recs = [record(index=i) for i in range(n)]
    for rec in recs:
        assert store.write(RUN, rec) is True
    assert store.verify(RUN).ok
    return path, store, recs


def tamper(path: Path, sql: str, *params) -> None:
    """Change the file behind the store's back, as someone with write access would."""
    conn = sqlite3.connect(path)
    with conn:
        conn.execute(sql, params)
    conn.close()


def stored_record(path: Path, seq: int) -> dict:
    conn = sqlite3.connect(path)
    (text,) = conn.execute("SELECT record FROM episodes WHERE run_id = ? AND seq = ?", (RUN, seq)).fetchone()
    conn.close()
    return json.loads(text)


def assert_tampered(store: ResultsStore, *needles: str) -> None:
    check = store.verify(RUN)
    assert not check.ok
    text = "\n".join(check.problems)
    for needle in needles:
        assert needle in text, text
    with pytest.raises(TamperedRunError) as info:
        store.records(RUN)
    assert isinstance(info.value, ConfigError)
    assert RUN in str(info.value)
    assert info.value.problems == check.problems


# -- round trip and resume -------------------------------------------------------------------------


def test_round_trip(tmp_path):
    path, store, recs = filled(tmp_path)
    failed = record(split="ood", index=0, failure="raised: RuntimeError: boom", failure_kind="raised", success=False)
    assert store.write(RUN, failed)
    got = store.records(RUN)
    assert got == sorted(recs + [failed], key=lambda r: (r["task"], r["split"], r["episode_index"]))
    check = store.verify(RUN)
    assert check.ok and check.episodes == 6 and check.problems == []
    assert len(check.head) == 64 and int(check.head, 16) >= 0
    assert store.runs() == [RunInfo(RUN, CREATED, CONFIG, 6)]
    # the query columns, failure_kind included, are real columns
    conn = sqlite3.connect(path)
    assert conn.execute("SELECT failure_kind FROM episodes WHERE split = 'ood'").fetchone() == ("raised",)
    assert conn.execute("SELECT head_count, head_chain FROM runs").fetchone() == (6, check.head)
    assert conn.execute("SELECT value FROM wallbench_meta WHERE key = 'schema_version'").fetchone() == (
        str(SCHEMA_VERSION),
    )
    # the stored JSON is canonical, carries its seq, and chains from the previous record
    rows = conn.execute("SELECT seq, chain, record FROM episodes ORDER BY seq").fetchall()
    conn.close()
    assert [r[0] for r in rows] == list(range(1, 7))
    for (_, prev, _), (seq, chain, text) in zip(rows, rows[1:]):
        assert json.loads(text)["seq"] == seq and canonical_json(json.loads(text)) == text
        assert chain == link(prev, text)
    assert rows[-1][1] == check.head
    # a record without failure_kind is stored with NULL
    rec = record(index=9)
    del rec["failure_kind"]
    assert store.write(RUN, rec)
    assert store.verify(RUN).ok
    assert [r for r in store.records(RUN) if r["episode_index"] == 9] == [rec]


def test_duplicate_write_returns_false_and_changes_nothing(tmp_path):
    _, store, recs = filled(tmp_path, 3)
    head = store.verify(RUN).head
    assert store.write(RUN, record(index=1, progress=1.0)) is False
    assert store.verify(RUN).head == head
    assert store.records(RUN) == recs


def test_resume_keys(tmp_path):
    path, store, _ = filled(tmp_path, 4)
    store.close()
    again = ResultsStore(url(path))
    again.open_run(RUN, json.loads(json.dumps(CONFIG)), "2030-01-01T00:00:00+00:00")  # a resume keeps the run
    assert again.finished(RUN) == {("pick_place_cup", "id", i) for i in range(4)}
    assert again.finished("no-such-run") == set()
    assert again.write(RUN, record(index=4))
    assert again.verify(RUN).ok and again.verify(RUN).episodes == 5
    assert again.runs()[0].created == CREATED


def test_open_run_with_another_config_is_refused(tmp_path):
    _, store, _ = filled(tmp_path, 1)
    with pytest.raises(ConfigError, match="another configuration.*policy"):
        store.open_run(RUN, {**CONFIG, "policy": "random"}, CREATED)


def test_bad_records_are_refused_and_nothing_written(tmp_path):
    _, store, _ = filled(tmp_path, 1)
    head = store.verify(RUN).head
    bad = record(index=1)
    del bad["seed"]
    with pytest.raises(ConfigError, match="lacks seed"):
        store.write(RUN, bad)
    with pytest.raises(ConfigError, match="progress must be a finite number"):
        store.write(RUN, record(index=1, progress=float("nan")))
    with pytest.raises(ConfigError, match="not plain JSON"):
        store.write(RUN, record(index=1, extra=float("inf")))
    with pytest.raises(ConfigError, match="seq"):
        store.write(RUN, record(index=1, seq=3))
    with pytest.raises(ConfigError, match="no run 'elsewhere'"):
        store.write("elsewhere", record(index=1))
    assert store.verify(RUN).head == head and store.finished(RUN) == {("pick_place_cup", "id", 0)}


def test_store_pickles_as_its_url_and_tampered_error_pickles(tmp_path):
    path, store, recs = filled(tmp_path, 2)
    copy = pickle.loads(pickle.dumps(store))
    assert copy.records(RUN) == recs
    err = pickle.loads(pickle.dumps(TamperedRunError(RUN, str(path), ["seq 1 x: edited"])))
    assert isinstance(err, TamperedRunError) and err.problems == ["seq 1 x: edited"] and "seq 1 x" in str(err)


# -- tamper evidence -------------------------------------------------------------------------------


def test_edited_record_json_is_named(tmp_path):
    path, store, _ = filled(tmp_path)
    rec = stored_record(path, 3)
    rec["stages"][0]["reached"] = not rec["stages"][0]["reached"]  # a field that has no query column
    tamper(path, "UPDATE episodes SET record = ? WHERE seq = 3", canonical_json(rec))
    assert_tampered(store, "seq 3 pick_place_cup/id#2", "edited")
    check = store.verify(RUN)
    assert len(check.problems) == 1, check.problems
    # still readable for inspection
    assert len(store.unverified_records(RUN)) == 5


def test_edited_record_json_and_its_column_is_named(tmp_path):
    path, store, _ = filled(tmp_path)
    rec = stored_record(path, 2)
    rec["success"] = True
    rec["progress"] = 1.0
    tamper(path, "UPDATE episodes SET record = ?, success = 1, progress = 1.0 WHERE seq = 2", canonical_json(rec))
    assert_tampered(store, "seq 2 pick_place_cup/id#1: the record does not match its hash chain")


def test_edited_query_column_only(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "UPDATE episodes SET progress = 1.0, success = 1 WHERE seq = 2")
    assert_tampered(store, "seq 2 pick_place_cup/id#1: column progress is 1.0 but the record says 0.25", "success")


def test_edited_key_column_only(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "UPDATE episodes SET episode_index = 40 WHERE seq = 4")
    assert_tampered(store, "seq 4 pick_place_cup/id#3: column episode_index is 40")


def test_edited_run_config(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "UPDATE runs SET config = ?", canonical_json({**CONFIG, "policy": "expert"}))
    assert_tampered(store, "seq 1 pick_place_cup/id#0", "configuration")


def test_deleted_middle_record(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "DELETE FROM episodes WHERE seq = 3")
    assert_tampered(store, "seq 3 missing before seq 4 pick_place_cup/id#3", "deleted")


def test_deleted_last_record_is_caught_by_the_head(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "DELETE FROM episodes WHERE seq = 5")
    assert_tampered(store, "head counts 5", "seq 5 deleted")
    # appending after the deletion keeps it visible: the chain goes on from the head
    assert store.write(RUN, record(index=10))
    assert_tampered(store, "seq 5 missing before seq 6 pick_place_cup/id#10")


def test_deleted_last_record_and_head_edited_without_rehashing(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "DELETE FROM episodes WHERE seq = 5")
    tamper(path, "UPDATE runs SET head_count = 4")
    assert_tampered(store, "head hash does not match")


@pytest.mark.parametrize("chained", [False, True], ids=["junk-chain", "correct-chain"])
def test_inserted_forged_record(tmp_path, chained):
    path, store, _ = filled(tmp_path)
    forged = record(index=77, success=True, progress=1.0)
    forged["seq"] = 6
    text = canonical_json(forged)
    conn = sqlite3.connect(path)
    (last,) = conn.execute("SELECT chain FROM episodes WHERE seq = 5").fetchone()
    conn.close()
    chain = link(last, text) if chained else "0" * 64
    columns, marks = ", ".join(COLUMNS), ", ".join("?" * len(COLUMNS))
    tamper(
        path,
        f"INSERT INTO episodes (run_id, seq, chain, record, {columns}) VALUES (?, 6, ?, ?, {marks})",
        RUN,
        chain,
        text,
        *[forged[c] for c in COLUMNS],
    )
    assert_tampered(store, "seq 6 pick_place_cup/id#77", "inserted")
    # the store does not chain a new record onto a forged one
    with pytest.raises(TamperedRunError):
        store.write(RUN, record(index=8))


def test_swapped_records(tmp_path):
    path, store, _ = filled(tmp_path)
    tamper(path, "UPDATE episodes SET seq = -1 WHERE seq = 2")
    tamper(path, "UPDATE episodes SET seq = 2 WHERE seq = 4")
    tamper(path, "UPDATE episodes SET seq = 4 WHERE seq = -1")
    assert_tampered(
        store,
        "seq 2 pick_place_cup/id#3: the record was written as seq 4",
        "seq 4 pick_place_cup/id#1: the record was written as seq 2",
    )


def test_swapped_records_with_rewritten_seq(tmp_path):
    path, store, _ = filled(tmp_path)
    conn = sqlite3.connect(path)
    rows = dict(conn.execute("SELECT seq, record FROM episodes").fetchall())
    conn.close()
    two, four = json.loads(rows[2]), json.loads(rows[4])
    two["seq"], four["seq"] = 4, 2
    tamper(path, "UPDATE episodes SET seq = -1 WHERE seq = 2")
    tamper(path, "UPDATE episodes SET seq = 2, record = ? WHERE seq = 4", canonical_json(four))
    tamper(path, "UPDATE episodes SET seq = 4, record = ? WHERE seq = -1", canonical_json(two))
    assert_tampered(store, "seq 2 pick_place_cup/id#3: the record does not match its hash chain")


def test_unverified_records_with_provenance(tmp_path):
    path, store, recs = filled(tmp_path, 3)
    tamper(path, "UPDATE episodes SET record = 'not json' WHERE seq = 2")
    assert_tampered(store, "seq 2 pick_place_cup/id#1: its record is not valid JSON")
    rows = store.unverified_records(RUN, provenance=True)
    assert [r["seq"] for r in rows] == [1, 2, 3]
    assert rows[1]["unreadable_record"] == "not json" and rows[1]["episode_index"] == 1
    assert {k: v for k, v in rows[0].items() if k not in ("seq", "chain")} == recs[0]


# -- concurrency -----------------------------------------------------------------------------------


def _writer(store_url: str, owner: str, claimed: list, raced: list, barrier, results) -> None:
    try:
        barrier.wait(30)
        store = ResultsStore(store_url)  # both create the new store at once
        store.open_run(RUN, CONFIG, CREATED)  # and the run
        barrier.wait(30)
        wrote_claimed = 0
        keys = [tuple(k) for k in claimed]
        for start in range(0, len(keys), 4):
            for key in store.claim(RUN, keys[start : start + 4], owner):
                assert store.write(RUN, record(*key)) is True, key
                wrote_claimed += 1
            store.heartbeat(RUN, owner)
        store.release(RUN, owner)
        barrier.wait(30)
        wrote_raced = sum(store.write(RUN, record(*key)) for key in map(tuple, raced))  # no claims: races
        results.put((owner, wrote_claimed, wrote_raced, None))
    except BaseException as exc:  # reported to the test, which fails with it
        results.put((owner, 0, 0, repr(exc)))


def _hold_write_lock(path: Path, started, release) -> None:
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("CREATE TABLE other (x)")
    conn.execute("BEGIN IMMEDIATE")  # a writer in the middle of its transaction (rollback journal)
    conn.execute("INSERT INTO other VALUES (1)")
    started.set()
    release.wait(30)
    time.sleep(0.5)
    conn.execute("COMMIT")
    conn.close()


def test_opening_waits_for_a_writer_instead_of_failing(tmp_path):
    # Switching a file to WAL while another process holds its write lock gets SQLite's "database
    # is locked" at once (its busy timeout does not apply): the race of two evaluations creating
    # one store together. Opening waits for the writer instead.
    path = tmp_path / "busy.db"
    ctx = multiprocessing.get_context("spawn")
    started, release = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold_write_lock, args=(path, started, release))
    holder.start()
    try:
        assert started.wait(60)
        release.set()  # commits half a second from now, while the store below is opening
        store = ResultsStore(url(path))
        store.open_run(RUN, CONFIG, CREATED)
        assert store.write(RUN, record()) is True
        store.close()
    finally:
        holder.join(30)
    assert holder.exitcode == 0
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_two_processes_write_each_episode_once(tmp_path):
    path = tmp_path / "shared.db"
    claimed = [("pick_place_cup", split, i) for split in ("id", "ood") for i in range(100)]
    raced = [("set_table", "id", i) for i in range(150)]
    ctx = multiprocessing.get_context("spawn")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    procs = [
        ctx.Process(target=_writer, args=(url(path), owner, claimed, raced, barrier, results)) for owner in ("A", "B")
    ]
    for p in procs:
        p.start()
    got = [results.get(timeout=240) for _ in procs]
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    assert [g[3] for g in got] == [None, None], got
    assert sum(g[1] for g in got) == len(claimed)
    assert sum(g[2] for g in got) == len(raced)
    store = ResultsStore(url(path))
    check = store.verify(RUN)
    assert check.ok, check.problems
    assert check.episodes == len(claimed) + len(raced)
    assert store.finished(RUN) == set(claimed) | set(raced)
    conn = sqlite3.connect(path)
    seqs = [r[0] for r in conn.execute("SELECT seq FROM episodes ORDER BY seq")]
    assert seqs == list(range(1, len(claimed) + len(raced) + 1))
    assert conn.execute("SELECT count(*) FROM claims").fetchone() == (0,)
    conn.close()


def test_claims(tmp_path):
    _, store, _ = filled(tmp_path, 1)
    done, a, b, c = [("pick_place_cup", "id", i) for i in range(4)]
    assert store.claim(RUN, [done, a, b], "A") == [a, b]  # a recorded episode is never claimed
    assert store.claim(RUN, [a, b, c], "B") == [c]  # A's claims are live
    assert store.claim(RUN, [a, a, b], "A") == [a, b]  # already ours: refreshed
    assert store.claimed_elsewhere(RUN, "A") == {c}
    assert store.claimed_elsewhere(RUN, "B") == {a, b}
    assert store.write(RUN, record(*a))  # writing ends the claim
    assert store.claimed_elsewhere(RUN, "B") == {b}
    assert store.heartbeat(RUN, "A") == 1
    time.sleep(0.2)
    assert store.claimed_elsewhere(RUN, "B", stale_s=0.1) == set()  # A went quiet: stale
    assert store.claim(RUN, [b], "B", stale_s=30.0) == []  # but not that stale
    assert store.claim(RUN, [b], "B", stale_s=0.1) == [b]  # taken over
    assert store.heartbeat(RUN, "A") == 0  # A can tell it lost it
    assert store.claimed_elsewhere(RUN, "A") == {b, c}
    store.release(RUN, "B", [c])
    assert store.claimed_elsewhere(RUN, "A") == {b}
    assert store.claim(RUN, [c], "A") == [c]
    store.release(RUN, "B")
    assert store.claimed_elsewhere(RUN, "A") == set()
    assert store.claimed_elsewhere(RUN, "B") == {c}
    with pytest.raises(ConfigError, match="no run"):
        store.claim("missing", [a], "A")


def test_plan(tmp_path):
    _, store, _ = filled(tmp_path, 2)
    keys = [("pick_place_cup", "id", i) for i in range(4)]
    assert store.planned(RUN) == set(keys[:2])  # recorded episodes count as planned
    store.plan(RUN, keys[:3])
    store.plan(RUN, keys)  # a later evaluation asks for more
    assert store.planned(RUN) == set(keys)
    assert store.verify(RUN).ok  # the plan is no part of the chain
    with pytest.raises(ConfigError, match="no run"):
        store.plan("missing", keys)


# -- stores refused before anything runs ------------------------------------------------------------


def test_garbage_file(tmp_path):
    path = tmp_path / "results.db"
    path.write_bytes(b"this is a spreadsheet, not a database\n" * 50)
    before = path.read_bytes()
    with pytest.raises(ConfigError, match="is not an SQLite database") as info:
        ResultsStore(url(path))
    assert str(path) in str(info.value)
    assert path.read_bytes() == before  # left as it was


def test_damaged_sqlite_file(tmp_path):
    path = tmp_path / "results.db"
    path.write_bytes(b"SQLite format 3\x00" + bytes(range(256)) * 40)
    with pytest.raises(ConfigError, match="not an SQLite database, or a damaged one") as info:
        ResultsStore(url(path))
    assert str(path) in str(info.value)


def test_folder_instead_of_file_and_missing_folder(tmp_path):
    with pytest.raises(ConfigError, match="is a folder"):
        ResultsStore(url(tmp_path))
    with pytest.raises(ConfigError, match="does not exist"):
        ResultsStore(url(tmp_path / "nowhere" / "results.db"))


def _writes_despite_permissions(path: Path) -> bool:
    """Root (CAP_DAC_OVERRIDE) writes files and folders whatever their mode bits say."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    except PermissionError:
        return False
    os.close(fd)
    return True


def test_read_only_file(tmp_path):
    path, store, _ = filled(tmp_path, 1)
    store.close()
    folder = path.parent
    path.chmod(stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH)
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR | stat.S_IRGRP | stat.S_IXGRP)
    try:
        if _writes_despite_permissions(path):
            pytest.skip("running as root: a read-only mode does not stop writes (see test_read_only_open)")
        with pytest.raises(ConfigError, match="read-only") as info:
            ResultsStore(url(path))
        assert str(path) in str(info.value)
        # a read-only file in a writable folder
        folder.chmod(0o755)
        with pytest.raises(ConfigError, match="the file is read-only") as info:
            ResultsStore(url(path))
        assert str(path) in str(info.value)
    finally:
        folder.chmod(0o755)
        path.chmod(0o644)


def test_read_only_folder_for_a_new_store(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        probe = folder / "probe"
        try:
            probe.touch()
            probe.unlink()
            pytest.skip("running as root: a read-only folder does not stop writes (see test_read_only_open)")
        except PermissionError:
            pass
        with pytest.raises(ConfigError, match="its folder .* is read-only") as info:
            ResultsStore(url(folder / "results.db"))
        assert str(folder / "results.db") in str(info.value)
    finally:
        folder.chmod(0o755)


def test_read_only_open(tmp_path):
    """A store SQLite opens read-only (as root too) is refused on opening, by a real write."""
    path, store, recs = filled(tmp_path, 2)
    store.close()
    with pytest.raises(ConfigError, match="cannot be written") as info:
        ResultsStore(f"sqlite:///file:{path}?mode=ro&uri=true")
    assert str(path) in str(info.value)
    reader = ResultsStore(f"sqlite:///file:{path}?mode=ro&uri=true", readonly=True)  # reading is fine
    assert reader.records(RUN) == recs and reader.verify(RUN).ok
    with pytest.raises(ConfigError, match="read-only"):
        reader.write(RUN, record(index=5))


def test_old_schema(tmp_path):
    path = tmp_path / "old.db"
    conn = sqlite3.connect(path)
    conn.executescript(
        """
        CREATE TABLE runs (run_id VARCHAR(64) PRIMARY KEY, created VARCHAR(32) NOT NULL, config TEXT NOT NULL);
        CREATE TABLE episodes (
            run_id VARCHAR(64) REFERENCES runs (run_id), task VARCHAR(64), split VARCHAR(8), episode_index INTEGER,
            seed BIGINT NOT NULL, policy TEXT NOT NULL, policy_hash VARCHAR(64) NOT NULL,
            asset_hash VARCHAR(64) NOT NULL, progress FLOAT NOT NULL, success BOOLEAN NOT NULL,
            steps INTEGER NOT NULL, wall_s FLOAT NOT NULL, failure TEXT, record TEXT NOT NULL,
            PRIMARY KEY (run_id, task, split, episode_index)
        );
        INSERT INTO runs VALUES ('0123456789abcdef', '2024-01-01', '{}');
        """
    )
    conn.close()
    with pytest.raises(ConfigError, match="made by an older wallbench.*use a new store file") as info:
        ResultsStore(url(path))
    assert str(path) in str(info.value)
    conn = sqlite3.connect(path)  # untouched
    assert {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")} == {"runs", "episodes"}
    conn.close()


def test_newer_schema(tmp_path):
    path, store, _ = filled(tmp_path, 1)
    store.close()
    tamper(path, "UPDATE wallbench_meta SET value = ? WHERE key = 'schema_version'", str(SCHEMA_VERSION + 1))
    with pytest.raises(ConfigError, match="newer wallbench"):
        ResultsStore(url(path))


@pytest.mark.parametrize(
    ("bad", "why"),
    [
        ("not a url", "not an SQLAlchemy URL"),
        ("nosuchdb://host/db", "unknown database or driver"),
        ("postgresql+nosuchdriver://user:secret@host/db", "unknown database or driver"),
    ],
)
def test_unknown_url(bad, why):
    with pytest.raises(ConfigError, match=why) as info:
        ResultsStore(bad)
    assert "secret" not in str(info.value)


def test_in_memory_store():
    store = ResultsStore("sqlite://")
    store.open_run(RUN, CONFIG, CREATED)
    assert store.write(RUN, record())
    assert store.records(RUN) == [record()]


# -- run ids ---------------------------------------------------------------------------------------


def test_resolve_run(tmp_path):
    store = ResultsStore(url(tmp_path / "runs.db"))
    for run_id in ("abcd1111", "abcd2222", "ffff0000", "abc"):
        store.open_run(run_id, {"policy": run_id}, CREATED)
    assert store.resolve_run("abcd1") == "abcd1111"
    assert store.resolve_run("ffff") == "ffff0000"
    assert store.resolve_run("abc") == "abc"  # exact, though short
    with pytest.raises(ConfigError, match="ambiguous.*abcd1111, abcd2222"):
        store.resolve_run("abcd")
    with pytest.raises(ConfigError, match="no run '9999'.*runs: .*abcd1111"):
        store.resolve_run("9999")
    with pytest.raises(ConfigError, match="4 characters"):
        store.resolve_run("ff")
    with pytest.raises(ConfigError, match="no run 'nope'"):
        store.verify("nope")
    assert [r.run_id for r in store.runs()] == ["abc", "abcd1111", "abcd2222", "ffff0000"]
    assert all(r.episodes == 0 for r in store.runs())
