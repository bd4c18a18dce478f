"""A subtask planner behind an OpenAI-compatible chat endpoint: the paper's GPT4-Subtask
paradigm (``wallbench eval --instructions llm --planner-url URL --planner-model NAME``).

Every ``plan_every`` steps (and at the start) the planner sends the task instruction, the
subtasks it gave so far and, when the observation has images, the head camera frame (as a
``data:image/png;base64`` URL, the OpenAI vision message format) to ``POST {url}/chat/completions``
and takes the first line of the reply as the current subtask, given to the policy as
``observation["subtask"]``. The API key, if any, comes from ``OPENAI_API_KEY``. A planner that
fails (HTTP error, timeout, empty reply) fails the episode with the reason.
"""

from __future__ import annotations

import base64
import io
import json
import os
import time
import urllib.request
from collections.abc import Mapping
from typing import Any

import numpy as np

SYSTEM = (
    "You plan a robot's next step. Given the task instruction, the subtasks already given and the "
    "robot's head camera image, answer with the single next subtask, one short imperative sentence, "
    "in the style 'Place the letter F on the wooden board'. Answer with the subtask only."
)


class PlannerError(RuntimeError):
    pass


class ChatPlanner:
    def __init__(self, url: str, model: str, timeout_s: float = 30.0) -> None:
        self.url = url.rstrip("/") + "/chat/completions"
        self.model = model
        self.timeout_s = timeout_s
        self.given: list[str] = []
        self.latencies: list[float] = []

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
        key = os.environ.get("OPENAI_API_KEY")
        if key:
            headers["Authorization"] = f"Bearer {key}"
        request = urllib.request.Request(self.url, data=json.dumps(body).encode(), headers=headers, method="POST")
        start = time.perf_counter()
        try:
            with urllib.request.urlopen(request, timeout=self.timeout_s) as reply:
                answer = json.loads(reply.read())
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
