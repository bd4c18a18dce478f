"""Pairwise blind review of a round's episode videos (the RoboArena protocol), and its agreement.

A *pair* is two episodes of two different submissions with the same task, split label and
episode index: the same sealed seed, so the same initial state. ``wallbench round review``
serves a local page on which a reviewer watches the two side by side as A and B, ticks the
rubric stages each one reached and says which did better. Nothing the page gets names a
submission: each pair and each of its two videos is served under an opaque token (HMAC-SHA256
with a key drawn per server), and a video is re-encoded to its camera frames only (the recorder
writes the task, the seed label, the step and the progress on a banner under them). Which
episode is A is drawn per reviewer and pair from the server's seed; each answer stores the
codes in A/B order and that seed.

    ROOT/NAME/reviews.db      SQLite, table ``answers``: one row per answer (see SCHEMA)

``wallbench round review --report`` measures agreement with Cohen's kappa: between every two
reviewers, on the preferences of the pairs both answered; and between the reviewers and the
automatic rubric, each stage checkbox against the record's ``reached`` and each preference
against the rubric's verdict (more progress is better, equal progress a tie). A reviewer who
answered a pair more than once counts with the last answer.
"""

from __future__ import annotations

import hashlib
import hmac
import html
import json
import os
import secrets
import sqlite3
import tempfile
import threading
from collections import Counter
from collections.abc import Hashable, Iterable, Mapping, Sequence
from contextlib import closing
from dataclasses import asdict, dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from itertools import combinations
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from wallbench.errors import ConfigError
from wallbench.scoring.rounds import Round, now

PREFERENCES = ("A", "B", "tie")
ANSWER_FIELDS = ("pair", "reviewer", "preference", "stages")
MAX_REVIEWER_CHARS = 80
MAX_BODY_BYTES = 64 * 1024
CHUNK_BYTES = 64 * 1024

SCHEMA = """
CREATE TABLE IF NOT EXISTS answers (
    id INTEGER PRIMARY KEY,
    reviewer TEXT NOT NULL,
    task TEXT NOT NULL,
    split TEXT NOT NULL,              -- the round's split label: id, ood, ood:AXIS
    episode_index INTEGER NOT NULL,
    code_a TEXT NOT NULL,             -- the submission shown as A
    code_b TEXT NOT NULL,             -- the submission shown as B
    stages_a TEXT NOT NULL,           -- JSON: {stage name: ticked as reached} for A
    stages_b TEXT NOT NULL,
    preference TEXT NOT NULL CHECK (preference IN ('A', 'B', 'tie')),
    order_seed INTEGER NOT NULL,      -- the server's seed that drew the A/B order
    answered_at TEXT NOT NULL         -- UTC, ISO 8601
)
"""


# ----------------------------------------------------------------------------- Cohen's kappa
@dataclass(frozen=True)
class Kappa:
    """Two raters' agreement on ``n`` items."""

    n: int
    observed: float | None
    """Share of the items both labelled alike (None without items)."""
    expected: float | None
    """Share expected by chance from each rater's own label frequencies."""
    kappa: float | None
    """``(observed - expected) / (1 - expected)``; 1 where ``expected`` is 1; None without items."""


def cohen_kappa(labels: Iterable[tuple[Hashable, Hashable]]) -> Kappa:
    """Cohen's kappa of two raters' labels, one ``(first rater's, second rater's)`` pair per item.

    Where the expected agreement is 1 (both raters gave every item the one same label) the
    formula is 0/0; the agreement is then perfect with nothing left to chance-correct, and
    kappa is defined as 1 here."""
    items = list(labels)
    n = len(items)
    if not n:
        return Kappa(0, None, None, None)
    first = Counter(a for a, _ in items)
    second = Counter(b for _, b in items)
    alike = sum(a == b for a, b in items)
    chance = sum(first[c] * second[c] for c in first)  # x n**2: exact integers for the degenerate test
    observed, expected = alike / n, chance / n**2
    if chance == n * n:
        return Kappa(n, observed, 1.0, 1.0)
    return Kappa(n, observed, expected, (observed - expected) / (1.0 - expected))


