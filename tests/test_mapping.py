"""RF-Visual mapping on tiny scenes with a known answer."""

import numpy as np
import pytest
from conftest import build_handmade
from scipy import ndimage
from scipy.spatial.transform import Rotation

from fusebot.geometry import (
    CameraIntrinsics,
    D415_640x480,
    VoxelGrid,
    points_from_depth,
    pose_look_down,
)
from fusebot.mapping import (
    AMBIGUOUS_WEIGHT,
    OccupancyMap,
    PaperKernels,
    TagKernel,
    VisualMap,
    candidate_areas,
    occupancy_distribution,
    rf_certainty,
    rf_kernel,
    target_kernel,
)
from fusebot.mapping.visual import FREE, OCCUPIED, UNKNOWN
from fusebot.perception import heightmap_from_frame, top_surface
from fusebot.robot import RGBDFrame
from fusebot.sim.camera import WristCamera
from fusebot.task import TargetDescription

GRID = VoxelGrid.covering((-0.3, -0.3, 0.0), (0.3, 0.3, 0.3), 0.01)
TOP = pose_look_down(np.array([0.0, 0.0, 0.75]))


def frame(camera, T):
    return RGBDFrame(np.zeros((1, 1, 3), np.uint8), camera.true_depth(T), T, camera.intrinsics)


@pytest.fixture(scope="module")
def box_world():
    return build_handmade([("toy_block", (0.2, 0.2)), ("small_box", (0.0, 0.0))])


def test_box_hides_exactly_its_underside(box_world, perfect_camera):
    camera = perfect_camera(box_world)
    vm = VisualMap(GRID)
    vm.integrate([frame(camera, TOP)])
    lo, hi = box_world.aabbs_m()[1]
    c = GRID.centers_m()
    under = np.all((c[..., :2] > lo[:2] + 0.01) & (c[..., :2] < hi[:2] - 0.01), axis=-1) & (
        c[..., 2] < hi[2] - 0.01
    )
    assert np.all(vm.state[under] == UNKNOWN)  # the box's inside and underside
    in_view = np.all(np.abs(c[..., :2]) < 0.15, axis=-1)  # in the view up to z = 0.3 m
    assert np.all(vm.state[in_view & (c[..., 2] > hi[2] + 0.02)] == FREE)  # above the box
    open_table = (np.abs(c[..., 0]) > 0.12) & (np.abs(c[..., 1]) > 0.12) & (c[..., 2] < 0.01)
    open_table &= np.linalg.norm(c[..., :2] - [0.2, 0.2], axis=-1) > 0.06
    assert np.mean(vm.state[open_table] == OCCUPIED) > 0.9  # the table top is seen
    # Hidden volume in view is the items' columns, not more: a view from straight above
    # casts no shadow beyond the footprint.
    assert np.mean(vm.state[in_view] == UNKNOWN) < 0.05


def test_the_rendered_camera_projects_as_opencv_does(box_world, perfect_camera):
    """The box's top face, seen from off its axis, is centered on the pixel OpenCV's
    pinhole formula (u = fx x / z + cx, pixel centers at integers) gives its center."""
    camera = perfect_camera(box_world)
    T = pose_look_down(np.array([0.08, -0.05, 0.6]), 0.4)
    depth = camera.true_depth(T)
    lo, hi = box_world.aabbs_m()[1]
    center_cam = np.linalg.inv(T) @ [*(lo[:2] + hi[:2]) / 2, hi[2], 1.0]
    top = np.abs(depth - center_cam[2]) < 1e-3
    rows, cols = np.nonzero(top)
    K = camera.intrinsics
    u = K.fx * center_cam[0] / center_cam[2] + K.cx
    v = K.fy * center_cam[1] / center_cam[2] + K.cy
    assert top.sum() > 500
    assert abs(cols.mean() - u) < 0.2 and abs(rows.mean() - v) < 0.2


def test_the_simulated_camera_refuses_intrinsics_it_cannot_render(box_world):
    off_center = CameraIntrinsics(640, 480, 615.0, 615.0, 318.2, 243.9)
    with pytest.raises(ValueError, match="intrinsics: .*principal"):
        WristCamera(box_world, off_center)


