"""Blind scoring rounds end to end: open, submit under names, score on sealed seeds (a hostile
policy in its sandbox finds nothing), close, verify, and tampering caught. Real MuJoCo, real
SQLite, real sandbox processes (namespaces), the real CLI."""

from __future__ import annotations

import json
import os
import sqlite3
import stat
import tempfile
from pathlib import Path

import pytest
from typer.testing import CliRunner

from wallbench.cli.common import app
from wallbench.errors import ConfigError
from wallbench.scoring.rounds import Round, open_round
from wallbench.scoring.seeds import SEED_CEILING, SEED_FLOOR, commitment, new_salt, round_seed
from wallbench.scoring.submit import submit
from wallbench.seeding import episode_seed

TASK = "InstructionPickPlace"  # the shortest step limit (220)
SNOOPER = Path(__file__).with_name("round_snooper.py")
runner = CliRunner()


def cli(*args: str) -> str:
    result = runner.invoke(app, list(args), catch_exceptions=False)
    return result.exit_code, result.output


def test_round_seeds_are_the_salts_hmac_above_every_public_seed():
    salt, other = new_salt(), new_salt()
    seeds = {round_seed(salt, TASK, s, i) for s in ("id", "ood", "ood:lighting") for i in range(200)}
    assert len(seeds) == 600 and all(SEED_FLOOR <= s < SEED_CEILING for s in seeds)
    public = {
        episode_seed(TASK, s, i, stream) for s in ("id", "ood") for i in range(200) for stream in ("eval", "train")
    }
    assert max(public) < SEED_FLOOR and not seeds & public
    assert round_seed(salt, TASK, "id", 3) == round_seed(salt, TASK, "id", 3) != round_seed(other, TASK, "id", 3)
    assert commitment(salt) != commitment(other) and len(commitment(salt)) == 64


@pytest.fixture(scope="module")
def rounds_root():
    """A rounds folder others may traverse (as a shared /srv would be): only the round's own
    protections keep a sandboxed policy out, not a private parent folder."""
    folder = Path(tempfile.mkdtemp(prefix="wallbench-rounds-"))
    os.chmod(folder, 0o755)
    yield folder / "rounds"
    import shutil

    shutil.rmtree(folder, ignore_errors=True)


def write_still_policy(path: Path) -> None:
    """A class policy in its own file that holds still."""
    path.write_text(
        "import numpy as np\nclass Still:\n    control_mode = 'ee_delta'\n"
        "    def reset(self, info): self.dim = info['action_dim']\n"
        "    def act(self, obs): return np.zeros(self.dim)\n"
    )


def snooper_file(rnd: Round, dest: Path, report: Path) -> Path:
    text = SNOOPER.read_text()
    text = text.replace(
        "TARGETS: list[str] = []", f"TARGETS: list[str] = {[str(rnd.folder.parent), str(rnd.folder)]!r}"
    )
    text = text.replace('REPORT = ""', f"REPORT = {str(report)!r}")
    text = text.replace('COMMITMENT = ""', f"COMMITMENT = {rnd.manifest.salt_commitment!r}")
    dest.write_text(text)
    return dest


def test_bad_rounds_and_submissions_are_refused_by_name(rounds_root, tmp_path):
    with pytest.raises(ConfigError, match="lower-case"):
        open_round(rounds_root, "Bad Name", [TASK], ["id"], 1)
    with pytest.raises(ConfigError, match="ood:AXIS"):
        open_round(rounds_root, "bad-split", [TASK], ["iid"], 1)
    with pytest.raises(Exception, match="no_such_axis"):
        open_round(rounds_root, "bad-axis", [TASK], ["ood:no_such_axis"], 1)
    rnd = open_round(rounds_root, "limits", [TASK], ["id"], 1, max_per_name=1, max_submissions=2)
    assert stat.S_IMODE(rnd.folder.stat().st_mode) == 0o700
    assert stat.S_IMODE((rnd.folder / "sealed" / "salt").stat().st_mode) == 0o600
    with pytest.raises(ConfigError, match="exists already"):
        open_round(rounds_root, "limits", [TASK], ["id"], 1)
    submit(rnd, "zero", "Bob")
    with pytest.raises(ConfigError, match="limit per name"):
        submit(rnd, "zero_joint", "bob")
    with pytest.raises(ConfigError, match="a policy spec is one of"):
        submit(rnd, "no-such-policy", "Carol")
    with pytest.raises(ConfigError, match="printable"):
        submit(rnd, "zero", "")
    submit(rnd, "zero_joint", "Carol")
    plain = open_round(rounds_root, "no-choices", ["PickPlaceCup"], ["id"], 1)
    with pytest.raises(ConfigError, match="makes none"):  # refused when submitted, not when scored
        submit(plain, "random_choice", "Carol")
    with pytest.raises(ConfigError, match="full"):
        submit(rnd, "zero", "Dave")
    # a frozen copy changed after submission is refused when scored
    policy = tmp_path / "still.py"
    write_still_policy(policy)
    other = open_round(rounds_root, "frozen", [TASK], ["id"], 1)
    code = submit(other, f"{policy}:Still", "Erin").code
    policy.write_text(policy.read_text() + "# changed after submission: the frozen copy is what runs\n")
    frozen = other.frozen(code) / "policy" / "policy.py"
    frozen.write_text(frozen.read_text() + "# tampered\n")
    from wallbench.scoring.score import score_round

    written, refused = score_round(other, None)  # the other submissions would be scored all the same
    assert written == [] and "changed after submission" in refused[code]


