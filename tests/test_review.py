"""Pairwise blind review of a round's videos: Cohen's kappa on textbook tables, the review server's
blindness and refusals, answers in reviews.db, the agreement report, and the page in a real
browser (headless Chromium) end to end. Real episodes (the expert and the zero policy scored in a
round with videos), real SQLite, real HTTP, the real CLI."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import threading
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from typer.testing import CliRunner

from wallbench.cli.common import app
from wallbench.errors import ConfigError
from wallbench.scoring.review import Kappa, byte_range, cohen_kappa, kappa_from_table, make_server
from wallbench.scoring.rounds import Round

TASK = "InstructionPickPlace"  # the shortest step limit (220)
STAGES = ["grasped", "in_container"]
EXPERT, ZERO = "Ada Expertson", "Zed Zeroman"
CHROMIUM = "/usr/bin/chromium"
SEED = 11
runner = CliRunner()


def cli(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, list(args), catch_exceptions=False)
    return result.exit_code, result.output


# ----------------------------------------------------------------------------- Cohen's kappa
def test_kappa_on_textbook_tables():
    # The classic 2x2 example (50 items, yes/no): agreement 0.7, chance 0.5, kappa 0.4.
    k = kappa_from_table([[20, 5], [10, 15]])
    assert (k.n, k.observed, k.expected) == (50, pytest.approx(0.7), pytest.approx(0.5))
    assert k.kappa == pytest.approx(0.4)
    # Same agreement (60 of 100), other margins, other kappas: 0.1304 and 0.2593.
    assert kappa_from_table([[45, 15], [25, 15]]).kappa == pytest.approx(0.1304, abs=5e-5)
    assert kappa_from_table([[25, 35], [5, 35]]).kappa == pytest.approx(0.2593, abs=5e-5)
    # 3 categories by hand: agreement 23/30, chance 310/900, kappa 38/59.
    k3 = kappa_from_table([[10, 2, 0], [1, 8, 1], [0, 3, 5]])
    assert (k3.observed, k3.expected, k3.kappa) == (
        pytest.approx(23 / 30), pytest.approx(310 / 900), pytest.approx(38 / 59),
    )  # fmt: skip
    # From labels: the same; symmetric in the raters; blind to the categories' names.
    labels = [("y", "y")] * 20 + [("y", "n")] * 5 + [("n", "y")] * 10 + [("n", "n")] * 15
    assert cohen_kappa(labels) == k
    assert cohen_kappa((b, a) for a, b in labels).kappa == pytest.approx(0.4)
    assert cohen_kappa((a == "y", b == "y") for a, b in labels).kappa == pytest.approx(0.4)
    assert kappa_from_table([[0, 5], [5, 0]]).kappa == pytest.approx(-1.0)
    assert kappa_from_table([[4, 0, 0], [0, 3, 0], [0, 0, 2]]).kappa == 1.0


def test_kappa_degenerate_and_empty():
    # Every item the one same label from both: chance agreement is 1, kappa is defined as 1.
    assert cohen_kappa([("tie", "tie")] * 4) == Kappa(4, 1.0, 1.0, 1.0)
    # Each rater one label, different ones: no agreement and none expected, kappa 0.
    assert cohen_kappa([("A", "B")] * 3).kappa == 0.0
    none = cohen_kappa([])
    assert (none.n, none.observed, none.expected, none.kappa) == (0, None, None, None)
    with pytest.raises(ValueError, match="square"):
        kappa_from_table([[1, 2, 3], [4, 5, 6]])


def test_byte_ranges():
    assert byte_range("bytes=0-99", 1000) == (0, 99)
    assert byte_range("bytes=900-", 1000) == (900, 999)
    assert byte_range("bytes=-100", 1000) == (900, 999)
    assert byte_range("bytes=990-2000", 1000) == (990, 999)
    for ignored in ("items=0-1", "bytes=0-1,5-9", "bytes=abc", "bytes=9-3", "bytes=-"):
        assert byte_range(ignored, 1000) is None
    for unsatisfiable in ("bytes=1000-", "bytes=-0"):
        with pytest.raises(ValueError):
            byte_range(unsatisfiable, 1000)


# ----------------------------------------------------------------------------- a scored round
@pytest.fixture(scope="module")
def scored(tmp_path_factory):
    """A round of the expert and the zero policy, one episode each, both recorded."""
    root = tmp_path_factory.mktemp("review") / "rounds"
    steps = [
        ("open", "rv", "--tasks", TASK, "--splits", "id", "--episodes", "1", "--image-size", "32"),
        ("submit", "rv", "expert", "--name", EXPERT),
        ("submit", "rv", "zero", "--name", ZERO),
        ("score", "rv", "--videos", "1", "--leaderboard", str(root.parent / "leaderboard")),
    ]
    for step in steps:
        code, out = cli("round", *step, "--root", str(root))
        assert code == 0, out
    rnd = Round(root / "rv")
    return rnd, {i.name: i.code for i in rnd.identities()}


@pytest.fixture
def server(scored):
    """A review server on a free port with a fresh reviews.db; yields it and its base URL."""
    rnd, _ = scored
    for suffix in ("", "-journal", "-wal", "-shm"):
        (rnd.folder / f"reviews.db{suffix}").unlink(missing_ok=True)
    srv = make_server(rnd, "127.0.0.1", 0, seed=SEED)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    yield srv, f"http://127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()
    srv.server_close()
    thread.join(10)


def request(url: str, data: bytes | None = None, headers: dict[str, str] | None = None):
    """(status, headers, body) of a GET (or a POST with ``data``), error statuses included."""
    req = urllib.request.Request(url, data=data, headers=headers or {}, method="POST" if data is not None else "GET")
    try:
        with urllib.request.urlopen(req, timeout=60) as res:
            return res.status, res.headers, res.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers, exc.read()


def post(base: str, value, content_type: str = "application/json"):
    data = value if isinstance(value, bytes) else json.dumps(value).encode()
    status, _, body = request(f"{base}/api/answer", data, {"Content-Type": content_type})
    return status, json.loads(body)


def next_pair(base: str, reviewer: str) -> dict:
    status, _, body = request(f"{base}/api/pair?reviewer={urllib.request.quote(reviewer)}")
    assert status == 200, body
    return json.loads(body)


def rows(rnd: Round) -> list[dict]:
    with sqlite3.connect(rnd.folder / "reviews.db") as conn:
        conn.row_factory = sqlite3.Row
        return [dict(r) for r in conn.execute("SELECT * FROM answers ORDER BY id")]


def answer(srv, pair: dict, reviewer: str, expert_ticks, zero_ticks, prefer: str, codes) -> dict:
    """The answer ``reviewer`` gives on ``pair``: ticks and preference by policy, put on the sides shown."""
    expert_is_a = srv.review.showing(pair["pair"]).a.code == codes[EXPERT]
    ticks = {"expert": dict(zip(STAGES, expert_ticks)), "zero": dict(zip(STAGES, zero_ticks))}
    sides = ("expert", "zero") if expert_is_a else ("zero", "expert")
    choice = "tie" if prefer == "tie" else "AB"[sides.index(prefer)]
    return {"pair": pair["pair"], "reviewer": reviewer, "preference": choice,
            "stages": {"A": ticks[sides[0]], "B": ticks[sides[1]]}}  # fmt: skip


def test_review_needs_a_round_with_videos(scored, tmp_path):
    rnd, _ = scored
    copy = tmp_path / "rounds" / "rv"
    shutil.copytree(rnd.folder, copy)
    shutil.rmtree(copy / "videos")
    with pytest.raises(ConfigError, match=r"nothing to review.*--videos K"):
        make_server(Round(copy), "127.0.0.1", 0)
    code, out = cli("round", "review", "rv", "--root", str(tmp_path / "rounds"), "--port", "0")
    assert code == 2 and "wallbench round score rv --videos K" in " ".join(out.split())
    code, out = cli("round", "open", "unscored", "--tasks", TASK, "--splits", "id", "--episodes", "1",
                    "--root", str(tmp_path / "rounds"))  # fmt: skip
    assert code == 0, out
    with pytest.raises(ConfigError, match="0 submission"):
        make_server(Round(tmp_path / "rounds" / "unscored"), "127.0.0.1", 0)


def test_the_pair_names_no_one_and_its_videos_are_the_cameras_only(scored, server):
    import imageio.v2 as imageio

    rnd, codes = scored
    srv, base = server
    pair = next_pair(base, "ann")
    assert pair["done"] is False and (pair["answered"], pair["pairs"]) == (0, 1)
    assert (pair["task"], pair["split"], pair["stages"]) == (TASK, "id", STAGES)
    assert pair["instruction"]
    status, headers, page = request(f"{base}/")
    assert status == 200 and headers.get_content_type() == "text/html"
    shown = json.dumps(pair) + page.decode()
    assert not [c for c in codes.values() if c in shown]
    words = [*codes, "InstructionPickPlace_id", ".mp4", "progress", "success", "rubric"]
    assert not [w for w in words if w.lower() in shown.lower()]
    token_a, token_b = pair["videos"]["A"].rsplit("/", 1)[1], pair["videos"]["B"].rsplit("/", 1)[1]
    assert len({token_a, token_b, pair["pair"]}) == 3
    assert all(len(t) == 32 and int(t, 16) >= 0 for t in (token_a, token_b))
    assert next_pair(base, "ann") == pair  # the same pair, in the same order, until answered
    # Both orders occur across reviewers (drawn from the server's seed).
    assert {srv.review.next_pair(f"r{i}")[0].a.code for i in range(20)} == set(codes.values())

    status, headers, video = request(base + pair["videos"]["A"])
    assert status == 200 and headers["Content-Type"] == "video/mp4" and headers["Accept-Ranges"] == "bytes"
    assert int(headers["Content-Length"]) == len(video) and not [c for c in codes.values() if c.encode() in video]
    status, headers, part = request(base + pair["videos"]["A"], headers={"Range": "bytes=0-99"})
    assert (status, part, headers["Content-Range"]) == (206, video[:100], f"bytes 0-99/{len(video)}")
    status, headers, _ = request(base + pair["videos"]["A"], headers={"Range": f"bytes={len(video)}-"})
    assert status == 416 and headers["Content-Range"] == f"bytes */{len(video)}"
    assert request(f"{base}/video/{'0' * 32}")[0] == 404
    status, _, body = request(f"{base}/api/pair")
    assert status == 400 and json.loads(body)["field"] == "reviewer"

    clip = Path(srv.review.video(token_a))
    reader = imageio.get_reader(str(clip))
    try:
        frame = reader.get_data(0)
    finally:
        reader.close()
    original = imageio.get_reader(str(srv.review.showing(pair["pair"]).a.video))
    try:
        banner = original.get_data(0)
    finally:
        original.close()
    assert frame.shape[0] == rnd.manifest.image_size < banner.shape[0]  # the banner with the progress is gone


def test_malformed_answers_are_refused_by_field(scored, server):
    rnd, _ = scored
    _, base = server
    pair = next_pair(base, "ann")
    good = {"pair": pair["pair"], "reviewer": "ann", "preference": "A",
            "stages": {"A": dict.fromkeys(STAGES, True), "B": dict.fromkeys(STAGES, False)}}  # fmt: skip
    bad = [
        (b"{not json", "body"),
        ([1, 2], "body"),
        ({**good, "code": "X"}, "code"),
        ({k: v for k, v in good.items() if k != "pair"}, "pair"),
        ({**good, "reviewer": "  "}, "reviewer"),
        ({**good, "reviewer": "x" * 81}, "reviewer"),
        ({**good, "preference": "C"}, "preference"),
        ({**good, "stages": {"A": good["stages"]["A"]}}, "stages"),
        ({**good, "stages": {"A": [], "B": {}}}, "stages.A"),
        ({**good, "stages": {**good["stages"], "A": {**good["stages"]["A"], "nope": True}}}, "stages.A.nope"),
        ({**good, "stages": {**good["stages"], "B": {"grasped": "yes", "in_container": False}}}, "stages.B.grasped"),
        ({**good, "stages": {**good["stages"], "B": {"grasped": False}}}, "stages.B.in_container"),
    ]
    for body, field in bad:
        status, error = post(base, body if isinstance(body, bytes) else json.dumps(body).encode())
        assert (status, error["field"]) == (400, field), (body, error)
        assert error["error"]
    status, error = post(base, {**good, "pair": "f" * 32})
    assert (status, error["field"]) == (404, "pair")
    status, error = post(base, good, content_type="text/plain")
    assert status == 415
    assert rows(rnd) == []
    assert post(base, good)[0] == 200


def test_an_answer_lands_in_reviews_db_with_the_codes_resolved(scored, server):
    rnd, codes = scored
    srv, base = server
    pair = next_pair(base, "ann")
    showing = srv.review.showing(pair["pair"])
    status, reply = post(base, answer(srv, pair, "ann", (True, True), (False, False), "expert", codes))
    assert status == 200 and reply["ok"]
    (row,) = rows(rnd)
    assert (row["reviewer"], row["task"], row["split"], row["episode_index"]) == ("ann", TASK, "id", 0)
    assert (row["code_a"], row["code_b"]) == (showing.a.code, showing.b.code)
    assert {row["code_a"], row["code_b"]} == set(codes.values())
    expert_side = "a" if row["code_a"] == codes[EXPERT] else "b"
    assert json.loads(row[f"stages_{expert_side}"]) == dict.fromkeys(STAGES, True)
    assert json.loads(row[f"stages_{'b' if expert_side == 'a' else 'a'}"]) == dict.fromkeys(STAGES, False)
    assert row["preference"] == expert_side.upper() and row["order_seed"] == SEED and row["answered_at"]
    assert next_pair(base, "ann") == {"answered": 1, "pairs": 1, "done": True}
    assert next_pair(base, "bea")["done"] is False  # another reviewer still gets it


def test_report_agreement_between_reviewers_and_with_the_rubric(scored, server):
    rnd, codes = scored
    srv, base = server
    # ann and bea see what the rubric saw (the expert reaches both stages, the zero policy none);
    # cy ticks the opposite and prefers the zero policy.
    for reviewer, expert_ticks, zero_ticks, prefer in [
        ("ann", (True, True), (False, False), "expert"),
        ("bea", (True, True), (False, False), "expert"),
        ("cy", (False, False), (True, True), "zero"),
    ]:
        pair = next_pair(base, reviewer)
        status, reply = post(base, answer(srv, pair, reviewer, expert_ticks, zero_ticks, prefer, codes))
        assert status == 200, reply
    code, out = cli("round", "review", "rv", "--root", str(rnd.folder.parent), "--report", "--json")
    assert code == 0, out
    result = json.loads(out)
    assert (result["answers"], result["reviewers"], result["pairs"]) == (3, ["ann", "bea", "cy"], 1)
    between = {tuple(b["reviewers"]): b for b in result["between_reviewers"]}
    assert (between[("ann", "bea")]["n"], between[("ann", "bea")]["kappa"]) == (1, 1.0)
    assert (between[("ann", "cy")]["n"], between[("ann", "cy")]["observed"]) == (1, 0.0)
    stages = result["rubric"]["stages"]
    assert stages["by_reviewer"]["ann"]["kappa"] == stages["by_reviewer"]["bea"]["kappa"] == 1.0
    assert stages["by_reviewer"]["cy"]["kappa"] == pytest.approx(-1.0)
    assert (stages["all"]["n"], stages["all"]["kappa"]) == (12, pytest.approx(1 / 3))
    assert set(stages["by_stage"]) == {f"{TASK}/{s}" for s in STAGES}
    preference = result["rubric"]["preference"]
    assert preference["by_reviewer"]["ann"]["observed"] == 1.0 and preference["by_reviewer"]["cy"]["observed"] == 0.0
    assert (preference["all"]["n"], preference["all"]["observed"]) == (3, pytest.approx(2 / 3))
    code, out = cli("round", "review", "rv", "--root", str(rnd.folder.parent), "--report")
    assert code == 0 and "kappa" in out and "cy" in out


# ----------------------------------------------------------------------------- in a browser
def chromium_or_skip():
    """Playwright's sync API, or a skip (a failure with WALLBENCH_REQUIRE_BROWSER=1) that says what to install."""
    missing = [] if Path(CHROMIUM).is_file() else [CHROMIUM]
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing.append("playwright")
    if missing:
        reason = (
            f"the review page's browser test needs Debian's chromium (apt-get install chromium) and "
            f"Playwright (pip install playwright); missing: {', '.join(missing)}"
        )
        if os.environ.get("WALLBENCH_REQUIRE_BROWSER") == "1":
            pytest.fail(reason)
        pytest.skip(reason)
    return sync_playwright