def test_oblique_view_adds_the_shadow(box_world, perfect_camera):
    camera = perfect_camera(box_world)
    side = pose_look_down(np.array([-0.25, 0.0, 0.75]))
    side_only, with_side = VisualMap(GRID), VisualMap(GRID)
    side_only.integrate([frame(camera, side)])
    with_side.integrate([frame(camera, TOP), frame(camera, side)])
    c = GRID.centers_m()
    # Seen from x = -0.25 m, 0.75 m up, the 6 cm box hides the table to x = 0.087 m.
    shadow = (c[..., 0] > 0.062) & (c[..., 0] < 0.08) & (np.abs(c[..., 1]) < 0.02)
    shadow &= c[..., 2] < 0.01
    assert np.mean(side_only.state[shadow] == UNKNOWN) > 0.9  # behind the box, seen from -x
    assert np.mean(with_side.state[shadow] == UNKNOWN) < 0.1  # the top view fills it in


def test_local_update_frees_a_removed_surface(box_world, perfect_camera):
    camera = perfect_camera(box_world)
    vm = VisualMap(GRID)
    vm.integrate([frame(camera, TOP)])
    lo, hi = box_world.aabbs_m()[1]
    surface = GRID.indices_from_points(np.array([[0.0, 0.0, hi[2] - 0.005]]))[0][0]
    assert vm.state[tuple(surface)] == OCCUPIED
    box_world.move_to_bin(1)
    center = np.array([0.0, 0.0, 0.05])
    cube = vm.local_update([frame(camera, TOP)], center - 0.05, center + 0.05)
    assert cube.sum() == 10**3  # a 10 cm cube of 1 cm voxels
    assert vm.state[tuple(surface)] == FREE
    table = GRID.indices_from_points(np.array([[0.0, 0.0, 0.005]]))[0][0]
    assert vm.state[tuple(table)] == OCCUPIED  # the table under the box is now seen
    far = GRID.indices_from_points(np.array([[-0.15, -0.15, 0.005]]))[0][0]
    assert vm.state[tuple(far)] != UNKNOWN  # outside the cube nothing was forgotten


def test_rf_kernel_matches_a_naive_loop():
    grid = VoxelGrid.covering((0, 0, 0), (0.2, 0.15, 0.1), 0.025)
    tag, dims = np.array([0.08, 0.07, 0.03]), np.array([0.12, 0.04, 0.06])
    fast = rf_kernel(grid, tag, dims)
    slow = np.zeros(grid.shape)
    for idx in np.ndindex(*grid.shape):
        r = np.linalg.norm(grid.points_from_indices(np.array(idx)) - tag)
        slow[idx] = -np.exp(-(r**2) / (2 * 0.04**2)) if r <= 0.12 else 0.0
    np.testing.assert_allclose(fast, slow, atol=1e-6)
    assert fast.min() >= -1 and fast.max() == 0


def test_fft_convolution_matches_direct():
    grid = VoxelGrid.covering((0, 0, 0), (0.3, 0.3, 0.15), 0.025)
    rng = np.random.default_rng(0)
    C = (rng.random(grid.shape) > 0.5).astype(np.float32)
    target = TargetDescription((0.1, 0.05, 0.05))
    occ = occupancy_distribution(grid, C, None, target)
    direct = ndimage.convolve(C, target_kernel(0.025, np.array(target.dims_m)), mode="constant")
    expected = direct * (C > 0)
    np.testing.assert_allclose(occ.probability, expected / expected.sum(), atol=1e-6)


def test_target_kernel_support_follows_its_dimensions():
    for dims in ((0.1, 0.05, 0.05), (0.2, 0.05, 0.02)):
        k = target_kernel(0.01, np.array(dims))
        assert k.sum() == pytest.approx(1.0)
        half = k.shape[0] // 2
        assert half == int(np.ceil(max(dims) / 2 / 0.01))
        axis = (np.arange(k.shape[0]) - half) * 0.01
        r = np.linalg.norm(np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1), axis=-1)
        assert np.all(k[r > max(dims) / 2 + 1e-9] == 0)
        assert np.all(k[r <= max(dims) / 2] > 0)
    narrow = target_kernel(0.01, np.array((0.1, 0.02, 0.02)))
    wide = target_kernel(0.01, np.array((0.1, 0.08, 0.08)))
    assert narrow[5, 5, 5] > wide[5, 5, 5]  # sigma = shortest side: a thin item is peakier


