"""Simpler baselines: the naive extraction of the paper's Table III, and largest-first and
random from Mechanical Search (Danielczuk et al., ICRA 2019)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.policy.base import (
    Choice,
    SearchMaps,
    WorkAreaView,
    best_grasp_in,
    graspable_masks,
    heap_looks,
)
from fusebot.policy.fusebot import candidate_looks

#: The naive policy grasps within this distance of the most probable voxel, meters.
NAIVE_RADIUS_M = 0.05


@dataclass(frozen=True)
class NaivePolicy:
    """Table III's naive extraction: the voxel with the highest RF-Visual probability among
    the columns in view, then the best grasp within 5 cm of its projection on the surface.
    Looks where FuseBot looks, so only the extraction differs."""

    name: str = "naive"
    uses_rf: bool = True

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        return candidate_looks(maps.occupancy)

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        hm, occ = view.heightmap, view.occupancy
        seen = np.isfinite(hm.height_m)
        cells = hm.cell_xy_m()
        xy = cells[seen]
        idx, inside = occ.grid.indices_from_points(np.column_stack([xy, np.zeros(len(xy))]))
        if not inside.any():
            return None
        in_view = np.zeros(occ.grid.shape[:2], dtype=bool)
        in_view[idx[inside, 0], idx[inside, 1]] = True
        column_max = np.where(in_view, occ.probability.max(axis=2), -1.0)
        i, j = np.unravel_index(int(np.argmax(column_max)), column_max.shape)
        best = occ.grid.points_from_indices(np.array([[i, j, 0]]))[0, :2]
        near = np.linalg.norm(cells - best, axis=-1) <= NAIVE_RADIUS_M
        found = best_grasp_in(view, near & seen)
        if found is None:
            return None
        command, quality = found
        row, col = hm.cell_of(command.position_m)
        return Choice(command, int(view.labels[row, col]), float(column_max[i, j]), quality)


@dataclass(frozen=True)
class LargestFirstPolicy:
    """Remove the object with the largest visible mask; look at heaps, largest first."""

    name: str = "largest"
    uses_rf: bool = False

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        return heap_looks(maps.surface)

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        grasps = graspable_masks(view)
        if not grasps:
            return None
        areas = {m: int(np.count_nonzero(view.labels == m)) for m in grasps}
        chosen = max(areas, key=lambda m: areas[m])
        return Choice(grasps[chosen][0], chosen, float(areas[chosen]), grasps[chosen][1])


@dataclass(frozen=True)
class RandomPolicy:
    """Remove a random graspable object; look at the heaps in random order."""

    name: str = "random"
    uses_rf: bool = False

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        heaps = heap_looks(maps.surface)
        return [heaps[i] for i in rng.permutation(len(heaps))]

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        grasps = graspable_masks(view)
        if not grasps:
            return None
        chosen = sorted(grasps)[int(rng.integers(len(grasps)))]
        return Choice(grasps[chosen][0], chosen, 0.0, grasps[chosen][1])
