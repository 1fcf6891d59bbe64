"""The work area as the searcher sees it: the targets in view, what the perception stack
(:class:`~fusebot.perception.Perception`) makes of a frame, the height map of a frame cut
to what it shows, and the two changes the episode makes to a view (grasps that failed, a
pinned target)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from fusebot.geometry import Workspace
from fusebot.perception import ColorDetector, HeightMap, Perception, heightmap_from_frame
from fusebot.policy import WorkAreaView
from fusebot.robot import RGBDFrame
from fusebot.search.scan import RFVisualMapping

#: The order's targets still to find: their detectors, by place in the order.
Detectors = dict[int, ColorDetector]
#: A target in view: (its place in the order, its (H, W) bool mask on the height map).
Sighting = tuple[int, np.ndarray]


def sightings(hm: HeightMap, detectors: Detectors) -> dict[int, np.ndarray]:
    """{place in the order: (H, W) bool mask} of every target still to find that shows on
    ``hm``."""
    return {k: m for k, d in detectors.items() if (m := d.detect(hm)) is not None}


def spot(hm: HeightMap, detectors: Detectors) -> Sighting | None:
    """The target that shows most on ``hm`` (the largest blob), or None."""
    return largest(sightings(hm, detectors))


def largest(seen: dict[int, np.ndarray]) -> Sighting | None:
    """The sighting of the largest mask in ``seen`` (:func:`sightings`), or None."""
    return max(seen.items(), key=lambda f: int(f[1].sum()), default=None)


def perceive(hm: HeightMap, mapping: RFVisualMapping, perception: Perception,
             sighting: Sighting | None) -> WorkAreaView:
    """Masks, grasps and the target in view (``sighting``, from :func:`spot`) on a
    work-area height map."""
    return WorkAreaView(hm, perception.segmenter.segment(hm), perception.grasps.predict(hm),
                        None if sighting is None else sighting[1], mapping.occupancy)


def avoid_failed(view: WorkAreaView, failed: list[np.ndarray], radius_m: float) -> WorkAreaView:
    """The view with zero grasp quality within ``radius_m`` of earlier grasps that took
    nothing, so the same failed grasp is not repeated on an unchanged scene (an addition
    to Alg. 1, which is silent on it)."""
    if not failed:
        return view
    hm = view.heightmap
    xy = hm.cell_xy_m()
    near = np.zeros(hm.height_m.shape, dtype=bool)
    for p in failed:
        near |= np.linalg.norm(xy - p, axis=-1) < radius_m
    quality = np.where(near, 0.0, view.grasps.quality).astype(np.float32)
    return dataclasses.replace(view, grasps=dataclasses.replace(view.grasps, quality=quality))


def focus_on_target(view: WorkAreaView, touch_m: float) -> WorkAreaView:
    """The view with the distribution collapsed onto the voxel columns under the visible
    target (uniform below its top), and only the masks within ``touch_m`` of the target
    left (its own segments removed): the masks that score are the ones lying on or against
    it, and no other can be chosen."""
    hm, occ = view.heightmap, view.occupancy
    rows, cols = np.nonzero(view.target_mask)
    idx, inside = occ.grid.indices_from_points(
        np.column_stack([hm.xy_m(rows, cols), np.zeros(len(rows))])
    )
    P = np.zeros_like(occ.probability)
    top = float(np.nanmax(hm.height_m[rows, cols]))
    n_z = max(1, int(np.ceil(top / occ.grid.voxel_size_m)))
    cols_xy = np.unique(idx[inside, :2], axis=0)
    P[cols_xy[:, 0], cols_xy[:, 1], :n_z] = 1.0
    P /= max(P.sum(), 1.0)
    labels = view.labels.copy()
    near = ndimage.binary_dilation(view.target_mask,
                                   iterations=max(1, round(touch_m / hm.cell_m)))
    for label in np.unique(labels):
        own = np.mean(view.target_mask[labels == label]) > 0.5
        if label and (own or not near[labels == label].any()):
            labels[labels == label] = 0
    focused = dataclasses.replace(occ, probability=P, unexplained=None)
    return dataclasses.replace(view, labels=labels, occupancy=focused, target_mask=None)


def target_in_frames(frames: Sequence[RGBDFrame], workspace: Workspace, cell_m: float,
                     detectors: Detectors) -> np.ndarray | None:
    """(2,) world xy of the largest blob of any target that any of ``frames`` shows (on
    height maps of ``cell_m`` cells), or None."""
    best: tuple[int, np.ndarray] | None = None
    for frame in frames:
        hm = workspace_heightmap(frame, workspace, cell_m)
        sighting = spot(hm, detectors)
        mask = None if sighting is None else sighting[1]
        if mask is not None and (best is None or mask.sum() > best[0]):
            rows, cols = np.nonzero(mask)
            best = (int(mask.sum()), hm.xy_m(rows, cols).mean(axis=0))
    return None if best is None else best[1]


#: How far a view's height map reaches beyond where its image corners meet the table, m.
VIEW_MARGIN_M = 0.02


def workspace_heightmap(frame: RGBDFrame, workspace: Workspace, cell_m: float) -> HeightMap:
    """The frame's height map over the part of the workspace footprint it can see: the
    footprint's cell grid (so the cells of every view line up), cut to the box around the
    camera and where its image corners meet the table (every point it sees lies between
    the two, give or take :data:`VIEW_MARGIN_M` of depth noise below the table); the whole
    footprint if a corner's ray never meets the table."""
    lower, upper = (np.asarray(v, float) for v in workspace.footprint_xy_m)
    K, T = frame.intrinsics, frame.T_world_cam
    corners = np.array([[0, 0], [K.width, 0], [0, K.height], [K.width, K.height]], float)
    rays = T[:3, :3] @ np.column_stack([(corners[:, 0] - K.cx) / K.fx,
                                        (corners[:, 1] - K.cy) / K.fy, np.ones(4)]).T
    if np.all(rays[2] < 0):
        hits = T[:2, 3, None] - rays[:2] * T[2, 3] / rays[2]
        seen = np.column_stack([hits, T[:2, 3]])
        low = np.clip(seen.min(axis=1) - VIEW_MARGIN_M, lower, upper)
        lo = lower + np.floor((low - lower) / cell_m) * cell_m
        hi = np.clip(seen.max(axis=1) + VIEW_MARGIN_M, lower, upper)
        if np.all(hi - lo >= cell_m):
            lower, upper = lo, hi
    return heightmap_from_frame(frame, lower, upper, cell_m)
