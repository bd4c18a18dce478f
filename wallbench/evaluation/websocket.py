"""openpi-style websocket policy serving: ``wallbench serve-policy SPEC`` and the ``ws://`` client.

The protocol is openpi's: on connect the server sends its metadata (one msgpack frame); then each
observation frame gets an action frame ``{"actions": (H, action_dim) array, "policy_timing":
{...}}``; a server error comes back as a one-line text frame ``"<ExceptionType>: <message>"`` (the
full traceback only when the server runs with ``debug``), after which the server closes the
connection; ``GET /healthz`` answers 200. wallbench adds one optional frame, ``{"__wallbench__":
"reset", "episode_info": {...}}``, sent by its client when the server's metadata says
``"wallbench": true`` (an openpi client never sends it; the server then resets its policy on the
first observation). A connection's policy object is built on its first valid request (a reset
frame or an observation), not on connect.

What the server accepts (:func:`serve`'s keyword arguments, ``serve-policy``'s options):

* ``max_connections`` (``--max-connections``, default 4): connections beyond it get HTTP 503 in
  the opening handshake, before any policy is built.
* ``handshake_timeout`` (``--handshake-timeout``, default 10 s): a client that does not complete
  the opening handshake in time is dropped.
* ``idle_timeout`` (``--idle-timeout``, default 300 s): the longest the server waits for a
  client's next complete frame; a client silent for longer is disconnected (close code 1000).
* ``max_frame_bytes`` (``--max-frame-mb``, default 2 MiB): the largest request frame. An
  observation with three 224x224x3 uint8 images is 3 x 150,528 B = 451,584 B (441 KiB), plus
  under 1 KiB of state, instruction and msgpack framing; 2 MiB leaves a 4.6x margin. A larger
  frame closes that connection with code 1009 ("message too big", websockets' own close; no text
  frame precedes it) and the server goes on serving other clients.
* ``token`` (``--token`` / ``WALLBENCH_POLICY_TOKEN``): when set, a handshake must carry
  ``Authorization: Api-Key <token>`` (what openpi's ``WebsocketClientPolicy(api_key=...)`` sends)
  or ``Authorization: Bearer <token>``; without it HTTP 401, with a wrong one HTTP 403. ``ws://``
  is cleartext: across an untrusted network put the server behind a TLS proxy and use ``wss://``.
* ``allow_origins`` (``--allow-origin``, repeatable): a handshake carrying an ``Origin`` header (a
  web browser's) is refused with HTTP 403 unless its origin is listed; non-browser clients send
  none. ``/healthz`` answers everyone.

Client spec: ``ws://HOST:PORT`` sends wallbench's observation dict as it is (plus ``prompt``, the
instruction). ``ws://HOST:PORT?map=images.face_view:observation/image,proprio_ee:observation/state,
instruction:prompt`` sends only the mapped entries, under the server's keys (for openpi servers).
``&control=ee_pose`` says which control mode the server's actions are in, when its metadata
does not. ``&token=TOKEN`` is the server's token (else ``WALLBENCH_POLICY_TOKEN``, else none); it
travels as an ``Authorization`` header, never in the URL, and :func:`redact` removes it from a
spec before the spec is recorded or hashed.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import os
import re
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from http import HTTPStatus
from typing import Any, Protocol
from urllib.parse import parse_qs, unquote_plus, urlsplit, urlunsplit

import numpy as np

from wallbench.errors import ConfigError, WallbenchError
from wallbench.evaluation.specs import map_entries
from wallbench.evaluation.wire import pack, unpack

RESET = "__wallbench__"
TOKEN_ENV = "WALLBENCH_POLICY_TOKEN"
"""Environment variable holding the shared token (read by the ``serve-policy`` command and the client)."""

MIB = 1 << 20
DEFAULT_MAX_FRAME_BYTES = 2 * MIB
"""2 MiB: three 224x224x3 uint8 images are 451,584 B; state and framing add under 1 KiB."""
DEFAULT_MAX_CONNECTIONS = 4
DEFAULT_HANDSHAKE_TIMEOUT_S = 10.0
DEFAULT_IDLE_TIMEOUT_S = 300.0
ERROR_CHARS = 300
"""Longest error text frame the server sends without ``debug`` (characters)."""

_AUTH_SCHEMES = ("api-key", "bearer")
_SPEC_OPTIONS = ("map", "control", "token")
_ABS_PATH = re.compile(r"(?<![\w.:/~-])/(?:[^\s/'\"]+/)+([^\s/'\"]*)")


# ----------------------------------------------------------------------------- server
class BadFrame(WallbenchError, ValueError):
    """A client frame that is no request (not msgpack, not a map, a text frame)."""


class _Slots:
    """A count of the connections being served, at most ``limit`` (thread-safe)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0
        self._lock = threading.Lock()

    def full(self) -> bool:
        with self._lock:
            return self.used >= self.limit

    def take(self) -> bool:
        with self._lock:
            if self.used >= self.limit:
                return False
            self.used += 1
            return True

    def give(self) -> None:
        with self._lock:
            self.used -= 1


