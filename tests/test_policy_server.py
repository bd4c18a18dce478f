"""The openpi-style websocket adapter, for real: ``wallbench serve-policy`` runs as its own process
on loopback; the real ``openpi-client`` package talks to it, and so does wallbench's ``ws://``
client inside ``wallbench eval``'s worker processes."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from wallbench.env import WallbenchEnv
from wallbench.errors import ConfigError
from wallbench.evaluation.runner import jobs_for, make_config, run_jobs
from wallbench.evaluation.store import ResultsStore
from wallbench.evaluation.websocket import parse_spec
from wallbench.evaluation.wire import pack, unpack

POLICIES = Path(__file__).parent / "eval_policies.py"
TASK = "InstructionPickPlace"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, policy: str) -> None:
        self.port = _free_port()
        cmd = [sys.executable, "-m", "wallbench.cli", "serve-policy", policy, "--port", str(self.port)]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=dict(os.environ))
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

    def stop(self) -> None:
        self.proc.terminate()
        self.proc.wait(timeout=10)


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
