"""Shared test setup. Every test runs against the real MuJoCo, real rendering (EGL/OSMesa) and the
real task cards; nothing is faked."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import pytest  # noqa: E402

import wallbench  # noqa: E402,F401  (registration)
from wallbench.registry import task_table  # noqa: E402

TASKS = [row["task"] for row in task_table()]
GYM_IDS = [row["gym_id"] for row in task_table()]


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--runslow", action="store_true", help="also run tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--runslow") or "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def env_cache():
    """WallbenchEnv instances keyed by constructor arguments, shared across tests (compiling is cheap,
    renderers are not)."""
    from wallbench.env import WallbenchEnv

    cache: dict[tuple, WallbenchEnv] = {}

    def get(task: str, **kwargs):
        key = (task, tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in kwargs.items())))
        if key not in cache:
            cache[key] = WallbenchEnv(task, **kwargs)
        return cache[key]

    yield get
    for env in cache.values():
        env.close()


def put_object(env, entity: str, pos, yaw: float = 0.0, quat=None) -> None:
    """Test set-up: an entity's free body at rest at ``pos`` (world, m), turned ``yaw`` about z (or
    to ``quat``, w x y z) — the state a policy's placement would leave, to test what scores it."""
    import math

    import mujoco

    handle = env.sim.entity(entity)
    adr, d = handle.qpos_adr, env.sim.data
    d.qpos[adr : adr + 3] = pos
    d.qpos[adr + 3 : adr + 7] = quat if quat is not None else (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))
    d.qvel[handle.dof_adr : handle.dof_adr + 6] = 0
    mujoco.mj_forward(env.sim.model, d)
    env.sim._contact_step = -1  # contacts were recomputed by mj_forward


def made_up_record(task="T", split="id", index=0, progress=0.0, success=False, kind=None, **extra):
    """An EpisodeRecord made up for tests of what reads records (statistics, plots): no episode behind it."""
    from wallbench.evaluation.records import EpisodeRecord

    values = dict(
        task=task,
        split=split,
        episode_index=index,
        seed=100 + index,
        policy="p",
        policy_hash="h",
        control_mode="ee_delta",
        obs_mode="state",
        privileged=False,
        task_version=1,
        asset_hash="a",
        progress=progress,
        success=success,
        steps=1,
        max_steps=1,
        wall_s=0.0,
        env_step_s=0.0,
        failure_kind=kind,
        failure=f"{kind}: made up" if kind else None,
        instruction="i",
    )
    return EpisodeRecord(**{**values, **extra})


def export_demos(root, task: str, cameras, episodes: int = 2, image_size: int = 32):
    """``episodes`` scripted-expert demonstrations of ``task`` (train seed stream) as a LeRobot
    dataset in ``root/dataset``: the small exports the baseline tests train on."""
    from wallbench.evaluation.jobs import make_config
    from wallbench.export.dataset import export_episodes

    out = root / "dataset"
    config = make_config("expert", image_size=image_size, cameras=list(cameras))
    workers = 2 if episodes > 1 else 1
    export_episodes(
        config, [task], ["id"], episodes, out, workers=workers, source={"kind": "demonstrations"}, stream="train"
    )
    return out
