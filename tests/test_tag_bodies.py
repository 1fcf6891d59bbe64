"""What the tagged items fill, on a real simulated scan: the body model fills exactly its
item's volume and only unseen space, the paper's kernel far more, the ceiling the truth."""

import numpy as np
import pytest
from conftest import SMALL_WORKSPACE, build_handmade

from fusebot.bench.ceiling import TrueTagBodies
from fusebot.geometry import D415_640x480, VoxelGrid, square_scan_poses
from fusebot.mapping import (
    PaperKernels,
    TagBodyKernels,
    TagKernel,
    VisualMap,
    candidate_areas,
    occupancy_distribution,
)
from fusebot.mapping.tag_bodies import ITEM_VOLUME_SHARE, _fill_to
from fusebot.mapping.visual import UNKNOWN
from fusebot.robot import RGBDFrame
from fusebot.search.scan import workspace_grid
from fusebot.sim.rf_channel import tag_pose_m
from fusebot.task import TargetDescription


@pytest.fixture(scope="module")
def scene(request):
    """A tagged toy ball (7 cm) under a notebook beside the target, scanned noise-free at
    the searcher's 2.5 cm voxels."""
    from fusebot.sim.camera import DepthNoise, WristCamera

    world = build_handmade([("toy_block", (0.0, 0.0)), ("toy_ball", (0.1, 0.0)),
                            ("notebook", (0.1, 0.0)), ("sponge", (-0.12, 0.05))],
                           tagged=(1,))
    camera = WristCamera(world, D415_640x480, DepthNoise(enabled=False))
    request.addfinalizer(camera.close)
    grid = workspace_grid(SMALL_WORKSPACE)
    visual = VisualMap(grid)
    visual.integrate([RGBDFrame(np.zeros((1, 1, 3), np.uint8), camera.true_depth(T), T,
                                camera.intrinsics) for T in square_scan_poses(SMALL_WORKSPACE)])
    ball = world.objects[1]
    tag = TagKernel(tag_pose_m(world, 1)[0], ball.kind.dims_m)
    return world, grid, visual, tag


def test_a_body_fills_its_own_volume_and_only_unseen_space(scene):
    _, grid, visual, tag = scene
    box_m3 = float(np.prod(tag.dims_m))
    whole = TagBodyKernels(volume_share=1.0, fill_seen=False).filled(grid, visual.state, [tag])
    assert whole.min() >= 0 and whole.max() <= 1
    assert np.all(whole[visual.state != UNKNOWN] == 0)
    assert whole.sum() * grid.voxel_size_m**3 == pytest.approx(box_m3, rel=0.01)
    default = TagBodyKernels().filled(grid, visual.state, [tag])  # seen surfaces hold some
    assert np.all(default[visual.state != UNKNOWN] == 0)
    assert 0 < default.sum() * grid.voxel_size_m**3 <= ITEM_VOLUME_SHARE * box_m3 * 1.001


def test_the_papers_kernel_is_unrelated_to_its_items_volume_and_the_body_model_is_not():
    grid = VoxelGrid.covering((-0.3, -0.3, -0.3), (0.3, 0.3, 0.3), 0.01)
    unseen = np.full(grid.shape, UNKNOWN, dtype=np.int8)
    for dims, low, high in (((0.07, 0.07, 0.07), 3.0, 4.0),  # a ball: 3.5 x its box
                            ((0.21, 0.15, 0.012), 0.04, 0.1)):  # a notebook: 0.07 x
        tag = TagKernel(np.zeros(3), np.array(dims))
        box_voxels = np.prod(dims) / grid.voxel_size_m**3
        paper = PaperKernels().filled(grid, unseen, [tag]).sum() / box_voxels
        assert low < paper < high
        body = TagBodyKernels().filled(grid, unseen, [tag]).sum() / box_voxels
        assert body == pytest.approx(ITEM_VOLUME_SHARE, rel=0.01)


def test_the_ceiling_fills_the_true_body_and_the_body_model_lands_on_it(scene):
    world, grid, visual, tag = scene
    truth = TrueTagBodies(world).filled(grid, visual.state, [])
    ball_m3 = 4 / 3 * np.pi * 0.035**3
    assert truth.sum() * grid.voxel_size_m**3 == pytest.approx(ball_m3, rel=0.3)
    C = visual.uncertainty()
    body = TagBodyKernels().filled(grid, visual.state, [tag])
    paper = C * PaperKernels().filled(grid, visual.state, [tag])
    on_ball = (body * truth).sum() / body.sum()
    assert on_ball > 0.3  # measured 0.36: a body beside its tag, on one side of it
    assert on_ball > (paper * truth).sum() / paper.sum()  # the paper's: 0.27
    world.move_to_bin(1)  # a removed item fills nothing
    assert TrueTagBodies(world).filled(grid, visual.state, []).sum() == 0


def test_tagged_bodies_reweigh_the_places_to_look_but_never_remove_one(scene):
    world, grid, visual, _ = scene
    C, target = visual.uncertainty(), TargetDescription(world.objects[0].kind.dims_m)
    truth = TrueTagBodies(world).filled(grid, visual.state, [])  # as much as RF can explain
    plain = candidate_areas(occupancy_distribution(grid, C, None, target))
    explained = candidate_areas(occupancy_distribution(grid, C, truth, target))
    assert len(explained) == len(plain) >= 2
    for a in plain:  # the same places, each found again
        b = min(explained, key=lambda e: np.linalg.norm(e.center_m - a.center_m))
        assert b.n_voxels == a.n_voxels and np.linalg.norm(b.center_m - a.center_m) < 0.01
        under_ball = np.linalg.norm(a.center_m[:2] - tag_pose_m(world, 1)[0][:2]) < 0.05
        assert (b.total_probability < a.total_probability) == under_ball  # reweighed


def test_an_uncertain_or_ambiguous_tag_spreads_or_weighs_its_body_less(scene):
    _, grid, visual, tag = scene
    model = TagBodyKernels(fill_seen=False)  # all of its volume in the unseen space
    sharp = model.filled(grid, visual.state, [tag])
    unsure_x = np.diag([0.06**2, 1e-6, 1e-6])
    loose = model.filled(grid, visual.state, [tag._replace(covariance_m2=unsure_x)])
    assert np.count_nonzero(loose) > np.count_nonzero(sharp)
    assert loose.sum() == pytest.approx(sharp.sum(), rel=0.01)  # the same item, spread
    half = model.filled(grid, visual.state, [tag._replace(weight=0.5)])
    np.testing.assert_allclose(half, 0.5 * sharp, atol=1e-6)


def test_the_water_level_fills_exactly_and_never_above_one():
    g = np.array([1.0, 0.9, 0.5, 0.1, 0.0, 0.05])
    for n in (0.3, 1.0, 2.5, 4.2):
        filled = _fill_to(g, n)
        assert filled.sum() == pytest.approx(n) and filled.max() <= 1 + 1e-12
        assert np.all(np.diff(filled[np.argsort(-g)]) <= 1e-12)  # more likely, fuller
    np.testing.assert_array_equal(_fill_to(g, 9.0), g > 0)  # less room than volume: all
