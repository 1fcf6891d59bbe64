"""Several targets in one search: the order in the scenario, the world that buries or
shows each, the map of the remaining targets, the episode that strikes each off, the
one-after-another baseline, the oracle's count for the order, the environment."""

import subprocess
import sys

import numpy as np
import pytest

from fusebot.geometry import VoxelGrid
from fusebot.mapping import OccupancyMap, order_distribution
from fusebot.perception import ColorDetector
from fusebot.policy import WorkAreaView, mask_scores
from fusebot.sim.catalog import TARGET_COLORS, distractor_hue_bands, distractor_rgba
from fusebot.sim.scenario import Scenario, ScenarioError, scenario_from_dict
from fusebot.task import TargetDescription, as_order

#: Two visible targets on a small table: quick to build, and each shows from the scan.
TWO_VISIBLE = dict(workspace_size_m=(0.6, 0.6), piles=1, distractors=10, tagged_distractors=2,
                   seed=1, targets=[{"kind": "toy_block", "visibility": "visible"},
                                    {"kind": "sponge", "visibility": "visible", "tagged": True}])


def test_an_order_is_validated_and_one_target_stays_the_single_target_task():
    single = Scenario(target="sponge", target_tagged=True)
    (spec,) = single.order()
    assert (spec.kind, spec.tagged, spec.visibility.value) == ("sponge", True, "occluded")
    with pytest.raises(ScenarioError, match=r"^scenario: targets: give either targets or target$"):
        scenario_from_dict({"target": "sponge", "targets": [{"kind": "toy_car"}]})
    with pytest.raises(ScenarioError, match=r"^scenario: targets.1.kind: 'anvil' is not one"):
        scenario_from_dict({"targets": [{"kind": "toy_car"}, {"kind": "anvil"}]})
    with pytest.raises(ScenarioError, match="targets: List should have at most 3 items"):
        scenario_from_dict({"targets": [{"kind": "toy_car"}] * 4})
    order = Scenario(piles=3, distractors=30, targets=[{"kind": "toy_car"}] * 3)
    assert sum(order.pile_sizes()) == 33  # each pile holds one target
    assert Scenario(piles=2, distractors=20).pile_sizes() == [11, 10]  # one target: as before


def test_targets_are_told_apart_by_color_and_no_distractor_takes_one():
    with pytest.raises(ValueError, match="two targets of one color"):
        as_order([TargetDescription((0.1, 0.1, 0.1)), TargetDescription((0.1, 0.1, 0.1))])
    assert distractor_hue_bands(1) == [(40.0, 320.0)]
    rng = np.random.default_rng(0)
    detectors = [ColorDetector().for_target(TargetDescription((0.1,) * 3, color=name))
                 for name, _ in TARGET_COLORS]
    image = np.array([[[round(255 * c) for c in rgba[:3]] for _, rgba in TARGET_COLORS]], np.uint8)
    assert [list(d.mask(image)[0]) for d in detectors] == np.eye(3, dtype=bool).tolist()
    others = np.array([[[round(255 * c) for c in distractor_rgba(rng, 3)[:3]]
                        for _ in range(2000)]], np.uint8)
    assert not any(d.mask(others).any() for d in detectors)


def test_the_detectors_hue_is_the_hexcone_models():
    """The detector's HSV, vectorized, is :mod:`colorsys`'s pixel by pixel (grey, black and
    white included: hue 0)."""
    import colorsys

    from fusebot.perception.target import hsv

    rgb = np.random.default_rng(0).integers(0, 256, (40, 50, 3), dtype=np.uint8)
    rgb[0, :4] = [(0, 0, 0), (255, 255, 255), (128, 128, 128), (255, 0, 10)]
    hue, saturation, value = hsv(rgb)
    want = np.array([colorsys.rgb_to_hsv(*(p / 255.0)) for p in rgb.reshape(-1, 3)])
    assert np.allclose(hue.ravel(), want[:, 0] * 360.0, atol=1e-3)
    assert np.allclose(saturation.ravel(), want[:, 1], atol=1e-6)
    assert np.allclose(value.ravel(), want[:, 2], atol=1e-6)


