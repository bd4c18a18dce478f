"""Gymnasium registration, derived from the task cards: one id per card, ``wallbench/<Task>-v<version>``.

Splits and OOD axes are arguments, not ids: ``gym.make("wallbench/PickPlaceCup-v1", split="ood")``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from wallbench.engine.spec import card_headers

ENTRY_POINT = "wallbench.env:WallbenchEnv"


def task_table() -> list[dict[str, Any]]:
    """One row per task: id, gym id, paper task, step limit, zero-shot flag, card path."""
    rows = []
    for header in card_headers():
        rows.append(
            {
                "task": header["id"],
                "gym_id": f"wallbench/{header['id']}-v{header['version']}",
                "paper_task": header.get("paper_task", ""),
                "max_episode_steps": header["max_episode_steps"],
                "zero_shot": bool(header.get("zero_shot", False)),
                "summary": header.get("summary", ""),
                "path": header["path"],
            }
        )
    return sorted(rows, key=lambda r: r["task"])


def register_all() -> list[str]:
    """Register every card on the search path (idempotent). Returns the gym ids."""
    ids = []
    for row in task_table():
        if row["gym_id"] not in gym.registry:
            gym.register(
                id=row["gym_id"],
                entry_point=ENTRY_POINT,
                kwargs={"task": row["task"]},
                max_episode_steps=row["max_episode_steps"],
            )
        ids.append(row["gym_id"])
    return ids