def _log(line: str) -> None:
    print(f"serve-policy: {line}", file=sys.stderr, flush=True)


def _peer(connection: Any) -> str:
    try:
        host, port = connection.remote_address[:2]
        return f"{host}:{port}"
    except (AttributeError, OSError, TypeError, ValueError):
        return "client"


def error_line(exc: BaseException, limit: int = ERROR_CHARS) -> str:
    """``"<ExceptionType>: <message>"`` on one line, at most ``limit`` characters, with absolute
    paths cut to their last component (what a client is told about a server-side error)."""
    message = _ABS_PATH.sub(r".../\1", " ".join(str(exc).split()))
    line = f"{type(exc).__name__}: {message}" if message else type(exc).__name__
    return line if len(line) <= limit else line[: limit - 3] + "..."


def _presented_token(headers: Any) -> str | None:
    """The token in the request's one ``Authorization: Api-Key|Bearer TOKEN`` header, else None."""
    values = headers.get_all("Authorization")
    if len(values) != 1:
        return None
    scheme, _, value = values[0].strip().partition(" ")
    if scheme.lower() not in _AUTH_SCHEMES or not value.strip():
        return None
    return value.strip()


def _check_serve_options(
    max_connections: int, handshake_timeout: float, idle_timeout: float, max_frame_bytes: int, token: str | None
) -> None:
    if max_connections < 1:
        raise ConfigError(f"max_connections (--max-connections) must be at least 1, got {max_connections}")
    for name, value in (("handshake_timeout", handshake_timeout), ("idle_timeout", idle_timeout)):
        if not value > 0:
            flag = "--" + name.replace("_", "-")
            raise ConfigError(f"{name} ({flag}) must be a positive number of seconds, got {value}")
    if max_frame_bytes < 1024:
        raise ConfigError(f"max_frame_bytes must be at least 1024 bytes (--max-frame-mb 0.001), got {max_frame_bytes}")
    if token is not None and not token.strip():
        raise ConfigError("the token is empty; give a non-empty token, or none to serve without one")


def _gate(slots: _Slots, token: str | None, allow_origins: Iterable[str]) -> Callable[[Any, Any], Any]:
    """``process_request``: health checks, then Origin, token and capacity, each refusal an HTTP
    answer in the handshake (no policy is built, nothing else is read)."""
    allowed = frozenset(allow_origins)
    expected = token.encode() if token is not None else None

    def process_request(connection: Any, request: Any) -> Any:
        if request.path == "/healthz":
            return connection.respond(HTTPStatus.OK, "OK\n")
        origins = request.headers.get_all("Origin")
        refused = next((o for o in origins if o not in allowed), None)
        if refused is not None:
            _log(f"{_peer(connection)}: refused Origin {refused!r} (HTTP 403)")
            return connection.respond(
                HTTPStatus.FORBIDDEN, f"Origin {refused!r} is not allowed by this server (--allow-origin)\n"
            )
        if expected is not None:
            presented = _presented_token(request.headers)
            if presented is None:
                _log(f"{_peer(connection)}: refused, no token (HTTP 401)")
                return connection.respond(
                    HTTPStatus.UNAUTHORIZED,
                    "this server needs its token: send 'Authorization: Api-Key TOKEN' (or 'Bearer TOKEN')\n",
                )
            if not hmac.compare_digest(presented.encode(), expected):
                _log(f"{_peer(connection)}: refused, wrong token (HTTP 403)")
                return connection.respond(HTTPStatus.FORBIDDEN, "wrong token\n")
        if slots.full():
            _log(f"{_peer(connection)}: refused, {slots.limit} connections already (HTTP 503)")
            return connection.respond(
                HTTPStatus.SERVICE_UNAVAILABLE,
                f"the server is serving its maximum of {slots.limit} connections; try again later\n",
            )
        return None

    return process_request


