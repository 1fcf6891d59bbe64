import numpy as np
import pytest

from fusebot.geometry import (
    CameraIntrinsics,
    D415_640x480,
    VoxelGrid,
    Workspace,
    check_pose,
    points_from_depth,
    pose_look_down,
    sample_polyline,
    square_scan_poses,
)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
def test_look_down_pose_is_rigid_and_points_down(yaw):
    T = check_pose(pose_look_down(np.array([0.1, -0.2, 0.6]), yaw))
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)
    assert np.isclose(np.linalg.det(T[:3, :3]), 1.0)


def test_points_from_depth_inverts_projection():
    K = D415_640x480
    T = pose_look_down(np.array([0.05, 0.02, 0.6]), 0.3)
    depth = np.full((K.height, K.width), 0.6, dtype=np.float32)
    depth[100:120, 200:260] = 0.5
    depth[0, 0] = np.nan
    pts = points_from_depth(depth, K, T)
    assert pts.shape == (K.height * K.width - 1, 3)
    # Every point re-projects to the pixel it came from.
    p_cam = (pts - T[:3, 3]) @ T[:3, :3]
    u = p_cam[:, 0] / p_cam[:, 2] * K.fx + K.cx  # OpenCV: pixel centers at integers
    v = p_cam[:, 1] / p_cam[:, 2] * K.fy + K.cy
    vv, uu = np.nonzero(np.isfinite(depth))
    np.testing.assert_allclose(u, uu, atol=1e-6)
    np.testing.assert_allclose(v, vv, atol=1e-6)
    # A flat table at 0.6 m below a camera at z = 0.6 lands on z = 0.
    assert np.allclose(pts[depth[vv, uu] == 0.6, 2], 0.0, atol=1e-6)


@pytest.mark.parametrize(
    ("T", "message"),
    [(np.eye(3), "shape"), (np.full((4, 4), np.nan), "NaN"), (np.diag([2.0, 1, 1, 1]), "rigid")],
)
def test_check_pose_names_the_problem(T, message):
    with pytest.raises(ValueError, match=f"T_test.*{message}"):
        check_pose(T, "T_test")


def test_a_real_cameras_intrinsics_plug_in_unchanged():
    """OpenCV's convention, with a RealSense's factory intrinsics (off-center principal
    point, fx != fy): the point back-projected from pixel (u, v) projects through the
    camera matrix K onto (u, v) itself."""
    K = CameraIntrinsics(640, 480, fx=616.4, fy=616.1, cx=318.2, cy=243.9)  # a D415's
    T = pose_look_down(np.array([0.1, 0.0, 0.6]), 0.5)
    depth = np.full((K.height, K.width), np.nan, np.float32)
    depth[37, 501], depth[400, 12] = 0.55, 0.31
    points = points_from_depth(depth, K, T)
    p_cam = (points - T[:3, 3]) @ T[:3, :3]
    pixels = (K.matrix() @ p_cam.T).T
    np.testing.assert_allclose(pixels[:, :2] / pixels[:, 2:], [[501, 37], [12, 400]], atol=1e-6)


def test_a_voxel_larger_than_its_box_is_refused():
    """A 1e9 m voxel over a 30 cm box asked for a 186 GiB localization grid."""
    with pytest.raises(ValueError, match="voxel_size_m: 1000000000.0 m is larger"):
        VoxelGrid.covering((0, 0, 0), (0.6, 0.6, 0.3), 1e9)
    with pytest.raises(ValueError, match="must be finite"):
        VoxelGrid.covering((0, 0, 0), (np.inf, 0.6, 0.3), 0.01)


def test_points_from_depth_rejects_wrong_shape():
    with pytest.raises(ValueError, match="depth_m"):
        points_from_depth(np.zeros((10, 10)), D415_640x480, np.eye(4))


def test_square_scan_covers_the_workspace_corners():
    ws = Workspace.centered(1.0, 0.8)
    poses = square_scan_poses(ws, height_m=0.6, per_side=3)
    assert len(poses) == 8
    xy = np.array([T[:2, 3] for T in poses])
    # The footprint of each view at table height, unioned, reaches every workspace corner.
    half_w = 0.6 * D415_640x480.cx / D415_640x480.fx
    half_h = 0.6 * D415_640x480.cy / D415_640x480.fy
    for corner in [(-0.5, -0.4), (0.5, -0.4), (0.5, 0.4), (-0.5, 0.4)]:
        seen = (np.abs(xy[:, 0] - corner[0]) <= half_w) & (np.abs(xy[:, 1] - corner[1]) <= half_h)
        assert seen.any(), corner


def test_sample_polyline_spacing_and_ends():
    pts = sample_polyline(np.array([[0, 0, 0], [1.0, 0, 0], [1.0, 0.5, 0]]), 0.1)
    assert len(pts) == 15
    np.testing.assert_allclose(pts[-1], [1.0, 0.5, 0])
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 0.1 + 1e-12
    with pytest.raises(ValueError, match="spacing_m"):
        sample_polyline(np.zeros((2, 3)), 0.0)
