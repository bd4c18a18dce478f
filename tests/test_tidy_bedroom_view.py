"""TidyBedroom (card v2): the head camera shows the bed and the basket, not the robot; the
episode sampler never fails.

The robot's share of the head image is measured as the benchmark renders it (``face_view``, the
default 224 px, the rig's default scene options), by MuJoCo segmentation: each pixel's geom,
its body, and whether that body is the robot's (``Simulation.robot_body_mask``)."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest
from gymnasium.utils import seeding

from wallbench.engine.variant import Variant
from wallbench.env import WallbenchEnv
from wallbench.evaluation.rollout import run_episode
from wallbench.seeding import episode_seed
from wallbench.tasks import SampleContext
from wallbench.tasks import tidy_bedroom as tb

TASK = "TidyBedroom"
EVERY = 10
"""Steps between measured frames (and the reset frame): ~120 frames an episode."""
ROBOT_MEAN_MAX = 0.15
ROBOT_PEAK_MAX = 0.30
"""The robot's share of the head image over an expert episode's frames: the mean and the largest.
v1 (head tilted 0.95 rad: the chest filled the image's bottom) measured, on these seeds (the
first of each split), a mean of 27 % ID / 38 % OOD and peaks of 35 % / 50 % (over the first
eight seeds of each split: means 27-30 % / 17-38 %, peaks to 44 % / 50 %). v2's pose measures
3.5 % / 7 % with peaks of 10 % / 18 % (the working arm reaching in front of the camera); over
the first eight seeds of each split, means of at most 7 % and peaks of at most 19 %. The bounds
leave room for other seeds and small changes of the expert's motions, and fail at once if the
chest comes back into view."""
BED_MIN = 0.15
"""The bed's smallest share of any measured frame (v2 measures 21 % or more): it stays in view."""
BASKET_SEEN = 0.05
"""The basket's largest share over the episode (v2 measures 15-17 %, while a garment drops in):
the camera sees where the garments go."""
GARMENTS_AT_RESET = 0.01
"""The garments' share of the reset frame (v2 measures 3-5 %): some lie in view from the start."""


def _segments(env: WallbenchEnv, renderer: mujoco.Renderer) -> np.ndarray:
    """Per pixel of the head image, the body id (-1 where no geom is drawn)."""
    sim = env.sim
    renderer.update_scene(sim.data, camera=sim.layout.head_camera_id, scene_option=mujoco.MjvOption())
    seg = renderer.render()
    ids, types = seg[..., 0], seg[..., 1]
    geom = (types == int(mujoco.mjtObj.mjOBJ_GEOM)) & (ids >= 0)
    return np.where(geom, sim.model.geom_bodyid[np.clip(ids, 0, None)], -1)


def _shares(env: WallbenchEnv, bodies: np.ndarray) -> dict[str, float]:
    sim = env.sim
    robot = np.zeros(sim.model.nbody + 1, dtype=bool)  # the last entry: no body (index -1)
    robot[:-1] = sim.robot_body_mask
    bed = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "table")
    garments = np.concatenate([sim.entity(f"garment_{i}").body_ids for i in range(tb.N_GARMENTS)])
    return {
        "robot": float(robot[bodies].mean()),
        "bed": float((bodies == bed).mean()),
        "basket": float(np.isin(bodies, sim.entity("basket").body_ids).mean()),
        "garments": float(np.isin(bodies, garments).mean()),
    }


@pytest.fixture(scope="module")
def episodes() -> dict[str, tuple[object, list[dict[str, float]]]]:
    """One expert episode per split (the first seed of each), measured every EVERY steps."""
    out = {}
    for split in ("id", "ood"):
        env = WallbenchEnv(TASK, split=split, obs_mode="state", control_mode="ee_pose", cameras=("face_view",))
        renderer = mujoco.Renderer(env.sim.model, height=224, width=224)
        renderer.enable_segmentation_rendering()
        frames: list[dict[str, float]] = []

        def on_step(env, obs, info, expert, frames=frames, renderer=renderer) -> None:
            if info["step"] % EVERY == 0:
                frames.append(_shares(env, _segments(env, renderer)))

        seed = episode_seed(TASK, split, 0)
        env.reset(seed=seed)
        frames.append(_shares(env, _segments(env, renderer)))  # the reset frame; run_episode resets the same
        result = run_episode(env, "expert", seed, on_step=on_step)
        renderer.close()
        env.close()
        out[split] = (result, frames)
    return out


