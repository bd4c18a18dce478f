"""Bad input gets a clear error naming what was wrong and what is allowed; nothing recorded is lost."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wallbench.engine.spec import find_card, load_task
from wallbench.env import WallbenchEnv
from wallbench.errors import ActionError, CardError

CARD = (Path(__file__).parent / "cards" / "pick_place_cup_procedural.toml").read_text()
"""PickPlaceCup v1 with procedural cups and plates: the validation of those kinds' values."""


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
            'hooks = "wallbench.tasks.pick_place_cup"',
            'hooks = "wallbench.tasks.distractors"',
            "task.hooks",
            "defines no sample_episode and no Expert",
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


# --------------------------------------------------------------------------- card values
@pytest.mark.parametrize(
    "old, new, key, message",
    [
        ("control_hz = 20", "control_hz = nan", "task.control_hz", "finite"),
        ("control_hz = 20", "control_hz = inf", "task.control_hz", "finite"),
        ("control_hz = 20", "control_hz = 0", "task.control_hz", "must divide 500 Hz"),
        ("version = 1", "version = -1", "task.version", "must be an integer >= 0"),
        ('id = "PickPlaceCup"', 'id = "Pick Place/Cup"', "task.id", "must be letters, digits"),
        ("room_size = [5.0, 5.0]", "room_size = 0", "scene.room_size", "must be a list"),
        ("room_size = [5.0, 5.0]", "room_size = [0, 5.0]", "scene.room_size", "two finite numbers (m) > 0"),
        ("room_size = [5.0, 5.0]", "room_size = [5.0, -5.0]", "scene.room_size", "> 0"),
        ("room_size = [5.0, 5.0]", "room_size = [5.0, 5.0]\nwall_height = 0", "scene.wall_height", "> 0"),
        ("size = [0.62, 1.10]", "size = [0.62, -1.10]", "scene.table.size", "> 0"),
        ("height = 0.75,", "height = 0.0,", "scene.table.height", "> 0"),
        ("center = [0.60, 0.0] }", "center = [0.60, 0.0], thickness = 0.9 }", "scene.table.thickness", "less than"),
        ("center = [0.60, 0.0]", "center = [2.60, 0.0]", "scene.table.center", "outside the room"),
        ("x = 0.0, y = 0.0, yaw", "x = 0.0, y = -2.5, yaw", "scene.robot_start.y", "inside the room"),
        ("radius = 0.038", "radius = 0.0", "objects.cup_white.radius", "must be a finite number > 0, got 0.0"),
        ("radius = 0.036", "radius = -0.036", "objects.cup_red.radius", "> 0"),
        ("height = 0.095", "height = nan", "objects.cup_white.height", "finite"),
        ("mass = 0.32", "mass = 0", "objects.mug_tall_blue.mass", "> 0"),
        ("mass = 0.32", "mass = -0.32", "objects.mug_tall_blue.mass", "> 0"),
        ("mass = 0.32", "mass = nan", "objects.mug_tall_blue.mass", "finite"),
        ("handle_reach = 0.022", "handle_reach = -0.022", "objects.cup_wide_yellow.handle_reach", "> 0"),
        ("handle_reach = 0.022", "handle_reach = 0.022\nfriction = -1", "objects.cup_wide_yellow.friction", ">= 0"),
        ("thickness = 0.018", "thickness = 0", "objects.plate_wide_green.thickness", "> 0"),
        ("radius = 0.038", "radius = 0.004", "objects.cup_white", "does not build"),
        (
            "rgba = [0.95, 0.95, 0.93, 1.0]",
            "rgba = [1.5, 0.95, 0.93, 1.0]",
            "objects.cup_white.rgba",
            "four numbers (red, green, blue, alpha) within [0, 1]",
        ),
        ("rgba = [0.78, 0.16, 0.14, 1.0]", "rgba = [-0.1, 0.16, 0.14, 1.0]", "objects.cup_red.rgba", "within [0, 1]"),
        (
            "interior_rgba = [0.93, 0.92, 0.88, 1.0]",
            "interior_rgba = [0.93, 0.92, 0.88, 2]",
            "objects.cup_red.interior_rgba",
            "within [0, 1]",
        ),
        ("p_cup_inverted = 0.4", "p_cup_inverted = 1.5", "params.p_cup_inverted", "a probability"),
        ("p_plate_misplaced = 0.5", "p_plate_misplaced = -0.1", "params.p_plate_misplaced", "within [0, 1]"),
        ("p_plate_misplaced = 0.5", "p_plate_misplaced = nan", "params.p_plate_misplaced", "finite"),
        ("plate_offset = [0.12, 0.20]", "plate_offset = [0.20, 0.12]", "params.plate_offset", "lo <= hi"),
        ("cup_region_x = [-0.12, 0.10]", "cup_region_x = [0.10, -0.12]", "params.cup_region_x", "lo <= hi"),
        ("cup_region_x = [-0.12, 0.10]", "cup_region_x = [-inf, 0.10]", "params.cup_region_x", "finite"),
        ("plate_jitter = 0.008", "plate_jitter = -0.008", "params.plate_jitter", ">= 0"),
        ("intensity = [0.75, 0.95]", "intensity = [0.95, 0.75]", "axes.lighting.id.intensity", "lo <= hi"),
        ("intensity = [0.45, 1.25]", "intensity = [-0.45, 1.25]", "axes.lighting.ood.intensity", ">= 0"),
        ("elevation_deg = [30.0, 80.0]", "elevation_deg = [30.0, 100.0]", "axes.lighting.ood.elevation_deg", "[0, 90]"),
        ("tint = 0.18", "tint = 1.5", "axes.lighting.ood.tint", "within [0, 1]"),
        ("tint = 0.0 }", "tint = 0.0, brightness = 2.0 }", "axes.lighting.id.brightness", "not a known key"),
        ("pos_jitter = 0.015", "pos_jitter = -0.015", "axes.camera.ood.pos_jitter", ">= 0"),
        ("weight = 2.0", "weight = nan", "rubric[3].weight", "finite"),
        ("tol = 0.03", "tol = inf", "rubric[0].conditions[0].tol", "finite"),
    ],
)
def test_bad_card_values_are_caught_when_the_card_loads(tmp_path, old, new, key, message):
    path = _card(tmp_path, old, new)
    with pytest.raises(CardError) as err:
        load_task(path)
    text = str(err.value)
    assert str(path) in text and f"[{key}]" in text and message in text, text


