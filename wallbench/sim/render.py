"""Offscreen camera rendering with documented quality presets.

The preset changes what a policy sees, so it is part of every result record. Measured costs of
each visual feature on CPU rendering (Mesa llvmpipe) are in the README.

=========  ========  ===========  ======  =========  =====================================
preset     shadows   reflections  skybox  MSAA       intended for
=========  ========  ===========  ======  =========  =====================================
fast       off       off          off     none       CPU evaluation (default); round shapes
                                                   drawn with 16 slices instead of 28
quality    on (key)  on           on      4 samples  GPU rendering, videos
=========  ========  ===========  ======  =========  =====================================

Both presets light the scene alike. Without shadows MuJoCo shades every light in one pass, whose
summed light fixed-function OpenGL clamps to 1 before multiplying the texture; with shadows the
key light gets a pass (and a clamp) of its own. The scene's light budget (``scene.py``) keeps the
sum under 1 for ID light, so the lighting axis shows in ``fast`` about as much as in ``quality``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from wallbench.errors import ConfigError


@dataclass(frozen=True)
class RenderPreset:
    name: str
    shadows: bool
    reflections: bool
    skybox: bool
    offsamples: int
    shadowsize: int
    slices: int = 28
    """Tessellation of spheres, capsules and cylinders (MuJoCo's ``quality.numslices``; stacks are half)."""


PRESETS: dict[str, RenderPreset] = {
    "fast": RenderPreset("fast", shadows=False, reflections=False, skybox=False, offsamples=0, shadowsize=0, slices=16),
    "quality": RenderPreset("quality", shadows=True, reflections=True, skybox=True, offsamples=4, shadowsize=2048),
}


def get_preset(name: str) -> RenderPreset:
    if name not in PRESETS:
        raise ConfigError(f"unknown render preset {name!r}; presets: {', '.join(PRESETS)}")
    return PRESETS[name]


class CameraRig:
    """Renders a fixed list of cameras at one image size with one shared ``mujoco.Renderer``."""

    def __init__(
        self, model: mujoco.MjModel, camera_ids: dict[str, int], height: int, width: int, preset: RenderPreset
    ) -> None:
        model.vis.quality.offsamples = preset.offsamples
        model.vis.quality.numslices = preset.slices
        model.vis.quality.numstacks = max(4, preset.slices // 2)
        if preset.shadowsize:
            model.vis.quality.shadowsize = preset.shadowsize
        self.camera_ids = dict(camera_ids)
        self.preset = preset
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        except (mujoco.FatalError, ImportError, RuntimeError) as exc:
            raise ConfigError(
                f"offscreen rendering failed ({exc}). Set MUJOCO_GL=egl (Debian packages libegl1 libegl-mesa0 "
                "libgl1-mesa-dri) or MUJOCO_GL=osmesa (libosmesa6) before Python imports mujoco, or use "
                "obs_mode='state' without a render_mode."
            ) from exc
        flags = self.renderer.scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = preset.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = preset.reflections
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = preset.skybox
        self._option = mujoco.MjvOption()

    def render(self, data: mujoco.MjData, names: list[str] | None = None) -> dict[str, NDArray[np.uint8]]:
        out = {}
        for name in names or list(self.camera_ids):
            self.renderer.update_scene(data, camera=self.camera_ids[name], scene_option=self._option)
            out[name] = self.renderer.render()
        return out

    def close(self) -> None:
        self.renderer.close()


def tile(images: list[NDArray[np.uint8]]) -> NDArray[np.uint8]:
    """First image large on the left, the others stacked on its right at half size."""
    if len(images) == 1:
        return images[0]
    main = images[0]
    h, w = main.shape[:2]
    side_h = h // 2
    column = []
    for img in images[1:3]:
        step_y = max(1, img.shape[0] // side_h)
        step_x = max(1, img.shape[1] // (w // 2))
        column.append(img[::step_y, ::step_x][:side_h, : w // 2])
    right = np.concatenate(column, axis=0)
    if right.shape[0] < h:
        right = np.concatenate([right, np.zeros((h - right.shape[0], right.shape[1], 3), np.uint8)], axis=0)
    return np.concatenate([main, right], axis=1)
