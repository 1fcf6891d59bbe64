"""Ground truth for scoring: what covers the target, whether it is visible, the oracle bound.

Only :mod:`fusebot.sim` and :mod:`fusebot.bench` may use this; the searcher never sees it.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

import mujoco
import numpy as np
from scipy.spatial import ConvexHull

from fusebot.geometry import points_from_depth, pose_look_down
from fusebot.sim.camera import WristCamera
from fusebot.sim.model import GROUP_DISTRACTOR, GROUP_TARGET
from fusebot.sim.scenario import Visibility
from fusebot.sim.world import World

#: Spacing of the vertical rays that probe what lies over an object, meters.
COLUMN_STEP_M = 0.006
#: :func:`visible_fraction` at or below which an item counts as fully occluded, and at or
#: above which as visible.
OCCLUDED_MAX_FRACTION = 0.02
VISIBLE_MIN_FRACTION = 0.5


def column_stack(world: World, x: float, y: float, max_hits: int = 32) -> list[int]:
    """Objects a vertical ray at (x, y) passes through, top to bottom (no repeats in a row)."""
    m, d = world.model, world.data
    groups = np.zeros(6, dtype=np.uint8)
    groups[[GROUP_DISTRACTOR, GROUP_TARGET]] = 1
    origin = np.array([x, y, 2.0])
    down = np.array([0.0, 0.0, -1.0])
    geom = np.zeros(1, dtype=np.int32)
    exclude = -1
    stack: list[int] = []
    for _ in range(max_hits):
        dist = mujoco.mj_ray(m, d, origin, down, groups, 0, exclude, geom)
        if dist < 0:
            break
        obj = int(world.object_of_geom[geom[0]])
        if obj >= 0 and (not stack or stack[-1] != obj):
            stack.append(obj)
        exclude = int(m.geom_bodyid[geom[0]])
        origin = origin + (dist + 1e-6) * down
    return stack


def top_at(world: World, x: float, y: float) -> tuple[int, float]:
    """(object, height m) of the top surface a vertical ray at world (x, y) meets first:
    an item's index, or -1 with height 0 where it meets the table or nothing."""
    m, d = world.model, world.data
    groups = np.zeros(6, dtype=np.uint8)
    groups[[GROUP_DISTRACTOR, GROUP_TARGET]] = 1
    geom = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(m, d, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), groups, 0,
                         -1, geom)
    if dist < 0 or world.object_of_geom[geom[0]] < 0:
        return -1, 0.0
    return int(world.object_of_geom[geom[0]]), 2.0 - float(dist)


def objects_above(world: World, index: int) -> set[int]:
    """Objects lying directly over object ``index`` somewhere in its footprint (top-down)."""
    (x0, y0, _), (x1, y1, _) = world.aabbs_m()[index]
    above: set[int] = set()
    for x in np.arange(x0, x1 + 1e-9, COLUMN_STEP_M):
        for y in np.arange(y0, y1 + 1e-9, COLUMN_STEP_M):
            stack = column_stack(world, x, y)
            if index in stack:
                above.update(stack[: stack.index(index)])
    return above


def covering_objects(world: World, index: int = 0) -> set[int]:
    """Objects that must go before ``index`` is uncovered: those over it, those over them, and
    so on (transitive, top-down). Excludes objects already removed."""
    covers: set[int] = set()
    frontier = [index]
    while frontier:
        new = objects_above(world, frontier.pop()) - covers - {index}
        covers |= new
        frontier.extend(new)
    return covers


def oracle_actions(world: World, index: int = 0) -> int:
    """The oracle's count of grasp actions to retrieve object ``index``: one per object lying
    directly on it, then one for it. Not a strict lower bound (a grasp may lift two stacked
    items), and not the transitive :func:`covering_objects`, which counts items that merely
    rest on an edge of a cover and slide off when it is lifted."""
    return len(objects_above(world, index)) + 1


def order_oracle_actions(world: World) -> int:
    """The oracle's count for the whole order (every target of the world): one per
    distractor lying directly on any target, counted once however many it covers, then one
    per target (a target lying on another is grasped as a target). For one target it is
    :func:`oracle_actions`."""
    targets = set(world.target_indices)
    above = set().union(*(objects_above(world, t) for t in targets))
    return len(above - targets) + len(targets)