def _two_region_grid():
    grid = VoxelGrid.covering((0, 0, 0), (0.6, 0.3, 0.15), 0.01)
    C = np.zeros(grid.shape, np.float32)
    C[5:25, 5:25, 0:10] = 1  # a 20 x 20 x 10 cm hollow
    C[40:42, 5:25, 0:10] = 1  # a 2 cm slot
    return grid, C


def test_probability_zero_in_free_space_and_lower_in_narrow_regions():
    grid, C = _two_region_grid()
    occ = occupancy_distribution(grid, C, None, TargetDescription((0.1, 0.06, 0.06)))
    assert occ.probability.sum() == pytest.approx(1.0, rel=1e-5)
    assert np.all(occ.probability[C == 0] == 0)
    assert occ.probability[5:25].max() > 3 * occ.probability[40:42].max()


def test_a_tag_lowers_probability_around_it_within_reach():
    grid, C = _two_region_grid()
    target = TargetDescription((0.1, 0.06, 0.06))
    tag = np.array([0.1, 0.1, 0.05])
    dims = np.array([0.06, 0.04, 0.03])
    without = occupancy_distribution(grid, C, None, target).probability
    paper = PaperKernels().filled(grid, np.full(grid.shape, UNKNOWN), [(tag, dims)])
    with_tag = occupancy_distribution(grid, C, paper, target).probability
    near = grid.indices_from_points(tag[None])[0][0]
    assert with_tag[tuple(near)] < 0.75 * without[tuple(near)]
    far = grid.indices_from_points(np.array([[0.22, 0.22, 0.05]]))[0][0]  # out of reach
    assert with_tag[tuple(far)] >= without[tuple(far)]
    R = rf_certainty(grid, [(tag, dims)])
    assert R[tuple(near)] == pytest.approx(-1.0, abs=0.05)


def test_tagged_target_gets_a_positive_kernel_where_the_camera_saw_nothing():
    grid, C = _two_region_grid()
    target = TargetDescription((0.1, 0.06, 0.06), "E2")
    tag = np.array([0.45, 0.15, 0.05])  # in observed space, 3-5 cm from the unseen slot
    occ = occupancy_distribution(grid, C, None, target, tag)
    assert occ.probability.sum() == pytest.approx(1.0, rel=1e-5)
    assert np.all(occ.probability[C == 0] == 0)  # not where the camera saw free space
    assert occ.probability[40:42].sum() == pytest.approx(1.0, rel=1e-5)  # the slot beside it
    alone = np.zeros(grid.shape, np.float32)  # nothing unseen: the paper's kernel alone
    occ = occupancy_distribution(grid, alone, None, target, tag)
    peak = np.unravel_index(np.argmax(occ.probability), grid.shape)
    assert np.linalg.norm(grid.points_from_indices(np.array(peak)) - tag) < 0.02


def test_an_uncertain_tag_spreads_its_kernel_and_an_ambiguous_one_counts_less():
    grid = VoxelGrid.covering((0, 0, 0), (0.6, 0.6, 0.3), 0.01)
    tag, dims = np.array([0.3, 0.3, 0.15]), np.array([0.06, 0.04, 0.03])
    np.testing.assert_allclose(rf_kernel(grid, tag, dims, np.zeros((3, 3))),
                               rf_kernel(grid, tag, dims), atol=1e-6)
    sharp = rf_kernel(grid, tag, dims, np.diag([0.005, 0.005, 0.005]) ** 2)
    loose = rf_kernel(grid, tag, dims, np.diag([0.08, 0.005, 0.005]) ** 2)  # unsure along x
    assert loose.min() > 0.5 * sharp.min()  # a lower peak ...
    along_x = grid.indices_from_points(np.array([[0.38, 0.3, 0.15]]))[0][0]
    along_y = grid.indices_from_points(np.array([[0.3, 0.38, 0.15]]))[0][0]
    assert abs(loose[tuple(along_x)]) > 5 * abs(loose[tuple(along_y)])  # ... spread along x
    assert sharp[tuple(along_x)] == pytest.approx(sharp[tuple(along_y)], abs=1e-6)
    assert loose.sum() == pytest.approx(sharp.sum(), rel=0.2)  # the same item (less masked)
    half = rf_certainty(grid, [TagKernel(tag, dims, None, AMBIGUOUS_WEIGHT)])
    np.testing.assert_allclose(half, AMBIGUOUS_WEIGHT * rf_kernel(grid, tag, dims))


