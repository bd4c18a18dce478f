"""Takeover demonstrations (``wallbench demos export --lead-in``): another policy acts first,
unrecorded, and the scripted expert takes over from the state it left. Real MuJoCo episodes,
exported as a real LeRobotDataset; the lead-in here is the expert itself, so what the takeover
episode must start from is known exactly (the plain demonstration's frame at the lead-in's end)."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from wallbench.evaluation.jobs import lead_in_length, make_config
from wallbench.export.dataset import export_episodes
from wallbench.seeding import episode_seed

TASK = "PickPlaceCup"
LEAD = 40


def _frames(root) -> tuple[np.ndarray, np.ndarray]:
    (data,) = (root / "data").glob("chunk-*/file-*.parquet")
    table = pq.read_table(data, columns=["observation.state", "action"])
    state = np.stack(table.column("observation.state").to_numpy(zero_copy_only=False))
    action = np.stack(table.column("action").to_numpy(zero_copy_only=False))
    return state, action


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """The first train-stream PickPlaceCup episode, exported plain and as a takeover after 40 expert steps."""
    root = tmp_path_factory.mktemp("takeover")
    made = {}
    for name, lead_in in (("plain", ""), ("takeover", "expert")):
        config = make_config(
            "expert", image_size=32, cameras=["face_view"], lead_in=lead_in, lead_in_steps=(LEAD, LEAD)
        )
        made[name] = (
            export_episodes(config, [TASK], ["id"], 1, root / name, source={"kind": name}, stream="train"),
            root / name,
        )
    return made


def test_a_takeover_episode_starts_where_the_lead_in_left_and_records_only_the_expert(exports):
    (plain, plain_root), (takeover, takeover_root) = exports["plain"], exports["takeover"]
    assert plain["episodes"] == 1 and takeover["episodes"] == 1, (plain["left_out"], takeover["left_out"])
    plain_state, plain_action = _frames(plain_root)
    state, action = _frames(takeover_root)
    # the lead-in's 40 steps were executed and not recorded: the first frame is the plain episode's 41st
    np.testing.assert_allclose(state[0], plain_state[LEAD], atol=1e-6)
    assert not np.allclose(state[0], plain_state[0], atol=1e-3)
    # the expert replanned from there and still solved the task (successes only are exported)
    assert len(state) < len(plain_state)
    # it holds head, torso and base where the episode began, as the plain expert does
    held = slice(14, 20)
    np.testing.assert_allclose(action[:, held], np.broadcast_to(plain_action[0, held], action[:, held].shape))
    source = json.loads((takeover_root / "meta" / "info.json").read_text())["wallbench"]
    assert source["lead_in"] == "expert" and source["lead_in_steps"] == [LEAD, LEAD]
    assert "lead_in" not in json.loads((plain_root / "meta" / "info.json").read_text())["wallbench"]


def test_a_lead_in_is_its_own_run_and_is_checked_when_configured():
    plain = make_config("expert", image_size=32)
    lead = make_config("expert", image_size=32, lead_in="expert", lead_in_steps=(10, 20))
    assert plain.run_id() != lead.run_id() and "lead_in" not in plain.public()
    assert lead.public()["lead_in_steps"] == (10, 20)
    with pytest.raises(ValueError, match="LOW:HIGH with 0 <= LOW <= HIGH, got 20:10"):
        make_config("expert", lead_in="expert", lead_in_steps=(20, 10))
    with pytest.raises(ValueError, match="the scripted expert .* not zero"):
        make_config("zero", lead_in="expert", lead_in_steps=(0, 5))
    with pytest.raises(ValueError, match="the lead-in zero acts in ee_delta, expert in ee_pose"):
        make_config("expert", lead_in="zero", lead_in_steps=(0, 5))


def test_the_lead_in_length_is_drawn_per_episode_from_its_seed_within_the_range():
    seeds = [episode_seed(TASK, "id", i, "train") for i in range(50)]
    lengths = [lead_in_length(s, (10, 150)) for s in seeds]
    assert lengths == [lead_in_length(s, (10, 150)) for s in seeds]
    assert all(10 <= n <= 150 for n in lengths) and len(set(lengths)) > 25
    assert lead_in_length(seeds[0], (7, 7)) == 7


def test_the_export_command_refuses_a_bad_lead_in_before_any_episode_runs(tmp_path):
    from typer.testing import CliRunner

    import wallbench.cli  # noqa: F401  (registers the commands)
    from wallbench.cli.common import app

    out = tmp_path / "never"
    for args, message in (
        (["--lead-in", "expert", "--lead-in-steps", "ten"], "expected LOW:HIGH control steps"),
        (["--lead-in", "zero"], "acts in ee_delta"),
    ):
        result = CliRunner().invoke(app, ["demos", "export", "--out", str(out), "--tasks", TASK, *args])
        assert result.exit_code == 2 and message in " ".join(result.output.split()), result.output
    assert not out.exists()


def test_the_expert_takes_its_home_at_the_episode_start_wherever_it_was_bound():
    """Bound before the env's reset, the expert plans from the episode's start; reset mid-episode,
    it needs to have been bound at that episode's start (its home), and says so otherwise."""
    from wallbench.engine.spec import find_card, load_task
    from wallbench.env import WallbenchEnv
    from wallbench.evaluation.reference import ExpertPolicy

    env = WallbenchEnv(load_task(find_card(TASK)), split="id", obs_mode="state", control_mode="ee_pose")
    try:
        bound_early, bound_late = ExpertPolicy(), ExpertPolicy()
        bound_early.bind_env(env)
        obs, info = env.reset(seed=episode_seed(TASK, "id", 0))
        bound_early.reset(info)
        actions = []
        for _ in range(5):
            actions.append(bound_early.act(obs))
            obs, *_ = env.step(actions[-1])
        bound_late.bind_env(env)
        with pytest.raises(RuntimeError, match="takes over at step 5 of an episode it was not bound to"):
            bound_late.reset(info)
        obs, info = env.reset(seed=episode_seed(TASK, "id", 0))
        bound_early.reset(info)  # a new episode: its first step, its home
        assert np.array_equal(bound_early.act(obs), actions[0])
    finally:
        env.close()
