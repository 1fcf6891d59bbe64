"""Alg. 1: the scoring equations, the tau fallback, the episode limits, an end-to-end run."""

import time

import numpy as np
import pytest
from conftest import write_small_scenario

from fusebot.geometry import D415_640x480, VoxelGrid, Workspace
from fusebot.mapping import OccupancyMap
from fusebot.perception import AnalyticGrasps, ColorDetector, DepthSegmenter, GraspMap, HeightMap
from fusebot.policy import (
    ExpectedPayoffPolicy,
    FuseBotPolicy,
    GraspSuccess,
    WorkAreaView,
    mask_scores,
)
from fusebot.robot import GraspFeedback, RFIDReads, RGBDFrame
from fusebot.search import run_scan
from fusebot.search.episode import NO_ROOM_LEFT, EpisodeConfig, run_episode
from fusebot.search.records import EpisodeResult
from fusebot.task import TagDatabase, TargetDescription

GRID = VoxelGrid((0.0, 0.0, 0.0), 0.025, (4, 4, 6))


def _view(labels, quality, heights, P):
    H, W = labels.shape
    hm = HeightMap((0.0, 0.0), 0.025, heights.astype(np.float32), np.zeros((H, W, 3), np.uint8))
    grasps = GraspMap(quality.astype(np.float32), np.zeros((H, W), np.float32),
                      np.full((H, W), 0.08, np.float32), 0.015)
    occ = OccupancyMap(GRID, P, P, P, P.astype(np.float32))
    return WorkAreaView(hm, labels, grasps, None, occ)


def test_mask_score_matches_eq_1_by_hand():
    P = np.zeros(GRID.shape, np.float32)
    P[1, 2, :] = [0.1, 0.2, 0.3, 0.05, 0.0, 0.0]  # one column, voxels centered 1.25 ... cm
    labels = np.zeros((4, 4), int)
    labels[2, 1] = 1  # row = y index 2, col = x index 1: the column above
    heights = np.full((4, 4), np.nan)
    heights[2, 1] = 0.0625  # the mask's top: center of the third voxel (z index 2)
    s = mask_scores(_view(labels, np.zeros((4, 4)), heights, P), gamma=0.95)
    z = (np.arange(6) + 0.5) * 0.025
    expected = sum(0.95 ** ((0.0625 - z[k]) / 0.025) * P[1, 2, k] for k in range(3))
    assert s[1] == pytest.approx(expected, rel=1e-5)
    assert expected == pytest.approx(0.95**2 * 0.1 + 0.95 * 0.2 + 0.3)


def _two_masks(q1, q2):
    P = np.zeros(GRID.shape, np.float32)
    P[0, 0, :2] = 0.6  # mask 1's column holds more probability
    P[3, 3, :2] = 0.2
    labels = np.zeros((4, 4), int)
    labels[0, 0], labels[3, 3] = 1, 2
    quality = np.zeros((4, 4))
    quality[0, 0], quality[3, 3] = q1, q2
    heights = np.where(labels > 0, 0.05, np.nan)
    return _view(labels, quality, heights, P)


def test_tau_selects_among_good_grasps_and_falls_back_to_the_best_score():
    policy = FuseBotPolicy()
    rng = np.random.default_rng(0)
    assert policy.choose(_two_masks(0.5, 0.9), rng).mask == 2  # only mask 2 beats tau
    assert policy.choose(_two_masks(0.95, 0.9), rng).mask == 1  # both do: the best score
    fallback = policy.choose(_two_masks(0.5, 0.3), rng)  # neither: best score regardless
    assert fallback.mask == 1 and fallback.grasp_quality == pytest.approx(0.5)


def test_expected_payoff_weighs_the_score_by_the_calibrated_chance_of_holding():
    """Mask 1 holds 3x mask 2's mass. The default quality is a chance already (identity
    calibration): 0.35 x 3 > 0.85 picks mask 1. Through the calibration measured for the
    geometric quality (0.35 -> 0.22, 0.85 -> 0.81), mask 2."""
    rng = np.random.default_rng(0)
    policy = ExpectedPayoffPolicy()
    assert policy.grasp_success(0.35) == pytest.approx(0.35)
    assert policy.choose(_two_masks(0.35, 0.85), rng).mask == 1
    geometric = GraspSuccess((0.05, 0.35, 0.85, 0.95), (0.05, 0.22, 0.81, 0.89))
    calibrated = ExpectedPayoffPolicy(grasp_success=geometric)
    choice = calibrated.choose(_two_masks(0.35, 0.85), rng)
    assert choice.mask == 2
    assert choice.scores[1] == pytest.approx(choice.scores[2] * 3 * 0.22 / 0.81, rel=1e-3)
    assert calibrated.choose(_two_masks(0.95, 0.9), rng).mask == 1