def kappa_from_table(table: Sequence[Sequence[int]]) -> Kappa:
    """Cohen's kappa from a square contingency table: ``table[i][j]`` items the first rater put in
    category ``i`` and the second in ``j``."""
    if any(len(row) != len(table) for row in table):
        raise ValueError("a contingency table for kappa is square (the same categories for both raters)")
    return cohen_kappa((i, j) for i, row in enumerate(table) for j, count in enumerate(row) for _ in range(count))


# ----------------------------------------------------------------------------- the round's episodes
@dataclass(frozen=True)
class Episode:
    """One scored episode of a submission, as review needs it."""

    code: str
    task: str
    split: str
    """The round's split label."""
    index: int
    progress: float
    reached: Mapping[str, bool | None]
    """The rubric's stages in order -> whether the record reached it (None: the record has no stages)."""
    instruction: str
    video: Path | None
    """The episode's mp4 (None: not recorded)."""

    @property
    def key(self) -> tuple[str, str, str, int]:
        return (self.code, self.task, self.split, self.index)


@dataclass(frozen=True)
class Pair:
    """Two submissions' episodes from the same initial state, ``first.code < second.code``."""

    first: Episode
    second: Episode

    @property
    def key(self) -> str:
        e = self.first
        return f"{e.task}/{e.split}/{e.index}/{self.first.code}/{self.second.code}"

    @property
    def stages(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys([*self.first.reached, *self.second.reached]))


def pair_key(task: str, split: str, index: int, code_a: str, code_b: str) -> str:
    low, high = sorted((code_a, code_b))
    return f"{task}/{split}/{index}/{low}/{high}"


def load_episodes(rnd: Round) -> dict[tuple[str, str, str, int], Episode]:
    """Every scored episode of the round, from its entries and their verified records (matched by
    the entry's ``record_sha256``)."""
    from wallbench.engine.spec import load_task
    from wallbench.evaluation.store import ResultsStore
    from wallbench.scoring.score import record_digest

    paths = [rnd.entry_path(s.code) for s in rnd.submissions()]
    entries = [json.loads(path.read_text()) for path in paths if path.is_file()]
    if not entries:
        return {}
    card_stages: dict[str, tuple[str, ...]] = {}
    out = {}
    with ResultsStore(rnd.store_url, readonly=True) as store:
        for entry in entries:
            code = entry["code"]
            records = {record_digest(r): r for run in entry["runs"] for r in store.records(run["run_id"])}
            for ep in entry["episodes"]:
                rec = records.get(ep["record_sha256"])
                if rec is None:
                    raise ConfigError(
                        f"round {rnd.name}: {code}'s entry names a record of {ep['task']}/{ep['split']}#{ep['index']} "
                        "that its runs in results.db do not hold; score it again ('wallbench round score')"
                    )
                stages = [s for s in rec.get("stages") or () if s.get("applicable", True)]
                if stages:
                    reached: dict[str, bool | None] = {s["name"]: bool(s["reached"]) for s in stages}
                else:
                    if ep["task"] not in card_stages:
                        card_stages[ep["task"]] = tuple(s.name for s in load_task(ep["task"]).rubric)
                    reached = dict.fromkeys(card_stages[ep["task"]])
                video = rnd.folder / "videos" / code / ep["video"] if ep.get("video") else None
                episode = Episode(
                    code, ep["task"], ep["split"], int(ep["index"]), float(ep["progress"]), reached,
                    str(rec.get("instruction") or ""), video if video is not None and video.is_file() else None,
                )  # fmt: skip
                out[episode.key] = episode
    return out


def review_pairs(episodes: Mapping[tuple[str, str, str, int], Episode]) -> list[Pair]:
    """Every pair of two submissions' episodes with the same task, split and index, both with videos."""
    groups: dict[tuple[str, str, int], list[Episode]] = {}
    for ep in episodes.values():
        if ep.video is not None:
            groups.setdefault((ep.task, ep.split, ep.index), []).append(ep)
    pairs = []
    for group_key in sorted(groups):
        group = sorted(groups[group_key], key=lambda e: e.code)
        pairs.extend(Pair(a, b) for a, b in combinations(group, 2))
    return pairs


def no_pairs_error(rnd: Round, episodes: Mapping[Any, Episode]) -> ConfigError:
    scored = {e.code for e in episodes.values()}
    filmed = {e.code for e in episodes.values() if e.video is not None}
    return ConfigError(
        f"round {rnd.name} has nothing to review: a pair is two submissions' videos of the same episode, and "
        f"{len(scored)} submission(s) are scored, {len(filmed)} with videos. Score the round with videos: "
        f"'wallbench round score {rnd.name} --videos K' records the first K episodes of each task and split"
    )


