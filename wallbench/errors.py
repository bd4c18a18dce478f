"""Exception hierarchy: one root type so callers can catch everything wallbench raises."""

from __future__ import annotations


class WallbenchError(Exception):
    """Root of every error raised by wallbench."""


class CardError(WallbenchError):
    """A task card is malformed. The message names the file, the key and what is allowed."""

    def __init__(self, path: str, key: str, problem: str) -> None:
        self.path = path
        self.key = key
        self.problem = problem
        super().__init__(f"{path}: [{key}] {problem}")

    def __reduce__(self):  # picklable, so it crosses process boundaries intact
        return (type(self), (self.path, self.key, self.problem))


class UnknownTaskError(WallbenchError, KeyError):
    """A task id that no card defines."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0])


class VariantError(WallbenchError, ValueError):
    """A split or OOD axis that the task does not define."""


class ActionError(WallbenchError, ValueError):
    """An action that does not fit the control mode's layout (shape, NaN/inf)."""


class ConfigError(WallbenchError, ValueError):
    """A bad environment argument (obs_mode, control_mode, camera name, render preset...)."""


class SetupError(WallbenchError, RuntimeError):
    """The harness could not set an episode up (the env cannot be created or reset, the renderer is
    broken, the policy cannot be constructed): no episode result, the run stops."""
