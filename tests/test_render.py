"""Camera observations: real offscreen renders, sizes, presets, and legible printed words."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wallbench.assets.textures import COLORS
from wallbench.env import WallbenchEnv


def project(env: WallbenchEnv, camera: str, point: np.ndarray) -> tuple[int, int]:
    """Pixel (row, col) of a world point in a camera image (MuJoCo cameras look along -z, y up)."""
    cid = env.camera_names[camera]
    d, m = env.sim.data, env.sim.model
    rel = d.cam_xmat[cid].reshape(3, 3).T @ (point - d.cam_xpos[cid])
    h, w = env.image_hw
    f = 0.5 * h / math.tan(math.radians(m.cam_fovy[cid]) / 2)
    return int(round(h / 2 - f * rel[1] / -rel[2])), int(round(w / 2 + f * rel[0] / -rel[2]))


def test_three_cameras_render_distinct_non_blank_images():
    env = WallbenchEnv("PickPlaceCup", obs_mode="rgb", image_size=(96, 128))
    obs, _ = env.reset(seed=0)
    images = obs["images"]
    assert set(images) == {"face_view", "left_wrist_view", "right_wrist_view"}
    for img in images.values():
        assert img.shape == (96, 128, 3) and img.dtype == np.uint8 and img.std() > 10
    views = list(images.values())
    assert not np.array_equal(views[0], views[1]) and not np.array_equal(views[1], views[2])
    env.close()


def test_quality_preset_differs_from_fast():
    fast = WallbenchEnv("PickPlaceCup", obs_mode="rgb", cameras=("face_view",), image_size=96)
    quality = WallbenchEnv(
        "PickPlaceCup", obs_mode="rgb", cameras=("face_view",), image_size=96, render_preset="quality"
    )
    a, info_a = fast.reset(seed=0)
    b, info_b = quality.reset(seed=0)
    assert info_a["render_preset"] == "fast" and info_b["render_preset"] == "quality"
    assert np.abs(a["images"]["face_view"].astype(int) - b["images"]["face_view"]).mean() > 1.0
    fast.close()
    quality.close()


def test_printed_colour_words_are_visible_at_224():
    env = WallbenchEnv("PlaceByColor", obs_mode="rgb", cameras=("face_view",), image_size=224)
    found = {"word": 0, "color": 0}
    for seed in range(12):
        obs, info = env.reset(seed=seed)
        condition = info["episode"]["details"]["condition"]
        img = obs["images"]["face_view"]
        for i in range(4):
            sheet = env.sim.entity(f"sheet_{i}")
            row, col = project(env, "face_view", env.sim.body_pos(sheet))
            patch = img[max(row - 10, 0) : row + 10, max(col - 18, 0) : col + 18].astype(int)
            if patch.size == 0:
                continue
            ink = np.all(patch < 90, axis=2).mean()  # dark print on white paper
            white = np.all(patch > 170, axis=2).mean()
            if condition == "word":
                assert ink > 0.04 and white > 0.2, (seed, i, ink, white)
            else:  # the sheet shows its colour (a material's colour is not overridden by the geom's)
                assert ink < 0.02 and white < 0.2, (seed, i, ink, white)
                colour = np.asarray(COLORS[info["episode"]["details"]["sheet_colors"][i]]) * 255
                centre = img[max(row - 3, 0) : row + 3, max(col - 3, 0) : col + 3].reshape(-1, 3).mean(axis=0)
                hue = (centre - centre.mean()) / (np.linalg.norm(centre - centre.mean()) + 1e-6)
                want = (colour - colour.mean()) / np.linalg.norm(colour - colour.mean())
                assert hue @ want > 0.8, (seed, i, centre, colour)
            found[condition] += 1
    assert found["word"] and found["color"]
    env.close()


@pytest.mark.parametrize("size", [64, (120, 160)])
def test_render_mode_rgb_array_tiles_the_cameras(size):
    env = WallbenchEnv("PlaceByColor", obs_mode="state", render_mode="rgb_array", image_size=size)
    env.reset(seed=0)
    frame = env.render()
    h = size if isinstance(size, int) else size[0]
    assert frame.shape[0] == h and frame.shape[2] == 3 and frame.std() > 10
    env.close()
