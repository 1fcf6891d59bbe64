"""The Gymnasium environment on real simulated worlds: Gymnasium's own checker, the
benchmark's rewards and limits, and the example agent."""

import runpy
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from fusebot.envs import ENV_ID, MechanicalSearchEnv  # noqa: E402
from fusebot.search.episode import EpisodeConfig  # noqa: E402
from fusebot.sim.scenario import Scenario  # noqa: E402

#: A small world that builds fast: one pile, the target in view.
SMALL = Scenario(workspace_size_m=(0.5, 0.5), piles=1, distractors=10, tagged_distractors=2,
                 target="toy_block", target_visibility="visible")


@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")  # grasps are in meters
def test_the_environment_passes_gymnasiums_checker():
    env = MechanicalSearchEnv(SMALL, max_reads=2048)
    check_env(env, skip_render_check=True)
    env.close()


def test_reset_is_reproducible_and_the_observation_holds_the_scan():
    env = gym.make(ENV_ID, scenario=SMALL, max_reads=2048)
    first, info = env.reset(seed=5)
    again, _ = env.reset(seed=5)
    for key in ("rgb", "depth_m", "rf_phase_rad", "rf_tag"):
        np.testing.assert_array_equal(first[key], again[key])
    n = int(first["rf_count"])
    assert 0 < n <= 2048 and env.observation_space.contains(first)
    assert np.all(first["rf_tag"][:n] >= 0) and np.all(first["rf_tag"][n:] == -1)
    assert len(info["epcs"]) == 2 and info["n_actions"] == 0
    env.close()


def test_grasps_cost_and_the_benchmarks_limits_end_the_episode():
    """Empty grasps at a bare corner cost 1/15 each and five in a row terminate; a grasp on
    the target (placed by truth here, at the first of four yaws that holds it: it may lie
    tilted on its pile) earns 1 and terminates with success."""
    env = MechanicalSearchEnv(SMALL, max_reads=512)
    env.reset(seed=2)
    ws = SMALL.workspace
    corner = np.array([ws.x_min_m + 0.01, ws.y_min_m + 0.01, 0.01, 0.0, 0.085], np.float32)
    limit = EpisodeConfig().max_consecutive_failures
    for k in range(limit):
        _, reward, terminated, truncated, info = env.step(corner)
        assert reward == pytest.approx(-1 / 15) and not info["holding"] and not truncated
        assert terminated is (k == limit - 1)
    _, info = env.reset(seed=2)
    assert info["n_actions"] == 0 and not info["success"]
    for yaw in np.linspace(0.0, np.pi, 4, endpoint=False):  # the first yaw that holds it
        x, y, z = env.unwrapped._robot.generated.world.positions_m()[0]  # the target's center
        _, reward, terminated, _, info = env.step(np.array([x, y, z - 0.01, yaw, 0.085],
                                                           np.float32))
        if info["holding"]:
            break
    assert info["success"] and terminated and reward == pytest.approx(1 - 1 / 15)
    env.close()


def test_the_example_agent_runs_episodes_to_their_end():
    script = Path(__file__).parents[1] / "examples" / "gym_agent.py"
    agent = runpy.run_path(str(script))
    env = MechanicalSearchEnv(SMALL, max_reads=512)
    (summary,) = agent["run"](env, episodes=1, seed=0)
    env.close()
    assert summary["grasps"] >= 1
    assert summary["return"] == pytest.approx(summary["success"] - summary["grasps"] / 15)


def test_an_action_outside_the_space_is_refused_naming_its_component():
    env = MechanicalSearchEnv(SMALL, max_reads=512)
    env.reset(seed=2)
    far = np.array([5.0, 0.0, 0.02, 0.0, 0.085], np.float32)  # 5 m off the table
    x = SMALL.workspace.x_max_m
    with pytest.raises(ValueError, match=rf"action: x_m 5 is outside \[-{x:.4g}, {x:.4g}\]"):
        env.step(far)
    assert env.unwrapped._actions == 0  # nothing was grasped
    env.close()