@pytest.mark.parametrize("knots", [((0.0,), (0.5,)), ((0.0, 1.0), (0.5, 0.4)),
                                   ((0.0, 1.0), (0.0, float("nan"))), ((0.5, 0.2), (0.1, 0.2)),
                                   ((0.0, 1.5), (0.0, 1.0))])
def test_a_grasp_calibration_that_is_not_one_is_refused(knots):
    with pytest.raises(ValueError, match="quality"):
        GraspSuccess(*knots)


class BlockRobot:
    """A Robot with a 6 x 6 x 4 cm block on a table, seen by an ideal pinhole camera, whose
    gripper never (or always) holds something; the target is never seen."""

    def __init__(self, holds: bool) -> None:
        self.holds = holds
        self._T = np.eye(4)
        self.grasps = 0
        self.workspace = Workspace.centered(0.4, 0.4)
        self.intrinsics = D415_640x480

    def move_camera(self, T):
        self._T = np.asarray(T)

    def capture(self):
        K, T = self.intrinsics, self._T
        v, u = np.mgrid[0 : K.height, 0 : K.width]
        rays = np.stack([(u + 0.5 - K.cx) / K.fx, (v + 0.5 - K.cy) / K.fy, np.ones(u.shape)], -1)
        d_world = rays @ T[:3, :3].T
        cam_z = T[2, 3]
        t_table = cam_z / -d_world[..., 2]
        t_top = (cam_z - 0.04) / -d_world[..., 2]
        hit = T[:3, 3] + t_top[..., None] * d_world
        on_block = np.all(np.abs(hit[..., :2]) < 0.03, axis=-1)
        depth = np.where(on_block, t_top, t_table).astype(np.float32)
        rgb = np.full((K.height, K.width, 3), 120, np.uint8)
        return RGBDFrame(rgb, depth, T.copy(), K)

    def read_rfid(self):
        return RFIDReads.empty()

    def grasp(self, command):
        self.grasps += 1
        return GraspFeedback(0.05 if self.holds else 0.0, self.holds)

    @property
    def motion_time_s(self):
        return 1.0


def _run(holds, target_m: float = 0.03):
    robot = BlockRobot(holds)
    result = EpisodeResult("fusebot", "block", 0)
    run_episode(robot, TargetDescription((target_m,) * 3), TagDatabase(), FuseBotPolicy(),
                result, np.random.default_rng(0), EpisodeConfig())
    return robot, result


def test_the_search_does_not_dig_where_its_map_leaves_no_room_for_the_target():
    """A 10 cm cube cannot lie under a 6 x 6 x 4 cm block, the only space the camera has
    not seen: the search stops before its first grasp and says why."""
    robot, result = _run(holds=True, target_m=0.10)
    assert robot.grasps == 0 and result.failure_reason == NO_ROOM_LEFT


def test_five_consecutive_empty_grasps_end_the_episode():
    robot, result = _run(holds=False)
    assert robot.grasps == 5 and result.n_actions == 5
    assert "5 consecutive" in result.failure_reason
    assert not result.believed_success


def test_fifteen_grasp_actions_end_the_episode():
    robot, result = _run(holds=True)
    assert robot.grasps == 15 and result.n_actions == 15
    assert "15 grasp actions" in result.failure_reason
    assert len(result.actions) == 15 and all(a.kind == "extract" for a in result.actions)


def test_an_actions_step_time_is_the_searchers_not_the_robots():
    """Each action's planning_time_s covers the choice and the update after the grasp but
    none of the robot's calls: with a grasp that takes 0.3 s, the steps still sum to less
    than the episode's own planning time (which adds the scan's mapping)."""

    class SlowGrasps(BlockRobot):
        def grasp(self, command):
            time.sleep(0.3)
            return super().grasp(command)

    robot = SlowGrasps(holds=False)
    result = EpisodeResult("fusebot", "block", 0)
    run_episode(robot, TargetDescription((0.03, 0.03, 0.03)), TagDatabase(), FuseBotPolicy(),
                result, np.random.default_rng(0), EpisodeConfig())
    steps = [a.planning_time_s for a in result.actions]
    assert len(steps) == 5 and min(steps) > 0
    assert sum(steps) < result.planning_time_s
    assert result.robot_time_s > 5 * 0.3


