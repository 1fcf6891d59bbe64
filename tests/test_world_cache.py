"""Built worlds kept on disk: a kept world steps, grasps and renders as the built one does;
an entry is taken only for its own scenario and version of the world; a scenario that
cannot be built is kept as its error; a torn entry is built again."""

import pickle

import numpy as np
import pytest
from conftest import build_handmade, write_small_scenario

from fusebot.geometry import pose_look_down
from fusebot.robot import GraspCommand
from fusebot.sim import world_cache
from fusebot.sim.gripper import execute_grasp
from fusebot.sim.scenario import ScenarioError, load_scenario
from fusebot.sim.world import SettleTolerance
from fusebot.sim.world_cache import WORLD_CACHE_ENV, WorldCache, build_world


def _in_motion():
    """A settled hand-made pile, then one item pushed so contacts are live mid-step."""
    world = build_handmade([("sponge", (0.0, 0.0)), ("toy_block", (0.0, 0.0)),
                            ("eraser", (0.05, 0.0))])
    world.data.qvel[world._dof_adr[2] : world._dof_adr[2] + 3] = (0.3, 0.0, 0.1)
    world.step(40)
    assert world.data.ncon > 0
    return world


@pytest.mark.parametrize("make", [
    lambda: build_handmade([("sponge", (0.0, 0.0)), ("toy_block", (0.0, 0.0))]),
    _in_motion,
], ids=["at rest", "in motion"])
def test_a_pickled_world_steps_and_grasps_bit_for_bit_as_the_original(make):
    world = make()
    restored = pickle.loads(pickle.dumps(world))
    for w in (world, restored):
        w.step(300)
    np.testing.assert_array_equal(restored.data.qpos, world.data.qpos)
    np.testing.assert_array_equal(restored.data.qvel, world.data.qvel)
    command = GraspCommand(position_m=(0.0, 0.0, 0.06), yaw_rad=0.0, opening_m=0.08)
    a, b = (execute_grasp(w, command, SettleTolerance()) for w in (world, restored))
    assert (a.feedback, a.result, list(a.lifted)) == (b.feedback, b.result, list(b.lifted))
    np.testing.assert_array_equal(restored.positions_m(), world.positions_m())
    np.testing.assert_array_equal(restored.removed, world.removed)


def test_a_kept_world_is_the_built_one_and_is_not_built_again(tmp_path, monkeypatch):
    scenario = load_scenario(write_small_scenario(tmp_path / "small.toml"))
    cache = WorldCache(tmp_path / "worlds")
    built = cache.generate(scenario)
    assert len(list(cache.folder.glob("*.pickle"))) == 1

    def no_build(*args, **kwargs):
        raise AssertionError("built again")

    monkeypatch.setattr(world_cache, "generate_world", no_build)
    kept = cache.generate(scenario)
    try:
        assert (kept.attempt, kept.visible_fractions, kept.hidden_fractions) == (
            built.attempt, built.visible_fractions, built.hidden_fractions)
        assert [o.tag for o in kept.world.objects] == [o.tag for o in built.world.objects]
        pose = pose_look_down(np.array([0.0, 0.0, 0.5]))
        np.testing.assert_array_equal(kept.camera.true_depth(pose), built.camera.true_depth(pose))
        for g in (built, kept):
            g.world.step(200)
        np.testing.assert_array_equal(kept.world.data.qpos, built.world.data.qpos)
        with pytest.raises(AssertionError, match="built again"):  # another seed: a new world
            cache.generate(scenario.model_copy(update={"seed": scenario.seed + 1}))
        monkeypatch.setattr(world_cache, "world_version", lambda: "another version")
        with pytest.raises(AssertionError, match="built again"):
            cache.generate(scenario)
    finally:
        built.camera.close()
        kept.camera.close()


def test_a_scenario_that_cannot_be_built_is_kept_as_its_error(tmp_path, monkeypatch):
    scenario = load_scenario(write_small_scenario(tmp_path / "small.toml"))
    tries = []

    def cannot(*args, **kwargs):
        tries.append(1)
        raise ScenarioError("distractors: the piles did not come to rest")

    monkeypatch.setattr(world_cache, "generate_world", cannot)
    cache = WorldCache(tmp_path / "worlds")
    for _ in range(2):
        with pytest.raises(ScenarioError, match="did not come to rest"):
            cache.generate(scenario)
    assert len(tries) == 1


def test_a_torn_entry_is_built_again_and_the_environment_names_the_cache(tmp_path, monkeypatch,
                                                                        caplog):
    scenario = load_scenario(write_small_scenario(tmp_path / "small.toml"))
    cache = WorldCache(tmp_path / "worlds")
    entry = cache.path(scenario, world_cache.D415_640x480, SettleTolerance())
    entry.parent.mkdir()
    entry.write_bytes(b"half a pickle")
    monkeypatch.setenv(WORLD_CACHE_ENV, str(cache.folder))
    built = build_world(scenario)
    built.camera.close()
    assert "unreadable" in caplog.text
    assert pickle.loads(entry.read_bytes())["attempt"] == built.attempt
    monkeypatch.setenv(WORLD_CACHE_ENV, "")
    assert WorldCache.from_environment() is None


def test_a_cache_that_cannot_be_written_costs_a_warning_not_the_world(tmp_path, caplog):
    scenario = load_scenario(write_small_scenario(tmp_path / "small.toml"))
    blocker = tmp_path / "not a folder"
    blocker.write_text("a file where the cache would go")
    built = WorldCache(blocker).generate(scenario)
    built.camera.close()
    assert built.world.objects and "cannot keep" in caplog.text
    assert list(tmp_path.glob("**/*.part")) == []
