"""Predicates on real simulator state (poses written directly, then kinematics recomputed)."""

from __future__ import annotations

import math

import pytest
from conftest import put_object

from wallbench.assets.objects import JOINTS_PER_BEND
from wallbench.engine.predicates import PREDICATES
from wallbench.env import WallbenchEnv


def _check(env: WallbenchEnv, name: str, **args) -> bool:
    pred = PREDICATES[name]
    full = {k: (a.default if a.default is not None else None) for k, a in pred.args.items()}
    full.update(args)
    return pred.bind(env.sim, full)()


@pytest.fixture(scope="module")
def table_env():
    env = WallbenchEnv("SetTable", obs_mode="state")
    env.reset(seed=0)
    yield env
    env.close()


def test_placed_takes_any_of_interchangeable_objects(table_env):
    env = table_env
    spot = env.sim.anchors["left_plate"]
    plates = ("plate_a", "plate_b")
    assert not _check(env, "placed", object=plates, at="left_plate")
    put_object(env, "plate_b", spot + [0, 0, env.sim.entity("plate_b").geometry.half_height])
    assert _check(env, "placed", object=plates, at="left_plate")
    assert not _check(env, "placed", object=("plate_a",), at="left_plate")
    put_object(env, "plate_b", spot + [0.05, 0, env.sim.entity("plate_b").geometry.half_height])
    assert not _check(env, "placed", object=plates, at="left_plate", tol=0.04)


def test_placed_checks_the_heading(table_env):
    env = table_env
    spot = env.sim.anchors["left_fork"]
    z = env.sim.entity("fork_a").geometry.half_height
    kwargs = dict(object=("fork_a",), at="left_fork", heading=(1.0, 0.0, 0.0), heading_tol_deg=25.0)
    put_object(env, "fork_a", spot + [0, 0, z], yaw=math.radians(10))
    assert _check(env, "placed", **kwargs)
    put_object(env, "fork_a", spot + [0, 0, z], yaw=math.radians(40))
    assert not _check(env, "placed", **kwargs)
    put_object(env, "fork_a", spot + [0, 0, z], yaw=math.pi)  # pointing back at the robot
    assert not _check(env, "placed", **kwargs)
    assert _check(env, "placed", heading_symmetric=True, **kwargs)


def test_inside_needs_every_body_in_the_container():
    env = WallbenchEnv("TidyBedroom", obs_mode="state")
    env.reset(seed=0)
    basket = env.sim.body_pos(env.sim.entity("basket"))
    garment = env.sim.entity("garment_0")
    assert not _check(env, "inside", object="garment_0", container="basket")
    segment = garment.geometry.footprint[0] * 2 / (garment.geometry.joints // JOINTS_PER_BEND + 1)
    start = basket + [-segment * (len(garment.body_ids) - 1) / 2, 0, 0.1]
    put_object(env, "garment_0", start)  # lying straight along the basket's x axis, inside
    assert _check(env, "inside", object="garment_0", container="basket")
    put_object(env, "garment_0", start + [0.25, 0, 0])  # one end now sticks out over the rim
    assert not _check(env, "inside", object="garment_0", container="basket")
    put_object(env, "garment_0", start + [0, 0, 0.5])  # above the opening
    assert not _check(env, "inside", object="garment_0", container="basket")
    env.close()


def test_inside_measures_from_a_mesh_bins_bottom_not_its_origin():
    """A mesh bin's origin is its box's centre, not its bottom: a piece on its floor is inside, one
    on the room's floor beside it or held over the rim is not."""
    env = WallbenchEnv("PickUpWaste", obs_mode="state")
    env.reset(seed=0)
    bin_ = env.sim.entity("bin")
    assert env.spec_task.objects[bin_.name].kind == "mesh"
    centre = env.sim.body_pos(bin_)
    assert centre[2] == pytest.approx(bin_.geometry.half_height, abs=0.01)  # it stands on the floor
    piece = env.sim.entity("waste_0").geometry
    bottom = centre - [0, 0, bin_.geometry.half_height]
    put_object(env, "waste_0", bottom + [0, 0, 0.03 + piece.half_height])  # on its 3 cm floor
    assert _check(env, "inside", object="waste_0", container="bin")
    put_object(env, "waste_0", bottom + [0.6, 0, piece.half_height])  # on the floor beside it
    assert not _check(env, "inside", object="waste_0", container="bin")
    put_object(env, "waste_0", bottom + [0, 0, bin_.geometry.height + piece.half_height + 0.05])  # over the rim
    assert not _check(env, "inside", object="waste_0", container="bin")
    env.close()
