"""The baselines: X-Ray's analytic distribution and choice, naive extraction, largest-first,
and that a policy without RF never gets an RF read."""

import numpy as np
import pytest

from fusebot.geometry import VoxelGrid
from fusebot.mapping import OccupancyMap
from fusebot.perception import GraspMap, HeightMap
from fusebot.policy import LargestFirstPolicy, NaivePolicy, WorkAreaView, XRayPolicy
from fusebot.policy.xray import footprint, xray_distribution

CELL = 0.005


def _surface(height: np.ndarray) -> HeightMap:
    h = height.astype(np.float32)
    return HeightMap((0.0, 0.0), CELL, h, np.zeros((*h.shape, 3), np.uint8))


def test_footprint_area_is_the_rectangle_within_a_cell_whatever_the_yaw():
    for yaw in np.linspace(0, np.pi, 7):
        area = footprint(0.10, 0.04, yaw, CELL).sum() * CELL**2
        assert (0.10 - CELL) * (0.04 - CELL) <= area <= (0.10 + CELL) * (0.04 + CELL)


def test_xray_distribution_lives_where_the_target_fits_under_the_heap():
    h = np.zeros((80, 80))
    h[10:30, 10:70] = 0.05  # a 10 x 30 cm heap
    h[50:56, 10:70] = 0.05  # a 3 cm wide strip: too narrow for a 5 cm wide target
    d = xray_distribution(_surface(h), (0.10, 0.05, 0.03))
    assert d.sum() == pytest.approx(1.0)
    assert d[h == 0].sum() == 0  # never on the table
    assert d[50:56].sum() < 1e-3  # the strip cannot hide it (only its 3 cm face fits)
    assert d[20, 40] > d[11, 11]  # the heap's middle is covered by more placements
    assert xray_distribution(_surface(np.zeros((40, 40))), (0.1, 0.05, 0.03)).sum() == 0


def _view(labels, heights, quality, P=None, grid=None):
    H, W = labels.shape
    hm = HeightMap((0.0, 0.0), CELL, heights.astype(np.float32), np.zeros((H, W, 3), np.uint8))
    grasps = GraspMap(quality.astype(np.float32), np.zeros((H, W), np.float32),
                      np.full((H, W), 0.08, np.float32), 0.015)  # fmt: skip
    grid = grid or VoxelGrid((0.0, 0.0, 0.0), 0.025, (16, 16, 4))
    P = np.zeros(grid.shape, np.float32) if P is None else P
    return WorkAreaView(hm, labels, grasps, None, OccupancyMap(grid, P, P, P, P))


def test_xray_removes_the_mask_holding_most_distribution_regardless_of_grasp_quality():
    labels = np.zeros((80, 80), int)
    labels[10:40, 10:40] = 1  # a big object: most placements hide under it
    labels[50:62, 50:62] = 2  # a small one, easy to grasp
    heights = np.where(labels > 0, 0.05, 0.0)
    quality = np.where(labels == 1, 0.1, np.where(labels == 2, 0.99, 0.0))
    choice = XRayPolicy((0.08, 0.05, 0.03)).choose(_view(labels, heights, quality), None)
    assert choice.mask == 1 and choice.grasp_quality == pytest.approx(0.1)
    assert choice.scores[1] > choice.scores[2]


def test_largest_first_takes_the_largest_mask():
    labels = np.zeros((80, 80), int)
    labels[5:15, 5:15], labels[30:60, 30:60] = 1, 2
    heights = np.where(labels > 0, 0.04, 0.0)
    quality = np.where(labels == 1, 0.9, np.where(labels == 2, 0.5, 0.0))
    assert LargestFirstPolicy().choose(_view(labels, heights, quality), None).mask == 2


def test_naive_grasps_within_5_cm_of_the_most_probable_voxel():
    labels = np.zeros((80, 80), int)
    labels[0:20, 0:20], labels[60:80, 60:80] = 1, 2
    heights = np.where(labels > 0, 0.04, 0.0)
    quality = np.where(labels == 1, 0.99, np.where(labels == 2, 0.6, 0.0))  # mask 1 grasps best
    grid = VoxelGrid((0.0, 0.0, 0.0), 0.025, (16, 16, 4))
    P = np.zeros(grid.shape, np.float32)
    P[14, 14, 0] = 1.0  # voxel at (0.36, 0.36): under mask 2
    choice = NaivePolicy().choose(_view(labels, heights, quality, P, grid), None)
    assert choice.mask == 2
    assert np.linalg.norm(np.asarray(choice.command.position_m[:2]) - 0.3625) <= 0.05 + CELL


def test_a_policy_without_rf_never_sees_a_localized_tag():
    from fusebot.bench.episode import run_sim_episode
    from fusebot.sim.scenario import Scenario

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=10,
                        tagged_distractors=4, target="toy_block", seed=2)  # fmt: skip
    seen: dict[str, list[int]] = {}
    for policy in ("fusebot", "xray"):
        hook = lambda i, view, choice, m, p=policy: seen.setdefault(p, []).append(  # noqa: E731
            len(m.localization.estimates)
        )
        run_sim_episode(scenario, policy, on_step=hook)
    assert max(seen["fusebot"]) >= 1
    assert set(seen["xray"]) == {0}


def test_surface_of_the_visual_map_is_the_top_of_its_highest_occupied_voxel():
    from fusebot.mapping import VisualMap
    from fusebot.mapping.visual import OCCUPIED
    from fusebot.policy import heap_looks, surface_heightmap

    grid = VoxelGrid((0.0, 0.0, 0.0), 0.025, (8, 6, 4))
    visual = VisualMap(grid)
    visual.state[2, 1, :3] = OCCUPIED  # a column three voxels high at x index 2, y index 1
    visual.state[6, 4, 0] = OCCUPIED
    surface = surface_heightmap(visual)
    assert surface.height_m.shape == (6, 8)  # rows are y
    assert surface.height_m[1, 2] == pytest.approx(0.075)
    assert surface.height_m[4, 6] == pytest.approx(0.025)
    assert surface.height_m[0, 0] == 0  # unknown but never occupied: the table
    looks = heap_looks(surface)
    assert len(looks) == 2
    np.testing.assert_allclose(looks[0], [0.0625, 0.0375])
