"""Stage-wise progress rubrics.

A stage counts when all its conditions have held for ``hold_steps`` consecutive control steps
(guarding against physics-glitch credit); reached stages latch and record the step at which
they were reached. A stage already true at reset is *not applicable* unless its card says
``credit_initial = true``: nothing was done to earn it. Nor is a stage whose conditions name a
group that is empty this episode (a word's sixth letter, when the word has four). A stage with
``after`` can only be reached once those stages have been (reached, or not applicable).

    progress = sum(weight of reached applicable stages) / sum(weight of applicable stages)
    success  = every applicable stage reached, and every ``hold_at_end`` stage true now
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from wallbench.engine.predicates import PREDICATES, Check
from wallbench.engine.sim_view import SimView
from wallbench.engine.spec import StageSpec


@dataclass
class StageState:
    name: str
    weight: float
    applicable: bool = True
    reached: bool = False
    reached_step: int | None = None
    holds: bool = False
    streak: int = 0

    def record(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "weight": self.weight,
            "applicable": self.applicable,
            "reached": self.reached,
            "reached_step": self.reached_step,
            "holds": self.holds,
        }


class Rubric:
    def __init__(self, stages: tuple[StageSpec, ...]) -> None:
        self.specs = stages
        self.states = [StageState(s.name, s.weight) for s in stages]
        self._unique_checks: list[Check] = []
        self._rows: list = []
        index = {s.name: i for i, s in enumerate(stages)}
        self._after = [tuple(index[n] for n in spec.after) for spec in stages]
        """Per stage, the indices of the stages it waits for."""
        self._final_subtask = ""

    def bind(self, sim: SimView) -> None:
        """Resolve every condition against this episode's bindings and evaluate the initial state.

        Identical conditions in several stages (``upright(cup)``, say) share one check, evaluated
        at most once per step.
        """
        unique: dict[tuple, int] = {}
        self._unique_checks: list[Check] = []
        self._stage_conditions: list[tuple[tuple[int, bool], ...]] = []
        void = [self._names_empty_group(spec, sim) for spec in self.specs]
        for spec, skip in zip(self.specs, void):
            refs = []
            for c in spec.conditions if not skip else ():
                key = (c.predicate, tuple(sorted((k, str(v)) for k, v in c.args.items())))
                if key not in unique:
                    unique[key] = len(self._unique_checks)
                    self._unique_checks.append(PREDICATES[c.predicate].bind(sim, c.args))
                refs.append((unique[key], c.negate))
            self._stage_conditions.append(tuple(refs))
        self.states = [StageState(s.name, s.weight) for s in self.specs]
        self._rows = list(zip(self.specs, self.states, self._stage_conditions, self._after, void))
        values = [check() for check in self._unique_checks]
        for spec, state, refs, _, skip in self._rows:
            state.holds = not skip and all(values[i] != negate for i, negate in refs)
            state.applicable = not skip and (spec.credit_initial or not state.holds)
        self._total = sum(s.weight for s in self.states if s.applicable)
        applicable = [spec for spec, state in zip(self.specs, self.states) if state.applicable]
        self._final_subtask = (applicable or list(self.specs))[-1].subtask
        """The subtask shown once every applicable stage is reached."""
        self._reached = 0.0
        self._refresh_success()

    def update(self, step: int) -> None:
        """Evaluate every stage on the current state (once per control step)."""
        checks = self._unique_checks
        values: list[bool | None] = [None] * len(checks)
        states = self.states
        for spec, state, refs, after, void in self._rows:
            if void:  # names an empty group: never applies
                continue
            holds = True
            for i, negate in refs:
                value = values[i]
                if value is None:
                    value = values[i] = checks[i]()
                if value == negate:
                    holds = False
                    break
            state.holds = holds
            state.streak = state.streak + 1 if holds else 0
            if (
                state.applicable
                and not state.reached
                and state.streak >= spec.hold_steps
                and all(states[k].reached or not states[k].applicable for k in after)
            ):
                state.reached = True
                state.reached_step = step
                self._reached += state.weight
        self._refresh_success()

    @staticmethod
    def _names_empty_group(spec: StageSpec, sim: SimView) -> bool:
        return any(
            isinstance(name, str) and name in sim.groups and not sim.groups[name]
            for c in spec.conditions
            for value in c.args.values()
            for name in (value if isinstance(value, tuple) else (value,))
        )

    def _refresh_success(self) -> None:
        self._success = all(s.reached for s in self.states if s.applicable) and all(
            state.holds for spec, state, _, _, void in self._rows if spec.hold_at_end and not void
        )

    @property
    def progress(self) -> float:
        """Reached weight over applicable weight (1 if nothing is applicable)."""
        return 1.0 if self._total == 0 else self._reached / self._total

    @property
    def success(self) -> bool:
        return self._success

    def current_subtask(self, words: Mapping[str, str] | None = None) -> str:
        """The oracle subtask: the first applicable stage not yet reached (or the last applicable one's),
        with ``{placeholders}`` filled from ``words``."""
        text = self._final_subtask
        for spec, state in zip(self.specs, self.states):
            if state.applicable and not state.reached:
                text = spec.subtask
                break
        return text.format_map(words or {})

    def records(self) -> list[dict[str, Any]]:
        return [s.record() for s in self.states]
