"""What every extraction policy sees and returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from fusebot.mapping import OccupancyMap
from fusebot.perception import GraspMap, HeightMap
from fusebot.robot import GraspCommand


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
        mask: label of the chosen mask (0 when the grasp is not tied to a mask).
        score: the policy's score of that mask.
        grasp_quality: predicted quality of the grasp.
        scores: every mask's score, by label (for pictures and records).
    """

    command: GraspCommand
    mask: int
    score: float
    grasp_quality: float
    scores: dict[int, float] = field(default_factory=dict)


class Policy(Protocol):
    """Chooses the next grasp when the target is not visible."""

    name: str

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        """The next grasp, or None when nothing in view can be grasped."""
        ...


def best_grasp_in(view: WorkAreaView, mask: np.ndarray) -> tuple[GraspCommand, float] | None:
    """The highest-quality grasp whose center lies in boolean (H, W) ``mask`` (Eq. 2)."""
    if not mask.any():
        return None
    q = np.where(mask, view.grasps.quality, -1.0)
    row, col = np.unravel_index(int(np.argmax(q)), q.shape)
    hm = view.heightmap
    if not np.isfinite(hm.height_m[row, col]):
        return None
    x, y = hm.xy_m(np.array([row]), np.array([col]))[0]
    z = view.grasps.grasp_height_m(hm, row, col)
    command = GraspCommand((float(x), float(y), z), float(view.grasps.angle_rad[row, col]),
                           float(view.grasps.width_m[row, col]))  # fmt: skip
    return command, float(view.grasps.quality[row, col])
