"""openpi-style websocket policy serving: ``wallbench serve-policy SPEC`` and the ``ws://`` client.

The protocol is openpi's: on connect the server sends its metadata (one msgpack frame); then each
observation frame gets an action frame ``{"actions": (H, action_dim) array, "policy_timing":
{...}}``; a server error comes back as a text frame holding the traceback; ``GET /healthz`` answers
200. wallbench adds one optional frame, ``{"__wallbench__": "reset", "episode_info": {...}}``,
sent by its client when the server's metadata says ``"wallbench": true`` (an openpi client never
sends it; the server then resets its policy on the first observation).

Client spec: ``ws://HOST:PORT`` sends wallbench's observation dict as it is (plus ``prompt``, the
instruction). ``ws://HOST:PORT?map=images.face_view:observation/image,proprio_ee:observation/state,
instruction:prompt`` sends only the mapped entries, under the server's keys (for openpi servers).
``&control=ee_pose`` says which control mode the server's actions are in, when its metadata
does not.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import time
import traceback
from collections.abc import Mapping
from http import HTTPStatus
from typing import Any
from urllib.parse import parse_qs, urlsplit

import numpy as np

from wallbench.errors import ConfigError
from wallbench.evaluation.policies import map_entries
from wallbench.evaluation.wire import pack, unpack

RESET = "__wallbench__"


# ----------------------------------------------------------------------------- server
def serve(spec: str, host: str = "127.0.0.1", port: int = 8000, action_dim: int = 20, ready=None) -> None:
    """Serve the wallbench policy ``spec`` until interrupted (one policy instance per connection)."""
    from websockets.sync.server import serve as ws_serve

    from wallbench.evaluation.policies import instantiate, resolve

    info = resolve(spec)
    metadata = {
        "wallbench": True,
        "policy": spec,
        "policy_hash": info.hash,
        "control_mode": info.control_mode,
        "obs_mode": info.obs_mode,
        "action_dim": action_dim,
    }

    def healthz(connection, request):
        if request.path == "/healthz":
            return connection.respond(HTTPStatus.OK, "OK\n")
        return None

    def handler(connection) -> None:
        policy = instantiate(spec)
        connection.send(pack(metadata))
        was_reset = False
        for message in connection:
            try:
                obs = unpack(message)
                if isinstance(obs, dict) and obs.get(RESET) == "reset":
                    policy.reset(obs["episode_info"])
                    was_reset = True
                    connection.send(pack({"ok": True}))
                    continue
                if not was_reset:  # an openpi client: no reset frames, so reset on the first observation
                    text = obs.get("instruction", obs.get("prompt", "")) if isinstance(obs, dict) else ""
                    policy.reset({"action_dim": action_dim, "instruction": text, "control_mode": info.control_mode})
                    was_reset = True
                start = time.perf_counter()
                actions = np.asarray(policy.act(obs))
                infer_ms = 1000.0 * (time.perf_counter() - start)
                connection.send(pack({"actions": actions, "policy_timing": {"infer_ms": infer_ms}}))
            except Exception:  # noqa: BLE001 - the client gets the traceback, as openpi servers do
                connection.send(traceback.format_exc())
                connection.close()
                return

    with ws_serve(handler, host, port, compression=None, max_size=None, process_request=healthz) as server:
        if ready is not None:
            ready(server)
        server.serve_forever()


# ----------------------------------------------------------------------------- client
def parse_spec(spec: str) -> tuple[str, dict[str, str], str | None]:
    """``ws://host:port?map=a:b,c:d&control=mode`` -> (uri, {wallbench path: server key}, control)."""
    parts = urlsplit(spec)
    if parts.scheme not in ("ws", "wss") or not parts.netloc:
        raise ConfigError(f"policy server {spec!r}: expected ws://HOST:PORT")
    query = parse_qs(parts.query)
    unknown = set(query) - {"map", "control"}
    if unknown:
        raise ConfigError(f"policy server {spec!r}: unknown option {sorted(unknown)[0]!r}; options: map, control")
    mapping = dict(map_entries(spec, query.get("map", []), "WALLBENCH_PATH:SERVER_KEY"))
    uri = f"{parts.scheme}://{parts.netloc}{parts.path}"
    return uri, mapping, (query.get("control") or [None])[0]


def _lookup(obs: Mapping[str, Any], path: str) -> Any:
    value: Any = obs
    for key in path.split("."):
        if not isinstance(value, Mapping) or key not in value:
            raise ConfigError(f"observation has no {path!r} (its keys: {', '.join(obs)})")
        value = value[key]
    return value


def server_metadata(spec: str, timeout: float = 10.0) -> dict[str, Any]:
    """Connect once and read the server's metadata (checks the server is there)."""
    from websockets.sync.client import connect

    uri, _, _ = parse_spec(spec)
    try:
        with connect(uri, compression=None, max_size=None, open_timeout=timeout) as ws:
            return dict(unpack(ws.recv(timeout=timeout)))
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"policy server {uri} is not reachable: {exc}") from None


def spec_hash(spec: str, metadata: Mapping[str, Any]) -> str:
    return hashlib.sha256((spec + json.dumps(metadata, sort_keys=True, default=str)).encode()).hexdigest()


class WebsocketPolicy:
    """A policy behind an openpi-style websocket server (wallbench's own, or openpi's)."""

    def __init__(self, spec: str) -> None:
        self.uri, self.mapping, self.control = parse_spec(spec)
        self._ws: Any = None
        self._stack: contextlib.ExitStack | None = None
        self.metadata: dict[str, Any] = {}

    def _connect(self) -> None:
        from websockets.sync.client import connect

        self.close()
        self._stack = contextlib.ExitStack()
        self._ws = self._stack.enter_context(connect(self.uri, compression=None, max_size=None, open_timeout=10))
        self.metadata = dict(unpack(self._ws.recv(timeout=10)))

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        if self._ws is None or self._ws.protocol.state.name != "OPEN":
            self._connect()
        if self.metadata.get("wallbench"):
            self._ws.send(pack({RESET: "reset", "episode_info": dict(episode_info)}))
            self._receive()

    def _receive(self) -> Any:
        reply = self._ws.recv()
        if isinstance(reply, str):
            raise RuntimeError(f"policy server error:\n{reply}")
        return unpack(reply)

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        if self.mapping:
            payload = {target: _lookup(observation, source) for source, target in self.mapping.items()}
        else:
            payload = dict(observation)
            payload.setdefault("prompt", observation.get("instruction", ""))
        self._ws.send(pack(payload))
        reply = self._receive()
        if not isinstance(reply, dict) or "actions" not in reply:
            raise RuntimeError(
                f"policy server reply has no 'actions' (keys: {list(reply) if isinstance(reply, dict) else reply!r})"
            )
        return np.asarray(reply["actions"])

    def close(self) -> None:
        if self._stack is not None:
            self._stack.close()
        self._ws, self._stack = None, None
