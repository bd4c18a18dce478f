"""The openpi-style websocket adapter, for real: ``wallbench serve-policy`` runs as its own process
on loopback; the real ``openpi-client`` package talks to it, and so does wallbench's ``ws://``
client inside ``wallbench eval``'s worker processes. What makes the server safe to expose (token,
Origins, connection cap, timeouts, frame limit, one-line errors) is tested against real peers too:
websockets clients, raw sockets and openpi's client."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from wallbench.env import WallbenchEnv
from wallbench.errors import ConfigError
from wallbench.evaluation.policies import instantiate, resolve, serve_refusal
from wallbench.evaluation.runner import jobs_for, make_config, run_jobs
from wallbench.evaluation.store import ResultsStore
from wallbench.evaluation.websocket import (
    WebsocketPolicy,
    parse_spec,
    redact,
    serve,
    server_metadata,
    spec_hash,
    spec_token,
)
from wallbench.evaluation.wire import pack, unpack

POLICIES = Path(__file__).parent / "eval_policies.py"
TASK = "InstructionPickPlace"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, policy: str, *options: str, env: dict[str, str] | None = None) -> None:
        self.port = _free_port()
        cmd = [sys.executable, "-m", "wallbench.cli", "serve-policy", policy, "--port", str(self.port), *options]
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env={**os.environ, **(env or {})}
        )
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/healthz", timeout=1) as reply:
                    self.health = (reply.status, reply.read().decode())
                    return
            except OSError:
                if self.proc.poll() is not None:
                    raise RuntimeError(self.proc.stderr.read().decode()) from None
                time.sleep(0.2)
        raise RuntimeError("policy server did not come up")

    @property
    def uri(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def stop(self) -> str:
        """Stop the server; its stderr."""
        self.proc.terminate()
        return self.proc.communicate(timeout=10)[1].decode()


@pytest.fixture
def chunked_server():
    server = Server(f"{POLICIES}:Chunked")
    yield server
    server.stop()


def test_wire_format_round_trips_arrays_and_refuses_objects():
    data = {"a": np.arange(6, dtype=np.float32).reshape(2, 3), "b": np.int64(7), "c": "text", "d": [1, 2.5]}
    back = unpack(pack(data))
    assert back["a"].dtype == np.float32 and np.array_equal(back["a"], data["a"]) and back["b"] == 7
    assert back["c"] == "text" and back["d"] == [1, 2.5]
    with pytest.raises(ValueError, match="no pickles"):
        pack({"x": np.array([object()])})


def test_client_specs_are_checked():
    assert parse_spec("ws://h:1?map=images.face_view:observation/image,instruction:prompt&control=ee_delta") == (
        "ws://h:1",
        {"images.face_view": "observation/image", "instruction": "prompt"},
        "ee_delta",
    )
    for bad, message in [
        ("http://h:1", "expected ws://"),
        ("ws://h:1?foo=1", "unknown option"),
        ("ws://h:1?map=x", "map entries"),
    ]:
        with pytest.raises(ConfigError, match=message):
            parse_spec(bad)
    with pytest.raises(ConfigError, match="not reachable"):
        make_config(f"ws://127.0.0.1:{_free_port()}")


def test_the_real_openpi_client_talks_to_wallbench_serve_policy(chunked_server):
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    assert chunked_server.health == (200, "OK\n")
    client = WebsocketClientPolicy(host="127.0.0.1", port=chunked_server.port)
    meta = client.get_server_metadata()
    assert meta["wallbench"] is True and meta["control_mode"] == "ee_delta" and len(meta["policy_hash"]) == 64
    env = WallbenchEnv(TASK, obs_mode="state", control_mode="ee_delta")
    obs, _ = env.reset(seed=0)
    reply = client.infer(obs)
    assert reply["actions"].shape == (4, 20) and not reply["actions"].any()
    assert reply["policy_timing"]["infer_ms"] >= 0
    env.close()


def test_wallbench_eval_through_the_server(chunked_server, tmp_path):
    store = ResultsStore(f"sqlite:///{tmp_path / 'ws.db'}")
    config = make_config(chunked_server.uri, replan=4)
    assert config.control_mode == "ee_delta" and config.obs_mode == "state"  # from the server's metadata
    assert run_jobs(config, jobs_for([TASK], ["id"], 2), store, workers=2) == 2
    records = store.records(config.run_id())
    assert all(r["failure"] is None and r["steps"] == 220 for r in records)
    assert all(r["latency_ms"]["calls"] == 55 and r["latency_ms"]["mean"] > 0 for r in records)
    assert records[0]["policy_subtasks"] == []  # a served policy's subtask does not cross the wire


def test_the_key_map_renames_what_the_server_gets(tmp_path):
    server = Server(f"{POLICIES}:ExpectsOpenpiKeys")
    try:
        store = ResultsStore(f"sqlite:///{tmp_path / 'map.db'}")
        config = make_config(f"{server.uri}?map=instruction:prompt,proprio_ee:observation/state", replan=20)
        run_jobs(config, jobs_for([TASK], ["id"], 1), store)
        (record,) = store.records(config.run_id())
        assert record["failure"] is None and record["steps"] == 220, record["failure"]
    finally:
        server.stop()


def test_a_server_that_drops_fails_episodes_and_the_run_goes_on(tmp_path):
    server = Server(f"{POLICIES}:DiesOnStep10")
    try:
        store = ResultsStore(f"sqlite:///{tmp_path / 'drop.db'}")
        config = make_config(server.uri)
        assert run_jobs(config, jobs_for([TASK], ["id"], 3), store, workers=1) == 3
        records = store.records(config.run_id())
        assert len(records) == 3
        first = records[0]
        assert first["failure"].startswith("raised:") and first["steps"] == 9, first["failure"]
        for later in records[1:]:  # the server is gone: each later episode says so
            assert later["failure"] == "raised: ConnectionRefusedError: [Errno 111] Connection refused"
    finally:
        if server.proc.poll() is None:
            server.stop()


# ----------------------------------------------------------------------------- exposing the server
SERVED = textwrap.dedent(
    """
    import os

    import numpy as np


    class Counted:
        control_mode = "ee_delta"
        obs_mode = "state"

        def __init__(self):
            if os.environ.get("BUILT_LOG"):
                with open(os.environ["BUILT_LOG"], "a") as log:
                    log.write("built\\n")

        def reset(self, episode_info):
            self.dim = episode_info["action_dim"]

        def act(self, observation):
            return np.zeros(self.dim)


    class Raises(Counted):
        def act(self, observation):
            raise RuntimeError("weights missing at /srv/secret/models/w.pt\\nsee the log")
    """
)
TOKEN = "s3cret-token"
RESET_FRAME = {"__wallbench__": "reset", "episode_info": {"action_dim": 3, "instruction": "x"}}


@pytest.fixture
def served(tmp_path) -> Path:
    path = tmp_path / "served.py"
    path.write_text(SERVED)
    return path


def _refusal(uri: str, **kwargs) -> int:
    """The HTTP status a handshake with these connect() arguments is refused with."""
    with pytest.raises(InvalidStatus) as refused:
        with connect(uri, **kwargs):
            pass
    return refused.value.response.status_code


def test_redact_removes_the_token_and_the_hash_ignores_it():
    spec = "ws://h:1?map=images.face_view:observation/image&token=abc%2Fdef&control=ee_delta"
    assert redact(spec) == "ws://h:1?map=images.face_view:observation/image&control=ee_delta"
    assert redact("ws://user:pw@h:1?token=x") == "ws://user@h:1" and redact("ws://h:1") == "ws://h:1"
    assert spec_token(spec) == "abc/def" and spec_token("ws://h:1") is None
    assert parse_spec(spec) == ("ws://h:1", {"images.face_view": "observation/image"}, "ee_delta")
    meta = {"wallbench": True}
    assert spec_hash(spec, meta) == spec_hash(redact(spec), meta)
    with pytest.raises(ConfigError) as bad:
        parse_spec("ws://h:1?token=abc&foo=1")
    assert "abc" not in str(bad.value) and "options: map, control, token" in str(bad.value)


def test_serve_refuses_what_it_cannot_serve_and_bad_options(served):
    """What cannot be served is refused by the registry (serve-policy asks it before serving);
    bad options by the server."""
    assert "reads the simulator" in serve_refusal("expert")
    assert serve_refusal(f"{served}:Counted") is None
    spec = f"{served}:Counted"
    for option, message in [
        ({"max_connections": 0}, r"max_connections \(--max-connections\) must be at least 1"),
        ({"idle_timeout": 0}, r"idle_timeout \(--idle-timeout\) must be a positive"),
        ({"handshake_timeout": -1}, "handshake_timeout"),
        ({"max_frame_bytes": 10}, "max_frame_bytes must be at least"),
        ({"token": " "}, "the token is empty"),
    ]:
        with pytest.raises(ConfigError, match=message):
            serve(resolve(spec), lambda: instantiate(spec), port=0, **option)


def test_a_token_server_refuses_clients_without_it_and_serves_those_with_it(served, monkeypatch):
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    monkeypatch.delenv("WALLBENCH_POLICY_TOKEN", raising=False)
    server = Server(f"{served}:Counted", env={"WALLBENCH_POLICY_TOKEN": TOKEN})
    try:
        assert server.health == (200, "OK\n")  # health checks need no token
        assert _refusal(server.uri) == 401
        assert _refusal(server.uri, additional_headers={"Authorization": "Api-Key wrong"}) == 403
        assert _refusal(server.uri, additional_headers={"Authorization": f"Basic {TOKEN}"}) == 401
        with pytest.raises(ConfigError, match="refused the connection: HTTP 401: this server needs its token"):
            server_metadata(server.uri)
        with pytest.raises(ConfigError, match="HTTP 403: wrong token"):
            WebsocketPolicy(f"{server.uri}?token=wrong").reset({"action_dim": 3, "instruction": "x"})
        with connect(server.uri, additional_headers={"Authorization": f"Bearer {TOKEN}"}) as ws:
            assert unpack(ws.recv(timeout=5))["wallbench"] is True
        assert server_metadata(server.uri, token=TOKEN)["control_mode"] == "ee_delta"
        for policy in (
            WebsocketPolicy(f"{server.uri}?token={TOKEN}"),
            WebsocketPolicy(f"{server.uri}?token=wrong", token=TOKEN),  # the argument overrides the spec
        ):
            policy.reset({"action_dim": 3, "instruction": "x"})
            assert policy.act({"instruction": "x"}).shape == (3,)
            policy.close()
        monkeypatch.setenv("WALLBENCH_POLICY_TOKEN", TOKEN)
        assert server_metadata(server.uri)["wallbench"] is True  # the token from the environment
        client = WebsocketClientPolicy(host="127.0.0.1", port=server.port, api_key=TOKEN)  # openpi's client
        assert client.infer({"prompt": "x"})["actions"].shape == (20,)
        client._ws.close()
    finally:
        stderr = server.stop()
    assert "refused, no token (HTTP 401)" in stderr and "wrong token (HTTP 403)" in stderr
    assert TOKEN not in stderr


def test_the_policy_is_built_on_the_first_request_not_on_connect(served, tmp_path):
    log = tmp_path / "built.log"
    server = Server(f"{served}:Counted", env={"BUILT_LOG": str(log)})
    try:
        with connect(server.uri) as ws:
            assert unpack(ws.recv(timeout=5))["wallbench"] is True
            ws.send("hello")  # not a request: an error, and no policy
            assert ws.recv(timeout=5).startswith("BadFrame: text frames are no requests")
        with connect(server.uri) as ws:
            ws.recv(timeout=5)
            time.sleep(0.2)
            assert not log.exists()  # connected, metadata sent: nothing built yet
            ws.send(pack(RESET_FRAME))
            assert unpack(ws.recv(timeout=5)) == {"ok": True}
            ws.send(pack({"instruction": "x"}))
            assert unpack(ws.recv(timeout=5))["actions"].shape == (3,)
        assert log.read_text() == "built\n"
    finally:
        server.stop()


def test_an_oversize_frame_closes_its_connection_with_1009_and_the_server_serves_on(served):
    server = Server(f"{served}:Counted", "--max-frame-mb", "0.25")
    try:
        with connect(server.uri) as ws:
            ws.recv(timeout=5)
            ws.send(pack({"instruction": "x", "image": np.zeros(300_000, np.uint8)}))
            with pytest.raises(ConnectionClosed) as closed:
                ws.recv(timeout=5)
        assert closed.value.rcvd.code == 1009 and "exceeds limit of 262144 bytes" in closed.value.rcvd.reason
        policy = WebsocketPolicy(server.uri)
        policy.reset({"action_dim": 3, "instruction": "x"})
        with pytest.raises(RuntimeError, match="closed the connection: 1009 .*--max-frame-mb"):
            policy.act({"instruction": "x", "image": np.zeros(300_000, np.uint8)})
        policy.reset({"action_dim": 3, "instruction": "x"})  # the next client (a reconnect) is served
        assert policy.act({"instruction": "x", "image": np.zeros(100_000, np.uint8)}).shape == (3,)
        policy.close()
    finally:
        stderr = server.stop()
    assert "closed with 1009" in stderr and "Traceback" not in stderr


def test_connections_beyond_the_cap_are_refused(served):
    server = Server(f"{served}:Counted", "--max-connections", "2")
    try:
        with connect(server.uri) as first, connect(server.uri) as second:
            first.recv(timeout=5), second.recv(timeout=5)
            assert _refusal(server.uri) == 503
            with pytest.raises(ConfigError, match="HTTP 503: the server is serving its maximum of 2 connections"):
                server_metadata(server.uri)
        deadline = time.time() + 5  # the closed ones free their slots as their handlers end
        while True:
            try:
                assert server_metadata(server.uri)["wallbench"] is True
                break
            except ConfigError:
                if time.time() > deadline:
                    raise
                time.sleep(0.05)
    finally:
        server.stop()


def test_silent_clients_are_disconnected(served):
    server = Server(f"{served}:Counted", "--idle-timeout", "0.5", "--handshake-timeout", "0.5")
    try:
        with connect(server.uri) as ws:
            ws.recv(timeout=5)
            start = time.perf_counter()
            with pytest.raises(ConnectionClosed) as closed:
                ws.recv(timeout=5)
            assert 0.4 < time.perf_counter() - start < 3
        assert closed.value.rcvd.code == 1000 and "idle for 0.5 s" in closed.value.rcvd.reason
        with socket.create_connection(("127.0.0.1", server.port), timeout=5) as raw:  # no handshake at all
            start = time.perf_counter()
            assert raw.recv(1) == b"" and time.perf_counter() - start < 3
    finally:
        stderr = server.stop()
    assert "disconnected (idle timeout)" in stderr and "Traceback" not in stderr


def test_browser_origins_are_refused_unless_allowed(served):
    server = Server(f"{served}:Counted", "--allow-origin", "http://localhost:3000", "--allow-origin", "https://a.b")
    try:
        assert _refusal(server.uri, origin="http://evil.example") == 403
        for origin in ("http://localhost:3000", "https://a.b", None):  # listed, or no browser at all
            with connect(server.uri, origin=origin) as ws:
                assert unpack(ws.recv(timeout=5))["wallbench"] is True
    finally:
        stderr = server.stop()
    assert "refused Origin 'http://evil.example' (HTTP 403)" in stderr


def test_errors_reach_the_client_as_one_line_without_traceback(served):
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    server = Server(f"{served}:Raises")
    try:
        client = WebsocketClientPolicy(host="127.0.0.1", port=server.port)
        with pytest.raises(RuntimeError) as raised:
            client.infer({"prompt": "x"})
        client._ws.close()
        text = str(raised.value).split("\n", 1)[1]  # openpi's client: "Error in inference server:\n" + frame
        assert text == "RuntimeError: weights missing at .../w.pt see the log"
        policy = WebsocketPolicy(server.uri)
        policy.reset({"action_dim": 3, "instruction": "x"})
        with pytest.raises(RuntimeError, match="^policy server error: RuntimeError: weights missing at .../w.pt"):
            policy.act({"instruction": "x"})
        policy.close()
    finally:
        stderr = server.stop()
    assert "RuntimeError: weights missing" in stderr and "Traceback" not in stderr


def test_debug_sends_the_traceback(served):
    server = Server(f"{served}:Raises", "--debug")
    try:
        with connect(server.uri) as ws:
            ws.recv(timeout=5)
            ws.send(pack({"instruction": "x"}))
            frame = ws.recv(timeout=5)
        assert frame.startswith("Traceback (most recent call last)") and "/srv/secret/models/w.pt" in frame
    finally:
        stderr = server.stop()
    assert "Traceback (most recent call last)" in stderr


def test_client_disconnects_leave_no_traceback_on_the_server(served):
    server = Server(f"{served}:Counted")
    try:
        with connect(server.uri) as ws:  # a normal close, mid-session
            ws.recv(timeout=5)
            ws.send(pack(RESET_FRAME))
            ws.recv(timeout=5)
        ws = connect(server.uri).__enter__()  # an abrupt one: the socket goes, no close frame
        ws.recv(timeout=5)
        ws.send(pack(RESET_FRAME))
        ws.socket.shutdown(socket.SHUT_RDWR)
        ws.socket.close()
        with connect(server.uri) as ws:  # one that goes while its request is being answered
            ws.recv(timeout=5)
            ws.send(pack({"instruction": "x"}))
        time.sleep(0.3)
        assert server_metadata(server.uri)["wallbench"] is True  # still serving
    finally:
        stderr = server.stop()
    assert "Traceback" not in stderr and "Error" not in stderr, stderr