def test_a_sandbox_dies_with_its_scorer_however_the_scorer_dies(rounds_root, tmp_path):
    import signal
    import subprocess
    import sys
    import time
    import urllib.request

    policy = tmp_path / "still.py"
    write_still_policy(policy)
    rnd = open_round(rounds_root, "orphans", [TASK], ["id"], 1)
    code = submit(rnd, f"{policy}:Still", "Olga").code
    scorer = (
        "import sys, time\n"
        "from pathlib import Path\n"
        "from wallbench.scoring.rounds import Round\n"
        "from wallbench.scoring.sandbox import probe, sandboxed_policy\n"
        f"rnd = Round({str(rnd.folder)!r})\n"
        f"s, i = rnd.submission({code!r}), rnd.identity({code!r})\n"
        "with sandboxed_policy(i.run_spec, rnd.frozen(s.code), s.policy_hash, False, rnd.folder.parent,\n"
        "                      probe(rnd.folder.parent), rnd.folder / 'host.log') as url:\n"
        "    print(url, flush=True)\n"
        "    time.sleep(600)\n"
    )
    process = subprocess.Popen([sys.executable, "-c", scorer], stdout=subprocess.PIPE, text=True)
    health = process.stdout.readline().strip().replace("ws://", "http://") + "/healthz"
    assert urllib.request.urlopen(health, timeout=10).status == 200  # the sandboxed policy serves
    process.send_signal(signal.SIGTERM)  # no finally block runs: the sandbox must go by itself
    process.wait(timeout=30)
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline:
        try:
            urllib.request.urlopen(health, timeout=2)
        except OSError:
            break
        time.sleep(0.5)
    else:
        pytest.fail("the sandboxed policy outlived its scorer")