class _Session:
    """One connection's policy: built on the first valid request, reset before its first action."""

    def __init__(self, build: Callable[[], Any], action_dim: int, control_mode: str) -> None:
        self.build = build
        self.action_dim = action_dim
        self.control_mode = control_mode
        self.policy: Any = None
        self.was_reset = False

    def answer(self, message: bytes | str) -> bytes:
        """The reply frame to one request frame; raises on a bad frame or a policy error."""
        if isinstance(message, str):
            raise BadFrame("text frames are no requests; send msgpack binary frames (openpi's wire format)")
        try:
            obs = unpack(message)
        except Exception as exc:  # noqa: BLE001 - whatever msgpack or the array decoder refuses
            raise BadFrame(f"the frame is no msgpack request ({error_line(exc, 200)})") from None
        if not isinstance(obs, dict):
            raise BadFrame(f"expected a msgpack map (an observation or a reset frame), got {type(obs).__name__}")
        if obs.get(RESET) == "reset":
            info = obs.get("episode_info")
            if not isinstance(info, dict):
                raise BadFrame("a reset frame needs an 'episode_info' map")
            self._policy().reset(info)
            self.was_reset = True
            return pack({"ok": True})
        policy = self._policy()
        if not self.was_reset:  # an openpi client: no reset frames, so reset on the first observation
            text = obs.get("instruction", obs.get("prompt", ""))
            policy.reset({"action_dim": self.action_dim, "instruction": text, "control_mode": self.control_mode})
            self.was_reset = True
        start = time.perf_counter()
        actions = np.asarray(policy.act(obs))
        infer_ms = 1000.0 * (time.perf_counter() - start)
        return pack({"actions": actions, "policy_timing": {"infer_ms": infer_ms}})

    def _policy(self) -> Any:
        if self.policy is None:
            self.policy = self.build()
        return self.policy


class ServedPolicy(Protocol):
    """What the server tells its clients about the policy it serves (a resolved
    :class:`~wallbench.evaluation.policies.PolicySpec` is one)."""

    @property
    def spec(self) -> str: ...

    @property
    def hash(self) -> str: ...

    @property
    def control_mode(self) -> str: ...

    @property
    def obs_mode(self) -> str: ...


def serve(
    policy: ServedPolicy,
    build: Callable[[], Any],
    host: str = "127.0.0.1",
    port: int = 8000,
    action_dim: int = 20,
    ready: Callable[[Any], None] | None = None,
    *,
    max_connections: int = DEFAULT_MAX_CONNECTIONS,
    handshake_timeout: float = DEFAULT_HANDSHAKE_TIMEOUT_S,
    idle_timeout: float = DEFAULT_IDLE_TIMEOUT_S,
    max_frame_bytes: int = DEFAULT_MAX_FRAME_BYTES,
    token: str | None = None,
    allow_origins: Iterable[str] = (),
    debug: bool = False,
) -> None:
    """Serve ``policy`` until interrupted, one policy object per connection, made by ``build()``
    on the connection's first valid request. The caller resolves the policy and refuses what
    cannot be served (``wallbench serve-policy`` does, through the policy registry).

    ``ready(server)`` is called once the socket listens. ``max_connections`` caps the connections
    served at once; ``handshake_timeout`` and ``idle_timeout`` are seconds (the opening handshake;
    the wait for each next frame); ``max_frame_bytes`` is the largest request frame in bytes;
    ``token`` (None: no authentication) is the shared token clients must send; ``allow_origins``
    lists the browser Origins accepted; ``debug`` sends clients (and prints) full tracebacks. See
    the module docstring for what each refusal looks like. Raises ConfigError for a bad option."""
    from websockets.exceptions import ConnectionClosed
    from websockets.frames import CloseCode
    from websockets.sync.server import serve as ws_serve

    _check_serve_options(max_connections, handshake_timeout, idle_timeout, max_frame_bytes, token)
    metadata = {
        "wallbench": True,
        "policy": policy.spec,
        "policy_hash": policy.hash,
        "control_mode": policy.control_mode,
        "obs_mode": policy.obs_mode,
        "action_dim": action_dim,
    }
    slots = _Slots(max_connections)

    def converse(connection: Any, peer: str) -> None:
        session = _Session(build, action_dim, policy.control_mode)
        connection.send(pack(metadata))
        while True:
            try:
                message = connection.recv(timeout=idle_timeout)
            except TimeoutError:
                _log(f"{peer}: no frame for {idle_timeout:g} s, disconnected (idle timeout)")
                connection.close(CloseCode.NORMAL_CLOSURE, f"idle for {idle_timeout:g} s")
                return
            try:
                reply = session.answer(message)
            except Exception as exc:  # noqa: BLE001 - the client is told, the server goes on
                line = error_line(exc)
                told = traceback.format_exc() if debug else line
                _log(f"{peer}: {told.rstrip()}")
                connection.send(told)
                code = CloseCode.INVALID_DATA if isinstance(exc, BadFrame) else CloseCode.INTERNAL_ERROR
                connection.close(code, line.encode()[:120].decode(errors="ignore"))  # reasons: 123 bytes at most
                return
            connection.send(reply)

    def handler(connection: Any) -> None:
        peer = _peer(connection)
        if not slots.take():  # two handshakes raced past the check in process_request
            connection.close(CloseCode.TRY_AGAIN_LATER, f"the server is serving {slots.limit} connections")
            return
        try:
            converse(connection, peer)
        except ConnectionClosed as closed:  # the client went away, normally or not: no traceback
            if closed.sent is not None and closed.sent.code == CloseCode.MESSAGE_TOO_BIG:
                _log(f"{peer}: closed with 1009, a frame over the {max_frame_bytes}-byte limit (--max-frame-mb)")
        finally:
            slots.give()

    with ws_serve(
        handler,
        host,
        port,
        compression=None,
        max_size=max_frame_bytes,
        open_timeout=handshake_timeout,
        process_request=_gate(slots, token, allow_origins),
    ) as server:
        if ready is not None:
            ready(server)
        server.serve_forever()


