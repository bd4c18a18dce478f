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