# ----------------------------------------------------------------------------- answers
@dataclass(frozen=True)
class Answer:
    """One reviewer's answer on one pair, the codes in the order the page showed them."""

    reviewer: str
    task: str
    split: str
    episode_index: int
    code_a: str
    code_b: str
    stages_a: dict[str, bool]
    stages_b: dict[str, bool]
    preference: str
    """``A``, ``B`` or ``tie``."""
    order_seed: int
    answered_at: str

    @property
    def pair_key(self) -> str:
        return pair_key(self.task, self.split, self.episode_index, self.code_a, self.code_b)


class ReviewStore:
    """``reviews.db``: the answers, one row each."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            os.close(os.open(self.path, os.O_WRONLY | os.O_CREAT, 0o600))
        with closing(self._connect()) as conn, conn:
            conn.executescript(SCHEMA)

    def _connect(self) -> sqlite3.Connection:
        return sqlite3.connect(self.path, timeout=30)

    def add(self, answer: Answer) -> int:
        row = asdict(answer)
        row["stages_a"] = json.dumps(answer.stages_a, sort_keys=True)
        row["stages_b"] = json.dumps(answer.stages_b, sort_keys=True)
        columns = ", ".join(row)
        with closing(self._connect()) as conn, conn:
            marks = ", ".join("?" * len(row))
            cursor = conn.execute(f"INSERT INTO answers ({columns}) VALUES ({marks})", tuple(row.values()))
            return int(cursor.lastrowid)

    def answers(self) -> list[Answer]:
        """Every answer, oldest first."""
        fields = [f for f in Answer.__dataclass_fields__]
        with closing(self._connect()) as conn:
            rows = conn.execute(f"SELECT {', '.join(fields)} FROM answers ORDER BY id").fetchall()
        out = []
        for row in rows:
            values = dict(zip(fields, row))
            values["stages_a"] = json.loads(values["stages_a"])
            values["stages_b"] = json.loads(values["stages_b"])
            out.append(Answer(**values))
        return out


def latest_answers(answers: Iterable[Answer]) -> list[Answer]:
    """One answer per reviewer and pair: the last."""
    last: dict[tuple[str, str], Answer] = {}
    for a in answers:
        last[(a.reviewer, a.pair_key)] = a
    return list(last.values())


def check_reviewer(name: Any) -> str:
    if not isinstance(name, str) or not name.strip():
        raise Refused(400, "reviewer", "a reviewer name is required")
    name = name.strip()
    if len(name) > MAX_REVIEWER_CHARS or not name.isprintable():
        raise Refused(400, "reviewer", f"a reviewer name is 1 to {MAX_REVIEWER_CHARS} printable characters")
    return name


class Refused(ConfigError):
    """A request the server answers with ``status`` and a JSON error naming ``field``."""

    def __init__(self, status: int, field: str | None, message: str) -> None:
        super().__init__(message)
        self.status, self.field, self.message = status, field, message


# ----------------------------------------------------------------------------- the review
def camera_video(source: Path, dest: Path, height: int) -> None:
    """Re-encode ``source`` keeping each frame's top ``height`` rows (px): the tiled cameras
    (``render.tile`` keeps the main camera's height), without the recorder's banner and metadata."""
    import imageio.v2 as imageio
    import numpy as np

    from wallbench.video import VideoWriter

    part = dest.with_name(dest.stem + ".part.mp4")
    reader = imageio.get_reader(str(source))
    try:
        writer = VideoWriter(part, fps=max(1, round(float(reader.get_meta_data().get("fps") or 20))))
        try:
            for frame in reader:
                writer.add(np.asarray(frame)[:height])
        finally:
            writer.close()
    finally:
        reader.close()
    os.replace(part, dest)


@dataclass(frozen=True)
class Showing:
    """A pair in one A/B order."""

    pair: Pair
    a: Episode
    b: Episode
    token: str
    video_a: str
    video_b: str


class Review:
    """A round's pairs, their tokens and A/B orders, its answers and its camera-only videos."""

    def __init__(self, rnd: Round, seed: int | None = None) -> None:
        self.round = rnd
        self.episodes = load_episodes(rnd)
        self.pairs = review_pairs(self.episodes)
        if not self.pairs:
            raise no_pairs_error(rnd, self.episodes)
        self.seed = secrets.randbits(63) if seed is None else int(seed)
        if not 0 <= self.seed < 1 << 63:
            raise ConfigError(f"the A/B order's seed is an integer from 0 to 2**63 - 1, got {seed}")
        self.store = ReviewStore(rnd.folder / "reviews.db")
        self._key = secrets.token_bytes(32)
        self._height = rnd.manifest.image_size
        self._shown: dict[str, Showing] = {}
        self._videos: dict[str, Episode] = {}
        self._by_pair: dict[tuple[str, bool], Showing] = {}
        for pair in self.pairs:
            for swap in (False, True):
                a, b = (pair.second, pair.first) if swap else (pair.first, pair.second)
                token = self._mac(f"pair\n{pair.key}\n{int(swap)}")
                showing = Showing(pair, a, b, token, self._mac(f"video\n{token}\nA"), self._mac(f"video\n{token}\nB"))
                self._shown[token] = showing
                self._videos[showing.video_a], self._videos[showing.video_b] = a, b
                self._by_pair[(pair.key, swap)] = showing
        self._tmp = tempfile.TemporaryDirectory(prefix="wallbench-review-")
        self._cache = Path(self._tmp.name)
        self._locks: dict[Path, threading.Lock] = {}
        self._locks_lock = threading.Lock()

    def close(self) -> None:
        self._tmp.cleanup()

    def _mac(self, text: str) -> str:
        return hmac.new(self._key, text.encode(), hashlib.sha256).hexdigest()[:32]

    def _draw(self, reviewer: str, pair: Pair) -> bytes:
        return hashlib.sha256(f"{self.seed}\n{reviewer}\n{pair.key}".encode()).digest()

    def next_pair(self, reviewer: str) -> tuple[Showing | None, int]:
        """The pair ``reviewer`` has not answered with the fewest reviewers so far (ties: in an order
        drawn per reviewer), in the reviewer's A/B order; and how many pairs they answered."""
        answers = latest_answers(self.store.answers())
        mine = {a.pair_key for a in answers if a.reviewer == reviewer}
        count = Counter(a.pair_key for a in answers)
        todo = [p for p in self.pairs if p.key not in mine]
        answered = len(self.pairs) - len(todo)
        if not todo:
            return None, answered
        pair = min(todo, key=lambda p: (count[p.key], self._draw(reviewer, p)))
        return self._by_pair[(pair.key, bool(self._draw(reviewer, pair)[-1] & 1))], answered

    def showing(self, token: Any) -> Showing:
        if not isinstance(token, str) or not token:
            raise Refused(400, "pair", "the pair's token (a string) is required")
        showing = self._shown.get(token)
        if showing is None:
            raise Refused(404, "pair", "no such pair on this server (it may have restarted: load the page again)")
        return showing

    def pair_json(self, reviewer: str) -> dict[str, Any]:
        showing, answered = self.next_pair(reviewer)
        out: dict[str, Any] = {"answered": answered, "pairs": len(self.pairs), "done": showing is None}
        if showing is not None:
            out.update(
                pair=showing.token,
                task=showing.a.task,
                split=showing.a.split,
                instruction=showing.a.instruction,
                stages=list(showing.pair.stages),
                videos={"A": f"/video/{showing.video_a}", "B": f"/video/{showing.video_b}"},
            )
        return out

    def answer(self, body: Any) -> int:
        """Store a posted answer (see the module docstring); :class:`Refused` names what is wrong."""
        if not isinstance(body, dict):
            raise Refused(400, "body", f"an answer is a JSON object with {', '.join(ANSWER_FIELDS)}")
        extra = sorted(set(body) - set(ANSWER_FIELDS))
        if extra:
            raise Refused(400, extra[0], f"unknown field {extra[0]!r}: an answer has {', '.join(ANSWER_FIELDS)}")
        showing = self.showing(body.get("pair"))
        reviewer = check_reviewer(body.get("reviewer"))
        preference = body.get("preference")
        if preference not in PREFERENCES:
            raise Refused(400, "preference", f"preference is one of {', '.join(PREFERENCES)}, got {preference!r}")
        stages = body.get("stages")
        if not isinstance(stages, dict) or set(stages) != {"A", "B"}:
            raise Refused(400, "stages", "stages is an object with A and B, each {stage name: reached (true/false)}")
        names = showing.pair.stages
        ticks = {}
        for side in ("A", "B"):
            given = stages[side]
            if not isinstance(given, dict):
                raise Refused(400, f"stages.{side}", f"stages.{side} is an object {{stage name: true/false}}")
            for name in given:
                if name not in names:
                    known = ", ".join(names)
                    raise Refused(400, f"stages.{side}.{name}", f"no stage {name!r} in this task; its stages: {known}")
            for name in names:
                if not isinstance(given.get(name), bool):
                    raise Refused(400, f"stages.{side}.{name}", f"stages.{side}.{name} must be true or false")
            ticks[side] = {name: given[name] for name in names}
        a, b = showing.a, showing.b
        answer = Answer(
            reviewer=reviewer,
            task=a.task,
            split=a.split,
            episode_index=a.index,
            code_a=a.code,
            code_b=b.code,
            stages_a=ticks["A"],
            stages_b=ticks["B"],
            preference=preference,
            order_seed=self.seed,
            answered_at=now(),
        )
        return self.store.add(answer)

    def video(self, token: str) -> Path:
        """The camera-only copy of the video behind ``token`` (made on first request)."""
        episode = self._videos.get(token)
        if episode is None or episode.video is None:
            raise Refused(404, "video", "no such video on this server")
        name = hashlib.sha256(str(episode.video).encode()).hexdigest()[:24] + ".mp4"
        dest = self._cache / name
        with self._locks_lock:
            lock = self._locks.setdefault(dest, threading.Lock())
        with lock:
            if not dest.is_file():
                try:
                    camera_video(episode.video, dest, self._height)
                except Exception as exc:  # noqa: BLE001 - an unreadable video is the page's error, not the server's
                    raise Refused(500, "video", f"the video could not be prepared: {exc}") from None
        return dest


def byte_range(header: str, size: int) -> tuple[int, int] | None:
    """The first and last byte of a single ``bytes=`` range of a ``size``-byte file; None for a
    header to ignore (another unit, several ranges, bad syntax: RFC 9110 lets a server send it
    all); ValueError for a range the file cannot satisfy."""
    unit, _, spec = header.partition("=")
    if unit.strip().lower() != "bytes" or "," in spec:
        return None
    first, dash, last = spec.strip().partition("-")
    first, last = first.strip(), last.strip()
    if not dash or not (first.isdigit() or first == "") or not (last.isdigit() or last == "") or first == last == "":
        return None
    if not first:  # the last N bytes
        if int(last) == 0 or size == 0:
            raise ValueError("empty suffix range")
        return max(0, size - int(last)), size - 1
    start = int(first)
    end = size - 1 if not last else min(int(last), size - 1)
    if last and int(last) < start:
        return None
    if start >= size:
        raise ValueError("range starts past the end")
    return start, end


# ----------------------------------------------------------------------------- the server
class ReviewServer(ThreadingHTTPServer):
    """The review page and its API on ``(host, port)``; ``review`` holds the state."""

    daemon_threads = True

    def __init__(self, address: tuple[str, int], review: Review) -> None:
        self.review = review
        super().__init__(address, _Handler)

    def server_close(self) -> None:
        super().server_close()
        self.review.close()


def make_server(rnd: Round, host: str = "127.0.0.1", port: int = 8765, seed: int | None = None) -> ReviewServer:
    """A review server for ``rnd`` (port 0: a free one; ``server.server_address`` says which)."""
    review = Review(rnd, seed)
    try:
        return ReviewServer((host, port), review)
    except OSError as exc:
        review.close()
        raise ConfigError(f"cannot serve on {host}:{port} ({exc.strerror or exc}); pick another with --port") from None


class _Handler(BaseHTTPRequestHandler):
    server: ReviewServer
    protocol_version = "HTTP/1.1"
    server_version = "wallbench-review"

    def version_string(self) -> str:
        return self.server_version

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass

    def _headers(self, status: int, content_type: str, length: int, extra: Mapping[str, str] = {}) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(length))
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        for key, value in extra.items():
            self.send_header(key, value)
        self.end_headers()

    def _json(self, status: int, value: Any, head: bool = False) -> None:
        body = json.dumps(value).encode()
        self._headers(status, "application/json; charset=utf-8", len(body), {"Cache-Control": "no-store"})
        if not head:
            self.wfile.write(body)

    def _refused(self, exc: Refused, head: bool = False) -> None:
        self._json(exc.status, {"error": exc.message, "field": exc.field}, head)

    def do_GET(self, head: bool = False) -> None:  # noqa: N802 - http.server's name
        url = urlsplit(self.path)
        review = self.server.review
        try:
            if url.path in ("/", "/index.html"):
                nonce = secrets.token_urlsafe(16)
                body = page(review.round.name, nonce).encode()
                csp = (
                    f"default-src 'none'; script-src 'nonce-{nonce}'; style-src 'nonce-{nonce}'; media-src 'self'; "
                    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
                )
                extra = {"Cache-Control": "no-store", "Content-Security-Policy": csp}
                self._headers(200, "text/html; charset=utf-8", len(body), extra)
                if not head:
                    self.wfile.write(body)
            elif url.path == "/api/pair":
                reviewer = check_reviewer((parse_qs(url.query).get("reviewer") or [""])[0])
                self._json(200, review.pair_json(reviewer), head)
            elif url.path.startswith("/video/"):
                self._file(review.video(url.path[len("/video/") :]), "video/mp4", head)
            else:
                raise Refused(404, None, f"no such page: {url.path}")
        except Refused as exc:
            self._refused(exc, head)
        except (BrokenPipeError, ConnectionResetError):
            pass

    def do_HEAD(self) -> None:  # noqa: N802
        self.do_GET(head=True)

    def do_POST(self) -> None:  # noqa: N802
        try:
            if urlsplit(self.path).path != "/api/answer":
                raise Refused(404, None, f"no such endpoint: {self.path}")
            if self.headers.get_content_type() != "application/json":
                raise Refused(415, "Content-Type", "post an answer as application/json")
            try:
                length = int(self.headers.get("Content-Length", ""))
            except ValueError:
                raise Refused(411, "Content-Length", "an answer needs a Content-Length") from None
            if not 0 <= length <= MAX_BODY_BYTES:
                raise Refused(413, "body", f"an answer is at most {MAX_BODY_BYTES} bytes")
            raw = self.rfile.read(length)
            try:
                body = json.loads(raw)
            except ValueError:
                raise Refused(400, "body", "the answer is not valid JSON") from None
            row = self.server.review.answer(body)
            self._json(200, {"ok": True, "id": row})
        except Refused as exc:
            if exc.status in (411, 413, 415):
                self.close_connection = True  # the unread body must not be taken for the next request
            self._refused(exc)
        except (BrokenPipeError, ConnectionResetError):
            pass

    def _file(self, path: Path, content_type: str, head: bool) -> None:
        size = path.stat().st_size
        start, end, status = 0, size - 1, 200
        extra = {"Accept-Ranges": "bytes", "Cache-Control": "private, max-age=3600"}
        header = self.headers.get("Range")
        if header:
            try:
                wanted = byte_range(header, size)
            except ValueError:
                self._headers(416, "text/plain", 0, {"Content-Range": f"bytes */{size}"})
                return
            if wanted is not None:
                (start, end), status = wanted, 206
                extra["Content-Range"] = f"bytes {start}-{end}/{size}"
        self._headers(status, content_type, end - start + 1, extra)
        if head:
            return
        with path.open("rb") as fh:
            fh.seek(start)
            left = end - start + 1
            while left > 0:
                chunk = fh.read(min(CHUNK_BYTES, left))
                if not chunk:
                    break
                self.wfile.write(chunk)
                left -= len(chunk)