# ----------------------------------------------------------------------------- client
def _query_items(query: str) -> list[tuple[str, str]]:
    """``a=1&b=2`` -> [(a, 1), (b, 2)], decoded, blanks kept."""
    items = []
    for part in query.split("&"):
        if part:
            key, _, value = part.partition("=")
            items.append((unquote_plus(key), unquote_plus(value)))
    return items


def parse_spec(spec: str) -> tuple[str, dict[str, str], str | None]:
    """``ws://host:port?map=a:b,c:d&control=mode&token=T`` -> (uri, {wallbench path: server key},
    control). The token (see :func:`spec_token`) is not part of the uri."""
    parts = urlsplit(spec)
    if parts.scheme not in ("ws", "wss") or not parts.netloc:
        raise ConfigError(f"policy server {redact(spec)!r}: expected ws://HOST:PORT")
    query = parse_qs(parts.query)
    shown = redact(spec)
    unknown = set(query) - set(_SPEC_OPTIONS)
    if unknown:
        options = ", ".join(_SPEC_OPTIONS)
        raise ConfigError(f"policy server {shown!r}: unknown option {sorted(unknown)[0]!r}; options: {options}")
    if len(query.get("token", [])) > 1:
        raise ConfigError(f"policy server {shown!r}: token given more than once")
    mapping = dict(map_entries(shown, query.get("map", []), "WALLBENCH_PATH:SERVER_KEY"))
    uri = f"{parts.scheme}://{parts.netloc}{parts.path}"
    return uri, mapping, (query.get("control") or [None])[0]


def spec_token(spec: str) -> str | None:
    """The ``token=`` of a ``ws://`` spec's query, else None."""
    tokens = [value for key, value in _query_items(urlsplit(spec).query) if key == "token"]
    return tokens[0] if tokens and tokens[0] else None


def redact(spec: str) -> str:
    """``spec`` with its ``token=`` query entries and any URL password removed (what may be
    recorded, printed or hashed); the other query entries are kept as written."""
    parts = urlsplit(spec)
    kept = [p for p in parts.query.split("&") if p and unquote_plus(p.partition("=")[0]) != "token"]
    netloc = parts.netloc
    if "@" in netloc:
        userinfo, _, hostport = netloc.rpartition("@")
        netloc = f"{userinfo.partition(':')[0]}@{hostport}"
    return urlunsplit((parts.scheme, netloc, parts.path, "&".join(kept), parts.fragment))


def _client_token(spec: str, token: str | None) -> str | None:
    """The token a client sends: the argument, else the spec's ``token=``, else the environment's."""
    if token is not None:
        return token or None
    return spec_token(spec) or os.environ.get(TOKEN_ENV) or None