@pytest.mark.parametrize(
    "task, old, new, key, message",
    [
        ("BlockSpell", "block_x = [-0.10, 0.11]", "block_x = [0.11, -0.10]", "axes.layout.id.block_x", "lo <= hi"),
        ("BlockSpell", "size = 0.055", "size = 0.0", "objects.b0.size", "> 0"),
        ("PlaceByColor", "jitter = 0.01", "jitter = -0.01", "axes.layout.id.jitter", ">= 0"),
        ("SetTable", "count = [1, 2]", "count = [2, 1]", "axes.distractors.id.count", "lo <= hi"),
        ("TidyBedroom", "size = [0.38, 0.42]", "size = [0.38, 0.0]", "objects.basket_dark.size", "> 0"),
        (
            "TidyBedroom",
            'wall = 0.015\nlook = "tex:wicker_dark"',
            'wall = 0.2\nlook = "tex:wicker_dark"',
            "objects.basket_dark.wall",
            "must be less than half the size",
        ),
        ("PickUpWaste", 'model = "dustbin"', 'model = "teapot"', "objects.bin_grey", "no mesh model 'teapot'"),
        ("PickUpWaste", "size = [0.34, 0.34, 0.55]", "size = [0.34, -0.34, 0.55]", "objects.bin_grey.size", ">= 0"),
        ("InstructionPickPlace", "length = 0.080", "length = 0.03", "objects.lemon", "needs a length longer"),
        (
            "TidyBedroom",
            'look = "tex:wicker_dark"',
            'look = "tex:lava"',
            "objects.basket_dark.look",
            "unknown texture 'lava'",
        ),
        ("TidyBedroom", "segments = 5", "segments = 0", "objects.shirt_blue.segments", "an integer >= 1"),
        (
            "TidyBedroom",
            "garment_region_y = [-0.85, 0.45]",
            "garment_region_y = [0.45, -0.85]",
            "params.garment_region_y",
            "lo <= hi",
        ),
    ],
)
def test_bad_values_in_other_cards(tmp_path, task, old, new, key, message):
    text = find_card(task).read_text()
    assert old in text, f"test fixture out of date: {old!r} is not in {task}'s card"
    path = tmp_path / f"{task}.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(CardError) as err:
        load_task(path)
    text = str(err.value)
    assert str(path) in text and f"[{key}]" in text and message in text, text


