"""What every extraction policy sees and returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import ndimage

from fusebot.mapping import OccupancyMap, VisualMap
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
        mask: label of the chosen mask (0 when the grasp is not tied to a mask,
            :data:`TARGET_MASK` for a grasp of the target itself).
        score: the policy's score of that mask.
        grasp_quality: predicted quality of the grasp.
        scores: every mask's score, by label (for pictures and records).
        fallback: None when the policy's own rule chose; else the name of the stated rule
            that chose because the policy's own had nothing to go on (counted in records).
    """

    command: GraspCommand
    mask: int
    score: float
    grasp_quality: float
    scores: dict[int, float] = field(default_factory=dict)
    fallback: str | None = None

    @property
    def kind(self) -> str:
        """"target" for a grasp of the target itself, else "extract" (of what covers it)."""
        return "target" if self.mask == TARGET_MASK else "extract"


#: :attr:`Choice.mask` of a grasp of the target itself: its own cells, no mask of the view.
TARGET_MASK = -1


#: :attr:`Choice.fallback` when no mask's best grasp beats the policy's threshold tau.
NO_GRASP_ABOVE_TAU = "no grasp above tau: the highest score regardless of quality"


def best_scored(
    scores: dict[int, float], grasps: dict[int, tuple[GraspCommand, float]], tau: float | None,
) -> tuple[int, str | None]:
    """Eq. 3: the graspable mask with the highest score among those whose best grasp beats
    ``tau`` (any graspable mask when ``tau`` is None); if none beats it, the highest score
    regardless of quality, with :data:`NO_GRASP_ABOVE_TAU` as the fallback. Ties go to the
    lowest label. Returns (label, fallback)."""
    good = [m for m, (_, q) in grasps.items() if tau is None or q > tau]
    chosen = max(good or list(grasps), key=lambda m: scores[m])
    return chosen, None if good else NO_GRASP_ABOVE_TAU


@dataclass(frozen=True)
class SearchMaps:
    """What a policy may consult to choose where to look.

    Attributes:
        occupancy: the occupancy distribution; built without any RF read for a policy
            whose ``uses_rf`` is False (then it is the visual uncertainty times the target
            kernel only).
        visual: the visual map (every frame so far, locally updated after each grasp).
        surface: the workspace's observed top surface, height above the table (1 cm cells,
            no NaN): the scan's, each cell replaced where a later frame saw it.
    """

    occupancy: OccupancyMap
    visual: VisualMap
    surface: HeightMap


class Policy(Protocol):
    """Chooses where to look and, when the target is not visible, the next grasp.

    Attributes:
        name: how results and the command line name it.
        uses_rf: whether it may use RFID reads; if False the episode never localizes a tag
            for it, so it cannot use RF by accident.

    A policy may also carry ``tag_bodies`` (a :class:`~fusebot.mapping.TagBodyModel`):
    what its RF-Visual map takes the tagged items to fill; without it, the default
    :class:`~fusebot.mapping.TagBodyKernels`.
    """

    name: str
    uses_rf: bool

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        """World (x, y) points to view the work area from above, best first."""
        ...

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        """The next grasp, or None when nothing in view can be grasped."""
        ...


def heap_mask(surface: HeightMap) -> np.ndarray:
    """(H, W) bool: the cells of ``surface`` that are part of a heap, standing at least
    :data:`HEAP_MIN_HEIGHT_M` above the table. A cell with no depth (NaN: a stereo hole)
    takes its nearest seen cell's height, and specks of one or two cells (depth noise) are
    opened away, so holes inside a pile and noise on bare table do not change its shape."""
    height = surface.height_m
    seen = np.isfinite(height)
    if not seen.any():
        return np.zeros(height.shape, dtype=bool)
    nearest = ndimage.distance_transform_edt(~seen, return_distances=False, return_indices=True)
    heap = height[nearest[0], nearest[1]] > HEAP_MIN_HEIGHT_M
    return ndimage.binary_opening(heap, structure=np.ones((3, 3), dtype=bool))


def heap_looks(surface: HeightMap) -> list[np.ndarray]:
    """(2,) world xy of each connected heap of ``surface``, largest first: its innermost
    cell (farthest from the heap's edge), which lies on the heap however it is shaped."""
    heap = heap_mask(surface)
    labels, n = ndimage.label(heap)
    inner = ndimage.distance_transform_edt(heap)
    sizes = ndimage.sum_labels(heap, labels, index=np.arange(1, n + 1))
    peaks = ndimage.maximum_position(inner, labels, index=np.arange(1, n + 1))
    order = np.argsort(-np.asarray(sizes), kind="stable")
    return [surface.xy_m(np.array([peaks[k][0]]), np.array([peaks[k][1]]))[0] for k in order]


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
    return view.grasps.command_at(hm, row, col), float(view.grasps.quality[row, col])
