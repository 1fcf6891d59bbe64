"""What every extraction policy sees and returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import ndimage

from fusebot.mapping import OccupancyMap, VisualMap
from fusebot.mapping.visual import OCCUPIED
from fusebot.perception import GraspMap, HeightMap
from fusebot.robot import GraspCommand

#: A work-area surface at least this far above the table is part of a heap, meters.
HEAP_MIN_HEIGHT_M = 0.01


@dataclass(frozen=True)
class WorkAreaView:
    """Perception at the work area.

    Attributes:
        heightmap: the top surface seen.
        labels: (H, W) int instance masks (0 background).
        grasps: per-cell grasp quality, angle, width.
        target_mask: (H, W) bool where the target shows, or None.
        occupancy: the current RF-Visual occupancy distribution.
    """

    heightmap: HeightMap
    labels: np.ndarray
    grasps: GraspMap
    target_mask: np.ndarray | None
    occupancy: OccupancyMap


@dataclass(frozen=True)
class Choice:
    """A policy's decision.

    Attributes:
        command: the grasp to execute.
        mask: label of the chosen mask (0 when the grasp is not tied to a mask).
        score: the policy's score of that mask.
        grasp_quality: predicted quality of the grasp.
        scores: every mask's score, by label (for pictures and records).
    """

    command: GraspCommand
    mask: int
    score: float
    grasp_quality: float
    scores: dict[int, float] = field(default_factory=dict)


@dataclass(frozen=True)
class SearchMaps:
    """What a policy may consult to choose where to look.

    Attributes:
        occupancy: the occupancy distribution; built without any RF read for a policy
            whose ``uses_rf`` is False (then it is the visual uncertainty times the target
            kernel only).
        visual: the visual map (every frame so far, locally updated after each grasp).
    """

    occupancy: OccupancyMap
    visual: VisualMap


class Policy(Protocol):
    """Chooses where to look and, when the target is not visible, the next grasp.

    Attributes:
        name: how results and the command line name it.
        uses_rf: whether it may use RFID reads; if False the episode never localizes a tag
            for it, so it cannot use RF by accident.
    """

    name: str
    uses_rf: bool

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        """World (x, y) points to view the work area from above, best first."""
        ...

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        """The next grasp, or None when nothing in view can be grasped."""
        ...


def surface_heightmap(visual: VisualMap) -> HeightMap:
    """Coarse top surface of the visual map, one cell per voxel column: the top of the
    highest occupied voxel, 0 (the table) where a column holds none. No color."""
    grid = visual.grid
    occupied = visual.state == OCCUPIED
    top = np.where(occupied.any(axis=2),
                   grid.shape[2] - np.argmax(occupied[:, :, ::-1], axis=2), 0)  # fmt: skip
    height = (top * grid.voxel_size_m).astype(np.float32).T  # (Y, X): rows are y
    rgb = np.zeros((*height.shape, 3), dtype=np.uint8)
    return HeightMap((grid.origin_m[0], grid.origin_m[1]), grid.voxel_size_m, height, rgb)


def heap_looks(surface: HeightMap) -> list[np.ndarray]:
    """(2,) world xy centroid of each connected heap of ``surface``, largest first."""
    heap = np.nan_to_num(surface.height_m, nan=0.0) > HEAP_MIN_HEIGHT_M
    labels, n = ndimage.label(heap)
    heaps = [np.nonzero(labels == label) for label in range(1, n + 1)]
    heaps.sort(key=lambda cells: -len(cells[0]))
    return [surface.xy_m(rows, cols).mean(axis=0) for rows, cols in heaps]


def graspable_masks(view: WorkAreaView) -> dict[int, tuple[GraspCommand, float]]:
    """{label: (best grasp, its quality)} of every mask that has a grasp, labels ascending."""
    found = {int(m): best_grasp_in(view, view.labels == m) for m in np.unique(view.labels) if m}
    return {m: g for m, g in found.items() if g is not None}


def best_grasp_in(view: WorkAreaView, mask: np.ndarray) -> tuple[GraspCommand, float] | None:
    """The highest-quality grasp whose center lies in boolean (H, W) ``mask`` (Eq. 2)."""
    if not mask.any():
        return None
    q = np.where(mask, view.grasps.quality, -1.0)
    row, col = np.unravel_index(int(np.argmax(q)), q.shape)
    hm = view.heightmap
    if not np.isfinite(hm.height_m[row, col]):
        return None
    x, y = hm.xy_m(np.array([row]), np.array([col]))[0]
    z = view.grasps.grasp_height_m(hm, row, col)
    command = GraspCommand((float(x), float(y), z), float(view.grasps.angle_rad[row, col]),
                           float(view.grasps.width_m[row, col]))  # fmt: skip
    return command, float(view.grasps.quality[row, col])
