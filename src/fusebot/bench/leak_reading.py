"""Reading a built world as the leak checks do (:mod:`fusebot.bench.leaks`): where its
hidden items lie, which ended occluded, and where two policies that know everything the
camera sees but not the target would dig first; and the picture of its hidden items."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from fusebot.bench.leaks import WorldLeaks
from fusebot.sim.generate import GeneratedWorld
from fusebot.sim.truth import OCCLUDED_MAX_FRACTION, top_at
from fusebot.sim.world import World
from fusebot.viz import save_hidden_items_figure

#: Cells of the top surface the leak policies read, m.
SURFACE_CELL_M = 0.01
#: Width of the window over which a column's depth is averaged (a grasp's footprint), m.
COLUMN_WINDOW_M = 0.04
#: Height above the table below which a cell belongs to no pile, m.
PILE_FLOOR_M = 0.005
#: The table's color in the picture of the hidden items.
TABLE_RGB = (0.82, 0.82, 0.8)


def world_leaks(generated: GeneratedWorld) -> WorldLeaks:
    """Read ``generated`` (a world whose first target is occluded) for the checks."""
    world = generated.world
    candidates = [i for i, f in sorted(generated.hidden_fractions.items())
                  if f <= OCCLUDED_MAX_FRACTION]
    if 0 not in candidates:
        raise ValueError("generated: the target is not one of the hidden items that ended "
                         "occluded (the leak checks read worlds of occluded targets)")
    xy = world.positions_m()[:, :2]
    heights, _, cell_xy = top_view(generated.world)
    window = max(1, round(COLUMN_WINDOW_M / SURFACE_CELL_M))
    depth = ndimage.uniform_filter(heights, size=window, mode="constant")
    deepest = cell_xy[np.unravel_index(int(np.argmax(depth)), depth.shape)]
    centers = world.layout.centers_m
    nearest = np.argmin(np.linalg.norm(cell_xy[..., None, :] - centers, axis=-1), axis=-1)
    volume = np.array([heights[(nearest == p) & (heights > PILE_FLOOR_M)].sum()
                       for p in range(len(centers))])
    rank = np.empty(len(centers), dtype=int)
    rank[np.argsort(-volume, kind="stable")] = np.arange(len(centers))
    return WorldLeaks(
        piles=len(centers), target_pile=int(world.objects[0].pile), candidates=candidates,
        candidate_piles=[int(world.objects[c].pile) for c in candidates],
        candidate_xy_m=xy[candidates].tolist(), target_xy_m=xy[0].tolist(),
        deepest_xy_m=deepest.tolist(), pile_rank=rank.tolist(),
    )


def top_view(world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The workspace from straight above, as a camera overhead sees it, on
    :data:`SURFACE_CELL_M` cells: (X, Y) heights of the top surface (m), (X, Y) the object
    each cell shows (-1: the table), and (X, Y, 2) the cells' centers (m)."""
    ws = world.workspace
    xs = np.arange(ws.x_min_m + SURFACE_CELL_M / 2, ws.x_max_m, SURFACE_CELL_M)
    ys = np.arange(ws.y_min_m + SURFACE_CELL_M / 2, ws.y_max_m, SURFACE_CELL_M)
    tops = [[top_at(world, x, y) for y in ys] for x in xs]
    objects = np.array([[obj for obj, _ in row] for row in tops])
    heights = np.array([[h for _, h in row] for row in tops])
    return heights, objects, np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)


def hidden_items_picture(generated: GeneratedWorld, path: Path) -> Path:
    """The world's piles from above (:func:`top_view`), every item they were built to
    hide marked with its visible fraction, the target starred."""
    world = generated.world
    heights, shows, _ = top_view(world)
    palette = np.array([*(o.rgba[:3] for o in world.objects), TABLE_RGB])  # -1: the table
    xy = world.positions_m()[:, :2]
    hidden = [(xy[i], f, world.objects[i].name) for i, f in generated.hidden_fractions.items()]
    ws = world.workspace
    return save_hidden_items_figure(palette[shows], heights,
                                    (ws.x_min_m, ws.x_max_m, ws.y_min_m, ws.y_max_m), hidden,
                                    path)
