"""A subtask planner behind an OpenAI-compatible chat endpoint: the paper's GPT4-Subtask
paradigm (``wallbench eval --instructions llm --planner-url URL --planner-model NAME``).

Every ``plan_every`` steps (and at the start) the planner sends the task instruction, the
subtasks it gave so far and, when the observation has images, the head camera frame (as a
``data:image/png;base64`` URL, the OpenAI vision message format) to ``POST {url}/chat/completions``
and takes the first line of the reply as the current subtask, given to the policy as
``observation["subtask"]``. The API key, if any, comes from ``OPENAI_API_KEY``; it is sent as
``Authorization: Bearer KEY`` to the planner URL's origin (scheme, host and port) only: a redirect
to another origin is followed without it. Redirects follow urllib's rules, except that a 307 or 308
answer to the POST re-sends the POST (body included) to the new address, as HTTP says. A planner
that fails (HTTP error, timeout, empty reply) fails the episode with the reason.
"""

from __future__ import annotations

import base64
import io
import json
import os
import time
import urllib.error
import urllib.request
from collections.abc import Mapping
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from wallbench.errors import WallbenchError

SYSTEM = (
    "You plan a robot's next step. Given the task instruction, the subtasks already given and the "
    "robot's head camera image, answer with the single next subtask, one short imperative sentence, "
    "in the style 'Place the letter F on the wooden board'. Answer with the subtask only."
)


class PlannerError(WallbenchError, RuntimeError):
    pass


_DEFAULT_PORTS = {"http": 80, "https": 443}


def _origin(url: str) -> tuple[str, str, int | None]:
    """(scheme, host, port) of ``url``, with the scheme's default port filled in."""
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    return scheme, (parts.hostname or "").lower(), parts.port or _DEFAULT_PORTS.get(scheme)


class _KeyStaysHome(urllib.request.HTTPRedirectHandler):
    """Follows redirects, carrying the ``Authorization`` header (held as an unredirected header,
    which urllib never copies) only to a new address on the same origin as the one redirecting."""

    def redirect_request(self, req, fp, code, msg, headers, newurl):
        if code in (307, 308) and req.get_method() == "POST":  # urllib refuses these; HTTP says re-send
            new = urllib.request.Request(
                newurl.replace(" ", "%20"),
                data=req.data,
                headers=dict(req.headers),
                origin_req_host=req.origin_req_host,
                unverifiable=True,
                method="POST",
            )
        else:
            new = super().redirect_request(req, fp, code, msg, headers, newurl)
        key = req.unredirected_hdrs.get("Authorization")
        if new is not None and key is not None and _origin(new.full_url) == _origin(req.full_url):
            new.add_unredirected_header("Authorization", key)
        return new

    http_error_308 = urllib.request.HTTPRedirectHandler.http_error_302  # Python 3.10 has no 308 handler


class ChatPlanner:
    def __init__(self, url: str, model: str, timeout_s: float = 30.0) -> None:
        self.url = url.rstrip("/") + "/chat/completions"
        self.model = model
        self.timeout_s = timeout_s
        self.given: list[str] = []
        self.latencies: list[float] = []
        self._opener = urllib.request.build_opener(_KeyStaysHome())

    def reset(self) -> None:
        self.given = []

    def plan(self, instruction: str, observation: Mapping[str, Any]) -> str:
        content: list[dict[str, Any]] = [
            {
                "type": "text",
                "text": f"Task instruction: {instruction}\nSubtasks so far: {json.dumps(self.given)}\nNext subtask?",
            }
        ]
        image = (observation.get("images") or {}).get("face_view")
        if image is not None:
            content.append({"type": "image_url", "image_url": {"url": _png_data_url(np.asarray(image))}})
        body = {
            "model": self.model,
            "messages": [{"role": "system", "content": SYSTEM}, {"role": "user", "content": content}],
            "temperature": 0,
        }
        headers = {"Content-Type": "application/json"}
        request = urllib.request.Request(self.url, data=json.dumps(body).encode(), headers=headers, method="POST")
        key = os.environ.get("OPENAI_API_KEY")
        if key:  # unredirected: urllib does not copy it onto a redirect; _KeyStaysHome decides
            request.add_unredirected_header("Authorization", f"Bearer {key}")
        start = time.perf_counter()
        try:
            with self._opener.open(request, timeout=self.timeout_s) as reply:
                answer = json.loads(reply.read())
        except urllib.error.HTTPError as exc:
            moved = exc.url and _origin(exc.url) != _origin(self.url)
            where = f" (redirected to {exc.url}, which is not sent the API key)" if moved and key else ""
            raise PlannerError(f"planner at {self.url} failed: {exc}{where}") from None
        except (OSError, ValueError) as exc:
            raise PlannerError(f"planner at {self.url} failed: {exc}") from None
        self.latencies.append(time.perf_counter() - start)
        try:
            text = str(answer["choices"][0]["message"]["content"]).strip().splitlines()[0].strip()
        except (KeyError, IndexError, TypeError):
            raise PlannerError(f"planner at {self.url} gave no message: {str(answer)[:200]}") from None
        if not text:
            raise PlannerError(f"planner at {self.url} gave an empty subtask")
        if not self.given or self.given[-1] != text:
            self.given.append(text)
        return text


def _png_data_url(image: np.ndarray) -> str:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(image.astype(np.uint8)).save(buf, format="PNG")
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()