def test_the_order_distribution_is_the_mean_and_an_item_over_two_targets_is_worth_both():
    grid = VoxelGrid((0.0, 0.0, 0.0), 0.025, (4, 4, 2))
    first, second = np.zeros(grid.shape, np.float32), np.zeros(grid.shape, np.float32)
    first[0, 0, 0], second[0, 0, 0] = 0.5, 0.5  # both targets may lie under mask 1
    first[3, 3, 0], second[0, 3, 0] = 0.5, 0.5  # or each elsewhere, under masks 2 and 3
    maps = [OccupancyMap(grid, P, P, P, P) for P in (first, second)]
    mean = order_distribution(maps)
    assert mean.probability.sum() == pytest.approx(1.0)
    assert order_distribution(maps[:1]) is maps[0]
    labels = np.zeros((4, 4), int)
    labels[0, 0], labels[3, 3], labels[3, 0] = 1, 2, 3  # rows are y, columns x
    from fusebot.perception import GraspMap, HeightMap

    hm = HeightMap((0.0, 0.0), 0.025, np.where(labels > 0, 0.02, np.nan).astype(np.float32),
                   np.zeros((4, 4, 3), np.uint8))
    grasps = GraspMap(np.ones((4, 4), np.float32), np.zeros((4, 4), np.float32),
                      np.full((4, 4), 0.08, np.float32), 0.015)
    scores = mask_scores(WorkAreaView(hm, labels, grasps, None, mean))
    assert scores[1] == pytest.approx(scores[2] + scores[3])  # worth the other two together


@pytest.fixture(scope="module")
def two_visible_world():
    from fusebot.sim.generate import generate_world

    built = generate_world(Scenario(**TWO_VISIBLE))
    yield built
    built.camera.close()


def test_the_world_shows_each_target_in_its_own_color(two_visible_world):
    """On a real scan frame: each target's detector finds its own target and not the other."""
    from fusebot.geometry import pose_look_down
    from fusebot.search.views import spot, workspace_heightmap
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.truth import order_oracle_actions, visible_target_xy

    world = two_visible_world.world
    assert [o.name for o in world.objects[:3]] == ["target", "target1", "obj02_" +
                                                   world.objects[2].kind.name]
    assert all(f >= 0.5 for f in two_visible_world.visible_fractions)
    assert order_oracle_actions(world) >= 2
    with SimRobot(Scenario(**TWO_VISIBLE), built=two_visible_world) as robot:
        order = robot.target_descriptions()
        assert [t.color for t in order] == ["red", "green"]
        assert order[0].epc is None and order[1].epc is not None
        detectors = {k: ColorDetector().for_target(t) for k, t in enumerate(order)}
        for k in detectors:
            xy = visible_target_xy(robot.generated.camera, index=k)
            robot.move_camera(pose_look_down(np.array([*xy, 0.6])))  # beyond the 0.3 m min
            hm = workspace_heightmap(robot.capture(), robot.workspace, 0.004)
            _, mask = spot(hm, {k: detectors[k]})
            rows, cols = np.nonzero(mask)
            assert np.linalg.norm(hm.xy_m(rows, cols).mean(axis=0) - xy) < 0.03
            other = detectors[1 - k].detect(hm)
            assert other is None or not (other & mask).any()


def test_an_order_is_searched_and_each_target_struck_off(two_visible_world):
    """At once, one after another (a scan each) and by the oracle: both targets in the
    bin, each struck off by a target grasp that held, every grasp numbered in turn."""
    from fusebot.bench.episode import run_sim_episode

    results = {policy: run_sim_episode(Scenario(**TWO_VISIBLE), policy, built=two_visible_world)
               for policy in ("fusebot", "fusebot-in-turn", "oracle")}
    for result in results.values():
        assert result.retrieved == [True, True] and result.success
        assert result.believed_retrieved == [True, True] and result.believed_success
        aimed = [a.target for a in result.actions if a.kind == "target" and a.holding]
        assert sorted(set(aimed)) == [0, 1]
        assert [a.index for a in result.actions] == list(range(result.n_actions))
        assert all(k in (0, 1) for a in result.actions for k in a.truth["served"])
    scans = {p: r.motion_parts_s["scan"] for p, r in results.items()}
    assert scans["fusebot-in-turn"] == pytest.approx(2 * scans["fusebot"], rel=0.2)


def test_the_environment_says_which_targets_remain(two_visible_world):
    from fusebot.envs import MechanicalSearchEnv

    env = MechanicalSearchEnv(Scenario(**{**TWO_VISIBLE, "targets": None}),
                              targets=TWO_VISIBLE["targets"])
    assert env.observation_space["targets_left"].n == 2
    obs, info = env.reset(seed=1)
    assert obs["targets_left"].tolist() == [1, 1]
    assert [t["color"] for t in info["targets"]] == ["red", "green"]
    env.close()


def test_demo_refuses_a_bad_target_list_in_one_line(tmp_path):
    run = subprocess.run([sys.executable, "-m", "fusebot.cli", "demo", "--targets", "toy_car:red",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert run.returncode != 0 and "Traceback" not in run.stderr
    assert "expected KIND or KIND:tagged, got 'toy_car:red'" in run.stderr
    run = subprocess.run([sys.executable, "-m", "fusebot.cli", "demo", "--targets", "toy_car,anvil",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert run.returncode != 0 and "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and "targets.1.kind" in run.stderr
