"""Serve a :class:`~wallbench.vqa.models.VQAModel` as an OpenAI-compatible chat-completions
endpoint, with the standard library's ``http.server`` only: what ``openai:URL#MODEL`` (and any
OpenAI client) talks to, so an in-process model can be put behind the same wire as vLLM or SGLang.

Endpoints:

* ``POST /v1/chat/completions``: the last ``user`` message is the request (``system`` and earlier
  messages are ignored). Its content is a string (the prompt) or a list of parts: ``text`` parts,
  joined by newlines, are the prompt; ``image_url`` parts (``{"url": "data:image/png;base64,..."}``,
  PNG or JPEG) are the images, in order, the question's camera first. Remote image URLs are not
  fetched. The reply is a ``chat.completion`` object; its ``usage`` counts whitespace-separated
  words, not tokens. ``stream: true`` and ``n`` other than 1 are refused.
* ``GET /v1/models``: a list holding the model's name.
* ``GET /healthz``: ``OK``.

Errors are OpenAI-style JSON, ``{"error": {"message": ..., "type": ...}}``: 400
``invalid_request_error`` for a bad request, 404 for an unknown path, 413 for a body over the
limit, 411 without a Content-Length, 500 ``server_error`` (with the model's one-line error, absolute
paths cut) when the model raised.

The server has no authentication (any ``Authorization`` header is ignored) and binds loopback by
default: expose it on a network only behind a proxy that checks who calls.
"""

from __future__ import annotations

import base64
import binascii
import io
import json
import sys
import time
import uuid
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import numpy as np
from PIL import Image

from wallbench.errors import ConfigError, WallbenchError
from wallbench.evaluation.websocket import error_line
from wallbench.vqa.models import VQAModel, VQARequest

DEFAULT_MAX_BODY_BYTES = 64 << 20
"""64 MiB: a request with three 640x480 PNG camera images is a few MiB of base64."""
IMAGE_FORMATS = ("PNG", "JPEG")


class BadRequest(WallbenchError, ValueError):
    """A request the endpoint cannot answer (the message says what was wrong)."""

    def __init__(self, message: str, status: HTTPStatus = HTTPStatus.BAD_REQUEST) -> None:
        super().__init__(message)
        self.status = status


def _log(line: str) -> None:
    print(f"serve-vqa: {line}", file=sys.stderr, flush=True)


def _words(text: str) -> int:
    return len(text.split())


def decode_data_uri(url: str, where: str) -> np.ndarray:
    """A ``data:image/...;base64,`` URI as an HxWx3 uint8 array (PNG or JPEG)."""
    if not url.startswith("data:"):
        scheme = url.split(":", 1)[0] if ":" in url else "a relative URL"
        raise BadRequest(
            f"{where}: remote image URLs ({scheme}) are not fetched; send the image inline as "
            "data:image/png;base64,... (or image/jpeg)"
        )
    header, sep, payload = url.partition(",")
    if not sep or not header.endswith(";base64"):
        raise BadRequest(f"{where}: a data: image URL must be base64, data:image/png;base64,...")
    try:
        raw = base64.b64decode(payload, validate=True)
    except (binascii.Error, ValueError):
        raise BadRequest(f"{where}: the data: URL's payload is not valid base64") from None
    try:
        with Image.open(io.BytesIO(raw)) as im:
            if im.format not in IMAGE_FORMATS:
                raise BadRequest(f"{where}: a {im.format} image; send {' or '.join(IMAGE_FORMATS)}")
            return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except OSError as exc:
        raise BadRequest(f"{where}: the data: URL holds no readable image ({exc})") from None


