"""Gymnasium registration, derived from the task cards: one id per card, ``wallbench/<Task>-v<version>``.

Splits and OOD axes are arguments, not ids: ``gym.make("wallbench/PickPlaceCup-v2", split="ood")``.

A broken card on the search path does not stop the others from registering: a card that does not
parse or is not UTF-8, whose ``[task]`` id, version or step limit is invalid, or (for the cards of
``$WALLBENCH_TASK_PATH``, which registration loads in full; the shipped ones are tested) that fails
to load, is skipped with a warning naming the file and the error. It is left out of
:func:`task_table`; if its task id and version can be told, that id is registered all the same, so
``gym.make`` of it (and ``load_task``) raises the card's ``CardError`` rather than "not found".
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym

from wallbench.engine.spec import CardEntry, card_index, load_task, shipped_card_dir
from wallbench.errors import CardError

ENTRY_POINT = "wallbench.env:WallbenchEnv"


def task_table() -> list[dict[str, Any]]:
    """One row per task: id, gym id, paper task, step limit, zero-shot flag, card path."""
    chosen, broken = card_index()
    return _rows(_working(chosen, broken)[0])


def _working(chosen: dict[str, CardEntry], broken: list[CardEntry]) -> tuple[dict[str, CardEntry], list]:
    """The cards that register, and (card, error text) for those that do not."""
    problems: list[tuple[CardEntry, str]] = [(entry, str(entry.error)) for entry in broken]
    shipped = shipped_card_dir()
    working = {}
    for task_id, entry in chosen.items():
        if entry.header is None:
            continue
        if entry.path.parent.resolve() != shipped:
            try:
                load_task(entry.path)
            except Exception as exc:  # a user's card or hooks module: whatever it raises, only it fails
                problems.append((entry, str(exc) if isinstance(exc, CardError) else f"{entry.path}: {exc!r}"))
                continue
        working[task_id] = entry
    return working, problems


def _rows(chosen: dict[str, CardEntry]) -> list[dict[str, Any]]:
    rows = []
    for header in (entry.header for entry in chosen.values() if entry.header is not None):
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
    """Register every card on the search path (idempotent). Returns the gym ids of the cards that
    read; broken cards are skipped with a warning (see the module's docstring)."""
    chosen, broken = card_index()
    working, problems = _working(chosen, broken)
    ids = []
    for row in _rows(working):
        if row["gym_id"] not in gym.registry:
            gym.register(
                id=row["gym_id"],
                entry_point=ENTRY_POINT,
                kwargs={"task": row["task"]},
                max_episode_steps=row["max_episode_steps"],
            )
        ids.append(row["gym_id"])
    for entry, error in problems:
        warnings.warn(f"wallbench: skipped a broken task card: {error}", stacklevel=2)
        defines = entry.task_id is not None and chosen.get(entry.task_id) is entry
        if defines and entry.gym_id is not None and entry.gym_id not in gym.registry:
            # Not a working task, but its id fails with the card's error rather than "not found".
            gym.register(id=entry.gym_id, entry_point=ENTRY_POINT, kwargs={"task": entry.task_id})
    return ids
