"""Task-specific initial states and variants."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import TASKS
from test_render import project

from wallbench.assets.objects import JOINTS_PER_BEND
from wallbench.env import WallbenchEnv
from wallbench.evaluation.rollout import make_env, run_episode


def test_pick_place_cup_initial_states_cover_every_mode():
    env = WallbenchEnv("PickPlaceCup", obs_mode="state")
    modes = set()
    for seed in range(40):
        _, info = env.reset(seed=seed)
        d = info["episode"]["details"]
        modes.add((d["cup_inverted"], d["plate_misplaced"]))
        cup, plate = env.sim.entity("cup"), env.sim.entity("plate")
        gap = np.linalg.norm(env.sim.body_pos(cup)[:2] - env.sim.body_pos(plate)[:2])
        assert gap > plate.geometry.footprint[0] + cup.geometry.footprint[0]
        upright = env.sim.body_mat(cup)[2, 2] > 0.99
        assert upright != d["cup_inverted"]
    assert modes == {(False, False), (False, True), (True, False), (True, True)}


@pytest.mark.parametrize("task", TASKS)
def test_objects_start_at_rest(task):
    """Initial states are physical: nothing falls, slides or springs apart once physics runs."""
    env = WallbenchEnv(task, obs_mode="state+privileged", control_mode="ee_delta")
    for seed in (5, 6):
        obs, _ = env.reset(seed=seed)
        start = obs["privileged"].reshape(-1, 7)[:, :3].copy()
        for _ in range(20):
            obs, *_ = env.step(np.r_[np.zeros(6), 1.0, np.zeros(6), 1.0, np.zeros(6)])
        moved = np.linalg.norm(obs["privileged"].reshape(-1, 7)[:, :3] - start, axis=1)
        assert moved.max() < 0.004, dict(zip(env.entities, moved.round(4)))


def test_place_by_color_conditions_and_targets():
    env = WallbenchEnv("PlaceByColor", obs_mode="state+privileged")
    conditions = set()
    for seed in range(16):
        _, info = env.reset(seed=seed)
        ep = info["episode"]
        conditions.add(ep["details"]["condition"])
        for i, colour in enumerate(ep["details"]["ball_colors"]):
            target = ep["bindings"][f"target_{i}"]
            assert ep["looks"][target] == f"{ep['details']['condition']}:{colour}"
            assert ep["looks"][ep["bindings"][f"ball_{i}"]] == f"yarn:{colour}"
            assert colour in info["subtask"] or i > 0
        assert len(set(ep["details"]["sheet_colors"])) == 4
    assert conditions == {"word", "color"}


def test_place_by_color_layouts_row_versus_scatter():
    def yaws(split):
        env = WallbenchEnv("PlaceByColor", split=split, obs_mode="state+privileged")
        out = []
        for seed in range(8):
            env.reset(seed=seed)
            for i in range(4):
                m = env.sim.body_mat(env.sim.entity(f"sheet_{i}"))
                out.append(math.degrees(math.atan2(m[1, 0], m[0, 0])))
        return np.abs(out)

    assert yaws("id").max() <= 4.01
    assert yaws("ood").max() > 10


def test_instruction_reaches_observation_and_info():
    env = WallbenchEnv("PickPlaceCup", split="ood", obs_mode="state+privileged")
    obs, info = env.reset(seed=1)
    assert obs["instruction"] == info["instruction"] == info["episode"]["instruction"]
    assert obs["instruction"] in env.spec_task.axes["instruction"].ood
    obs, *_, info = env.step(obs["proprio_ee"])  # hold the pose (ee_pose, the default control mode)
    assert obs["instruction"] == info["instruction"]


def test_set_table_needs_the_base_to_move():
    """The two places are further apart than the arms reach: the expert drives between them."""
    env = make_env("SetTable", "id", "expert")
    ys = []
    result = run_episode(env, "expert", seed=3, on_step=lambda e, *_: ys.append(e.sim.base_pose()[1]))
    assert result.success
    left, right = env.sim.anchors["left_plate"], env.sim.anchors["right_plate"]
    assert np.linalg.norm(left - right) > 0.9
    assert max(ys) > 0.3 and min(ys) < -0.3


def test_pick_up_waste_starts_away_from_the_bin_and_the_expert_gets_next_to_it():
    env = make_env("PickUpWaste", "id", "expert")
    _, info = env.reset(seed=1)
    bin_xy = env.sim.body_pos(env.sim.entity("bin"))[:2]
    start = np.array(env.sim.base_pose()[:2])
    assert np.linalg.norm(start - bin_xy) > 0.8
    spot = env.sim.anchors["work_spot"][:2]  # the card's "next to the bin"
    distances = []
    result = run_episode(
        env,
        "expert",
        seed=1,
        on_step=lambda e, *_: distances.append(np.linalg.norm(np.array(e.sim.base_pose()[:2]) - spot)),
    )
    assert result.success and distances[0] > 0.5 and min(distances) < 0.03
    assert np.linalg.norm(spot - bin_xy) < 0.7
    kinds = {env.sim.entity(f"waste_{i}").kind for i in range(4)}
    assert len(kinds) >= 2  # several shapes


def test_garments_are_deformable_and_drape_when_lifted():
    env = WallbenchEnv("TidyBedroom", obs_mode="state", control_mode="ee_pose")
    env.reset(seed=2)
    garment = env.sim.entity("garment_0")
    assert len(garment.body_ids) >= 3 and garment.geometry.joints > 0  # an articulated chain, not one box
    m = env.sim.model
    joint_types = {int(m.jnt_type[j]) for j in range(m.njnt) if m.jnt_bodyid[j] in garment.body_ids}
    free, hinge = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_HINGE)
    assert joint_types == {free, hinge}  # a free chain, yaw and pitch hinges between its segments
    assert garment.geometry.joints == JOINTS_PER_BEND * (len(garment.body_ids) - 1)
    from wallbench.tasks import hooks_for

    expert = hooks_for(env.spec_task).expert(env)
    expert.reset()
    garments = [env.sim.entity(f"garment_{i}") for i in range(3)]
    sagged = 0.0
    for _ in range(400):
        env.step(expert.act())
        for g in garments:
            heights = env.sim.data.xpos[g.body_ids, 2]
            if env.sim.grasping_side(g.body_ids) and heights.min() > env.sim.layout.table_top_z + 0.05:
                sagged = max(sagged, float(heights.max() - heights.min()))
    assert sagged > 0.05  # held by its middle, the ends hang down


def test_some_garments_start_out_of_the_head_camera_view():
    env = WallbenchEnv("TidyBedroom", obs_mode="rgb", cameras=("face_view",), image_size=96)
    hidden = 0
    for seed in range(8):
        env.reset(seed=seed)
        for i in range(3):
            row, col = project(env, "face_view", env.sim.body_pos(env.sim.entity(f"garment_{i}")))
            hidden += not (0 <= row < 96 and 0 <= col < 96)
    assert hidden > 0