def test_candidate_areas_choose_the_highest_mean():
    grid, C = _two_region_grid()
    occ = occupancy_distribution(grid, C, None, TargetDescription((0.1, 0.06, 0.06)))
    areas = candidate_areas(occ, level=0.05, min_share=0.0)
    assert len(areas) == 2
    assert areas[0].center_m[0] < 0.3  # the big hollow wins
    assert areas[0].mean_probability > areas[1].mean_probability


def test_a_pile_its_tagged_items_explain_gives_its_probability_away_unless_shares_are_kept():
    grid = VoxelGrid.covering((0, 0, 0), (0.6, 0.3, 0.15), 0.01)
    C = np.zeros(grid.shape, np.float32)
    C[5:25, 5:25, 0:10] = 1  # two equal piles' hollows, 20 x 20 x 10 cm each
    C[35:55, 5:25, 0:10] = 1
    F = np.zeros_like(C)
    F[35:45, 5:25, 0:10] = 0.8  # tagged items' bodies fill most of the second's left half
    target = TargetDescription((0.06, 0.06, 0.04))
    occ = occupancy_distribution(grid, C, F, target)  # the paper's map
    P = occ.probability
    # The second pile's unexplained volume is 0.6 of the first's: 1 / 1.6 of it goes there.
    assert P[:30].sum() == pytest.approx(1 / 1.6, abs=0.02)
    assert P[45:].sum() > 3 * P[30:45].sum()  # within the pile, off the tagged bodies
    kept = occupancy_distribution(grid, C, F, target, keep_pile_shares=True)
    assert kept.probability[:30].sum() == pytest.approx(0.5, abs=1e-3)  # its visual share
    assert kept.probability[30:].sum() == pytest.approx(0.5, abs=1e-3)
    assert kept.probability[45:].sum() > 3 * kept.probability[30:45].sum()
    for fused in (occ, kept):  # both piles stay places to look
        assert sorted(a.center_m[0] < 0.3 for a in candidate_areas(fused)) == [False, True]
    F[35:55, 5:25, 0:10] = 1.0  # a pile of tagged items only: nowhere left for the target
    for keep in (False, True):
        occ = occupancy_distribution(grid, C, F, target, keep_pile_shares=keep)
        assert occ.probability[30:].sum() == pytest.approx(0.0, abs=1e-6)
        assert [a.center_m[0] < 0.3 for a in candidate_areas(occ)] == [True]
    plain = occupancy_distribution(grid, C, None, target)
    assert plain.unexplained is None and len(candidate_areas(plain)) == 2


def test_a_small_dense_strip_does_not_outrank_the_piles():
    grid = VoxelGrid((0.0, 0.0, 0.0), 0.025, (20, 20, 4))
    P = np.zeros(grid.shape, np.float32)
    P[2:10, 2:10, :2] = 1.0  # a pile's hollow: 128 voxels
    P[18:20, 0:2, 0] = 1.5  # a strip at the edge the scan never saw: 4 voxels, denser
    P /= P.sum()
    occ = OccupancyMap(grid, P, P, P, P)
    assert candidate_areas(occ, min_share=0.0)[0].n_voxels == 4  # the paper's rule alone
    areas = candidate_areas(occ)
    assert [a.n_voxels for a in areas] == [128]


