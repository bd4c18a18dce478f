"""Bad input gets a clear error naming what was wrong and what is allowed; nothing recorded is lost."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wallbench.engine.spec import find_card, load_task
from wallbench.env import WallbenchEnv
from wallbench.errors import ActionError, CardError

CARD = find_card("PickPlaceCup").read_text()


def _card(tmp_path: Path, old: str, new: str) -> Path:
    assert old in CARD, f"test fixture out of date: {old!r} is not in the card"
    path = tmp_path / "bad_card.toml"
    path.write_text(CARD.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old, new, key, message",
    [
        ("version = 1", 'version = "one"', "task.version", "must be an integer"),
        ("max_episode_steps = 1000", "max_episode_steps = -5", "task.max_episode_steps", "must be positive"),
        ("control_hz = 20", "control_hz = 33", "task.control_hz", "must divide 500 Hz"),
        (
            'hooks = "wallbench.tasks.pick_place_cup"',
            'hooks = "wallbench.tasks.nope"',
            "task.hooks",
            "cannot be imported",
        ),
        (
            '[objects.cup_red]\nkind = "cup"',
            '[objects.cup_red]\nkind = "teapot"',
            "objects.cup_red.kind",
            "allowed: cup, plate, ball, sheet",
        ),
        ("radius = 0.036", "radius = 0.036\nspout = true", "objects.cup_red.spout", "not a known key here"),
        (
            'plate = ["plate_white"] }',
            'plate = ["plate_gold"] }',
            "axes.objects.id.plate",
            "unknown object 'plate_gold'",
        ),
        ("[axes.camera]", "[axes.weather]", "axes.weather", "is not a variant axis"),
        ('floor = ["tex:planks_oak"]', 'floor = ["tex:lava"]', "axes.textures.id.floor", "unknown texture 'lava'"),
        ('predicate = "near"', 'predicate = "nearby"', "rubric[0].conditions[0].predicate", "allowed: near"),
        (
            'target = "table_center"',
            'target = "table_corner"',
            "rubric[0].conditions[0].target",
            "names 'table_corner', which is no role",
        ),
        ("tol = 0.03", 'tol = "3cm"', "rubric[0].conditions[0].tol", "must be a number"),
        ("p_cup_inverted = 0.4", "p_cup_upside_down = 0.4", "params.p_cup_upside_down", "not a known key"),
        ('name = "cup_upright"', 'name = "plate_centered"', "rubric[1].name", "used by an earlier stage"),
        ('handle to the right",\n]', 'handle to the right \u2192",\n]', "axes.instruction.id", "printable ASCII"),
    ],
)
def test_malformed_card_names_file_key_and_allowed(tmp_path, old, new, key, message):
    path = _card(tmp_path, old, new)
    with pytest.raises(CardError) as err:
        load_task(path)
    text = str(err.value)
    assert str(path) in text and f"[{key}]" in text and message in text, text


def test_invalid_toml_is_a_card_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[task\nid = 1")
    with pytest.raises(CardError, match="is not valid TOML"):
        load_task(path)


def test_a_good_card_copy_loads(tmp_path):
    path = tmp_path / "copy.toml"
    path.write_text(CARD)
    assert load_task(path).id == "PickPlaceCup"


@pytest.fixture(scope="module")
def env():
    e = WallbenchEnv("PickPlaceCup", obs_mode="state", control_mode="ee_pose")
    yield e
    e.close()


def test_wrong_action_shape_names_the_layout(env):
    env.reset(seed=0)
    with pytest.raises(
        ActionError,
        match=r"shape \(7,\); expected \(20,\): ee_pose action of 20 numbers: "
        r"\[0:3\] left_ee_pos",
    ):
        env.step(np.zeros(7))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf_action_is_rejected_and_the_env_stays_usable(env, bad):
    obs, _ = env.reset(seed=0)
    before = env.sim.data.qpos.copy(), env.sim.data.ctrl.copy(), env.sim.steps
    action = obs["proprio_ee"].copy()
    action[16] = bad
    with pytest.raises(ActionError, match=r"NaN/inf at \['torso'\]"):
        env.step(action)
    assert np.array_equal(env.sim.data.qpos, before[0]) and np.array_equal(env.sim.data.ctrl, before[1])
    assert env.sim.steps == before[2]
    obs, reward, terminated, truncated, info = env.step(obs["proprio_ee"])  # still usable
    assert info["step"] == 1


def test_non_numeric_action(env):
    env.reset(seed=0)
    with pytest.raises(ActionError, match="must be numeric"):
        env.step(["a"] * 20)


def test_out_of_range_actions_are_clipped_and_reported(env):
    obs, _ = env.reset(seed=0)
    action = obs["proprio_ee"].copy()
    action[6] = 3.0  # gripper opening > 1
    *_, info = env.step(action)
    assert info["action_clipped"]
    *_, info = env.step(obs["proprio_ee"])
    assert not info["action_clipped"]


def test_step_before_reset_is_an_error():
    from wallbench.errors import ConfigError

    fresh = WallbenchEnv("PickPlaceCup", obs_mode="state")
    with pytest.raises(ConfigError, match="reset"):
        fresh.step(np.zeros(22))


@pytest.mark.parametrize("task", ["PickPlaceCup", "PlaceByColor", "SetTable", "PickUpWaste", "TidyBedroom"])
def test_every_card_rejects_an_unknown_task_key(tmp_path, task):
    text = find_card(task).read_text().replace("[task]\n", "[task]\ncolour = 3\n", 1)
    path = tmp_path / f"{task}.toml"
    path.write_text(text)
    with pytest.raises(CardError, match=r"\[task.colour\] is not a known key here"):
        load_task(path)


def test_a_predicate_on_an_unsuited_object_is_caught_when_the_card_loads(tmp_path):
    text = find_card("PickUpWaste").read_text()
    text = text.replace(
        '{ predicate = "inside", object = "waste_0", container = "bin" }',
        '{ predicate = "inside", object = "waste_0", container = "waste_1" }',
        1,
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CardError, match=r"'inside' needs an opening \(a container\)"):
        load_task(path)


def test_errors_survive_pickling_across_processes():
    import pickle

    from wallbench.errors import UnknownTaskError

    err = pickle.loads(pickle.dumps(CardError("card.toml", "task.id", "is required")))
    assert str(err) == "card.toml: [task.id] is required" and err.key == "task.id"
    assert "known tasks" in str(pickle.loads(pickle.dumps(UnknownTaskError("unknown task 'x'; known tasks: A"))))