def visible_fraction(camera: WristCamera, poses: Sequence[np.ndarray], index: int = 0) -> float:
    """How much of object ``index`` (the target, by default) the scan shows: the most of
    its pixels any pose sees, over the most pixels it fills in any pose when it is
    rendered alone (0 if it is outside every view). A per-pose ratio would call an item
    that grazes one image's edge visible."""
    return float(visible_fractions(camera, poses, [index])[0])


def visible_fractions(camera: WristCamera, poses: Sequence[np.ndarray],
                      indices: Sequence[int]) -> np.ndarray:
    """(len(indices),) :func:`visible_fraction` of each object of ``indices``, from one
    view of the whole scene per pose (an object no pose sees is not rendered alone)."""
    seen = np.zeros(len(indices), dtype=int)
    for T in poses:
        counts = np.bincount(camera.segmentation(T).ravel() + 1,
                             minlength=len(camera.world.objects) + 1)
        seen = np.maximum(seen, counts[np.asarray(indices, dtype=int) + 1])
    return np.array([seen[k] / alone if seen[k] and (alone := alone_pixels(camera, poses, i))
                     else 0.0 for k, i in enumerate(indices)])


def alone_pixels(camera: WristCamera, poses: Sequence[np.ndarray], index: int) -> int:
    """The most pixels object ``index`` fills in any of ``poses`` rendered alone."""
    return max(int(np.count_nonzero(camera.segmentation(T, alone=index) == index))
               for T in poses)


def visible_target_xy(
    camera: WristCamera, height_m: float = 0.6, poses: Sequence[np.ndarray] = (),
    index: int = 0,
) -> np.ndarray | None:
    """(2,) world xy centroid of object ``index``'s pixels (the target, by default) seen
    from straight above it at ``height_m`` or from any of ``poses`` (4, 4), whichever
    shows the most of it; None if none shows."""
    world = camera.world
    above = pose_look_down(np.array([*world.positions_m()[index, :2], height_m]))
    return shown_xy(camera, [(T, camera.segmentation(T)) for T in [above, *poses]], index)


def shown_xy(camera: WristCamera, views: Sequence[tuple[np.ndarray, np.ndarray]],
             index: int) -> np.ndarray | None:
    """(2,) world xy centroid of object ``index``'s pixels in the view of ``views`` (pose,
    its :meth:`~WristCamera.segmentation`) that shows the most of it; None if none does."""
    shown = [np.count_nonzero(seg == index) for _, seg in views]
    best = int(np.argmax(shown))
    if not shown[best]:
        return None
    T, seg = views[best]
    depth = np.where(seg == index, camera.true_depth(T), np.nan)
    return points_from_depth(depth, camera.intrinsics, T)[:, :2].mean(axis=0)


def target_view(fraction: float) -> Visibility:
    """Classify a :func:`visible_fraction`."""
    if fraction <= OCCLUDED_MAX_FRACTION:
        return Visibility.OCCLUDED
    if fraction >= VISIBLE_MIN_FRACTION:
        return Visibility.VISIBLE
    return Visibility.PARTIAL


def inside_geom(world: World, geom: int, points: np.ndarray) -> np.ndarray:
    """(...) bool: whether ``points`` (..., 3), in geom ``geom``'s own frame (meters), lie
    inside it (boxes, spheres, ellipsoids, cylinders, capsules and convex meshes)."""
    m = world.model
    size = m.geom_size[geom]
    kind = m.geom_type[geom]
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.all(np.abs(points) <= size, axis=-1)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(points, axis=-1) <= size[0]
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return np.sum((points / size) ** 2, axis=-1) <= 1.0
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return (x**2 + y**2 <= size[0] ** 2) & (np.abs(z) <= size[1])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        along = np.clip(z, -size[1], size[1])
        return x**2 + y**2 + (z - along) ** 2 <= size[0] ** 2
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(m.geom_dataid[geom])
        start, n = int(m.mesh_vertadr[mesh]), int(m.mesh_vertnum[mesh])
        planes = _hull_planes(m.mesh_vert[start : start + n].tobytes())
        return np.all(points @ planes[:, :3].T + planes[:, 3] <= 0.0, axis=-1)
    raise ValueError(f"geom {geom}: type {kind} has no inside test")


@cache
def _hull_planes(vertices: bytes) -> np.ndarray:
    """(F, 4) face planes (normal, offset) of the convex hull of float32 ``vertices``."""
    return ConvexHull(np.frombuffer(vertices, dtype=np.float32).reshape(-1, 3)).equations