def test_bad_input_names_the_argument():
    grid, C = _two_region_grid()
    target = TargetDescription((0.1, 0.06, 0.06))
    with pytest.raises(ValueError, match="visual"):
        occupancy_distribution(grid, C[:-1], None, target)
    with pytest.raises(ValueError, match="voxel_size_m"):
        VoxelGrid.covering((0, 0, 0), (1, 1, 1), 0.0)
    with pytest.raises(ValueError, match="T_world_cam"):
        VisualMap(grid).integrate([RGBDFrame(np.zeros((1, 1, 3)), np.zeros((480, 640)),
                                             np.full((4, 4), np.nan), None)])
    with pytest.raises(ValueError, match="dims_m"):
        TargetDescription((0.1, 0.0, 0.05))


def test_top_surface_of_two_views_is_the_boxes_tops(perfect_camera):
    box_world = build_handmade([("toy_block", (0.2, 0.2)), ("small_box", (0.0, 0.0))])
    camera = perfect_camera(box_world)
    side = pose_look_down(np.array([-0.25, 0.0, 0.75]))
    surface = top_surface([frame(camera, TOP), frame(camera, side)], (-0.3, -0.3), (0.3, 0.3))
    assert np.all(np.isfinite(surface.height_m))
    for lo, hi in box_world.aabbs_m():
        row, col = surface.cell_of((lo[:2] + hi[:2]) / 2)
        assert abs(surface.height_m[row, col] - hi[2]) < 0.005
    assert abs(surface.height_m[surface.cell_of((-0.2, 0.2))]) < 0.005  # the bare table
    with pytest.raises(ValueError, match="frames"):
        top_surface([], (-0.3, -0.3), (0.3, 0.3))


def test_top_surface_ignores_what_one_frame_alone_saw(perfect_camera):
    """A phantom bump in one of three frames (a flying-pixel patch 10 cm nearer the camera)
    does not change the surface: each cell takes the frames' median."""
    camera = perfect_camera(build_handmade([("small_box", (0.0, 0.0))]))
    views = [frame(camera, pose_look_down(np.array([x, 0.0, 0.75]))) for x in (-0.05, 0.0, 0.05)]
    depth = views[1].depth_m.copy()
    depth[120:160, 120:160] -= 0.1
    bumped = [views[0], RGBDFrame(views[1].rgb, depth, views[1].T_world_cam, views[1].intrinsics),
              views[2]]
    footprint = (-0.3, -0.3), (0.3, 0.3)
    clean = top_surface(views, *footprint).height_m
    alone, before = (top_surface(v[1:2], *footprint).height_m for v in (bumped, views))
    assert (alone - before > 0.05).sum() > 10
    np.testing.assert_allclose(top_surface(bumped, *footprint).height_m, clean, atol=1e-6)


def test_heightmap_keeps_the_highest_point_per_cell_of_a_real_noisy_oblique_frame(box_world):
    """The one-pass kernel against the plain definition on a rendered frame with the depth
    noise model (holes, ties), turned 30 deg about z and tilted 10 deg: every cell the
    points reach holds their highest z (clipped at the table) and that point's color, the
    last pixel on ties."""
    with WristCamera(box_world, D415_640x480) as camera:
        T = pose_look_down(np.array([-0.15, 0.05, 0.6]))
        T[:3, :3] = Rotation.from_euler("zx", [30, 10], degrees=True).as_matrix() @ T[:3, :3]
        rng = np.random.default_rng(4)
        fr = RGBDFrame(camera.rgb(T, rng), camera.depth(T, rng), T, camera.intrinsics)
    assert np.isnan(fr.depth_m).mean() > 0.001  # the noise model dropped some pixels
    lo, hi, cell = np.array([-0.3, -0.3]), np.array([0.3, 0.3]), 0.004
    hm = heightmap_from_frame(fr, lo, hi, cell)
    pts = points_from_depth(fr.depth_m, fr.intrinsics, fr.T_world_cam)
    colors = fr.rgb.reshape(-1, 3)[np.isfinite(fr.depth_m).reshape(-1)]
    col, row = np.floor((pts[:, :2] - lo) / cell).astype(int).T
    inside = (row >= 0) & (row < 150) & (col >= 0) & (col < 150)
    flat, z = row[inside] * 150 + col[inside], np.maximum(pts[inside, 2], 0.0)
    top = np.full(150 * 150, -np.inf)
    np.maximum.at(top, flat, z)
    rgb = np.zeros((150 * 150, 3), np.uint8)
    highest = z >= top[flat]
    rgb[flat[highest]] = colors[inside][highest]  # repeated indices: the last one stays
    seen = np.isfinite(top)
    assert 0.3 < seen.mean() < 1.0
    np.testing.assert_array_equal(hm.height_m.reshape(-1)[seen], top[seen].astype(np.float32))
    np.testing.assert_array_equal(hm.rgb.reshape(-1, 3)[seen], rgb[seen])
    assert np.isfinite(hm.height_m).mean() > seen.mean()  # small holes filled