def serve(rnd: Round, host: str = "127.0.0.1", port: int = 8765, seed: int | None = None,
          on_ready: Any = None) -> None:  # fmt: skip
    """Serve the review page until interrupted; ``on_ready(server)`` is called once it listens."""
    server = make_server(rnd, host, port, seed)
    try:
        if on_ready is not None:
            on_ready(server)
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()


# ----------------------------------------------------------------------------- the report
def _side(pref: str, answer: Answer) -> str:
    """A preference as ``first``/``second`` (of the pair's codes in sorted order) or ``tie``."""
    if pref == "tie":
        return "tie"
    winner = answer.code_a if pref == "A" else answer.code_b
    return "first" if winner == min(answer.code_a, answer.code_b) else "second"


def _verdict(a: Episode, b: Episode) -> str:
    """The rubric's preference between ``a`` (the lower code) and ``b``: more progress is better."""
    return "tie" if a.progress == b.progress else ("first" if a.progress > b.progress else "second")


def agreement(answers: Sequence[Answer], episodes: Mapping[tuple[str, str, str, int], Episode]) -> dict[str, Any]:
    """Agreement between the reviewers and with the rubric, as JSON-ready values (see the module docstring)."""
    answers = latest_answers(answers)
    matched, unmatched = [], 0
    for a in answers:
        ea = episodes.get((a.code_a, a.task, a.split, a.episode_index))
        eb = episodes.get((a.code_b, a.task, a.split, a.episode_index))
        if ea is None or eb is None:
            unmatched += 1
        else:
            matched.append((a, ea, eb))
    reviewers = sorted({a.reviewer for a in answers})
    by_pair: dict[str, dict[str, str]] = {}
    for a, _, _ in matched:
        by_pair.setdefault(a.pair_key, {})[a.reviewer] = _side(a.preference, a)
    between = []
    for r1, r2 in combinations(reviewers, 2):
        both = [(prefs[r1], prefs[r2]) for prefs in by_pair.values() if r1 in prefs and r2 in prefs]
        between.append({"reviewers": [r1, r2], **asdict(cohen_kappa(both))})
    stage_items: list[tuple[str, str, bool, bool]] = []  # reviewer, task/stage, ticked, reached
    pref_items: list[tuple[str, str, str]] = []  # reviewer, reviewer's, rubric's
    for a, ea, eb in matched:
        for ticks, episode in ((a.stages_a, ea), (a.stages_b, eb)):
            for name, ticked in ticks.items():
                reached = episode.reached.get(name)
                if reached is not None:
                    stage_items.append((a.reviewer, f"{a.task}/{name}", bool(ticked), reached))
        first, second = (ea, eb) if ea.code < eb.code else (eb, ea)
        pref_items.append((a.reviewer, _side(a.preference, a), _verdict(first, second)))

    def kappas(items: Sequence[tuple], group: int | None) -> dict[str, Any]:
        keys = sorted({item[group] for item in items}) if group is not None else []
        return {k: asdict(cohen_kappa(item[-2:] for item in items if item[group] == k)) for k in keys}

    return {
        "answers": len(answers),
        "unmatched": unmatched,
        "reviewers": reviewers,
        "pairs_answered": len(by_pair),
        "between_reviewers": between,
        "rubric": {
            "stages": {
                "all": asdict(cohen_kappa(item[-2:] for item in stage_items)),
                "by_reviewer": kappas(stage_items, 0),
                "by_stage": kappas(stage_items, 1),
            },
            "preference": {
                "all": asdict(cohen_kappa(item[-2:] for item in pref_items)),
                "by_reviewer": kappas(pref_items, 0),
            },
        },
    }


