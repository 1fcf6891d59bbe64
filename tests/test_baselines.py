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
                      np.full((H, W), 0.08, np.float32), 0.015)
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


def test_xray_gq_takes_the_best_mask_among_those_with_a_grasp_above_tau():
    from fusebot.policy.base import NO_GRASP_ABOVE_TAU

    labels = np.zeros((80, 80), int)
    labels[10:40, 10:40] = 1  # holds the most distribution, but grasps poorly
    labels[50:62, 50:62] = 2
    heights = np.where(labels > 0, 0.05, 0.0)
    quality = np.where(labels == 1, 0.1, np.where(labels == 2, 0.99, 0.0))
    gq = XRayPolicy((0.08, 0.05, 0.03), tau=0.8, name="xray-gq")
    choice = gq.choose(_view(labels, heights, quality), None)
    assert choice.mask == 2 and choice.fallback is None
    low = gq.choose(_view(labels, heights, np.minimum(quality, 0.5)), None)
    assert low.mask == 1 and low.fallback == NO_GRASP_ABOVE_TAU


def test_xray_falls_back_to_the_largest_mask_when_no_placement_fits_and_says_so():
    from fusebot.policy.xray import NO_PLACEMENT

    labels = np.zeros((80, 80), int)
    labels[10:16, 10:40] = 1  # strips too narrow to hide the target
    labels[30:34, 10:70] = 2
    heights = np.where(labels > 0, 0.05, 0.0)
    quality = np.where(labels > 0, 0.9, 0.0)
    choice = XRayPolicy((0.10, 0.08, 0.06)).choose(_view(labels, heights, quality), None)
    assert choice.fallback == NO_PLACEMENT
    assert choice.mask == 2  # 240 cells against 180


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
                        tagged_distractors=4, target="toy_block", seed=2)
    seen: dict[str, list[int]] = {}
    for policy in ("fusebot", "xray"):
        hook = lambda i, view, choice, m, p=policy: seen.setdefault(p, []).append(  # noqa: E731
            len(m.localization.estimates)
        )
        run_sim_episode(scenario, policy, on_step=hook)
    assert max(seen["fusebot"]) >= 1
    assert set(seen["xray"]) == {0}


def test_heap_mask_fills_depth_holes_and_drops_specks():
    from fusebot.policy import heap_mask

    h = np.zeros((40, 40))
    h[5:25, 5:25] = 0.05
    h[12:15, 12:15] = np.nan  # a stereo hole inside the heap
    h[35, 35] = 0.02  # one noisy cell on the bare table
    heap = heap_mask(_surface(h))
    assert heap[5:25, 5:25].all()
    assert not heap[35, 35] and heap.sum() == 400


@pytest.fixture(scope="module")
def scanned_piles():
    """A real simulated scan (noisy depth) of two piles, mapped without RF, and its world."""
    from fusebot.robot import RFIDReads
    from fusebot.search import map_scan, run_scan
    from fusebot.search.scan import Scan
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import load_scenario
    from fusebot.task import TagDatabase

    with SimRobot(load_scenario("paper-2piles-20", seed=3)) as robot:
        scan = run_scan(robot, rf_loop=False)
        scan = Scan(scan.frames, RFIDReads.empty())
        mapping = map_scan(scan, robot.workspace, TagDatabase([]), robot.target_description())
        yield robot, mapping


def _on_a_pile(world, xy, margin_m=0.01) -> bool:
    """Whether world xy lies within ``margin_m`` of the footprint of an item on the table."""
    boxes = world.aabbs_m()[world.on_table()]
    inside = np.all((boxes[:, 0, :2] - margin_m <= xy) & (xy <= boxes[:, 1, :2] + margin_m),
                    axis=1)
    return bool(inside.any())


def test_every_xray_largest_and_random_look_falls_on_a_pile_of_a_real_scan(scanned_piles):
    from fusebot.policy import RandomPolicy, SearchMaps, heap_mask

    robot, mapping = scanned_piles
    world = robot.generated.world
    heap_share = heap_mask(mapping.surface).mean()
    assert 0.05 < heap_share < 0.4  # the piles, not the table's voxel layer (was 0.99)
    maps = SearchMaps(mapping.occupancy, mapping.visual, mapping.surface)
    dims = tuple(robot.target_description().dims_m)
    for policy in (XRayPolicy(dims), LargestFirstPolicy(), RandomPolicy()):
        looks = policy.looks(maps, np.random.default_rng(0))
        assert len(looks) >= 2, policy.name  # two piles
        for xy in looks:
            assert _on_a_pile(world, np.asarray(xy)), (policy.name, xy)


def test_xray_distribution_of_a_real_scan_covers_the_buried_target(scanned_piles):
    robot, mapping = scanned_piles
    surface = mapping.surface
    dist = xray_distribution(surface, tuple(robot.target_description().dims_m))
    assert dist.sum() == pytest.approx(1.0)
    row, col = surface.cell_of(robot.generated.world.positions_m()[0, :2])
    assert dist[row, col] > 0  # the target lies where a placement fits under the heap
    assert dist[row, col] > np.median(dist[dist > 0]) / 4
