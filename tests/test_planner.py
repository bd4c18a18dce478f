"""The LLM subtask planner (the paper's GPT4-Subtask paradigm) against a real HTTP server on
loopback that speaks the OpenAI chat-completions format. No language model can run on this
machine (and none may be downloaded), so the server answers from a script: what is tested is the
request the planner sends (model, instruction, history, head-camera image), the plan cadence, the
subtask reaching the policy, and the failure record when the planner errs. The API key's
``Authorization`` header is checked not to follow a redirect to another origin (two real servers
on two ports)."""

from __future__ import annotations

import base64
import io
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from wallbench.evaluation.planner import ChatPlanner, PlannerError
from wallbench.evaluation.runner import jobs_for, make_config, run_jobs
from wallbench.evaluation.store import ResultsStore

POLICIES = Path(__file__).parent / "eval_policies.py"
TASK = "InstructionPickPlace"


class ChatServer:
    def __init__(self, fail: bool = False) -> None:
        self.requests: list[dict] = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self):  # noqa: N802 - http.server's naming
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                outer.requests.append({"path": self.path, "body": body})
                if fail:
                    self.send_response(503)
                    self.end_headers()
                    return
                reply = {"choices": [{"message": {"role": "assistant", "content": f"Step {len(outer.requests)}\n"}}]}
                data = json.dumps(reply).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args):
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def close(self) -> None:
        self.server.shutdown()


@pytest.fixture
def chat():
    server = ChatServer()
    yield server
    server.close()


def test_planner_subtasks_reach_the_policy_on_schedule(chat, tmp_path):
    store = ResultsStore(f"sqlite:///{tmp_path / 'llm.db'}")
    config = make_config(
        f"{POLICIES}:EchoesSubtaskSeeing",
        instructions="llm",
        planner_url=chat.url,
        planner_model="gpt-4o",
        plan_every=50,
        image_size=64,
    )
    run_jobs(config, jobs_for([TASK], ["id"], 1), store)
    (record,) = store.records(config.run_id())
    assert record["failure"] is None and record["steps"] == 220
    assert [s for s, _ in record["planned_subtasks"]] == [0, 50, 100, 150, 200]
    assert [t for _, t in record["planned_subtasks"]] == [f"Step {i}" for i in range(1, 6)]
    assert [t for _, t in record["policy_subtasks"]] == [f"Step {i}" for i in range(1, 6)]
    first, last = chat.requests[0], chat.requests[-1]
    assert first["path"] == "/v1/chat/completions" and first["body"]["model"] == "gpt-4o"
    text, image = first["body"]["messages"][1]["content"]
    assert record["instruction"] in text["text"] and "Subtasks so far: []" in text["text"]
    assert '"Step 4"' in last["body"]["messages"][1]["content"][0]["text"]
    png = base64.b64decode(image["image_url"]["url"].split(",", 1)[1])
    assert np.asarray(Image.open(io.BytesIO(png))).shape == (64, 64, 3)


def test_a_failing_planner_fails_the_episode_with_its_reason(tmp_path):
    server = ChatServer(fail=True)
    try:
        store = ResultsStore(f"sqlite:///{tmp_path / 'llm.db'}")
        config = make_config(f"{POLICIES}:Still", instructions="llm", planner_url=server.url, planner_model="m")
        run_jobs(config, jobs_for([TASK], ["id"], 2), store)
        records = store.records(config.run_id())
        assert len(records) == 2 and all(
            r["failure"].startswith("planner: ") and "503" in r["failure"] for r in records
        )
    finally:
        server.close()
    with pytest.raises(ValueError, match="needs planner_url"):
        make_config("zero", instructions="llm")


class Hop:
    """A chat endpoint that records every request's method, path, Authorization header and body,
    and answers it: with a redirect (``code``, to ``to`` + the path) for paths under ``redirect``,
    else with a subtask (or ``status`` without a body when that is not 200)."""

    def __init__(self, code: int = 302, to: str = "", redirect: str = "/v1/", status: int = 200) -> None:
        self.seen: list[tuple[str, str, str | None, bytes]] = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def _answer(self):
                length = int(self.headers.get("Content-Length") or 0)
                body = self.rfile.read(length) if length else b""
                outer.seen.append((self.command, self.path, self.headers.get("Authorization"), body))
                if self.path.startswith(redirect):
                    self.send_response(code)
                    self.send_header("Location", (outer.to or "") + self.path.replace("/v1/", "/v2/"))
                    self.send_header("Content-Length", "0")
                    self.end_headers()
                    return
                data = json.dumps({"choices": [{"message": {"content": "Pick up the cup"}}]}).encode()
                self.send_response(status)
                self.send_header("Content-Length", str(len(data) if status == 200 else 0))
                self.end_headers()
                if status == 200:
                    self.wfile.write(data)

            do_GET = do_POST = _answer  # noqa: N815 - http.server's naming

            def log_message(self, *args):
                pass

        self.to = to
        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        threading.Thread(target=self.server.serve_forever, daemon=True).start()
        self.base = f"http://127.0.0.1:{self.server.server_address[1]}"

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.mark.parametrize("code", [302, 307, 308])
def test_the_api_key_does_not_follow_a_redirect_to_another_origin(code, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-key")
    elsewhere = Hop(redirect="/none/")
    origin = Hop(code=code, to=elsewhere.base)
    try:
        assert ChatPlanner(origin.base + "/v1", "m").plan("Tidy up", {}) == "Pick up the cup"
        ((method, path, auth, _),) = origin.seen
        assert (method, path, auth) == ("POST", "/v1/chat/completions", "Bearer sk-test-key")
        ((method, path, auth, body),) = elsewhere.seen
        assert path == "/v2/chat/completions" and auth is None
        if code == 302:  # urllib's (and browsers') rule: a 302 to a POST becomes a GET
            assert method == "GET" and body == b""
        else:  # 307 and 308 re-send the POST, body included
            assert method == "POST" and json.loads(body)["model"] == "m"
    finally:
        origin.close()
        elsewhere.close()


def test_the_api_key_follows_a_redirect_on_the_same_origin(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-key")
    same = Hop(code=307)
    same.to = same.base
    try:
        assert ChatPlanner(same.base + "/v1", "m").plan("Tidy up", {}) == "Pick up the cup"
        assert [(m, p, a) for m, p, a, _ in same.seen] == [
            ("POST", "/v1/chat/completions", "Bearer sk-test-key"),
            ("POST", "/v2/chat/completions", "Bearer sk-test-key"),
        ]
    finally:
        same.close()


def test_a_refusal_after_a_cross_origin_redirect_says_the_key_was_not_sent(monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-key")
    elsewhere = Hop(redirect="/none/", status=401)
    origin = Hop(code=307, to=elsewhere.base)
    try:
        with pytest.raises(PlannerError, match="HTTP Error 401.*redirected to .*not sent the API key") as err:
            ChatPlanner(origin.base + "/v1", "m").plan("Tidy up", {})
        assert "sk-test-key" not in str(err.value) and elsewhere.seen[0][2] is None
    finally:
        origin.close()
        elsewhere.close()