READY = """() => ['A', 'B'].every((side) => {
  const v = document.getElementById('video-' + side);
  return v.readyState >= 1 && v.videoWidth > 0;
})"""

VIDEO_STATE = """() => ['A', 'B'].map((side) => {
  const v = document.getElementById('video-' + side);
  return {side, readyState: v.readyState, videoWidth: v.videoWidth, error: v.error && v.error.code,
          h264: v.canPlayType('video/mp4; codecs="avc1.640015"')};
})"""


def test_the_page_in_a_real_browser(scored, server):
    sync_playwright = chromium_or_skip()
    rnd, codes = scored
    _, base = server
    problems: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        try:
            page = browser.new_page()
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.goto(base + "/")
            page.fill("#reviewer", "Rae")
            page.press("#reviewer", "Tab")  # the change event: the name is kept and a pair loads
            page.wait_for_selector("#form:not([hidden])", timeout=30_000)
            try:
                page.wait_for_function(READY, timeout=60_000)
            except Exception:  # noqa: BLE001 - say why: the codec (H.264 from libx264) or the server
                pytest.fail(f"the videos did not load: {page.evaluate(VIDEO_STATE)}")
            text = page.inner_text("body")
            assert not [s for s in [*codes.values(), *codes, ".mp4", "progress"] if s in text]
            assert page.inner_text("#task") == TASK and page.inner_text("#instruction")
            page.check('input[data-side="A"][data-stage="grasped"]')
            page.check('input[name="preference"][value="A"]')
            page.click("#submit")
            page.wait_for_function("() => document.getElementById('status').textContent.includes('every pair')")
            assert page.evaluate("localStorage.getItem('wallbench-reviewer')") == "Rae"
            page.reload()
            page.wait_for_function("() => document.getElementById('status').textContent.includes('every pair')")
            assert page.input_value("#reviewer") == "Rae"
        finally:
            browser.close()
    assert not problems
    (row,) = rows(rnd)
    assert (row["reviewer"], row["preference"], row["order_seed"]) == ("Rae", "A", SEED)
    assert json.loads(row["stages_a"]) == {"grasped": True, "in_container": False}
    assert json.loads(row["stages_b"]) == dict.fromkeys(STAGES, False)
    assert {row["code_a"], row["code_b"]} == set(codes.values())
