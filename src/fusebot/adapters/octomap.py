"""The visual map as an OctoMap (``.bt``), through the ``pyoctomap`` binding (extra
``[octomap]``): open it in ``octovis``, RViz's OctoMap plugin or any OctoMap reader.

Each observed voxel of a :class:`~fusebot.mapping.VisualMap` becomes a leaf at its center,
at the map's resolution: occupied ones with OctoMap's hit probability, free ones with its
miss probability; an unknown voxel has no node (OctoMap's own meaning of unknown). Voxel
centers a resolution apart fall in distinct OctoMap cells whatever the grid's origin, so
the file reads back voxel for voxel (:func:`read_octomap`). Frame: the world's, meters.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyoctomap

from fusebot.geometry import VoxelGrid
from fusebot.mapping import VisualMap
from fusebot.mapping.visual import FREE, OCCUPIED, UNKNOWN
from fusebot.validation import InputError


def write_octomap(visual: VisualMap, path: str | Path) -> Path:
    """Write ``visual``'s occupied and free voxels as a binary OctoMap at ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tree = pyoctomap.OcTree(visual.grid.voxel_size_m)
    centers = visual.grid.centers_m()
    for state, hit in ((OCCUPIED, True), (FREE, False)):
        points = centers[visual.state == state].reshape(-1, 3)
        if len(points):
            tree.updateNodes(np.ascontiguousarray(points, dtype=float), hit)
    tree.updateInnerOccupancy()
    if not tree.writeBinary(str(path)):
        raise OSError(f"octomap: could not write {path}")
    return path


def read_octomap(path: str | Path, grid: VoxelGrid) -> np.ndarray:
    """The (X, Y, Z) int8 states (UNKNOWN, FREE, OCCUPIED of :mod:`fusebot.mapping.visual`)
    an OctoMap file gives ``grid``'s voxel centers.

    Raises:
        InputError: the file cannot be read as an OctoMap.
    """
    tree = pyoctomap.OcTree(grid.voxel_size_m)
    if not Path(path).is_file() or not tree.readBinary(str(path)):
        raise InputError(f"octomap: cannot read {str(path)!r} as a binary OctoMap")
    centers = grid.centers_m().reshape(-1, 3)
    states = np.full(len(centers), UNKNOWN, dtype=np.int8)
    for i, point in enumerate(centers):
        node = tree.search(point)
        if node is not None:
            states[i] = OCCUPIED if tree.isNodeOccupied(node) else FREE
    return states.reshape(grid.shape)
