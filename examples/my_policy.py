"""A policy of your own, the smallest that does something: it holds the end effectors where they
are, in the ``ee_pose`` control mode (wallbench's default), and says what it is doing.

    wallbench eval --policy examples/my_policy.py:HoldPose --tasks PickPlaceCup --episodes 3
    wallbench serve-policy examples/my_policy.py:HoldPose --port 8000
    wallbench eval --policy ws://127.0.0.1:8000 --tasks PickPlaceCup --episodes 3
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


class HoldPose:
    control_mode = "ee_pose"
    """Actions are the 20-number WALL-OSS end-effector layout (positions in m, rotations, grippers)."""
    obs_mode = "state"
    """Proprioception and the instruction, no images (so nothing is rendered for it)."""

    def reset(self, episode_info: Mapping[str, Any]) -> None:
        self.instruction = episode_info["instruction"]
        self.subtask = "hold still"

    def act(self, observation: Mapping[str, Any]) -> np.ndarray:
        """One action: the measured end-effector pose, i.e. stay put (a chunk of shape (H, 20) works too)."""
        return np.asarray(observation["proprio_ee"], dtype=np.float64)