@pytest.mark.parametrize("split", ["id", "ood"])
def test_head_camera_sees_the_scene_not_the_robot(episodes, split):
    result, frames = episodes[split]
    assert result.success, f"{split}: the expert episode failed"
    robot = np.array([f["robot"] for f in frames])
    assert robot.mean() <= ROBOT_MEAN_MAX, f"{split}: robot covers {robot.mean():.1%} of the head image on average"
    assert robot.max() <= ROBOT_PEAK_MAX, f"{split}: robot covers up to {robot.max():.1%} of the head image"
    bed = min(f["bed"] for f in frames)
    assert bed >= BED_MIN, f"{split}: the bed shrinks to {bed:.1%} of the head image"
    basket = max(f["basket"] for f in frames)
    assert basket >= BASKET_SEEN, f"{split}: the basket never covers more than {basket:.1%} of the head image"


@pytest.mark.parametrize("split", ["id", "ood"])
def test_reset_view_shows_garments_not_the_basket(episodes, split):
    """What the card says of the reset frame: garments on the bed in view; the basket, at either
    end of the bed, out of it (so the layout axis shows only once the robot drives there)."""
    _, frames = episodes[split]
    reset = frames[0]
    assert reset["garments"] >= GARMENTS_AT_RESET, f"{split}: garments cover {reset['garments']:.1%} of the reset view"
    assert reset["basket"] == 0.0, f"{split}: the basket is in the reset view"


def _context(spec, layout, emap, split: str, seed: int) -> SampleContext:
    rng, _ = seeding.np_random(seed)
    return SampleContext(
        spec=spec, variant=Variant.make(spec, split, None), rng=rng, seed=seed, layout=layout, embodiment=emap
    )


@pytest.fixture(scope="module")
def scene():
    env = WallbenchEnv(TASK, obs_mode="state", cameras=())
    yield env.spec_task, env.sim.layout, env.sim.embodiment.map
    env.close()


@pytest.mark.parametrize("split", ["id", "ood"])
def test_sampler_never_fails(scene, split):
    """The sampler only (no physics), over many seeds; 20 000 seeds per split were checked once."""
    spec, layout, emap = scene
    for i in range(300):
        episode = tb.sample_episode(_context(spec, layout, emap, split, episode_seed(TASK, split, i)))
        assert episode.robot.head == tb.HEAD


@pytest.mark.parametrize("split", ["id", "ood"])
def test_fallback_layout_is_valid_for_every_draw(scene, split):
    """The layout of last resort passes the sampler's own checks for every ordered choice of three
    of the split's garments, at the extremes of the pillow's start."""
    spec, layout, emap = scene
    p = spec.params
    cx, cy = spec.scene.table.center
    bounds, region = tb.garment_boxes(spec)
    sx, sy = spec.scene.anchors["pillow_spot"]
    pool = Variant.make(spec, split, None).value(spec, "objects")["garment_0"]
    pillow_names = Variant.make(spec, split, None).value(spec, "objects")["pillow"]
    for names in itertools.permutations(pool, tb.N_GARMENTS):
        geos = [layout.objects[g].geometry for g in names]
        laid = tb._fallback_layout(geos, region, bounds)
        for pillow_name, dx, dy in itertools.product(pillow_names, (-0.03, 0.03), p.pillow_offset_y):
            pillow = layout.objects[pillow_name].geometry
            placed = [(np.array([[cx + sx + dx, cy + sy + dy]]), math.hypot(*pillow.footprint))]
            for geo, (centres, yaw, bends) in zip(geos, laid, strict=True):
                n = len(centres)
                middle = centres[n // 2]
                assert region[0] <= middle[0] <= region[1] and region[2] <= middle[1] <= region[3], names
                _, points = tb._chain(yaw, bends, geo.footprint[0] / n, *middle)
                assert tb._fits(points, geo.footprint[1], bounds, placed, p.garment_gap), names
                placed.append((points, geo.footprint[1]))


def test_sampler_falls_back_instead_of_failing(scene):
    """With no draw allowed, laying the garments ends in the fallback layout, not an error."""
    spec, layout, emap = scene
    ctx = _context(spec, layout, emap, "ood", 0)
    geos = [layout.objects[g].geometry for g in ("hoodie_grey", "towel_pink", "shirt_plaid")]
    bounds, region = tb.garment_boxes(spec)
    pillow = (np.array([[0.63, 0.6]]), 0.25)
    laid = tb._lay_garments(ctx.rng, geos, spec.params, region, bounds, pillow, tries=0)
    expected = tb._fallback_layout(geos, region, bounds)
    for (c1, y1, b1), (c2, y2, b2) in zip(laid, expected, strict=True):
        assert np.array_equal(c1, c2) and y1 == y2 and np.array_equal(b1, b2)