def report(rnd: Round) -> dict[str, Any]:
    """The round's review agreement (:func:`agreement`) with its pair count."""
    episodes = load_episodes(rnd)
    path = rnd.folder / "reviews.db"
    answers = ReviewStore(path).answers() if path.is_file() else []
    return {"round": rnd.name, "pairs": len(review_pairs(episodes)), **agreement(answers, episodes)}


# ----------------------------------------------------------------------------- the page
def page(round_name: str, nonce: str) -> str:
    """The review page: everything inline, data inserted by its script with ``textContent``."""
    return PAGE.replace("__NONCE__", nonce).replace("__ROUND__", html.escape(round_name))


PAGE = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>Blind review: __ROUND__</title>
<style nonce="__NONCE__">
  body { font: 16px/1.45 system-ui, sans-serif; margin: 1.5rem auto; max-width: 70rem; padding: 0 1rem; }
  body { color: #1c1c1e; }
  header { display: flex; flex-wrap: wrap; gap: 1rem 2rem; align-items: baseline; }
  h1 { font-size: 1.35rem; margin: 0; }
  h2 { font-size: 1.6rem; margin: .2rem 0; }
  #count, #status { color: #555; }
  #status { min-height: 1.5em; }
  .task { margin: .5rem 0 1rem; }
  .pair { display: grid; grid-template-columns: 1fr 1fr; gap: 1.5rem; }
  video { width: 100%; height: auto; background: #111; image-rendering: pixelated; }
  fieldset { border: 1px solid #ccc; border-radius: 6px; margin: .6rem 0; }
  fieldset label { display: block; padding: .15rem 0; }
  #preference label { display: inline-block; margin-right: 1.5rem; }
  button { font: inherit; padding: .45rem 1.4rem; }
  @media (max-width: 40rem) { .pair { grid-template-columns: 1fr; } }
</style>
</head>
<body>
<header>
  <h1>Blind review: __ROUND__</h1>
  <label>Reviewer <input id="reviewer" maxlength="80" autocomplete="name"></label>
  <span id="count"></span>
</header>
<p id="status" role="status"></p>
<form id="form" hidden>
  <p class="task"><b>Task</b> <span id="task"></span> (<span id="split"></span>)<br>
    <b>Instruction</b> <span id="instruction"></span></p>
  <div class="pair">
    <section><h2>A</h2><video id="video-A" controls muted loop playsinline preload="auto"></video>
      <fieldset id="stages-A"><legend>Stages A reached</legend></fieldset></section>
    <section><h2>B</h2><video id="video-B" controls muted loop playsinline preload="auto"></video>
      <fieldset id="stages-B"><legend>Stages B reached</legend></fieldset></section>
  </div>
  <fieldset id="preference"><legend>Which did better?</legend>
    <label><input type="radio" name="preference" value="A"> A better</label>
    <label><input type="radio" name="preference" value="tie"> Tie</label>
    <label><input type="radio" name="preference" value="B"> B better</label>
  </fieldset>
  <button type="submit" id="submit">Submit</button>
</form>
<script nonce="__NONCE__">
"use strict";
const KEY = "wallbench-reviewer";
const $ = (id) => document.getElementById(id);
const reviewer = $("reviewer");
let current = null;

function say(text) { $("status").textContent = text; }

function stageBoxes(side, stages) {
  const box = $("stages-" + side);
  const legend = document.createElement("legend");
  legend.textContent = "Stages " + side + " reached";
  box.replaceChildren(legend);
  for (const stage of stages) {
    const label = document.createElement("label");
    const input = document.createElement("input");
    input.type = "checkbox";
    input.dataset.side = side;
    input.dataset.stage = stage;
    const text = document.createElement("span");
    text.textContent = " " + stage;
    label.append(input, text);
    box.append(label);
  }
}

async function load(message = "") {
  const name = reviewer.value.trim();
  current = null;
  $("form").hidden = true;
  if (!name) { say("Enter your name to start."); reviewer.focus(); return; }
  let res, data;
  try {
    res = await fetch("/api/pair?reviewer=" + encodeURIComponent(name), { cache: "no-store" });
    data = await res.json();
  } catch (err) { say("The review server does not answer: " + err); return; }
  if (!res.ok) { say(data.error); return; }
  $("count").textContent = data.answered + " of " + data.pairs + " pairs answered";
  if (data.done) { say("You have answered every pair. Thank you."); return; }
  current = data;
  $("form").reset();
  $("task").textContent = data.task;
  $("split").textContent = data.split;
  $("instruction").textContent = data.instruction;
  for (const side of ["A", "B"]) {
    stageBoxes(side, data.stages);
    $("video-" + side).src = data.videos[side];
  }
  $("form").hidden = false;
  say(message);
}

reviewer.value = localStorage.getItem(KEY) || "";
reviewer.addEventListener("change", () => { localStorage.setItem(KEY, reviewer.value.trim()); load(); });

$("form").addEventListener("submit", async (event) => {
  event.preventDefault();
  if (!current) return;
  const choice = document.querySelector('input[name="preference"]:checked');
  if (!choice) { say("Choose A better, B better or tie."); return; }
  const stages = { A: {}, B: {} };
  for (const input of document.querySelectorAll("input[data-stage]")) {
    stages[input.dataset.side][input.dataset.stage] = input.checked;
  }
  const answer = { pair: current.pair, reviewer: reviewer.value.trim(), preference: choice.value, stages: stages };
  $("submit").disabled = true;
  try {
    const res = await fetch("/api/answer", {
      method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(answer),
    });
    const data = await res.json();
    if (!res.ok) { say(data.error); return; }
    await load("Saved. Here is the next pair.");
  } catch (err) {
    say("The answer was not saved: " + err);
  } finally {
    $("submit").disabled = false;
  }
});

load();
</script>
</body>
</html>
"""