def test_a_real_view_stands_no_phantoms_over_lower_surfaces():
    """On a real (noisy) view of a pile, dropouts beside an edge take the lower side: the
    item cells standing 2 cm or more above the true top at their centers are 7.6 % here,
    as many as with no filling at all (cells that straddle an edge keep their highest
    point); filled with the highest neighbour, 11.8 %."""
    from fusebot.geometry import pose_look_down
    from fusebot.search.views import workspace_heightmap
    from fusebot.sim.robot import SimRobot
    from fusebot.sim.scenario import Scenario
    from fusebot.sim.truth import top_at

    scenario = Scenario(workspace_size_m=(0.6, 0.6), piles=1, distractors=14,
                        tagged_distractors=0, target="toy_block", seed=6)
    with SimRobot(scenario) as robot:
        robot.move_camera(pose_look_down(robot.workspace.center_m + [0.0, 0.0, 0.6]))
        hm = workspace_heightmap(robot.capture(), robot.workspace, 0.004)
        rows, cols = np.nonzero(np.nan_to_num(hm.height_m) > 0.01)
        truth = np.array([top_at(robot.generated.world, x, y)[1]
                          for x, y in hm.xy_m(rows, cols)])
    too_high = hm.height_m[rows, cols] - truth > 0.02
    assert len(rows) > 1000 and too_high.mean() < 0.09


def test_the_map_says_when_no_target_fits_in_what_it_leaves_unexplained():
    """room: the most of the target kernel's weight the unexplained unseen space holds at
    one place; a pocket too small for the target, or one a tagged item fills, leaves none."""
    from fusebot.mapping import NO_ROOM

    grid = VoxelGrid((0.0, 0.0, 0.0), 0.025, (12, 12, 6))
    target = TargetDescription((0.06, 0.04, 0.03))
    visual = np.zeros(grid.shape, np.float32)
    visual[2:8, 2:8, 0:4] = 1.0  # a pile's unseen inside: room for the target
    assert occupancy_distribution(grid, visual, None, target).room > 0.9
    filled = np.zeros_like(visual)
    filled[2:8, 2:8, 0:4] = 1.0  # a tagged item's body fills all of it
    assert occupancy_distribution(grid, visual, filled, target).room < NO_ROOM
    pocket = np.zeros_like(visual)
    pocket[5, 5, 0] = 1.0  # one unseen voxel: the target does not fit
    assert occupancy_distribution(grid, pocket, None, target).room < NO_ROOM


def test_a_flat_target_under_a_thin_cover_has_room():
    """The kernel's weight below the table is no room the map denies: a door wedge (4 cm
    tall) lying on the table under a cover whose hidden space is one 2.5 cm voxel tall
    still fits there (the kernel is a ball; before, its half under the table and above
    the cover made a multi-target search stop with the wedge still buried)."""
    from fusebot.mapping import NO_ROOM

    grid = VoxelGrid((0.0, 0.0, 0.0), 0.025, (16, 16, 8))
    wedge = TargetDescription((0.12, 0.05, 0.04))
    under_cover = np.zeros(grid.shape, np.float32)
    under_cover[3:13, 3:13, 0] = 1.0  # seen free above it
    room = occupancy_distribution(grid, under_cover, None, wedge).room
    assert NO_ROOM < room < 0.9
