"""Faults the world can inject, as a real robot meets them (none by default).

:class:`Faults` is a section of a run's configuration (``[faults]``); the simulated robot
applies it (:class:`~fusebot.sim.robot.SimRobot`), with a random stream of its own so a
world with no fault draws exactly what it drew before.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fusebot.robot import RFIDReads, RobotError
from fusebot.sim.catalog import RFMaterial
from fusebot.sim.rf_channel import C_M_S
from fusebot.sim.world import SettleTolerance, World
from fusebot.validation import check_ranges, ranged

#: How far a ghost tag answers from where its item is, m (along +x, then +y).
GHOST_OFFSET_M = np.array([0.2, 0.1, 0.0])
#: Radius of one hole of lost depth, pixels.
HOLE_RADIUS_PX = 6


@dataclass(frozen=True)
class Faults:
    """What goes wrong, each independently (0 / False / 0: never).

    Attributes:
        rf_drop: share of the reader's reads lost.
        silent_tags: how many tagged items (the first ones) never answer.
        ghost_tag: the first answering tag's reads come from GHOST_OFFSET_M away from its
            item (a reflection, a tag seen through a fixture).
        depth_holes: share of each depth frame lost, in round holes.
        lost_frames: chance a frame comes with no depth at all.
        grasp_slip: chance an item held at the top of the lift slips and falls back near
            where it was taken (the gripper then holds nothing).
        drop_on_pile: chance an item held at the top of the lift falls onto the table at a
            random place instead of the bin (the gripper felt it, then lost it).
        timeouts: chance a move or a grasp fails with :class:`~fusebot.robot.RobotError`
            before doing anything (a driver timeout).
        metal_beside_target: before the search, the metal item on the table nearest the
            target is laid beside it (none in a world without one): it blocks the reads
            whose paths cross it and detunes a tag stuck on it.
    """

    rf_drop: float = ranged(0.0, 0.0, 1.0, why="a share")
    silent_tags: int = ranged(0, 0, why="a count of tags")
    ghost_tag: bool = False
    depth_holes: float = ranged(0.0, 0.0, 1.0, why="a share")
    lost_frames: float = ranged(0.0, 0.0, 1.0, why="a chance")
    grasp_slip: float = ranged(0.0, 0.0, 1.0, why="a chance")
    drop_on_pile: float = ranged(0.0, 0.0, 1.0, why="a chance")
    timeouts: float = ranged(0.0, 0.0, 1.0, why="a chance")
    metal_beside_target: bool = False

    def __post_init__(self) -> None:
        check_ranges(self)

    @property
    def any(self) -> bool:
        return self != Faults()


def faulty_reads(reads: RFIDReads, faults: Faults, silent: set[str],
                 ghost: tuple[str, np.ndarray] | None, rng: np.random.Generator,
                 ) -> RFIDReads:
    """``reads`` with the RF faults applied: the ``silent`` EPCs' reads and a share
    ``faults.rf_drop`` of the rest removed; the ``ghost`` (EPC, true (3,) tag position)'s
    phases moved to those of a tag GHOST_OFFSET_M away (free-space round trip)."""
    keep = ~np.isin(reads.epc, sorted(silent)) if silent else np.ones(len(reads), bool)
    if faults.rf_drop:
        keep &= rng.random(len(reads)) >= faults.rf_drop
    reads = reads.select(keep)
    if ghost is not None:
        epc, truth = ghost
        mine = reads.epc == epc
        if mine.any():
            a = reads.antenna_m[mine]
            extra = (np.linalg.norm(a - (truth + GHOST_OFFSET_M), axis=1)
                     - np.linalg.norm(a - truth, axis=1))
            phase = reads.phase_rad.copy()
            phase[mine] += 4 * np.pi * reads.frequency_hz[mine] * extra / C_M_S
            reads = dataclasses.replace(reads, phase_rad=np.mod(phase, 2 * np.pi))
    return reads


def faulty_depth(depth_m: np.ndarray, faults: Faults, rng: np.random.Generator) -> np.ndarray:
    """``depth_m`` (H, W) with the depth faults applied: all NaN for a lost frame, else a
    share ``faults.depth_holes`` of it NaN in round holes of HOLE_RADIUS_PX."""
    if faults.lost_frames and rng.random() < faults.lost_frames:
        return np.full_like(depth_m, np.nan)
    if not faults.depth_holes:
        return depth_m
    h, w = depth_m.shape
    area = np.pi * HOLE_RADIUS_PX**2
    centers = np.zeros((h, w), bool)
    n = int(np.ceil(faults.depth_holes * h * w / area))
    centers[rng.integers(0, h, n), rng.integers(0, w, n)] = True
    yy, xx = np.mgrid[-HOLE_RADIUS_PX : HOLE_RADIUS_PX + 1, -HOLE_RADIUS_PX : HOLE_RADIUS_PX + 1]
    holes = ndimage.binary_dilation(centers, structure=xx**2 + yy**2 <= HOLE_RADIUS_PX**2)
    return np.where(holes, np.nan, depth_m).astype(depth_m.dtype)


def maybe_time_out(faults: Faults, rng: np.random.Generator, call: str) -> None:
    """Raise :class:`~fusebot.robot.RobotError` for ``call`` with chance ``faults.timeouts``."""
    if faults.timeouts and rng.random() < faults.timeouts:
        raise RobotError(f"{call}: the driver timed out")


def lay_metal_beside_target(
    world: World, rng: np.random.Generator, tol: SettleTolerance
) -> int | None:
    """Move the metal item on the table nearest the target beside it (touching its
    bounding box, on a random side, dropped onto whatever lies there) and let the piles
    settle. Returns the item's index, None if the table holds no metal item."""
    pos = world.positions_m()
    on = world.on_table()
    metal = [i for i in range(1, len(world.objects))
             if on[i] and world.objects[i].kind.rf_material is RFMaterial.METAL]
    if not metal:
        return None
    item = min(metal, key=lambda i: float(np.linalg.norm(pos[i, :2] - pos[0, :2])))
    angle = rng.uniform(0.0, 2 * np.pi)
    sizes = [float(np.max(world.objects[i].kind.dims_m[:2])) for i in (0, item)]
    reach = sum(sizes) / 2
    world.drop_over(item, pos[0, :2] + (reach + 0.01) * np.array([np.cos(angle), np.sin(angle)]))
    world.settle(tol)
    return item

