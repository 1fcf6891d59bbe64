"""The learned grasp-success model: its weights, its features, and its chances on real views."""

import numpy as np
import pytest

from fusebot.geometry import pose_look_down
from fusebot.perception import AnalyticGrasps, DepthSegmenter
from fusebot.perception.grasp_success import (
    FEATURES,
    GraspSuccessModel,
    grasp_features,
    load_grasp_success,
)
from fusebot.robot import GraspCommand
from fusebot.search.views import workspace_heightmap
from fusebot.sim.gripper import execute_grasp
from fusebot.sim.robot import SimRobot
from fusebot.sim.scenario import Scenario
from fusebot.sim.world import SettleTolerance


def test_the_shipped_weights_load_and_round_trip(tmp_path):
    model = load_grasp_success()
    assert model.weights.shape == (len(FEATURES),) and np.all(np.isfinite(model.weights))
    chance = np.linspace(0, 1, 11)
    assert np.all(np.diff(model.calibration(chance)) >= 0)  # a calibration keeps the order
    model.save(tmp_path / "copy.npz")
    copy = GraspSuccessModel.load(tmp_path / "copy.npz")
    x = np.random.default_rng(0).normal(size=(5, len(FEATURES))) * model.std + model.mean
    np.testing.assert_allclose(copy.probability(x), model.probability(x))
    np.savez(tmp_path / "other.npz", features=np.array(["a"]), mean=[0.0], std=[1.0],
             weights=[1.0], bias=0.0, knots_quality=[0.0, 1.0],
             knots_success=[0.0, 1.0])
    with pytest.raises(ValueError, match="expects features"):
        GraspSuccessModel.load(tmp_path / "other.npz")
    fields = dict(np.load(tmp_path / "copy.npz"))
    np.savez(tmp_path / "knots.npz", **fields | {"knots_success": fields["knots_success"][::-1]})
    with pytest.raises(ValueError, match="knots.npz: calibration knots: quality must"):
        GraspSuccessModel.load(tmp_path / "knots.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a grasp-success model"):
        GraspSuccessModel.load(tmp_path / "junk.npz")


@pytest.fixture(scope="module")
def view():
    """A real view of one pile of 12 items and its robot (closed after the module)."""
    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=12,
                        tagged_distractors=0, target="toy_block", seed=4)
    with SimRobot(scenario) as robot:
        robot.move_camera(pose_look_down(robot.workspace.center_m + [0.0, 0.0, 0.6]))
        yield robot, workspace_heightmap(robot.capture(), robot.workspace, 0.004)


def test_features_describe_what_the_view_shows(view):
    _, hm = view
    g = AnalyticGrasps(learned_success=False).predict(hm)
    f = grasp_features(hm, g, 0.085, 0.008)
    assert f.shape == (*hm.height_m.shape, len(FEATURES)) and np.all(np.isfinite(f))
    named = dict(zip(FEATURES, np.moveaxis(f, -1, 0), strict=True))
    assert np.all(named["rise_m"] >= named["below_top_m"] - 1e-9)  # 40 mm holds 12 mm
    assert np.all((named["unseen_share"] > -1e-9) & (named["unseen_share"] < 1 + 1e-9))
    fits = g.quality > 0
    assert np.all(named["clearance_m"][fits] > 0)  # the fingers fit: room beside the item


def test_the_chance_is_a_probability_where_the_fingers_fit_and_the_best_grasps_hold(view):
    robot, hm = view
    g = AnalyticGrasps().predict(hm)
    geometric = AnalyticGrasps(learned_success=False).predict(hm)
    assert np.all((g.quality >= 0) & (g.quality <= 1))
    assert np.all(g.quality[geometric.quality == 0] == 0)
    np.testing.assert_array_equal(g.angle_rad, geometric.angle_rad)
    labels = DepthSegmenter().segment(hm)
    best = sorted(((float(g.quality[labels == m].max()), m) for m in np.unique(labels) if m),
                  reverse=True)[:3]
    lifted = 0
    for _, m in best:
        r, c = np.unravel_index(np.argmax(np.where(labels == m, g.quality, -1.0)), labels.shape)
        x, y = hm.xy_m(np.array([r]), np.array([c]))[0]
        command = GraspCommand((float(x), float(y), g.grasp_height_m(hm, r, c)),
                               float(g.angle_rad[r, c]), float(g.width_m[r, c]))
        lifted += bool(execute_grasp(robot.generated.world.copy(), command,
                                     SettleTolerance()).lifted)
    assert best[0][0] > 0.7 and lifted >= 2
