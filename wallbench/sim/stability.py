"""Physics instabilities: what ends an episode as a ``physics`` failure instead of letting it go on.

MuJoCo meets a diverging state (an object pinched against a wall reaching tens of m/s, a NaN)
by raising a warning and, for bad accelerations, *resetting the whole simulation* to the
model's default state: objects jump out of the scene, the robot returns to its default pose,
and without a check the episode would carry on as if nothing happened. :class:`StabilityMonitor`
watches, after every control step,

* MuJoCo's warning counters that mean the state is no longer trustworthy (``BADQACC``,
  ``BADQVEL``, ``BADQPOS``: the simulation was reset or is about to be; ``CONTACTFULL``,
  ``CNSTRFULL``: contacts or constraints were dropped), and
* contacts deeper than :data:`MAX_PENETRATION_M` held for :data:`MAX_PENETRATION_STEPS` control
  steps in a row (a basket sunk into the floor: the solver is not resolving it).

Either ends the episode; the environment reports the reason as ``info["physics_failure"]``
(a string starting ``physics:``), and the runner records it as its own failure kind.
"""

from __future__ import annotations

import mujoco
import numpy as np

MAX_PENETRATION_M = 0.03
"""Contacts deeper than this (m) are a failure of the contact solver, not a firm push."""
MAX_PENETRATION_STEPS = 5
"""Control steps in a row a too-deep contact may last (one-step spikes happen on impacts)."""

WATCHED_WARNINGS: dict[str, str] = {
    "mjWARN_BADQACC": "bad acceleration (MuJoCo reset the simulation)",
    "mjWARN_BADQVEL": "bad velocity",
    "mjWARN_BADQPOS": "bad position",
    "mjWARN_CONTACTFULL": "too many contacts (some were dropped)",
    "mjWARN_CNSTRFULL": "too many constraints (some were dropped)",
}


class StabilityMonitor:
    """Bound to one model and data; :meth:`reset` at episode start, :meth:`check` after each step."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self._warnings = [(int(getattr(mujoco.mjtWarning, name)), text) for name, text in WATCHED_WARNINGS.items()]
        self._index = np.array([i for i, _ in self._warnings], dtype=np.intp)
        self._counts = np.zeros(len(self._warnings), dtype=np.int64)
        self._deep_steps = 0

    def reset(self) -> None:
        self._counts = self._read_counts()
        self._deep_steps = 0

    def _read_counts(self) -> np.ndarray:
        return self.data.warning.number[self._index]

    def check(self, step: int) -> str | None:
        """The reason the state can no longer be trusted, or None."""
        counts = self._read_counts()
        if np.any(counts > self._counts):
            raised = [text for (_, text), was, now in zip(self._warnings, self._counts, counts) if now > was]
            self._counts = counts
            return f"physics: MuJoCo warned of {'; '.join(raised)} at step {step}"
        ncon = self.data.ncon
        if ncon:
            dist = self.data.contact.dist[:ncon]
            worst = int(np.argmin(dist))
            if dist[worst] < -MAX_PENETRATION_M:
                self._deep_steps += 1
                if self._deep_steps >= MAX_PENETRATION_STEPS:
                    return (
                        f"physics: a contact {-dist[worst] * 100:.1f} cm deep ({self._contact_names(worst)}) "
                        f"for {self._deep_steps} steps, at step {step}"
                    )
                return None
        self._deep_steps = 0
        return None

    def _contact_names(self, i: int) -> str:
        names = []
        for geom in self.data.contact.geom[i]:
            body = self.model.geom_bodyid[geom]
            names.append(mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body {body}")
        return " and ".join(names)