def test_a_blind_round_from_opening_to_verification(rounds_root, tmp_path):
    board = tmp_path / "leaderboard"
    root = str(rounds_root)
    code, out = cli("round", "open", "dec", "--tasks", TASK, "--splits", "id,ood", "--episodes", "2",
                    "--image-size", "32", "--root", root)  # fmt: skip
    assert code == 0, out
    rnd = Round(rounds_root / "dec")
    report = Path(tempfile.mkdtemp(prefix="wallbench-snoop-")) / "report.json"
    os.chmod(report.parent, 0o777)  # where the snooper, whoever it runs as, may write what it found
    snooper = snooper_file(rnd, tmp_path / "snooper.py", report)
    names = {"expert": "Alice", "zero": "Bob", f"{snooper}:Snooper": "Mallory <script>alert(1)</script>"}
    codes = {}
    for spec, name in names.items():
        code, out = cli("round", "submit", "dec", spec, "--name", name, "--contact", f"{name.split()[0]}@lab",
                        "--root", root)  # fmt: skip
        assert code == 0, out
        codes[name] = out.split("submitted as ")[1].split()[0]
    public = (rnd.folder / "submissions.json").read_text() + (rnd.folder / "manifest.json").read_text()
    assert not any(n.split()[0] in public for n in names.values()) and "@lab" not in public
    # the snooper's code is frozen: editing the submitted file changes nothing
    snooper.write_text(snooper.read_text().replace("searched = False", "searched = True"))

    code, out = cli("round", "score", "dec", "--videos", "1", "--root", root, "--leaderboard", str(board))
    assert code == 0, out
    # the hostile policy searched everything it could reach, and found nothing
    found = json.loads(report.read_text())
    salt = rnd.salt()
    assert found["files_read"] > 0 and found["memory_bytes"] > 0  # it did search
    assert found["found"] == [] and salt.hex() not in found["hex_tokens"]
    assert all(not isinstance(v, list) for v in found["targets"].values())  # the rounds folder: unreadable
    assert os.getpid() not in found["pids"] and len(found["pids"]) <= 3  # its own PID namespace
    assert "seed" not in found["episode_info_keys"] and "split" not in found["episode_info_keys"]
    assert not [k for k in found["environment"] if k.startswith("WALLBENCH") or "PYTEST" in k]
    # the same search, run outside the sandbox, finds the salt: the snooper is capable
    namespace: dict = {}
    exec(compile(snooper.read_text(), str(snooper), "exec"), namespace)
    assert namespace["search"]({})["found"]

    entries = {c: json.loads(rnd.entry_path(c).read_text()) for c in codes.values()}
    for entry in entries.values():
        assert entry["name"] is None and entry["spec"] is None and not entry["revealed"]
        assert {(s["task"], s["split"]) for s in entry["scores"]} == {(TASK, "id"), (TASK, "ood")}
    assert entries[codes["Alice"]]["privileged"] and not entries[codes["Bob"]]["privileged"]
    assert entries[codes["Alice"]]["scores"][0]["progress"] > entries[codes["Bob"]]["scores"][0]["progress"]
    with sqlite3.connect(rnd.folder / "results.db") as db:
        seeds = [json.loads(r)["seed"] for (r,) in db.execute("SELECT record FROM episodes")]
        policies = {json.loads(r)["policy"] for (r,) in db.execute("SELECT record FROM episodes")}
        recorded_videos = [json.loads(r)["video"] for (r,) in db.execute("SELECT record FROM episodes")]
    # a published round names no folder of the machine that scored it
    assert any(recorded_videos) and not [v for v in recorded_videos if v and os.path.isabs(v)]
    assert len(seeds) == 12 and all(s >= SEED_FLOOR for s in seeds)
    assert f"round:dec/{codes['Mallory <script>alert(1)</script>']}" in policies  # sandboxed: recorded anonymously
    videos = sorted((rnd.folder / "videos").rglob("*.mp4"))
    assert len(videos) == 6  # the first episode of each split, per submission
    code, out = cli("leaderboard", "show", "--root", str(board), "--json")
    assert code == 0, out
    rows = json.loads(out)
    assert sorted(r["code"] for r in rows) == sorted(codes.values()) and {r["name"] for r in rows} == {None}
    assert "Alice" not in out and "Mallory" not in out

    code, out = cli("round", "verify", "dec", "--root", root, "--leaderboard", str(board))
    assert code == 1 and "is open" in out  # nothing to verify before the salt is revealed
    code, out = cli("round", "close", "dec", "--root", root, "--leaderboard", str(board))
    assert code == 0, out
    assert commitment(bytes.fromhex(json.loads((rnd.folder / "revealed.json").read_text())["salt"])) == (
        rnd.manifest.salt_commitment
    )
    assert "@lab" not in (rnd.folder / "revealed.json").read_text()  # contacts stay sealed
    code, out = cli("leaderboard", "show", "--root", str(board), "--json")
    assert {r["code"]: r["name"] for r in json.loads(out)} == {c: n for n, c in codes.items()}
    code, out = cli("round", "submit", "dec", "zero", "--name", "Late", "--root", root)
    assert code == 2 and "closed" in out
    # what anyone gets: the published copy (no sealed folder, no frozen files) verifies on its own
    published = tmp_path / "published"
    code, out = cli("round", "publish", "dec", "--out", str(published), "--root", root)
    assert code == 0, out
    assert not (published / "dec" / "sealed").exists() and not (published / "dec" / "frozen").exists()
    code, out = cli("round", "verify", "dec", "--root", str(published), "--leaderboard", str(board))
    assert code == 0 and "FAIL" not in out, out
    code, out = cli(
        "round", "verify", "dec", "--root", str(published), "--rerun", codes["Mallory <script>alert(1)</script>"]
    )
    assert code == 2 and "no frozen copy" in out

    code, out = cli("round", "verify", "dec", "--root", root, "--leaderboard", str(board), "--rerun",
                    codes["Bob"], "--rerun", codes["Mallory <script>alert(1)</script>"], "--episodes", "1")  # fmt: skip
    assert code == 0, out
    assert "FAIL" not in out and "episodes re-run match record by record" in out

    # tampering: one stored record's progress edited, the chain breaks
    with sqlite3.connect(rnd.folder / "results.db") as db:
        run, seq, text = db.execute("SELECT run_id, seq, record FROM episodes ORDER BY seq LIMIT 1").fetchone()
        record = json.loads(text)
        record["progress"] = 1.0 - record["progress"]
        db.execute("UPDATE episodes SET record = ? WHERE run_id = ? AND seq = ?", (json.dumps(record), run, seq))
    code, out = cli("round", "verify", "dec", "--root", root, "--leaderboard", str(board))
    assert code == 1 and "FAIL" in out and "hash chain" in out
    with sqlite3.connect(rnd.folder / "results.db") as db:
        db.execute("UPDATE episodes SET record = ? WHERE run_id = ? AND seq = ?", (text, run, seq))
    code, out = cli("round", "verify", "dec", "--root", root, "--leaderboard", str(board))
    assert code == 0, out
    # tampering: one published results file edited, SHA256SUMS no longer holds
    published = next((board / "entries").glob(f"dec--{codes['Bob']}.json"))
    entry = json.loads(published.read_text())
    entry["scores"][0]["progress"] = 0.99
    published.write_text(json.dumps(entry))
    code, out = cli("round", "verify", "dec", "--root", root, "--leaderboard", str(board))
    assert code == 1 and "SHA256SUMS" in out