def _open(uri: str, token: str | None, timeout: float) -> Any:
    """A websockets client connection to ``uri`` sending ``token``; a refused handshake raises
    ConfigError with the server's answer."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    headers = {"Authorization": f"Api-Key {token}"} if token else None
    try:
        return connect(uri, compression=None, max_size=None, open_timeout=timeout, additional_headers=headers)
    except InvalidStatus as exc:
        status = exc.response.status_code
        body = exc.response.body.decode(errors="replace").strip().splitlines() if exc.response.body else []
        raise ConfigError(
            f"policy server {uri} refused the connection: HTTP {status}: {body[0] if body else ''}"
        ) from None


def _closed_message(uri: str, exc: Exception) -> str:
    """Why the server closed the connection, from a websockets ConnectionClosed."""
    close = getattr(exc, "rcvd", None) or getattr(exc, "sent", None)
    if close is None:
        return f"policy server {uri} dropped the connection"
    hint = " (a frame over the server's --max-frame-mb)" if close.code == 1009 else ""
    return f"policy server {uri} closed the connection: {close.code} {close.reason or ''}{hint}".rstrip()


def _lookup(obs: Mapping[str, Any], path: str) -> Any:
    value: Any = obs
    for key in path.split("."):
        if not isinstance(value, Mapping) or key not in value:
            raise ConfigError(f"observation has no {path!r} (its keys: {', '.join(obs)})")
        value = value[key]
    return value


def server_metadata(spec: str, timeout: float = 10.0, token: str | None = None) -> dict[str, Any]:
    """Connect once and read the server's metadata (checks the server is there and takes the
    token). ``timeout`` is seconds; ``token`` overrides the spec's and the environment's."""
    from websockets.exceptions import WebSocketException

    uri, _, _ = parse_spec(spec)
    try:
        with _open(uri, _client_token(spec, token), timeout) as ws:
            return dict(unpack(ws.recv(timeout=timeout)))
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"policy server {uri} is not reachable: {exc}") from None
    except WebSocketException as exc:
        raise ConfigError(f"policy server {uri} sent no metadata: {exc}") from None


def spec_hash(spec: str, metadata: Mapping[str, Any]) -> str:
    """SHA-256 of the redacted spec and the server's metadata (the same with or without a token)."""
    return hashlib.sha256((redact(spec) + json.dumps(metadata, sort_keys=True, default=str)).encode()).hexdigest()


class WebsocketPolicy:
    """A policy behind an openpi-style websocket server (wallbench's own, or openpi's). ``token``
    overrides the spec's ``token=`` and ``WALLBENCH_POLICY_TOKEN``."""

    def __init__(self, spec: str, token: str | None = None) -> None:
        self.uri, self.mapping, self.control = parse_spec(spec)
        self._token = _client_token(spec, token)
        self._ws: Any = None
        self._stack: contextlib.ExitStack | None = None
        self.metadata: dict[str, Any] = {}

    def _connect(self) -> None:
        self.close()
        self._stack = contextlib.ExitStack()
        self._ws = self._stack.enter_context(_open(self.uri, self._token, 10))
        self.metadata = dict(unpack(self._ws.recv(timeout=10)))

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        if self._ws is None or self._ws.protocol.state.name != "OPEN":
            self._connect()
        if self.metadata.get("wallbench"):
            self._send(pack({RESET: "reset", "episode_info": dict(episode_info)}))
            self._receive()

    def _send(self, data: bytes) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            self._ws.send(data)
        except ConnectionClosed as exc:
            raise RuntimeError(_closed_message(self.uri, exc)) from None

    def _receive(self) -> Any:
        from websockets.exceptions import ConnectionClosed

        try:
            reply = self._ws.recv()
        except ConnectionClosed as exc:
            raise RuntimeError(_closed_message(self.uri, exc)) from None
        if isinstance(reply, str):  # the server's error: one line, or a traceback from a debug server
            text = reply.strip()
            sep = "\n" if "\n" in text else " "
            raise RuntimeError(f"policy server error:{sep}{text}")
        return unpack(reply)

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        if self.mapping:
            payload = {target: _lookup(observation, source) for source, target in self.mapping.items()}
        else:
            payload = dict(observation)
            payload.setdefault("prompt", observation.get("instruction", ""))
        self._send(pack(payload))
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
