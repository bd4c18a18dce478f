"""The leaderboard, on real files: entries written as the scoring rounds write them, added to a
board folder, checked against its SHA256SUMS, ranked and compared, shown through the real command
line (rich output), and built into a static site that a real headless Chromium opens, sorts,
filters and draws, with a submitter named ``<script>alert(1)</script>`` shown as text."""

from __future__ import annotations

import copy
import io
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from wallbench.cli.common import app
from wallbench.errors import ConfigError
from wallbench.evaluation.stats import bootstrap_mean, wilson
from wallbench.leaderboard import Entry, add_entry, load_board, paired, rank, sign_test
from wallbench.leaderboard.board import canonical_json
from wallbench.leaderboard.site import script_json
from wallbench.leaderboard.table import board_rows

TASKS = ("PickPlaceCup", "PlaceByColor")
SPLITS = ("id", "ood", "ood:lighting")
EPISODES = 10
SCRIPT_NAME = "<script>alert(1)</script>"
MARKUP_NAME = "[bold]expert[/bold]"
CHROMIUM = Path("/usr/bin/chromium")
VIDEO = "PickPlaceCup/id/0.mp4"


def hexes(seed: int, n: int) -> str:
    return "".join(f"{b:02x}" for b in np.random.default_rng(seed).integers(0, 256, n // 2))


def manifest(round_: str) -> dict:
    return {
        "name": round_,
        "tasks": list(TASKS),
        "splits": list(SPLITS),
        "episodes": EPISODES,
        "task_versions": {"PickPlaceCup": 2, "PlaceByColor": 1},
        "card_hashes": {t: hexes(i, 64) for i, t in enumerate(TASKS)},
        "wallbench": "0.1.0",
        "mujoco": "4.0.1",
        "salt_commitment": hexes(sum(map(ord, round_)), 64),
        "opened_at": "2026-12-01T09:00:00+00:00",
        # the conditions the scoring rounds add (optional keys)
        **(
            {"image_size": 224, "cameras": ["face_view"], "deadline_s": 5.0, "max_submissions": 3, "max_per_name": 1}
            if round_ == "dec-2026"
            else {}
        ),
    }


def make_entry(
    round_: str,
    code: str,
    level: float,
    *,
    name: str | None = None,
    privileged: bool = False,
    seed: int = 0,
    first_touch: bool = False,
    video: str | None = None,
) -> dict:
    """An entry as the scoring code writes it: per-episode progress around ``level`` (the same
    noise for the same ``seed``), and score rows computed from those episodes."""
    rng = np.random.default_rng(seed)
    episodes, scores = [], []
    for t, task in enumerate(TASKS):
        for split in SPLITS:
            base = np.clip(level + 0.1 * t - 0.1 * (split != "id") + rng.normal(0, 0.08, EPISODES), 0, 1)
            progress = [round(float(p), 3) for p in base]
            wins = [p >= 0.9 for p in progress]
            for i, p in enumerate(progress):
                episodes.append(
                    {
                        "task": task,
                        "split": split,
                        "index": i,
                        "progress": p,
                        "success": wins[i],
                        "steps": 800,
                        "failure_kind": None,
                        "record_sha256": hexes(seed * 1000 + len(episodes), 64),
                        "video": video if (task, split, i) == ("PickPlaceCup", "id", 0) else None,
                    }
                )
            scores.append(
                {
                    "task": task,
                    "split": split,
                    "episodes": EPISODES,
                    "progress": float(np.mean(progress)),
                    "progress_ci": list(bootstrap_mean(progress, 1000)),
                    "success": sum(wins) / EPISODES,
                    "success_ci": list(wilson(sum(wins), EPISODES)),
                }
            )
    return {
        "format": "wallbench-leaderboard-entry/1",
        "round": round_,
        "code": code,
        "revealed": name is not None,
        "name": name,
        "spec": None if name is None else "examples/my_policy.py:HoldPose",
        "privileged": privileged,
        "policy_hash": hexes(seed + 77, 64),
        "scored_at": "2026-12-23T18:00:00+00:00",
        "manifest": manifest(round_),
        "runs": [{"run_id": hexes(seed + 5, 16), "ood_axes": [], "head_chain": hexes(seed + 6, 64), "records": 60}],
        "scores": scores,
        "first_touch": {"PlaceByColor": {"id": {"episodes": 10, "touched": 9, "accuracy": 0.6 + level / 10}}}
        if first_touch
        else {},
        "episodes": episodes,
    }


# Round dec-2026 is open (anonymous codes); nov-2026 closed (names revealed).
ENTRIES = {
    "A": make_entry("dec-2026", "K7P2QM", 0.7, seed=1, first_touch=True, video=VIDEO),
    "B": make_entry("dec-2026", "M3XR9T", 0.6, seed=2, first_touch=True),
    "E": make_entry("dec-2026", "W4NDER", 0.45, seed=3),
    "C": make_entry("nov-2026", "Q8VB6Z", 0.25, name=SCRIPT_NAME, seed=4, video=VIDEO),
    "D": make_entry("nov-2026", "EXPERT", 0.9, name=MARKUP_NAME, privileged=True, seed=5),
}
RANKED = ["D", "A", "B", "E", "C"]


@pytest.fixture(scope="module")
def board(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("board")
    for data in ENTRIES.values():
        add_entry(root, data)
    return root


@pytest.fixture
def own_board(board, tmp_path) -> Path:
    """A copy of the board to tamper with."""
    return Path(shutil.copytree(board, tmp_path / "board"))


@pytest.fixture(scope="module")
def site(board, tmp_path_factory) -> Path:
    videos = tmp_path_factory.mktemp("videos")
    for round_, code in (("dec-2026", "K7P2QM"), ("nov-2026", "Q8VB6Z")):  # the rounds folder's layout
        clip = videos / round_ / "videos" / code / VIDEO
        clip.parent.mkdir(parents=True)
        clip.write_bytes(b"not really an mp4, but a file to copy")
    out = tmp_path_factory.mktemp("site")
    result = CliRunner().invoke(
        app, ["leaderboard", "build", "--out", str(out), "--root", str(board), "--videos", str(videos)]
    )
    assert result.exit_code == 0, result.output
    return out


def show(*args: str) -> str:
    result = CliRunner().invoke(app, ["leaderboard", "show", *args], env={"COLUMNS": "250"})
    assert result.exit_code == 0, result.output
    return result.output


# ----------------------------------------------------------------------------- the entry format
def test_an_entry_reads_back_equal_and_its_file_is_canonical(board):
    entry = Entry.from_json(ENTRIES["A"], "A")
    assert Entry.from_json(entry.to_json()) == entry
    as_python = edit(ENTRIES["A"], "scores.0.progress_ci", tuple(ENTRIES["A"]["scores"][0]["progress_ci"]))
    assert Entry.from_json(as_python) == entry  # a tuple where JSON has a list is the same entry
    path = board / "entries" / "dec-2026--K7P2QM.json"
    assert path.read_bytes() == canonical_json(entry.to_json())
    assert path.read_text(encoding="utf-8").startswith('{\n "code": "K7P2QM",')


def edit(data: dict, path: str, value) -> dict:
    """A copy of ``data`` with the field at dotted ``path`` set to ``value`` (``...`` deletes it)."""
    out = copy.deepcopy(data)
    *parents, last = path.split(".")
    node = out
    for part in parents:
        node = node[int(part)] if part.isdigit() else node[part]
    if value is ...:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return out


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("format", "wallbench-leaderboard-entry/2", r"\[format\] unknown format"),
        ("runs", ..., r"\[entry\] missing key\(s\) runs"),
        ("extra", 1, r"\[entry\] unknown key\(s\) extra"),
        ("code", "K7P2Q0", r"\[code\] 'K7P2Q0' is not a submission code"),
        ("code", "k7p2qm", r"\[code\]"),
        ("round", "Dec-2026", r"\[round\] 'Dec-2026' is not a round name"),
        ("revealed", "no", r"\[revealed\] must be true or false"),
        ("name", "Alice", r"\[name\] must be null while the entry is not revealed"),
        ("policy_hash", "abc", r"\[policy_hash\]"),
        ("scored_at", "yesterday", r"\[scored_at\] 'yesterday' is not an ISO 8601 time"),
        ("scored_at", "2026-12-23T18:00:00", r"\[scored_at\] .* has no time zone"),
        ("manifest.name", "nov-2026", r"\[manifest.name\] 'nov-2026' is not the entry's round"),
        ("manifest.splits.2", "ood:Light", r"\[manifest.splits\[2\]\]"),
        ("manifest.card_hashes.PlaceByColor", ..., r"\[manifest.card_hashes\] missing key\(s\) PlaceByColor"),
        ("manifest.episodes", 0, r"\[manifest.episodes\] must be an integer >= 1"),
        ("manifest.deadline_s", -1, r"\[manifest.deadline_s\] must be a number of seconds > 0"),
        ("manifest.cameras", [], r"\[manifest.cameras\] must not be empty"),
        ("manifest.seed", 3, r"\[manifest\] unknown key\(s\) seed; allowed: name, .*, max_per_name"),
        ("runs.0.run_id", "xyz", r"\[runs\[0\].run_id\]"),
        ("scores.0.progress", 1.5, r"\[scores\[0\].progress\] must be a number in \[0, 1\]"),
        ("scores.0.progress", 53, r"\[scores\[0\].progress\] .*not per cent"),
        ("scores.0.progress", float("nan"), r"\[scores\[0\].progress\]"),
        ("scores.0.progress_ci", [0.7, 0.4], r"\[scores\[0\].progress_ci\] low 0.7 is above high 0.4"),
        ("scores.0.split", "ood:camera", r"\[scores\[0\].split\] 'ood:camera' is not one of the manifest's splits"),
        ("scores.0.task", "SetTable", r"\[scores\[0\].task\] 'SetTable' is not one of the manifest's tasks"),
        ("scores.0.episodes", 9, r"\[scores\[0\].episodes\] 9, but the entry lists 10"),
        ("scores.1.split", "id", r"\[scores\[1\]\] a second row for \(task, split\)"),
        ("episodes.0.index", 10, r"\[episodes\[0\].index\] 10 is past the round's 10 episodes"),
        ("episodes.0.success", 1, r"\[episodes\[0\].success\]"),
        ("episodes.0.failure_kind", "oops", r"\[episodes\[0\].failure_kind\] 'oops' is not one of the failure kinds"),
        ("episodes.0.video", "../../secret.mp4", r"\[episodes\[0\].video\]"),
        ("episodes.0.video", "/etc/passwd", r"\[episodes\[0\].video\]"),
        (
            "first_touch.PickPlaceCup",
            {"id": {"episodes": 10, "touched": 11, "accuracy": 0.5}},
            r"\[first_touch.PickPlaceCup.id.touched\] 11 touched of 10",
        ),
    ],
)
def test_a_bad_field_is_an_error_that_names_the_file_and_the_field(path, value, message):
    with pytest.raises(ConfigError, match=r"^entries/x\.json: " + message):
        Entry.from_json(edit(ENTRIES["A"], path, value), "entries/x.json")


def test_overall_averages_the_id_and_ood_rows_not_the_per_axis_ones():
    entry = Entry.from_json(ENTRIES["B"])
    rows = [s["progress"] for s in ENTRIES["B"]["scores"] if s["split"] in ("id", "ood")]
    assert len(rows) == 4
    assert entry.overall == pytest.approx(np.mean(rows))
    per_axis = edit(ENTRIES["B"], "scores.2.progress", 0.0)  # the PickPlaceCup ood:lighting row
    assert ENTRIES["B"]["scores"][2]["split"] == "ood:lighting"
    per_axis["episodes"] = []  # the rows no longer summarise the episodes; the overall is what is tested
    assert Entry.from_json(per_axis).overall == pytest.approx(entry.overall)


# ----------------------------------------------------------------------------- the board folder
def test_the_board_loads_ranked_and_its_sums_are_sha256sum_format(board):
    entries = load_board(board)
    assert len(entries) == 5
    by_code = {d["code"]: k for k, d in ENTRIES.items()}
    assert [by_code[e.code] for e in rank(entries)] == RANKED
    lines = (board / "SHA256SUMS").read_text().splitlines()
    assert lines == sorted(lines, key=lambda line: line.split("  ")[1])
    assert all(re.fullmatch(r"[0-9a-f]{64}  entries/[a-z0-9-]+--[A-Z2-9]{6}\.json", line) for line in lines)
    if shutil.which("sha256sum"):
        check = subprocess.run(["sha256sum", "-c", "--quiet", "SHA256SUMS"], cwd=board, capture_output=True)
        assert check.returncode == 0, check.stdout + check.stderr


def test_an_edited_file_is_refused_naming_it(own_board):
    path = own_board / "entries" / "dec-2026--M3XR9T.json"
    path.write_text(path.read_text().replace('"revealed": false', '"revealed": true'))
    with pytest.raises(ConfigError, match=r"dec-2026--M3XR9T\.json: its SHA-256 differs"):
        load_board(own_board)
    with pytest.raises(ConfigError, match="differs"):  # adding does not bless the edit
        add_entry(own_board, ENTRIES["A"])


def test_a_file_not_listed_is_refused_naming_it(own_board):
    shutil.copyfile(own_board / "entries" / "dec-2026--M3XR9T.json", own_board / "entries" / "dec-2026--M3XR9U.json")
    with pytest.raises(ConfigError, match=r"dec-2026--M3XR9U\.json: not listed in .*SHA256SUMS"):
        load_board(own_board)


def test_a_listed_file_that_is_missing_is_refused_naming_it(own_board):
    (own_board / "entries" / "nov-2026--Q8VB6Z.json").unlink()
    with pytest.raises(ConfigError, match=r"nov-2026--Q8VB6Z\.json: listed in .*SHA256SUMS but missing"):
        load_board(own_board)


def test_a_rounds_close_replaces_its_entries_with_named_ones(own_board):
    named = dict(ENTRIES["E"], revealed=True, name="Team E", spec="ws://127.0.0.1:8000")
    path = add_entry(own_board, named)
    assert path.name == "dec-2026--W4NDER.json"
    entries = {e.code: e for e in load_board(own_board)}
    assert len(entries) == 5 and entries["W4NDER"].label == "Team E"
    with pytest.raises(ConfigError, match="already revealed"):
        add_entry(own_board, ENTRIES["E"])
    with pytest.raises(ConfigError, match="one code is one submission"):
        add_entry(own_board, dict(named, policy_hash="0" * 64))
    with pytest.raises(ConfigError, match="manifest differs"):
        add_entry(own_board, edit(make_entry("dec-2026", "ZZZZZZ", 0.5, seed=9), "manifest.episodes", 20))


def test_a_bad_entry_is_refused_before_anything_is_written(own_board):
    before = (own_board / "SHA256SUMS").read_bytes()
    with pytest.raises(ConfigError, match=r"^new\.json: \[code\]"):
        add_entry(own_board, edit(ENTRIES["A"], "code", "BAD"), "new.json")
    assert (own_board / "SHA256SUMS").read_bytes() == before


# ----------------------------------------------------------------------------- paired comparison
def test_the_sign_test_on_known_numbers():
    assert sign_test(10, 0) == sign_test(0, 10) == pytest.approx(2 / 1024)
    assert sign_test(7, 3) == pytest.approx(2 * (1 + 10 + 45 + 120) / 1024)
    assert sign_test(5, 5) == 1.0 and sign_test(0, 0) == 1.0
    assert sign_test(1, 0) == 1.0


def one_task_entry(code: str, progress: list[float]) -> Entry:
    data = make_entry("dec-2026", code, 0.5, seed=1)
    data["episodes"] = [dict(e, progress=p) for e, p in zip(data["episodes"][:EPISODES], progress)]
    data["scores"] = [dict(data["scores"][0], progress=float(np.mean(progress)))]
    return Entry.from_json(data)


def test_paired_difference_all_pairs_positive():
    base = [0.1 * i for i in range(EPISODES)]
    low, high = one_task_entry("AAAAAA", base), one_task_entry("BBBBBB", [p + 0.1 for p in base])
    d = paired(high, low)
    assert (d.pairs, d.wins, d.losses) == (10, 10, 0)
    assert d.mean == pytest.approx(0.1)
    assert d.ci == pytest.approx((0.1, 0.1))
    assert d.p_value == pytest.approx(2 / 1024)
    assert paired(low, high).mean == pytest.approx(-0.1)


def test_paired_difference_mixed_signs_and_ties():
    a = [0.5] * EPISODES
    b = [0.7, 0.7, 0.7, 0.7, 0.7, 0.7, 0.3, 0.3, 0.5, 0.5]  # 6 wins, 2 losses, 2 ties
    d = paired(one_task_entry("BBBBBB", b), one_task_entry("AAAAAA", a))
    assert (d.wins, d.losses) == (6, 2)
    assert d.mean == pytest.approx(0.08)
    assert d.p_value == pytest.approx(2 * (1 + 8 + 28) / 256)
    assert d.ci[0] < d.mean < d.ci[1]


def test_entries_of_other_rounds_are_not_compared(board):
    rows = board_rows(load_board(board))
    notes = [(r.entry.code, r.note) for r in rows]
    assert notes[0][1] == "—" and notes[1] == ("K7P2QM", "other round") and notes[4] == ("Q8VB6Z", "other round")
    b_vs_a = rows[2].vs_above  # B under A: B is about 0.1 lower on every shared episode
    assert b_vs_a.pairs == 2 * 2 * EPISODES and b_vs_a.mean < 0 and b_vs_a.ci[1] < 0 and b_vs_a.p_value < 0.01
    with pytest.raises(ConfigError, match="different rounds"):
        paired(rows[0].entry, rows[1].entry)


# ----------------------------------------------------------------------------- the command line
def test_show_gives_codes_while_a_round_is_open(board):
    out = show("--root", str(board), "--round", "dec-2026")
    for code in ("K7P2QM", "M3XR9T", "W4NDER"):
        assert code in out
    assert "Q8VB6Z" not in out and "expert" not in out and "alert" not in out
    assert re.search(r"PickPlaceCup ID.*PickPlaceCup OOD.*PlaceByColor ID.*PlaceByColor OOD.*overall", out)
    assert "ood:lighting" not in out  # the per-axis rows are on the site
    assert re.search(r"\d+ % ±\d+", out)
    assert re.search(r"−\d+\.\d \[−\d+, [−+]?\d+\] p[=<]0\.\d+", out)  # B vs A, A's row above


def test_show_prints_names_as_text_never_as_markup(board):
    out = show("--root", str(board))
    assert SCRIPT_NAME in out
    assert MARKUP_NAME in out  # rich markup in a name is shown, not applied
    assert "(privileged)" in out and "other round" in out


def test_show_json_is_the_ranked_rows(board):
    rows = json.loads(show("--root", str(board), "--json"))
    assert [r["rank"] for r in rows] == [1, 2, 3, 4, 5]
    assert [r["label"] for r in rows] == ["[bold]expert[/bold]", "K7P2QM", "M3XR9T", "W4NDER", SCRIPT_NAME]
    assert rows[1]["name"] is None and rows[0]["privileged"] is True
    assert rows[2]["vs_above"]["pairs"] == 40 and rows[1]["vs_above"] is None


def test_show_says_what_is_wrong_and_exits_2(own_board):
    result = CliRunner().invoke(app, ["leaderboard", "show", "--root", str(own_board), "--round", "mar-2027"])
    assert result.exit_code == 2 and "rounds: dec-2026, nov-2026" in result.output
    (own_board / "entries" / "dec-2026--K7P2QM.json").write_text("{}")
    result = CliRunner().invoke(app, ["leaderboard", "show", "--root", str(own_board)])
    assert result.exit_code == 2 and "dec-2026--K7P2QM.json: its SHA-256 differs" in result.output


def test_add_command_adds_files(tmp_path):
    file = tmp_path / "entry.json"
    file.write_text(json.dumps(ENTRIES["A"]))
    result = CliRunner().invoke(app, ["leaderboard", "add", str(file), "--root", str(tmp_path / "lb")])
    assert result.exit_code == 0, result.output
    assert [e.code for e in load_board(tmp_path / "lb")] == ["K7P2QM"]
    file.write_text(json.dumps(edit(ENTRIES["A"], "round", "X")))
    result = CliRunner().invoke(app, ["leaderboard", "add", str(file), "--root", str(tmp_path / "lb")])
    assert result.exit_code == 2 and "entry.json: [round]" in result.output


# ----------------------------------------------------------------------------- the static site
def test_the_site_has_a_page_per_entry_and_links_the_copied_videos(site):
    pages = sorted(p.name for p in (site / "entries").iterdir())
    assert pages == sorted(f"{d['round']}--{d['code']}.html" for d in ENTRIES.values())
    assert (site / "videos" / "nov-2026" / "Q8VB6Z" / VIDEO).is_file()  # a closed round's video
    closed = (site / "entries" / "nov-2026--Q8VB6Z.html").read_text()
    assert f'href="../videos/nov-2026/Q8VB6Z/{VIDEO}"' in closed
    # an open round's videos show its sealed episodes: never published
    page = (site / "entries" / "dec-2026--K7P2QM.html").read_text()
    assert not (site / "videos" / "dec-2026").exists() and "../videos/" not in page
    for field in (ENTRIES["A"]["runs"][0]["head_chain"], ENTRIES["A"]["episodes"][5]["record_sha256"]):
        assert field in page
    assert "../videos/" not in (site / "entries" / "dec-2026--M3XR9T.html").read_text()
    assert "<dt>Cameras</dt><dd>face_view</dd>" in page and "<dt>Deadline s</dt><dd>5.0</dd>" in page


def test_the_site_fetches_nothing_from_elsewhere(site):
    for page in [site / "index.html", *(site / "entries").iterdir()]:
        text = page.read_text()
        assert "http://" not in text and "https://" not in text, page
        assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*//""", text), page
        assert "@import" not in text and "url(//" not in text, page
    assert "http" not in (site / "board.js").read_text()


def test_the_raw_html_has_user_text_only_escaped(site):
    index = (site / "index.html").read_text()
    assert SCRIPT_NAME not in index
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in index
    assert "\\u003cscript\\u003ealert(1)\\u003c/script\\u003e" in index  # in the embedded JSON
    assert index.count("<script") == 2 and index.count("</script>") == 2  # the data and board.js, nothing else
    assert SCRIPT_NAME not in (site / "entries" / "nov-2026--Q8VB6Z.html").read_text()
    assert json.loads(script_json({"name": SCRIPT_NAME, "x": "a&b"})) == {"name": SCRIPT_NAME, "x": "a&b"}
    assert "first-touch" in index  # A and B have first-touch scores


def test_the_site_builds_with_no_first_touch_and_refuses_a_missing_video(tmp_path):
    root = tmp_path / "lb"
    add_entry(root, ENTRIES["C"])
    result = CliRunner().invoke(app, ["leaderboard", "build", "--out", str(tmp_path / "s1"), "--root", str(root)])
    assert result.exit_code == 0, result.output
    add_entry(root, ENTRIES["E"])
    result = CliRunner().invoke(
        app, ["leaderboard", "build", "--out", str(tmp_path / "s2"), "--root", str(root), "--videos", str(tmp_path)]
    )
    assert result.exit_code == 2 and "no video at" in result.output
    only_e = tmp_path / "lb2"
    add_entry(only_e, ENTRIES["E"])
    result = CliRunner().invoke(app, ["leaderboard", "build", "--out", str(tmp_path / "s3"), "--root", str(only_e)])
    assert result.exit_code == 0 and "first-touch" not in (tmp_path / "s3" / "index.html").read_text()


# ----------------------------------------------------------------------------- in a real browser
def sync_playwright_or_skip():
    """Playwright's entry point, or a skip (a failure with WALLBENCH_REQUIRE_BROWSER=1) saying what to install."""
    missing = []
    if not CHROMIUM.is_file():
        missing.append(f"no {CHROMIUM} (install Debian's chromium: apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing.append("no playwright (pip install playwright)")
        sync_playwright = None
    if missing:
        reason = "the browser test needs a headless Chromium: " + "; ".join(missing)
        if os.environ.get("WALLBENCH_REQUIRE_BROWSER") == "1":
            pytest.fail(reason + " (WALLBENCH_REQUIRE_BROWSER=1)")
        pytest.skip(reason)
    return sync_playwright


def th(page, label: str):
    """The table's header cell whose text is exactly ``label``."""
    return page.locator("#board thead th").filter(has_text=re.compile(f"^{re.escape(label)}$"))


def first_column(page) -> list[str]:
    return page.locator("#board tbody tr td:first-child").all_inner_texts()


def test_the_site_in_a_headless_browser(site):
    from PIL import Image

    sync_playwright = sync_playwright_or_skip()
    entries = {d["code"]: Entry.from_json(d) for d in ENTRIES.values()}
    ranked = [entries[ENTRIES[k]["code"]] for k in RANKED]
    errors: list[str] = []
    dialogs: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
            page.goto((site / "index.html").as_uri())
            page.wait_for_load_state("load")

            # the filters were filled by the script: it ran
            assert page.locator("#filter-task option").all_inner_texts() == ["all tasks", *TASKS]
            assert first_column(page) == ["1", "2", "3", "4", "5"]

            # sort by a task column: highest first, then the other way; no score stays last
            header = th(page, "PlaceByColor ID")
            header.click()
            by_value = sorted(range(5), key=lambda i: -ranked[i].score("PlaceByColor", "id").progress)
            assert first_column(page) == [str(i + 1) for i in by_value]
            assert header.get_attribute("aria-sort") == "descending"
            header.click()
            assert first_column(page) == [str(i + 1) for i in reversed(by_value)]
            th(page, "#").click()
            assert first_column(page) == ["1", "2", "3", "4", "5"]
            th(page, "#").click()
            assert first_column(page) == ["5", "4", "3", "2", "1"]

            # the task filter hides the other task's columns; the split filter the other splits'
            page.select_option("#filter-task", "PickPlaceCup")
            assert th(page, "PlaceByColor ID").is_hidden() and th(page, "PlaceByColor OOD").is_hidden()
            assert th(page, "PickPlaceCup OOD").is_visible() and th(page, "Overall").is_visible()
            assert page.locator("#board tbody td:visible", has_text="PlaceByColor").count() == 0
            page.select_option("#filter-split", "ood:lighting")
            shown = [th.inner_text() for th in page.locator("#board thead th").all() if th.is_visible()]
            assert [t for t in shown if "PickPlaceCup" in t] == ["PickPlaceCup ood:lighting"]
            page.select_option("#filter-round", "nov-2026")
            rows = [tr for tr in page.locator("#board tbody tr").all() if tr.is_visible()]
            assert len(rows) == 2
            page.select_option("#filter-round", "")
            assert sum(tr.is_visible() for tr in page.locator("#board tbody tr").all()) == 5

            # the name is shown as the literal text, and nothing from it ran
            cell = page.locator("#board tbody td", has_text="alert(1)")
            assert cell.inner_text() == SCRIPT_NAME
            assert page.get_by_text(MARKUP_NAME).count() >= 1
            assert page.evaluate("document.scripts.length") == 2

            # Figure 7 is drawn: bars in several colours, not a blank box
            chart = page.locator("#figure7 svg")
            assert chart.locator("g.bar").count() == 5 * 2 * 2  # entries x tasks x (ID, OOD)
            pixels = np.asarray(Image.open(io.BytesIO(chart.screenshot())).convert("RGB"))
            flat = pixels.reshape(-1, 3)
            colours = {tuple(c) for c in flat[:: max(1, len(flat) // 20000)]}
            ink = np.any(flat < 240, axis=1).mean()
            assert len(colours) > 10 and ink > 0.05, (len(colours), ink)

            # an entry's page, from the table's link
            page.locator("#board a", has_text="alert(1)").click()
            page.wait_for_load_state("load")
            assert page.locator("h1").inner_text().startswith(SCRIPT_NAME)
            assert page.locator("table.episodes tbody tr").count() == len(TASKS) * len(SPLITS) * EPISODES
        finally:
            browser.close()
    assert errors == []
    assert dialogs == []