def test_a_card_that_is_not_utf8_is_a_card_error(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(CARD.encode().replace(b'summary = "', b'summary = "Caf\xe9 ', 1))  # a Latin-1 \xe9
    with pytest.raises(CardError) as err:
        load_task(path)
    assert str(path) in str(err.value) and "[<file>] is not UTF-8 text" in str(err.value), str(err.value)


def test_every_numeric_object_parameter_has_a_rule_and_the_defaults_keep_it():
    import dataclasses
    import typing

    from wallbench.assets.objects import KINDS
    from wallbench.engine.spec import _check_object, object_bound

    for kind, k in KINDS.items():
        hints = typing.get_type_hints(k.params)
        for f in dataclasses.fields(k.params):
            if hints[f.name] in (str, bool):
                continue
            assert object_bound(kind, f.name) is not None, f"{kind}.{f.name} has no rule in spec.py"
        if all(f.default is not dataclasses.MISSING for f in dataclasses.fields(k.params)):
            _check_object("defaults.toml", f"objects.{kind}", kind, k.params())


def test_every_shipped_card_loads_with_its_fingerprint():
    import hashlib

    from wallbench.engine.spec import card_paths

    for task, path in card_paths().items():
        spec = load_task(task)
        assert spec.id == task and spec.fingerprint == hashlib.sha256(path.read_bytes()).hexdigest()


# --------------------------------------------------------------------------- broken cards on the task path
def _user_cards(tmp_path: Path) -> Path:
    cards = tmp_path / "cards"
    cards.mkdir()
    (cards / "good.toml").write_text(CARD.replace('id = "PickPlaceCup"', 'id = "MyCup"', 1))
    (cards / "bad_value.toml").write_text(
        CARD.replace('id = "PickPlaceCup"', 'id = "BadMass"', 1).replace("mass = 0.32", "mass = -0.32", 1)
    )
    (cards / "bad_toml.toml").write_text(
        CARD.replace('id = "PickPlaceCup"', 'id = "BadToml"', 1).replace("[scene]", "[scene", 1)
    )
    (cards / "latin1.toml").write_bytes(
        CARD.replace('id = "PickPlaceCup"', 'id = "Latin"', 1)
        .encode()
        .replace(b'summary = "', b'summary = "Caf\xe9 ', 1)
    )
    (cards / "bad_header.toml").write_text(
        CARD.replace('id = "PickPlaceCup"', 'id = "NoSteps"', 1).replace(
            "max_episode_steps = 1000", "max_episode_steps = 0", 1
        )
    )
    (cards / "no_id.toml").write_text("this is = = not toml")
    return cards


def test_broken_cards_on_the_task_path_do_not_break_import(tmp_path, monkeypatch):
    import json
    import subprocess
    import sys

    cards = _user_cards(tmp_path)
    monkeypatch.setenv("WALLBENCH_TASK_PATH", str(cards))
    code = """
import json, warnings
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import wallbench
import gymnasium as gym
from wallbench.engine.spec import load_task
from wallbench.errors import CardError
from wallbench.registry import task_table
out = {"warnings": [str(w.message) for w in caught], "tasks": [r["task"] for r in task_table()], "make": {}, "load": {}}
for task in ("MyCup", "BadMass", "BadToml", "Latin", "NoSteps", "PickPlaceCup", "SetTable"):
    try:
        version = {"PickPlaceCup": 2, "SetTable": 2}.get(task, 1)  # the user cards are v1 copies
        gym.make(f"wallbench/{task}-v{version}", obs_mode="state").close()
        out["make"][task] = "ok"
    except CardError as exc:
        out["make"][task] = exc.key
    try:
        load_task(task)
        out["load"][task] = "ok"
    except CardError as exc:
        out["load"][task] = exc.key
print(json.dumps(out))
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    broken = {
        "bad_value.toml": "BadMass",
        "bad_toml.toml": "BadToml",
        "latin1.toml": "Latin",
        "bad_header.toml": "NoSteps",
    }
    for name in [*broken, "no_id.toml"]:
        assert any(str(cards / name) in w and "skipped a broken task card" in w for w in out["warnings"]), (name, out)
    assert len(out["warnings"]) == 5, out["warnings"]
    assert "MyCup" in out["tasks"] and "PickPlaceCup" in out["tasks"] and "SetTable" in out["tasks"]
    assert not set(broken.values()) & set(out["tasks"])
    keys = {
        "BadMass": "objects.mug_tall_blue.mass",
        "BadToml": "<file>",
        "Latin": "<file>",
        "NoSteps": "task.max_episode_steps",
    }
    for task, key in keys.items():
        assert out["make"][task] == key and out["load"][task] == key, (task, out)
    for task in ("MyCup", "PickPlaceCup", "SetTable"):
        assert out["make"][task] == "ok" and out["load"][task] == "ok", (task, out)


def test_a_broken_user_card_fails_only_its_own_task(tmp_path, monkeypatch):
    from wallbench.errors import UnknownTaskError

    cards = _user_cards(tmp_path)
    (cards / "override.toml").write_text(CARD.replace("p_cup_inverted = 0.4", "p_cup_inverted = 4", 1))
    monkeypatch.setenv("WALLBENCH_TASK_PATH", str(cards))
    with pytest.raises(CardError, match=r"override.toml: \[params.p_cup_inverted\]"):
        load_task("PickPlaceCup")  # the user's card for the task is used, and it is broken: no silent fallback
    assert load_task("MyCup").id == "MyCup" and load_task("PlaceByColor").id == "PlaceByColor"
    with pytest.raises(UnknownTaskError, match=r"cards that cannot be read: .*no_id.toml"):
        load_task("NoSuchTask")


# --------------------------------------------------------------------------- env arguments
def test_image_size_takes_numpy_integers_and_integer_pairs():
    e = WallbenchEnv("PickPlaceCup", obs_mode="rgb", image_size=np.int64(48), cameras="face_view")
    try:
        assert e.image_hw == (48, 48) and all(type(v) is int for v in e.image_hw)
        assert e.observation_space["images"]["face_view"].shape == (48, 48, 3)
    finally:
        e.close()
    e = WallbenchEnv("PickPlaceCup", obs_mode="state", image_size=(np.int32(32), 64))
    assert e.image_hw == (32, 64)
    e.close()


@pytest.mark.parametrize("bad", [64.0, None, (64.0, 64.0), (64, 64.5), True, "64", (64,), (64, 64, 3), 8, (64, 2000)])
def test_bad_image_size_is_a_clear_error(bad):
    from wallbench.errors import ConfigError

    with pytest.raises(ConfigError) as err:
        WallbenchEnv("PickPlaceCup", obs_mode="state", image_size=bad)
    text = str(err.value)
    assert "image_size must be an integer or a (height, width) pair of integers, each from 16 to 1280" in text
    assert f"got {bad!r} ({type(bad).__name__})" in text, text


def test_one_camera_and_one_ood_axis_may_be_given_as_a_plain_name():
    import gymnasium as gym

    env = gym.make(
        "wallbench/PickPlaceCup-v2",
        obs_mode="rgb",
        image_size=32,
        cameras="face_view",
        split="ood",
        ood_axes="lighting",
    )
    try:
        assert list(env.unwrapped.camera_names) == ["face_view"]
        assert env.unwrapped.variant.ood_axes == frozenset({"lighting"})
        obs, info = env.reset(seed=0)
        assert list(obs["images"]) == ["face_view"] and info["ood_axes"] == ["lighting"]
    finally:
        env.close()


def test_bad_cameras_and_ood_axes_are_clear_errors():
    from wallbench.engine.variant import Variant
    from wallbench.errors import ConfigError, VariantError

    spec = load_task("PickPlaceCup")
    with pytest.raises(VariantError, match="OOD axis 'weather' is not defined"):
        Variant.make(spec, "ood", "weather")  # one name, not the letters 'w', 'e', ...
    with pytest.raises(VariantError, match="ood_axes must be an axis name or a list of them, got 3"):
        Variant.make(spec, "ood", 3)
    with pytest.raises(VariantError, match="ood_axes must be axis names"):
        Variant.make(spec, "ood", ["lighting", None])
    with pytest.raises(VariantError, match=r"ood_axes=\('lighting',\) needs split='ood'"):
        Variant.make(spec, "id", "lighting")
    with pytest.raises(ConfigError, match="unknown camera 'nose_view'"):
        WallbenchEnv("PickPlaceCup", obs_mode="state", cameras="nose_view")
    with pytest.raises(ConfigError, match="cameras must be a camera name or a list of them, got None"):
        WallbenchEnv("PickPlaceCup", obs_mode="state", cameras=None)
    with pytest.raises(ConfigError, match=r"cameras must be camera names \(strings\), got 3"):
        WallbenchEnv("PickPlaceCup", obs_mode="state", cameras=["face_view", 3])


def test_rubric_arguments_take_params_by_name_and_unknown_names_are_card_errors(tmp_path):
    spec = load_task("PickPlaceCup")
    (aligned,) = [c for stage in spec.rubric for c in stage.conditions if c.predicate == "aligned"]
    assert aligned.args["direction"] == spec.params.handle_target  # one number, written once in the card
    bad = _card(tmp_path, 'direction = "params.handle_target"', 'direction = "params.handle_goal"')
    with pytest.raises(CardError, match=r"direction\] refers to \[params\].handle_goal.*it has: .*handle_target"):
        load_task(bad)


def test_hooks_params_have_no_defaults_of_their_own():
    """The card is the only source of a task's numbers: a Params field with a default could drift from it."""
    import dataclasses

    from wallbench.engine.spec import card_paths

    for task in card_paths():
        params = load_task(task).params
        if params is None:
            continue
        defaulted = [f.name for f in dataclasses.fields(params) if f.default is not dataclasses.MISSING]
        assert not defaulted, f"{task}: Params defaults {defaulted}"