def test_perception_on_a_synthetic_height_map():
    h = np.zeros((60, 60), np.float32)
    h[10:25, 10:25] = 0.04  # a 6 cm block
    h[35:50, 30:45] = 0.05  # another one
    h[5:55, 50:58] = 0.02  # a long 3 cm-wide strip
    rgb = np.full((60, 60, 3), 100, np.uint8)
    rgb[10:25, 10:25] = (220, 20, 15)
    hm = HeightMap((0.0, 0.0), 0.004, h, rgb)
    labels = DepthSegmenter().segment(hm)
    assert len(np.unique(labels[labels > 0])) == 3
    assert len(np.unique(labels[10:25, 10:25])) == 1
    red = ColorDetector().detect(hm)
    assert red is not None and red[17, 17] and not red[40, 40]
    sliver = rgb.copy()
    sliver[10:25, 10:25] = 100
    sliver[10:15, 10:15] = (220, 20, 15)  # 5 x 5 cells, 4 cm^2: a buried target's corner
    assert ColorDetector().detect(HeightMap((0.0, 0.0), 0.004, h, sliver))[12, 12]
    sliver[10:15, 10:15] = 100
    sliver[10:13, 10:14] = (220, 20, 15)  # 3 x 4 cells, 1.9 cm^2: a speck, not a target
    assert ColorDetector().detect(HeightMap((0.0, 0.0), 0.004, h, sliver)) is None
    grasps = AnalyticGrasps().predict(hm)
    assert grasps.quality[17, 17] > 0.8  # a 6 cm block in the open: graspable
    assert grasps.quality[30, 30] == 0  # the table: nothing to grasp
    assert grasps.width_m[17, 17] <= 0.085


def test_episode_in_the_world_retrieves_a_visible_target():
    from fusebot.bench.episode import run_sim_episode
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=2, target="toy_block",
                        target_visibility="visible", seed=1)
    result = run_sim_episode(scenario, "fusebot")
    assert result.success
    assert result.actions[-1].kind == "target"
    assert "target" in result.actions[-1].lifted
    assert result.motion_time_s > 0
    parts = result.motion_parts_s  # every second of motion is told by what it was for
    assert sum(parts.values()) == pytest.approx(result.motion_time_s)
    assert parts["scan"] > 0 and parts["grasps"] > 0 and parts["views_after_grasps"] > 0


def test_the_scan_spots_a_visible_target_and_each_view_is_cut_to_what_it_sees():
    """On real scan frames of a small world: the target's blob lies over the target, and a
    view's height map is the full footprint's on the cells it keeps, NaN on the rest."""
    from fusebot.geometry import pose_look_down
    from fusebot.perception import heightmap_from_frame
    from fusebot.search.views import target_in_frames, workspace_heightmap
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.9, 0.9), piles=1, distractors=10,
                        tagged_distractors=0, target="toy_block",
                        target_visibility="visible", seed=2)
    cfg = EpisodeConfig()
    with SimRobot(scenario) as robot:
        scan = run_scan(robot, rf_loop=False)
        spotted = target_in_frames(scan.frames, robot.workspace, cfg.heightmap_cell_m,
                                   {0: ColorDetector()})
        truth = robot.generated.world.positions_m()[0, :2]
        assert spotted is not None and np.linalg.norm(spotted - truth) < 0.04
        corner = robot.workspace.center_m + [0.3, 0.3, 0.0]
        robot.move_camera(pose_look_down(corner + [0.0, 0.0, 0.45]))
        frame = robot.capture()
    cut = workspace_heightmap(frame, robot.workspace, 0.004)
    full = heightmap_from_frame(frame, *robot.workspace.footprint_xy_m, 0.004)
    assert cut.height_m.size < 0.6 * full.height_m.size
    r0, c0 = full.cell_of(np.add(cut.origin_m, 0.002))
    H, W = cut.height_m.shape
    np.testing.assert_array_equal(cut.height_m, full.height_m[r0 : r0 + H, c0 : c0 + W])
    outside = np.ones(full.height_m.shape, bool)
    outside[r0 : r0 + H, c0 : c0 + W] = False
    assert not np.isfinite(full.height_m[outside]).any()


