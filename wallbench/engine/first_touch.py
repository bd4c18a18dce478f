"""The fine-grained instruction-following measure of the paper's Table 3.

Of a card's ``[first_touch]`` candidates (the letter blocks, the objects on the table), which did
the robot touch first, and was it one the instruction asked for? A wrong pick is what a policy
that does not ground the instruction makes; this is recorded per episode, apart from progress.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from wallbench.engine.sim_view import SimView
from wallbench.engine.spec import FirstTouchSpec

if TYPE_CHECKING:
    from wallbench.engine.episode import Episode


@dataclass
class FirstTouch:
    """Watches the robot's contacts until it first touches one of the candidates."""

    spec: FirstTouchSpec
    category: str = ""
    touched: str | None = None
    """Entity (role) first touched, or None while none has been."""
    touched_object: str | None = None
    """The pool object that role is this episode."""
    step: int | None = None
    correct: bool | None = None
    """Whether it was an instructed one (None until something is touched)."""

    def bind(self, sim: SimView, episode: Episode) -> None:
        self.category = self.spec.category.format_map(episode.words)
        in_play = {h.name for h in sim.active}

        def members(name: str) -> tuple[str, ...]:
            return tuple(episode.groups.get(name, (name,)))

        names = [e for name in self.spec.candidates for e in members(name) if sim.entity(e).name in in_play]
        self._candidates = [(e, sim.entity(e).name) for e in dict.fromkeys(names)]
        # Body id -> candidate index (-1: none), so a step's contacts are read once, not per candidate.
        self._owner = np.full(sim.model.nbody, -1, dtype=np.int64)
        for i, e in enumerate(self._candidates):
            self._owner[sim.entity(e[0]).body_ids] = i
        self._instructed = {sim.entity(e).name for e in members(self.spec.instructed)}
        self._sim = sim
        self.touched, self.touched_object, self.step, self.correct = None, None, None, None

    def update(self, step: int) -> None:
        if self.touched is not None:
            return
        pairs = self._sim.contact_bodies()
        if not len(pairs):
            return
        robot = self._sim.robot_body_mask
        owner = self._owner
        hits = np.concatenate([owner[pairs[robot[pairs[:, 1]], 0]], owner[pairs[robot[pairs[:, 0]], 1]]])
        hits = hits[hits >= 0]
        if len(hits):  # several in one step: the lowest-listed candidate, as before
            entity, obj = self._candidates[int(hits.min())]
            self.touched, self.touched_object, self.step = entity, obj, step
            self.correct = obj in self._instructed

    def record(self) -> dict[str, Any]:
        return {
            "category": self.category,
            "touched": self.touched,
            "object": self.touched_object,
            "step": self.step,
            "correct": self.correct,
        }


def first_touch_accuracy(records: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per category: episodes, how many touched a candidate, and the share whose first touch was
    the instructed one (over all episodes: touching nothing is not following the instruction)."""
    out: dict[str, dict[str, float]] = {}
    for category in sorted({r["category"] for r in records}):
        rows = [r for r in records if r["category"] == category]
        out[category] = {
            "episodes": len(rows),
            "touched": sum(r["touched"] is not None for r in rows),
            "accuracy": float(np.mean([bool(r["correct"]) for r in rows])),
        }
    return out
