"""The negative-RF ceiling: what an RF-Visual map could save if RF located every tagged
item's whole body (benchmark only; the searcher never sees it).

:class:`TrueTagBodies` is a :class:`~fusebot.mapping.TagBodyModel` that ignores the tag
estimates and reads the tagged items' true geometry from the world, as it is at each call
(a removed item fills nothing). Given to FuseBot's own policy it measures how much the
map's RF half can pay in our piles; a searcher's own model is judged by how much of that
saving it reaches.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fusebot.geometry import VoxelGrid
from fusebot.mapping import TagKernel
from fusebot.sim.truth import inside_geom
from fusebot.sim.world import World

#: Sample points per voxel edge: a voxel's fill is the share of its 3 x 3 x 3 points
#: inside a tagged item (a 1.5 cm thin notebook fills part of a 2.5 cm voxel).
SAMPLES_PER_EDGE = 3


@dataclass
class TrueTagBodies:
    """The share of each voxel that the tagged items on the table fill, from the world."""

    world: World
    name: str = "truth"
    keep_pile_shares: bool = False

    def filled(self, grid: VoxelGrid, state: np.ndarray, tags: Sequence[TagKernel]) -> np.ndarray:
        on_table = self.world.on_table()
        tagged = [o.index for o in self.world.objects
                  if o.tag is not None and not o.is_target and on_table[o.index]]
        return self.share(grid, tagged)

    def share(self, grid: VoxelGrid, indices: Sequence[int]) -> np.ndarray:
        """(X, Y, Z) float32: the share of each voxel that the objects ``indices`` fill."""
        world, m, d = self.world, self.world.model, self.world.data
        F = np.zeros(grid.shape, dtype=np.float32)
        steps = (np.arange(SAMPLES_PER_EDGE) + 0.5) / SAMPLES_PER_EDGE - 0.5
        sub = np.stack(np.meshgrid(steps, steps, steps, indexing="ij"), -1).reshape(-1, 3)
        for index in indices:
            for geom in np.flatnonzero(world.object_of_geom == index):
                box = grid.box_around(d.geom_xpos[geom], float(m.geom_rbound[geom]))
                centers = grid.centers_m(box)
                points = centers[..., None, :] + sub * grid.voxel_size_m  # (x, y, z, 27, 3)
                local = (points - d.geom_xpos[geom]) @ d.geom_xmat[geom].reshape(3, 3)
                share = inside_geom(world, geom, local).mean(axis=-1)
                F[box] = np.maximum(F[box], share)
        return F
