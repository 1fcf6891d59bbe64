"""The wrist camera: MuJoCo rendering with a RealSense-D415-like depth noise model."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numba
import numpy as np

from fusebot.geometry import CameraIntrinsics, check_pose
from fusebot.sim.model import GROUP_ALONE
from fusebot.sim.world import World
from fusebot.validation import InputError, check_ranges, ranged

#: MuJoCo cameras look along their -z with y up; OpenCV cameras along +z with y down.
_CV_FROM_MJ = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True)
class DepthNoise:
    """Active-stereo depth errors of a RealSense D415 (Intel D400 datasheet and tuning guide).

    Attributes:
        enabled: off gives perfect depth (for ablations and unit tests).
        baseline_m: stereo baseline (D415: 55 mm).
        subpixel_rms_px: disparity noise; the RMS depth error is z^2 * this / (f * baseline),
            about 1 mm at 0.6 m, growing with the square of distance.
        min_range_m, max_range_m: no return outside this range (D415 MinZ ~0.3 m at 640 px).
        shadow: invalidate the background the second imager cannot see next to a
            foreground edge (the stereo "shadow", as wide as the disparity jump).
        edge_dropout: chance that a pixel on a depth jump > ``edge_jump_m`` has no return.
        edge_jump_m: depth difference to a 4-neighbour that makes a pixel an edge.
        random_dropout: chance that any pixel has no return.
        quantization_m: depth unit of the reported values (D415 default 1 mm).
    """

    enabled: bool = True
    baseline_m: float = ranged(0.055, 0.0, 1.0, unit="m", low_open=True)
    subpixel_rms_px: float = ranged(0.1, 0.0, 5.0, unit="px")
    min_range_m: float = ranged(0.3, 0.0, 10.0, unit="m")
    max_range_m: float = ranged(3.0, 0.0, 20.0, unit="m", low_open=True)
    shadow: bool = True
    edge_dropout: float = ranged(0.5, 0.0, 1.0, why="a chance")
    edge_jump_m: float = ranged(0.01, 0.0, 1.0, unit="m", low_open=True)
    random_dropout: float = ranged(0.002, 0.0, 1.0, why="a chance")
    quantization_m: float = ranged(0.001, 0.0, 0.1, unit="m", low_open=True)

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.min_range_m < self.max_range_m:
            raise InputError(f"min_range_m: must be below max_range_m ({self.max_range_m} m), "
                             f"got {self.min_range_m}")

    def apply(self, depth_m: np.ndarray, fx: float, rng: np.random.Generator) -> np.ndarray:
        """Noisy copy of a perfect (H, W) depth image; NaN where there is no return."""
        z = depth_m.astype(np.float64)
        if not self.enabled:
            return z.astype(np.float32)
        invalid = (z < self.min_range_m) | (z > self.max_range_m)
        disparity = fx * self.baseline_m / z
        if self.shadow:
            max_shift = int(np.ceil(np.nanmax(disparity) - np.nanmin(disparity)))
            _stereo_shadow(disparity, min(max_shift, 64), invalid)
        jump = np.zeros_like(invalid)
        dz_x = np.abs(np.diff(z, axis=1)) > self.edge_jump_m
        dz_y = np.abs(np.diff(z, axis=0)) > self.edge_jump_m
        jump[:, 1:] |= dz_x
        jump[:, :-1] |= dz_x
        jump[1:] |= dz_y
        jump[:-1] |= dz_y
        invalid |= jump & (rng.random(z.shape) < self.edge_dropout)
        invalid |= rng.random(z.shape) < self.random_dropout
        sigma = z**2 * self.subpixel_rms_px / (fx * self.baseline_m)
        noisy = z + rng.normal(size=z.shape) * sigma
        noisy = np.round(noisy / self.quantization_m) * self.quantization_m
        noisy[invalid] = np.nan
        return noisy.astype(np.float32)


@numba.njit(cache=True, nogil=True)
def _stereo_shadow(disparity, max_shift, invalid):  # pragma: no cover
    """Mark in ``invalid`` (H, W) bool every pixel hidden from the right imager: some pixel
    ``s`` columns to its right (0 < s <= ``max_shift``) is nearer by more than ``s``
    pixels of ``disparity`` (H, W) float64. The same comparisons as a pass per shift over
    the whole image; a pixel stops at its first shift that hides it, or once no pixel
    farther right is near enough to (rounding is monotonic: the bound is exact)."""
    n_rows, n_cols = disparity.shape
    farther = np.empty(n_cols)  # the largest disparity at or right of each column (NaN: none)
    for v in range(n_rows):
        best = -np.inf
        for u in range(n_cols - 1, -1, -1):
            if disparity[v, u] > best:  # False for NaN, which hides nothing
                best = disparity[v, u]
            farther[u] = best
        for u in range(n_cols - 1):
            if invalid[v, u]:
                continue
            for s in range(1, min(max_shift, n_cols - 1 - u) + 1):
                if farther[u + s] - disparity[v, u] <= s:
                    break
                if disparity[v, u + s] - disparity[v, u] > s:
                    invalid[v, u] = True
                    break


def check_renderable(intrinsics: CameraIntrinsics) -> None:
    """MuJoCo's camera renders square pixels around the image's center: refuse intrinsics
    it cannot (a real camera's, with its own principal point, belong to the searcher).

    Raises:
        InputError: fx != fy, or the principal point is not ((W - 1) / 2, (H - 1) / 2).
    """
    k = intrinsics
    center = ((k.width - 1) / 2, (k.height - 1) / 2)
    if not np.isclose(k.fx, k.fy) or not np.allclose((k.cx, k.cy), center):
        raise InputError(f"intrinsics: the simulated camera renders fx = fy and the principal "
                         f"point at {center}, got fx {k.fx}, fy {k.fy}, cx {k.cx}, cy {k.cy}")


class WristCamera:
    """Renders RGB, depth and ground-truth segmentation from any pose above the workspace.

    One ``mujoco.Renderer`` switches modes (4x faster than one renderer per mode). Close it
    with :meth:`close` (or use the camera as a context manager).
    """

    def __init__(
        self, world: World, intrinsics: CameraIntrinsics, noise: DepthNoise | None = None
    ) -> None:
        check_renderable(intrinsics)
        self.world = world
        self.intrinsics = intrinsics
        self.noise = noise or DepthNoise()
        self._cam = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_CAMERA, "wrist")
        try:
            self._renderer = mujoco.Renderer(world.model, intrinsics.height, intrinsics.width)
        except mujoco.FatalError as err:  # mujoco was imported before fusebot.sim chose
            raise RuntimeError(
                f"the camera cannot render ({err}): MuJoCo picked its GL backend before "
                "fusebot.sim could choose one; import fusebot.sim before mujoco, or set "
                "MUJOCO_GL=egl (headless) before starting Python"
            ) from None
        self._all = mujoco.MjvOption()
        self._alone = mujoco.MjvOption()
        self._alone.geomgroup[:] = 0
        self._alone.geomgroup[GROUP_ALONE] = 1

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> WristCamera:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _place(self, T_world_cam: np.ndarray) -> None:
        T = check_pose(T_world_cam, "T_world_cam")
        # The renderer reads the camera pose from mjData (filled by kinematics), so set it
        # there directly: writing mjModel.cam_pos alone would only act after mj_forward.
        d = self.world.data
        d.cam_xpos[self._cam] = T[:3, 3]
        d.cam_xmat[self._cam] = (T[:3, :3] @ _CV_FROM_MJ).ravel()

    def _render(self, T_world_cam: np.ndarray, option: mujoco.MjvOption) -> np.ndarray:
        self._place(T_world_cam)
        self._renderer.update_scene(self.world.data, camera=self._cam, scene_option=option)
        return self._renderer.render()

    def rgb(self, T_world_cam: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(H, W, 3) uint8 color image with sensor noise (sigma 2 levels)."""
        img = self._render(T_world_cam, self._all).astype(np.float32)
        img += rng.normal(scale=2.0, size=img.shape)
        return np.clip(np.round(img), 0, 255).astype(np.uint8)

    def true_depth(self, T_world_cam: np.ndarray) -> np.ndarray:
        """(H, W) float32 noise-free depth in meters (ground truth)."""
        self._renderer.enable_depth_rendering()
        try:
            return self._render(T_world_cam, self._all)
        finally:
            self._renderer.disable_depth_rendering()

    def depth(self, T_world_cam: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(H, W) float32 depth in meters with :attr:`noise` applied; NaN for no return."""
        return self.noise.apply(self.true_depth(T_world_cam), self.intrinsics.fx, rng)

    def segmentation(self, T_world_cam: np.ndarray, alone: int | None = None) -> np.ndarray:
        """(H, W) int object index per pixel (-1: table, floor, gripper). Ground truth:
        for the world and the benchmark only. ``alone``: an object's index, rendered
        alone (what of it the view would show with nothing in front of it)."""
        model = self.world.model
        geoms = self.world.object_of_geom == alone if alone is not None else None
        groups = None if geoms is None else model.geom_group[geoms].copy()
        self._renderer.enable_segmentation_rendering()
        try:
            if geoms is not None:
                model.geom_group[geoms] = GROUP_ALONE
            seg = self._render(T_world_cam, self._all if geoms is None else self._alone)
        finally:
            if geoms is not None:
                model.geom_group[geoms] = groups
            self._renderer.disable_segmentation_rendering()
        geom = seg[..., 0]
        is_geom = (seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)) & (geom >= 0)
        out = np.full(geom.shape, -1, dtype=int)
        out[is_geom] = self.world.object_of_geom[geom[is_geom]]
        return out
