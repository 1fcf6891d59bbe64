"""The paper's scan and RF-Visual mapping, driven through the Robot protocol only."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fusebot.geometry import (
    SCAN_HEIGHT_M,
    SCAN_INSET_M,
    VoxelGrid,
    Workspace,
    scan_view_poses,
    square_scan_poses,
    workspace_grid,
)
from fusebot.mapping import (
    AMBIGUOUS_WEIGHT,
    OccupancyMap,
    TagBodyKernels,
    TagBodyModel,
    TagKernel,
    VisualMap,
    occupancy_distribution,
    order_distribution,
)
from fusebot.perception import HeightMap, top_surface, update_surface
from fusebot.rf import (
    Localization,
    LocalizerConfig,
    Overburden,
    Quality,
    SearchVolume,
    localize_tags,
)
from fusebot.robot import RFIDReads, RGBDFrame, Robot
from fusebot.task import TagDatabase, TargetDescription, as_order


@dataclass(frozen=True)
class Scan:
    """What one scan gathered: a frame per waypoint and every RF read along the path."""

    frames: tuple[RGBDFrame, ...]
    reads: RFIDReads


#: Inset from the workspace edges of the RF-only loop that ends the scan, meters.
RF_LOOP_INSET_M = 0.0


def run_scan(robot: Robot, height_m: float = SCAN_HEIGHT_M, rf_loop: bool = False,
             inset_m: float = SCAN_INSET_M) -> Scan:
    """Look down from above the workspace center, then move the wrist around the square path
    ``inset_m`` in from the workspace's edges, capturing an RGB-D frame at each stop; the
    reader reads all along, while the camera scans (paper Sec. IV-A: the distances are
    collected "simultaneously" with the depth views). The first view, from
    :data:`~fusebot.geometry.OVERVIEW_HEIGHT_M`, covers the middle of the workspace near
    its top, which the square's own views miss (:func:`~fusebot.geometry.scan_view_poses`).

    With ``rf_loop`` the wrist then goes once around the workspace's edges
    (:data:`RF_LOOP_INSET_M`) at the same height, reading RF only, before it returns to the
    square's start: a wider aperture for the tags' height, for about 18 s more motion (the
    benchmark's ``fusebot-rf-loop`` row and the RF bench's ``fcc-rf-loop`` setting measure
    what it buys).
    """
    ws = robot.workspace
    poses = scan_view_poses(ws, height_m, inset_m)
    robot.read_rfid()  # discard reads from before the scan
    frames = []
    for T in poses:
        robot.move_camera(T)
        frames.append(robot.capture())
    if rf_loop:
        edges = square_scan_poses(ws, height_m=height_m, inset_m=RF_LOOP_INSET_M, per_side=2)
        for T in [*edges, edges[0]]:
            robot.move_camera(T)
    robot.move_camera(poses[1])
    return Scan(tuple(frames), robot.read_rfid())


def grid_volume(grid: VoxelGrid) -> SearchVolume:
    """The box a tag may be in: the whole voxel grid."""
    upper = np.asarray(grid.origin_m) + np.asarray(grid.shape) * grid.voxel_size_m
    return SearchVolume(grid.origin_m, tuple(float(v) for v in upper))


def scan_surface(scan: Scan, workspace: Workspace) -> HeightMap:
    """The workspace's top surface as the scan's frames saw it (1 cm cells, no NaN)."""
    return top_surface(scan.frames, *workspace.footprint_xy_m)


def scan_overburden(scan: Scan, workspace: Workspace) -> Overburden:
    """What lies over the tags, as the scan's frames saw the pile's top surface."""
    return Overburden(scan_surface(scan, workspace))


@dataclass(frozen=True)
class RFVisualMapping:
    """Everything RF-Visual mapping produced.

    Attributes:
        surface: the workspace's observed top surface: the scan's (:func:`scan_surface`),
            each cell replaced where a later frame saw it.
        bodies: what the tagged items fill, from their estimates (the map's RF half).
        occupancy: the distribution of the target, or of an order's targets still to
            find (:func:`~fusebot.mapping.order_distribution`).
    """

    visual: VisualMap
    localization: Localization
    occupancy: OccupancyMap
    kernel_tags: tuple[str, ...]  # EPCs whose kernels went into R
    surface: HeightMap
    bodies: TagBodyModel


def map_scan(
    scan: Scan,
    workspace: Workspace,
    database: TagDatabase,
    target: TargetDescription | Sequence[TargetDescription],
    voxel_size_m: float = 0.025,
    localizer: LocalizerConfig | None = None,
    bodies: TagBodyModel | None = None,
) -> RFVisualMapping:
    """Localize the tags (charging the delay through the pile the frames saw; ``localizer``
    the settings, default :class:`~fusebot.rf.LocalizerConfig`'s), integrate the frames,
    and build the occupancy distribution of ``target`` (or of an order's targets), the
    tagged items' bodies from ``bodies`` (default :class:`~fusebot.mapping.TagBodyKernels`).

    Tags that gave a position (ok or ambiguous) and are in the database get a kernel; the
    target's own tag, if heard, gives the positive kernel instead.
    """
    grid = workspace_grid(workspace, voxel_size_m)
    visual = VisualMap(grid)
    visual.integrate(scan.frames)
    surface = scan_surface(scan, workspace)
    localization = localize_tags(scan.reads, grid_volume(grid), database, localizer,
                                 overburden=Overburden(surface))
    bodies = bodies or TagBodyKernels()
    occupancy, used = _distribution(grid, visual, localization, database, target, bodies)
    return RFVisualMapping(visual, localization, occupancy, used, surface, bodies)


def kernel_inputs(localization: Localization, database: TagDatabase, target: TargetDescription,
                  ) -> tuple[list[TagKernel], tuple[str, ...], TagKernel | None]:
    """(the kernels of the other tagged items, their EPCs, the target's own tag's or None):
    every tag with a position whose EPC the database knows, with its covariance, weighted
    down when ambiguous."""
    tags, used, target_tag = [], [], None
    for epc, est in localization.estimates.items():
        if est.position_m is None or est.quality is Quality.TOO_FEW_READS:
            continue
        weight = AMBIGUOUS_WEIGHT if est.quality is Quality.AMBIGUOUS else 1.0
        if epc == target.epc:
            target_tag = TagKernel(est.position_m, np.asarray(target.dims_m), est.covariance_m2)
        elif (item := database.get(epc)) is not None:
            tags.append(TagKernel(est.position_m, np.asarray(item.dims_m), est.covariance_m2,
                                  weight))
            used.append(epc)
    return tags, tuple(used), target_tag


def _distribution(
    grid: VoxelGrid,
    visual: VisualMap,
    localization: Localization,
    database: TagDatabase,
    targets: TargetDescription | Sequence[TargetDescription],
    bodies: TagBodyModel,
) -> tuple[OccupancyMap, tuple[str, ...]]:
    """The occupancy distribution of ``visual`` and the localized tags (their bodies as
    ``bodies`` has them) for each target, their order's distribution, and the EPCs whose
    kernels went into it. For one target of an order, the others' tags are tagged items
    like any (their bodies fill space that target is not in)."""
    maps, used = [], ()
    C = visual.uncertainty()
    filled: dict[tuple[str, ...], np.ndarray] = {}  # by the tags that fill it
    for target in as_order(targets):
        tags, used_here, target_tag = kernel_inputs(localization, database, target)
        at = cov = None
        if target_tag is not None:
            at, cov = target_tag.position_m, target_tag.covariance_m2
        if used_here not in filled:
            filled[used_here] = bodies.filled(grid, visual.state, tags)
        maps.append(occupancy_distribution(grid, C, filled[used_here], target, at, cov,
                                           bodies.keep_pile_shares))
        used = tuple(dict.fromkeys([*used, *used_here]))
    return order_distribution(maps), used


def remap(mapping: RFVisualMapping, database: TagDatabase,
          target: TargetDescription | Sequence[TargetDescription],
          frame: RGBDFrame | None = None,
          localization: Localization | None = None) -> RFVisualMapping:
    """After the scene or what is known of it changed: the surface updated with ``frame``
    (if given), the tag estimates replaced by ``localization`` (if given), and the
    distribution of ``target`` (or of an order's targets still to find) rebuilt from the
    (updated) visual map."""
    localization = localization or mapping.localization
    occupancy, used = _distribution(mapping.occupancy.grid, mapping.visual, localization,
                                    database, target, mapping.bodies)
    surface = mapping.surface if frame is None else update_surface(mapping.surface, frame)
    return RFVisualMapping(mapping.visual, localization, occupancy, used, surface,
                           mapping.bodies)
