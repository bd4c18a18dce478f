"""Policies for the evaluation tests, loaded by the runner from this file's path (the in-process
adapter), in worker processes. They hold still (``ee_delta`` zeros) unless told to misbehave."""

from __future__ import annotations

import os
import time

import numpy as np

from wallbench.evaluation.reference import ExpertPolicy

REPLAY_ENV = "WALLBENCH_TEST_REPLAY"
"""Environment variable naming the ``.npy`` of actions :class:`ReplayEchoingOracle` replays."""


class Still:
    control_mode = "ee_delta"
    obs_mode = "state"

    def reset(self, episode_info):
        self.dim = episode_info["action_dim"]
        self.instruction = episode_info["instruction"]

    def act(self, observation):
        assert observation["instruction"] == self.instruction
        return np.zeros(self.dim)


class Chunked(Still):
    """Returns 4-step chunks and says which subtask it is on (the 'self' paradigm)."""

    calls = 0

    def act(self, observation):
        super().act(observation)  # the observation (instruction included) reached the policy
        assert observation["proprio_ee"].shape == (20,)
        self.calls += 1
        self.subtask = f"chunk {self.calls}"
        return np.zeros((4, self.dim))


class ExpectsOpenpiKeys(Still):
    """Served behind ``?map=instruction:prompt,proprio_ee:observation/state``: gets exactly those keys."""

    def act(self, observation):
        assert set(observation) == {"prompt", "observation/state"}, sorted(observation)
        assert observation["prompt"] == self.instruction and np.shape(observation["observation/state"]) == (20,)
        return np.zeros(self.dim)


class Faulty(Still):
    """Misbehaves by episode seed: seed % 4 == 1 raises, 2 returns NaN, 3 a wrong shape; 0 is fine.
    (Kept apart from hanging, which needs its own short deadline.)"""

    def reset(self, episode_info):
        super().reset(episode_info)
        self.mode = episode_info["seed"] % 4
        self.steps = 0

    def act(self, observation):
        self.steps += 1
        if self.steps < 5 or self.mode == 0:
            return np.zeros(self.dim)
        if self.mode == 1:
            raise RuntimeError("policy blew up")
        if self.mode == 2:
            return np.full(self.dim, np.nan)
        return np.zeros(self.dim + 1)


class HangsOnOddSeeds(Still):
    def reset(self, episode_info):
        super().reset(episode_info)
        self.hang = episode_info["seed"] % 2 == 1

    def act(self, observation):
        if self.hang:
            time.sleep(120)
        return np.zeros(self.dim)


class HoldsTheGIL(Still):
    """On odd seeds, the third act() sleeps 120 s inside C with the GIL held (``ctypes.PyDLL``
    calls keep it): a hang no Python-level timer or thread of the worker can interrupt."""

    def reset(self, episode_info):
        super().reset(episode_info)
        self.hold = episode_info["seed"] % 2 == 1
        self.calls = 0

    def act(self, observation):
        self.calls += 1
        if self.hold and self.calls == 3:
            import ctypes

            ctypes.PyDLL(None).sleep(120)
        return np.zeros(self.dim)


class RaisesAtOnce(Still):
    def act(self, observation):
        raise RuntimeError("no weights loaded")


class NotAPolicy:
    def act(self, observation):
        return None


class DiesOnStep10(Still):
    """Served: the server process exits in the middle of the first episode (a dropped server)."""

    steps = 0

    def act(self, observation):
        self.steps += 1
        if self.steps == 10:
            import os

            os._exit(3)
        return np.zeros(self.dim)


class EchoesOracleSubtask(Still):
    """Under the oracle paradigm each observation carries the current subtask; this policy says it back."""

    def act(self, observation):
        self.subtask = observation["subtask"]
        return np.zeros(self.dim)


class ReplayEchoingOracle:
    """Replays actions the test recorded from the scripted expert on the same seed (so it moves
    through the stages without seeing the simulator: the runner gives user policies no env), and
    says back the oracle subtask it is given."""

    control_mode = "ee_pose"
    obs_mode = "state"
    subtask = ""

    def reset(self, episode_info):
        self.actions = np.load(os.environ[REPLAY_ENV])
        self.t = 0

    def act(self, observation):
        self.subtask = observation["subtask"]
        action = self.actions[min(self.t, len(self.actions) - 1)]
        self.t += 1
        return action[None]


class TalksTooMuch(Still):
    """Says a 100 kB subtask at every step."""

    subtask = "tidy " * 20_000


class SeesPrivileged(Still):
    """Asks for object poses, and checks it gets them."""

    obs_mode = "state+privileged"

    def act(self, observation):
        assert observation["privileged"].ndim == 1 and len(observation["privileged"]) % 7 == 0
        return super().act(observation)


class MyVisionPolicy(ExpertPolicy):
    """The scripted expert under another name, asking for the simulator through ``bind_env``: a
    user policy, so it never gets it."""

    obs_mode = "rgb"

    def bind_env(self, env):
        raise AssertionError("bind_env was called on a user policy")


class EchoesSubtaskSeeing(EchoesOracleSubtask):
    """The same, with camera images in its observations."""

    obs_mode = "rgb"


class SeesImages(Still):
    """Holds still, looking at the camera images (so a broken renderer stops its run)."""

    obs_mode = "rgb"

    def act(self, observation):
        assert observation["images"]
        return super().act(observation)


class CountsResets(Still):
    """Appends ``<seed>`` to the file named by ``$WALLBENCH_TEST_RESET_LOG`` at every reset (one
    ``write`` of one line on an ``O_APPEND`` file: lines of concurrent processes do not mix)."""

    def reset(self, episode_info):
        super().reset(episode_info)
        fd = os.open(os.environ["WALLBENCH_TEST_RESET_LOG"], os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        try:
            os.write(fd, f"{episode_info['seed']}\n".encode())
        finally:
            os.close(fd)


class NeedsAnArgument(Still):
    """Cannot be constructed with no arguments."""

    def __init__(self, checkpoint):
        self.checkpoint = checkpoint


class KilledOnce(Still):
    """Its worker is killed from outside (SIGKILL, as the OOM killer does) in the first episode it
    plays on odd seeds; the marker file ``$WALLBENCH_TEST_MARKER`` remembers that it happened."""

    def reset(self, episode_info):
        super().reset(episode_info)
        marker = os.environ["WALLBENCH_TEST_MARKER"]
        if episode_info["seed"] % 2 == 1 and not os.path.exists(marker):
            open(marker, "w").close()
            os.kill(os.getpid(), 9)


class AlwaysKilled(Still):
    """Its worker is killed from outside on every try of odd seeds."""

    def reset(self, episode_info):
        super().reset(episode_info)
        if episode_info["seed"] % 2 == 1:
            os.kill(os.getpid(), 9)


class Sleeps(Still):
    """Each act() sleeps 0.5 s (an evaluation that is still running when its parent is killed)."""

    def act(self, observation):
        time.sleep(0.5)
        return super().act(observation)


class HoldsItsFirstPose:
    """ee_pose targets: the hands' measured pose at reset, every step (holding still in ee_pose)."""

    control_mode = "ee_pose"
    obs_mode = "state"

    def reset(self, episode_info):
        self.target = None

    def act(self, observation):
        if self.target is None:
            self.target = np.asarray(observation["proprio_ee"], np.float32).copy()
        return self.target[None]
