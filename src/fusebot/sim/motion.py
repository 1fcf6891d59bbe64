"""How long the arm takes to move: one UR5e-like timing model shared by every policy.

Search-and-retrieval time (paper Table II) counts the time the robot moves. The world runs
physics at its own pace, so motion time is modelled, not measured: straight tool moves at a
fixed speed plus a constant for acceleration and settling, and gripper strokes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.validation import InputError, check_ranges, ranged


@dataclass(frozen=True)
class MotionModel:
    """Timing of arm and gripper motions.

    Attributes:
        tool_speed_m_s: Cartesian tool speed (UR5e: up to 1 m/s; a cautious 0.25 m/s, as in
            manipulation experiments around people).
        move_overhead_s: per move, for acceleration, deceleration and settling.
        gripper_stroke_s: one open or close of the 2F-85 (85 mm at ~150 mm/s).
        bin_position_m: (3,) where held items are dropped, beside the table.
        approach_clearance_m: height above the grasp point a grasp starts and ends at.
    """

    tool_speed_m_s: float = ranged(0.25, 0.01, 2.0, unit="m/s", why="an arm's tool: a UR5e's "
                                   "moves at up to 1 m/s; below 1 cm/s the scan alone takes "
                                   "over ten minutes")
    move_overhead_s: float = ranged(0.5, 0.0, 60.0, unit="s")
    gripper_stroke_s: float = ranged(0.6, 0.0, 60.0, unit="s")
    bin_position_m: tuple[float, float, float] = ranged((0.0, -0.75, 0.4), -5.0, 5.0, unit="m",
                                                        why="beside the table")
    approach_clearance_m: float = ranged(0.15, 0.0, 1.0, unit="m")

    def __post_init__(self) -> None:
        check_ranges(self)
        if len(self.bin_position_m) != 3:
            raise InputError(f"bin_position_m: (x, y, z), got {self.bin_position_m}")

    def move_s(self, start_m: np.ndarray, end_m: np.ndarray) -> float:
        """Time for one straight tool move between two (3,) points, seconds."""
        d = float(np.linalg.norm(np.asarray(end_m) - np.asarray(start_m)))
        return d / self.tool_speed_m_s + self.move_overhead_s if d > 1e-9 else 0.0

    def grasp_s(self, tool_m: np.ndarray, grasp_m: np.ndarray) -> tuple[float, np.ndarray]:
        """Time for a grasp from tool position ``tool_m`` at grasp point ``grasp_m``: above the
        point, down, close, up, to the bin, open. Returns (seconds, tool position after)."""
        above = np.asarray(grasp_m) + [0.0, 0.0, self.approach_clearance_m]
        bin_m = np.asarray(self.bin_position_m)
        t = (
            self.move_s(tool_m, above)
            + 2 * self.move_s(above, grasp_m)
            + self.move_s(above, bin_m)
            + 2 * self.gripper_stroke_s
        )
        return t, bin_m
