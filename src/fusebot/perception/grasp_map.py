"""What a grasp predictor says of a view: the best grasp at every cell of its height map
(GG-CNN's output format), and the command a cell's grasp is."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.perception.heightmap import HeightMap
from fusebot.robot import GraspCommand

#: Finger tips never aim lower than this above the table, meters.
MIN_GRASP_HEIGHT_M = 0.006


@dataclass(frozen=True)
class GraspMap:
    """Per-cell best grasp: ``quality`` (H, W) in [0, 1], ``angle_rad`` (H, W) of the
    closing axis in the world xy plane, ``width_m`` (H, W) opening, ``depth_m`` how far
    below the local top the finger tips go; ``clearance_m`` (H, W), where the predictor
    knows it, how far below the grasp height the higher of the two finger footprints stays
    (m, -inf where a finger has no room)."""

    quality: np.ndarray
    angle_rad: np.ndarray
    width_m: np.ndarray
    depth_m: float
    clearance_m: np.ndarray | None = None

    def grasp_height_m(self, heightmap: HeightMap, row: int, col: int) -> float:
        """Finger-tip height of the grasp at cell (row, col)."""
        return max(float(heightmap.height_m[row, col]) - self.depth_m, MIN_GRASP_HEIGHT_M)

    def command_at(self, heightmap: HeightMap, row: int, col: int) -> GraspCommand:
        """The grasp of cell (row, col) of ``heightmap`` (the map these grasps are of): at
        the cell's world xy and :meth:`grasp_height_m`, with its angle and opening."""
        x, y = heightmap.xy_m(np.array([row]), np.array([col]))[0]
        return GraspCommand((float(x), float(y), self.grasp_height_m(heightmap, row, col)),
                            float(self.angle_rad[row, col]), float(self.width_m[row, col]))