def test_cli_demo_and_map_write_their_files(tmp_path):
    for extra in ("rerun", "pyoctomap"):
        pytest.importorskip(extra, reason="the rerun and octomap extras")
    import json

    from fusebot.cli import main

    scenario = write_small_scenario(tmp_path / "small.toml")
    out = tmp_path / "demo"
    rrd = out / "episode.rrd"
    assert main(["demo", "--scenario", str(scenario), "--out", str(out), "--rrd", str(rrd)]) == 0
    record = json.loads((out / "episode.json").read_text(), parse_constant=_reject)
    assert record["success"] and record["n_actions"] == len(record["actions"]) >= 1
    assert {"motion_time_s", "planning_time_s", "oracle_actions", "policy", "seed",
            "scenario", "failure_reason"} <= set(record)
    assert len(list(out.glob("step_*.png"))) == record["n_actions"]
    # The 3D recording holds every frame (the scan's 9, one after each grasp, the looks),
    # every grasp, and the map and tags at each step, on the world's clock.
    rows = _rerun_rows(rrd)
    assert rows["/world/camera/rgb"] >= 9 + record["n_actions"]
    assert rows["/world/grasps"] == record["n_actions"]
    for entity in ("/world/map/occupied", "/world/map/distribution", "/world/tags",
                   "/world/antenna_path", "/world/camera/depth"):
        assert rows[entity] >= 1, entity
    bt = tmp_path / "map" / "visual.bt"
    assert main(["map", "--scenario", str(scenario), "--out", str(tmp_path / "map"),
                 "--octomap", str(bt), "--rrd", str(tmp_path / "map" / "map.rrd")]) == 0
    assert (tmp_path / "map" / "rf_visual_map.png").stat().st_size > 10_000
    assert bt.stat().st_size > 100 and _rerun_rows(tmp_path / "map" / "map.rrd")["/world/tags"]


def test_the_demo_says_what_each_grasp_lifted_and_leaves_no_earlier_run_beside_its_own(
        tmp_path, capsys):
    """Every grasp slips (a fault), so each comes up empty and the second in a row ends
    the episode: the step lines said nothing of an empty grasp, and a reused --out kept
    the pictures of an earlier, longer run beside the new episode.json."""
    import json

    from fusebot.cli import main

    scenario = write_small_scenario(tmp_path / "small.toml")
    config = tmp_path / "slip.toml"
    config.write_text("[faults]\ngrasp_slip = 1.0\n[episode]\nmax_consecutive_failures = 2\n")
    out = tmp_path / "demo"
    out.mkdir()
    for k in range(1, 7):  # an earlier run of six steps
        (out / f"step_{k:02d}.png").write_bytes(b"an earlier run's")
    (out / "notes.txt").write_text("mine")  # not the command's: kept
    capsys.readouterr()
    assert main(["demo", "--scenario", str(scenario), "--config", str(config),
                 "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    record = json.loads((out / "episode.json").read_text())
    assert record["n_actions"] == 2 and not any(a["holding"] for a in record["actions"])
    steps = [k for k, line in enumerate(lines) if line.startswith("step ")]
    assert [lines[k + 1].strip() for k in steps] == ["came up empty"] * 2, lines
    assert sorted(p.name for p in out.iterdir()) == ["episode.json", "notes.txt",
                                                     "step_01.png", "step_02.png"]
    assert b"earlier" not in (out / "step_02.png").read_bytes()


def _rerun_rows(path) -> dict[str, int]:
    """Rows logged per entity path in a Rerun recording."""
    from rerun.chunk import RrdReader

    rows: dict[str, int] = {}
    for chunk in RrdReader(path).stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def _reject(constant):
    raise ValueError(f"not JSON: {constant}")


class PathRobot(BlockRobot):
    """A BlockRobot that records where its camera went."""

    def __init__(self) -> None:
        super().__init__(holds=False)
        self.visited = []

    def move_camera(self, T):
        super().move_camera(T)
        self.visited.append(np.asarray(T)[:3, 3].copy())


@pytest.mark.parametrize("rf_loop", [True, False])
def test_the_scan_goes_round_the_workspace_edges_for_rf_only(rf_loop):
    robot = PathRobot()
    scan = run_scan(robot, rf_loop=rf_loop)
    assert len(scan.frames) == 9  # the overview and the square's 8 stops, either way
    reach = np.abs(np.array(robot.visited)[:, :2]).max(axis=0)
    edges = np.array([robot.workspace.x_max_m, robot.workspace.y_max_m])
    np.testing.assert_allclose(reach, edges if rf_loop else edges - 0.15)