def parse_chat_request(body: bytes) -> tuple[VQARequest, str | None]:
    """A chat-completions request body -> (the VQA request, the model it names); BadRequest says
    what is wrong."""
    try:
        data = json.loads(body)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BadRequest(f"the request body is not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise BadRequest("the request body must be a JSON object with 'messages'")
    if data.get("stream"):
        raise BadRequest("streaming is not supported: send stream=false (the answer comes in one reply)")
    if data.get("n", 1) not in (1, None):
        raise BadRequest(f"n={data.get('n')!r} is not supported: this server gives one answer per request (n=1)")
    messages = data.get("messages")
    if not isinstance(messages, list) or not messages:
        raise BadRequest("'messages' must be a non-empty list of {role, content} objects")
    users = [m for m in messages if isinstance(m, dict) and m.get("role") == "user"]
    if not users:
        raise BadRequest(
            "the request has no user message (system messages are ignored; the question is the last user message)"
        )
    content = users[-1].get("content")
    texts: list[str] = []
    images: list[np.ndarray] = []
    if isinstance(content, str):
        texts.append(content)
    elif isinstance(content, list):
        for i, part in enumerate(content):
            where = f"user message part {i}"
            kind = part.get("type") if isinstance(part, dict) else None
            if kind == "text":
                if not isinstance(part.get("text"), str):
                    raise BadRequest(f"{where}: a text part needs a string 'text'")
                texts.append(part["text"])
            elif kind == "image_url":
                image_url = part.get("image_url")
                url = image_url.get("url") if isinstance(image_url, dict) else image_url
                if not isinstance(url, str):
                    raise BadRequest(f"{where}: an image_url part needs image_url.url, a data: URL")
                images.append(decode_data_uri(url, where))
            else:
                raise BadRequest(f"{where}: unsupported content part type {kind!r}; parts: text, image_url")
    else:
        raise BadRequest("the user message's content must be a string or a list of text and image_url parts")
    if not images:
        raise BadRequest("the user message has no image: a VQA request sends the question's camera image first")
    model = data.get("model")
    return VQARequest("\n".join(texts), tuple(images)), model if isinstance(model, str) else None


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"  # keep-alive: the openai client reuses its connections
    timeout = 120  # seconds a connection may sit idle between requests
    server: VQAServer

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass  # one line per request would drown the errors, which _log prints

    def _send_json(self, status: HTTPStatus, payload: dict[str, Any]) -> None:
        body = json.dumps(payload).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def _send_error(self, status: HTTPStatus, message: str) -> None:
        kind = "server_error" if status >= 500 else "invalid_request_error"
        self._send_json(status, {"error": {"message": message, "type": kind, "param": None, "code": None}})

    def _path(self) -> str:
        return self.path.split("?", 1)[0].rstrip("/") or "/"

    def do_GET(self) -> None:  # noqa: N802 - http.server's naming
        path = self._path()
        if path == "/healthz":
            body = b"OK\n"
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", "text/plain")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
        elif path == "/v1/models":
            name = self.server.model.name
            self._send_json(
                HTTPStatus.OK,
                {
                    "object": "list",
                    "data": [{"id": name, "object": "model", "created": self.server.started, "owned_by": "wallbench"}],
                },
            )
        else:
            self._send_error(HTTPStatus.NOT_FOUND, f"no such endpoint: GET {path} (GET /v1/models, GET /healthz)")

    def do_POST(self) -> None:  # noqa: N802 - http.server's naming
        path = self._path()
        try:
            length = int(self.headers.get("Content-Length", ""))
        except ValueError:
            length = -1
        if length < 0:
            self._send_error(HTTPStatus.LENGTH_REQUIRED, "the request needs a Content-Length (a byte count)")
            self.close_connection = True
            return
        if length > self.server.max_body_bytes:
            self._send_error(
                HTTPStatus.REQUEST_ENTITY_TOO_LARGE,
                f"the request body is {length} bytes, over this server's limit of {self.server.max_body_bytes}",
            )
            self.close_connection = True  # the body is left unread
            return
        body = self.rfile.read(length)
        if path != "/v1/chat/completions":
            self._send_error(HTTPStatus.NOT_FOUND, f"no such endpoint: POST {path} (POST /v1/chat/completions)")
            return
        try:
            request, _ = parse_chat_request(body)
        except BadRequest as exc:
            self._send_error(exc.status, str(exc))
            return
        model = self.server.model
        try:
            answer = model.answer(request)
            if not isinstance(answer, str):
                raise TypeError(f"answer() returned {type(answer).__name__}, not str")
        except Exception as exc:  # noqa: BLE001 - the client is told, the server goes on
            line = error_line(exc)
            _log(f"{self.client_address[0]}: model {model.name} raised {line}")
            self._send_error(HTTPStatus.INTERNAL_SERVER_ERROR, f"the model raised {line}")
            return
        prompt_words, answer_words = _words(request.prompt), _words(answer)
        self._send_json(
            HTTPStatus.OK,
            {
                "id": f"chatcmpl-{uuid.uuid4().hex}",
                "object": "chat.completion",
                "created": int(time.time()),
                "model": model.name,
                "choices": [
                    {
                        "index": 0,
                        "message": {"role": "assistant", "content": answer},
                        "finish_reason": "stop",
                        "logprobs": None,
                    }
                ],
                "usage": {
                    "prompt_tokens": prompt_words,
                    "completion_tokens": answer_words,
                    "total_tokens": prompt_words + answer_words,
                },
            },
        )


class VQAServer(ThreadingHTTPServer):
    """The endpoint of one model, bound and listening; :meth:`serve_forever` serves it (each
    request in its own thread, so the model must be thread-safe), :meth:`shutdown` stops that from
    another thread, :meth:`server_close` releases the socket. A context manager."""

    daemon_threads = True

    def __init__(self, model: VQAModel, host: str, port: int, max_body_bytes: int) -> None:
        self.model = model
        self.max_body_bytes = max_body_bytes
        self.started = int(time.time())
        super().__init__((host, port), _Handler)

    @property
    def port(self) -> int:
        """The port it listens on (the one the OS chose for ``port=0``)."""
        return int(self.server_address[1])

    @property
    def url(self) -> str:
        """The base URL an OpenAI client takes: ``http://HOST:PORT/v1``."""
        host = self.server_address[0]
        host = f"[{host}]" if ":" in str(host) else host
        return f"http://{host}:{self.port}/v1"


def serve_vqa(
    model: VQAModel, host: str = "127.0.0.1", port: int = 8000, *, max_body_bytes: int = DEFAULT_MAX_BODY_BYTES
) -> VQAServer:
    """A server for ``model`` on ``host``:``port`` (0: any free port; :attr:`VQAServer.port` says
    which), listening but not yet serving: call ``serve_forever()`` (in a thread to go on). Raises
    ConfigError for a bad option or a port that cannot be bound."""
    if not callable(getattr(model, "answer", None)) or not isinstance(getattr(model, "name", None), str):
        raise ConfigError(
            f"serve_vqa needs a VQA model (a str name and answer(request) -> str), got {type(model).__name__}"
        )
    if max_body_bytes < 1024:
        raise ConfigError(f"max_body_bytes must be at least 1024 bytes, got {max_body_bytes}")
    try:
        return VQAServer(model, host, port, max_body_bytes)
    except OSError as exc:
        raise ConfigError(f"cannot listen on {host}:{port} ({exc})") from None
