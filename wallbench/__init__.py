"""wallbench: a Gymnasium benchmark and evaluation harness for embodied vision-language-action policies.

``import wallbench`` registers one Gymnasium id per task card (``wallbench/<Task>-v<N>``) and, on
a Linux machine without a display (no ``DISPLAY`` nor ``WAYLAND_DISPLAY``) where ``MUJOCO_GL`` is
not set, sets ``MUJOCO_GL=egl`` so that MuJoCo renders offscreen. MuJoCo reads the variable when it
is imported: import wallbench first (or set ``MUJOCO_GL`` yourself, e.g. ``osmesa``).
"""

from __future__ import annotations

import os as _os
import sys as _sys

__version__ = "0.1.0"

if (
    _sys.platform.startswith("linux")
    and not _os.environ.get("MUJOCO_GL")
    and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY"))
):
    _os.environ["MUJOCO_GL"] = "egl"

from wallbench.registry import register_all as _register_all  # noqa: E402  (after MUJOCO_GL)

_register_all()
