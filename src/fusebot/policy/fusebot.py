"""FuseBot's RF-Visual extraction policy (paper Sec. V, Alg. 1, Eqs. 1-3)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fusebot.mapping import OccupancyMap, TagBodyKernels, TagBodyModel, candidate_areas
from fusebot.policy.base import Choice, SearchMaps, WorkAreaView, best_scored, graspable_masks

#: Depth step of the discount in Eq. 1, meters (one 2.5 cm voxel in the paper).
DISCOUNT_STEP_M = 0.025


def mask_scores(view: WorkAreaView, gamma: float = 0.95) -> dict[int, float]:
    """Eq. 1: for every mask, the occupancy probability in the voxel columns under it, from
    the mask's top down to the table, each voxel discounted by gamma per 2.5 cm below the
    top. A column counts in proportion to the share of its area the mask covers."""
    occ, hm = view.occupancy, view.heightmap
    grid = occ.grid
    P = occ.probability
    z_centers = grid.origin_m[2] + (np.arange(grid.shape[2]) + 0.5) * grid.voxel_size_m
    cells_per_column = (grid.voxel_size_m / hm.cell_m) ** 2
    scores = {}
    for label in np.unique(view.labels):
        if label == 0:
            continue
        rows, cols = np.nonzero(view.labels == label)
        idx, inside = grid.indices_from_points(
            np.column_stack([hm.xy_m(rows, cols), np.zeros(len(rows))])
        )
        if not inside.any():
            scores[int(label)] = 0.0
            continue
        columns, counts = np.unique(idx[inside, :2], axis=0, return_counts=True)
        top = float(np.nanmax(hm.height_m[rows, cols]))
        below = z_centers <= top + grid.voxel_size_m / 2
        weight = np.where(below, gamma ** ((top - z_centers) / DISCOUNT_STEP_M), 0.0)
        column_p = P[columns[:, 0], columns[:, 1], :] @ weight
        scores[int(label)] = float(np.sum(column_p * np.minimum(counts / cells_per_column, 1.0)))
    return scores


def candidate_looks(occupancy: OccupancyMap) -> list[np.ndarray]:
    """(2,) world xy centers of the candidate areas, best first (paper Sec. V)."""
    return [a.center_m[:2] for a in candidate_areas(occupancy)]


@dataclass(frozen=True)
class FuseBotPolicy:
    """Alg. 1: among masks whose best grasp beats ``tau``, the highest score (Eq. 3); if no
    grasp beats ``tau``, the highest score regardless of grasp quality. ``tag_bodies``: what
    the RF-Visual map takes the tagged items to fill; ``rf_loop``: the scan ends with a
    loop around the workspace's edges that reads RF only
    (:func:`~fusebot.search.scan.run_scan`)."""

    gamma: float = 0.95
    tau: float = 0.8
    name: str = "fusebot"
    uses_rf: bool = True
    tag_bodies: TagBodyModel = field(default_factory=TagBodyKernels)
    rf_loop: bool = False

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        return candidate_looks(maps.occupancy)

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        scores = mask_scores(view, self.gamma)
        grasps = graspable_masks(view)
        if not grasps:
            return None
        chosen, fallback = best_scored(scores, grasps, self.tau)
        command, quality = grasps[chosen]
        return Choice(command, chosen, scores[chosen], quality, scores, fallback)
