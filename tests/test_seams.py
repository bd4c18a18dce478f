"""The protocols between layers are met by what crosses them, and task hooks read as typed
accessors with their documented defaults."""

from __future__ import annotations

import types

import pytest

from wallbench.engine.sim_view import EntityView, SimView
from wallbench.engine.spec import REQUIRED_HOOKS, card_paths, load_task
from wallbench.env import WallbenchEnv
from wallbench.evaluation.policies import resolve
from wallbench.evaluation.websocket import ServedPolicy
from wallbench.skills.context import ExpertEnv
from wallbench.tasks import TaskExpert, TaskHooks, TaskModule, hooks_for


def _members(protocol: type) -> set[str]:
    return {n for n in vars(protocol) if not n.startswith("_")} | set(getattr(protocol, "__annotations__", {}))


def _missing(obj: object, protocol: type) -> list[str]:
    return sorted(n for n in _members(protocol) if not hasattr(obj, n))


@pytest.fixture(scope="module")
def env():
    env = WallbenchEnv("InstructionPickPlace", obs_mode="state")
    env.reset(seed=0)
    yield env
    env.close()


def test_the_simulation_is_what_the_engine_reads(env):
    assert not _missing(env.sim, SimView)
    assert not _missing(env.sim.entity("target"), EntityView)
    assert _members(SimView) >= {"entity", "contact_bodies", "robot_body_mask", "layout"}


def test_the_env_is_what_the_experts_read(env):
    assert not _missing(env, ExpertEnv)
    assert not _missing(hooks_for(env.spec_task).expert(env), TaskExpert)


def test_every_shipped_hooks_module_is_a_task_module():
    for task in card_paths():
        hooks = hooks_for(load_task(task))
        assert not _missing(hooks.module, TaskModule), task
        assert set(REQUIRED_HOOKS) <= _members(TaskModule)


def test_a_resolved_policy_is_what_the_server_describes():
    assert not _missing(resolve("zero"), ServedPolicy)


def test_hooks_left_out_read_as_their_defaults():
    class Expert:
        def __init__(self, env, random_choice=None):
            self.env, self.random_choice = env, random_choice

    module = types.ModuleType("bare_hooks")
    module.sample_episode = lambda ctx: ("episode", ctx)
    module.Expert = Expert
    hooks = TaskHooks(module)
    spec = load_task("PickPlaceCup")
    assert hooks.params_class is None and hooks.extra_entities == () and hooks.groups == ()
    assert hooks.extra_looks(spec) == {} and hooks.chooses_from_instruction is False
    hooks.check_spec(spec)  # no extra checks
    assert hooks.sample("ctx") == ("episode", "ctx")
    assert hooks.expert("env").random_choice is None and hooks.expert("env", random_choice=1).random_choice == 1


def test_hooks_given_read_as_given():
    hooks = hooks_for(load_task("InstructionPickPlace"))
    assert hooks.params_class is not None and hooks.params_class.__name__ == "Params"
    assert hooks.extra_entities == ("target", "goal") and hooks.groups == ("items",)
    assert hooks.chooses_from_instruction is True and hooks.extra_looks(load_task("InstructionPickPlace"))


def test_a_module_without_the_required_hooks_is_refused():
    with pytest.raises(TypeError, match="defines no sample_episode and no Expert"):
        TaskHooks(types.ModuleType("not_hooks"))
