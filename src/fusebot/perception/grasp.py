"""Grasp quality per cell in GG-CNN's output format (quality in [0, 1], angle, opening
width), computed analytically from the height map for a top-down parallel-jaw gripper
with an 85 mm stroke, in the style of Domae et al. (ICRA 2014): a grasp at a cell is
possible when something stands there above the grasp height, both finger footprints
beside it are clear below the grasp height, and it fits the opening; the binary
graspability is then smoothed so the middle of a graspable region scores highest. By
default that geometric quality then goes through a grasp-success model learned from the
world's own grasp outcomes (:mod:`fusebot.perception.grasp_success`), so the quality is the
calibrated chance that the grasp lifts something. Replaceable by a learned network through
:class:`GraspPredictor`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy import ndimage

from fusebot.perception.grasp_map import MIN_GRASP_HEIGHT_M, GraspMap
from fusebot.perception.grasp_success import grasp_features, load_grasp_success
from fusebot.perception.heightmap import HeightMap
from fusebot.robot import MAX_OPENING_M
from fusebot.validation import InputError, check_ranges, ranged


class GraspPredictor(Protocol):
    def predict(self, heightmap: HeightMap) -> GraspMap: ...


@dataclass(frozen=True)
class AnalyticGrasps:
    """Attributes: ``n_angles`` closing directions over 180 deg; ``openings_m`` tried
    (smallest that works wins); ``depth_m`` finger tips below the local top;
    ``finger_radius_m`` a finger pad's footprint as a disk (2F-85 pad: 22 x 12 mm);
    ``smooth_m`` the Gaussian that turns graspability into quality; ``learned_success``:
    the quality is the grasp-success model's chance that the grasp lifts something
    (:mod:`~fusebot.perception.grasp_success`; weights at ``success_weights``, default
    the shipped ones), else the geometric quality itself."""

    n_angles: int = ranged(12, 1, 180, why="closing directions over 180 deg")
    openings_m: tuple[float, ...] = ranged((0.055, MAX_OPENING_M), 0.0, MAX_OPENING_M, unit="m",
                                           low_open=True, why="the 2F-85's stroke")
    depth_m: float = ranged(0.015, 0.0, 0.1, unit="m")
    finger_radius_m: float = ranged(0.008, 0.0, 0.05, unit="m", low_open=True)
    smooth_m: float = ranged(0.006, 0.0, 0.05, unit="m")
    learned_success: bool = True
    success_weights: str | None = None

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.openings_m:
            raise InputError("openings_m: need at least one opening")
        if self.learned_success and self.success_weights is not None:
            load_grasp_success(self.success_weights)  # a bad file is refused now

    def predict(self, heightmap: HeightMap) -> GraspMap:
        geometric = self.geometric(heightmap)
        if not self.learned_success:
            return geometric
        model = load_grasp_success(self.success_weights)
        features = grasp_features(heightmap, geometric, max(self.openings_m),
                                  self.finger_radius_m)
        chance = np.where(geometric.quality > 0, model.probability(features), 0.0)
        return dataclasses.replace(geometric, quality=chance.astype(np.float32))

    def geometric(self, heightmap: HeightMap) -> GraspMap:
        """The grasp map with the geometric quality (the fingers fit, smoothed)."""
        cell = heightmap.cell_m
        h = heightmap.height_m.astype(float)
        seen = np.isfinite(h)
        z_grasp = np.maximum(np.where(seen, h, 0.0) - self.depth_m, MIN_GRASP_HEIGHT_M)
        present = seen & (np.where(seen, h, 0.0) >= z_grasp + 0.005)
        r = max(1, int(round(self.finger_radius_m / cell)))
        yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
        # The highest point under a finger placed at each cell; unseen cells block.
        finger_top = ndimage.maximum_filter(
            np.where(seen, h, 1.0), footprint=xx**2 + yy**2 <= r * r
        )
        best_q = np.zeros_like(h)
        best_angle = np.zeros_like(h)
        best_width = np.full_like(h, self.openings_m[-1])
        best_clear = np.full_like(h, -np.inf)
        for angle in np.arange(self.n_angles) * np.pi / self.n_angles:
            chosen = np.zeros_like(present)
            width = np.full_like(h, self.openings_m[-1])
            clearance = np.full_like(h, -np.inf)
            for opening in sorted(self.openings_m, reverse=True):
                off = (opening / 2 + self.finger_radius_m) / cell
                dr, dc = int(round(off * np.sin(angle))), int(round(off * np.cos(angle)))
                room = z_grasp - np.maximum(_shift(finger_top, dr, dc),
                                            _shift(finger_top, -dr, -dc))
                ok = present & (room > 0)
                width[ok], clearance[ok] = opening, room[ok]  # smaller openings overwrite
                chosen |= ok
            q = ndimage.gaussian_filter(chosen.astype(float), self.smooth_m / cell) * chosen
            better = q > best_q
            best_q[better], best_angle[better], best_width[better] = q[better], angle, width[better]
            best_clear[better] = clearance[better]
        return GraspMap(best_q.astype(np.float32), best_angle.astype(np.float32),
                        best_width.astype(np.float32), self.depth_m,
                        best_clear.astype(np.float32))


def _shift(a: np.ndarray, dr: int, dc: int) -> np.ndarray:
    """``a`` moved so that out[i, j] = a[i + dr, j + dc]; cells from outside are +inf."""
    out = np.full_like(a, np.inf)
    H, W = a.shape
    r0, r1 = max(0, -dr), min(H, H - dr)
    c0, c1 = max(0, -dc), min(W, W - dc)
    if r0 < r1 and c0 < c1:
        out[r0:r1, c0:c1] = a[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
    return out
