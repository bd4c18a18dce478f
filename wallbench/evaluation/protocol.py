"""The policy protocol: what the runner needs from any policy, and how it checks what it gets.

A policy is any object with

* ``reset(episode_info)`` — a new episode begins; ``episode_info`` holds ``task``, ``split``,
  ``seed``, ``instruction``, ``control_mode``, ``action_dim``, ``obs_mode`` and ``max_steps``;
* ``act(observation) -> action chunk`` — an array of shape ``(H, action_dim)``, ``H >= 1`` (a
  single action of shape ``(action_dim,)`` is taken as ``H = 1``), in the env's control mode.

The runner executes up to ``replan`` actions of each chunk, then asks again. Optional attributes:
``control_mode`` / ``obs_mode`` (what the policy wants, if it cares) and ``subtask`` (a policy that
plans its own subtasks exposes the current one; the runner records it, up to
:data:`MAX_SUBTASK_CHARS` characters).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from wallbench.errors import WallbenchError


@runtime_checkable
class Policy(Protocol):
    def reset(self, episode_info: Mapping[str, Any]) -> None: ...

    def act(self, observation: Mapping[str, Any]) -> np.ndarray: ...


class PolicyFault(WallbenchError):
    """The policy misbehaved; the episode is recorded as failed with ``reason``, the run goes on."""

    def __init__(self, kind: str, detail: str) -> None:
        super().__init__(f"{kind}: {detail}")
        self.kind = kind
        self.detail = detail
        self.reason = f"{kind}: {detail}"

    def __reduce__(self):  # picklable, so it crosses process boundaries intact
        return (type(self), (self.kind, self.detail))


MAX_CHUNK = 1024
"""Longest action chunk (steps) a policy may return: far beyond any episode's replanning horizon."""
MAX_SUBTASK_CHARS = 4096
"""A policy's own subtask text is kept up to this many characters (longer is cut and flagged)."""


def check_chunk(chunk: Any, action_dim: int) -> np.ndarray:
    """The chunk as a float64 ``(H, action_dim)`` array, or a :class:`PolicyFault` saying what is
    wrong. Only real numbers count: booleans, complex numbers, strings and other objects are
    refused rather than converted, and so is a chunk longer than :data:`MAX_CHUNK` steps."""
    try:
        raw = np.asarray(chunk)
    except (TypeError, ValueError) as exc:
        raise PolicyFault("bad_action", f"act() returned {type(chunk).__name__}, not numbers ({exc})") from None
    if raw.dtype.kind not in "iuf":
        what = {"b": "booleans", "c": "complex numbers", "U": "text", "S": "bytes"}.get(raw.dtype.kind, "objects")
        raise PolicyFault("bad_action", f"act() returned {what} ({raw.dtype}); actions are real numbers")
    arr = raw.astype(np.float64, copy=False)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != action_dim:
        raise PolicyFault(
            "bad_shape",
            f"act() returned shape {np.shape(chunk)}; expected (H, {action_dim}) with H >= 1, or ({action_dim},)",
        )
    if arr.shape[0] > MAX_CHUNK:
        raise PolicyFault("bad_shape", f"act() returned a chunk of {arr.shape[0]} steps; at most {MAX_CHUNK}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise PolicyFault("non_finite", f"act() returned {arr[tuple(bad)]} at chunk step {bad[0]}, index {bad[1]}")
    return arr
