"""Golden trajectory checksums: physics, assets and sampling must not drift silently.

If this fails after an intended change, check the episodes (``wallbench demo``), bump the affected
task's ``version`` in its card, and regenerate: ``wallbench golden --write tests/golden/trajectories.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import pytest
from conftest import TASKS

from wallbench.engine.spec import load_task
from wallbench.tools.golden import SEED, STEPS, trajectory_checksum

GOLDEN = json.loads((Path(__file__).parent / "golden" / "trajectories.json").read_text())


def test_golden_file_matches_this_setup():
    assert GOLDEN["seed"] == SEED and GOLDEN["steps"] == STEPS
    assert GOLDEN["mujoco"] == mujoco.__version__, (
        f"golden trajectories were recorded with MuJoCo {GOLDEN['mujoco']}, this is {mujoco.__version__}: "
        "physics may differ; re-record deliberately (see this module's docstring)"
    )


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("split", ["id", "ood"])
def test_trajectory_checksum(task, split):
    spec = load_task(task)
    key = f"{spec.id}-v{spec.version}/{split}"
    assert key in GOLDEN["checksums"], f"no golden checksum for {key}"
    assert trajectory_checksum(task, split) == GOLDEN["checksums"][key]


def test_checksum_sees_a_physics_change(monkeypatch):
    """Sanity: the checksum is sensitive to the dynamics (here: a 1 % longer physics timestep)."""
    import wallbench.sim.scene as scene

    reference = trajectory_checksum("PickPlaceCup", "id")
    original = scene.compile_scene

    def longer_timestep(*args, **kwargs):
        model, layout = original(*args, **kwargs)
        model.opt.timestep *= 1.01
        return model, layout

    monkeypatch.setattr("wallbench.sim.simulation.compile_scene", longer_timestep)
    assert trajectory_checksum("PickPlaceCup", "id") != reference
