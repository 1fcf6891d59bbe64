"""Poses over time: an arm's log of where its tool (or an antenna) was."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fusebot.validation import InputError

if TYPE_CHECKING:  # imported where it interpolates: everything that loads geometry waits
    from scipy.spatial.transform import Rotation  # for scipy.spatial otherwise (0.3 s)


@dataclass(frozen=True)
class PoseLog:
    """The antenna's (or the tool's) poses over time.

    Attributes:
        time_s: (P,) increasing timestamps, seconds.
        position_m: (P, 3) world positions.
        rotation: the tool's orientations at those times, or None (positions are the
            antenna's own).
    """

    time_s: np.ndarray
    position_m: np.ndarray
    rotation: Rotation | None = None

    def antenna_at(self, time_s: np.ndarray, offset_m=None) -> tuple[np.ndarray, np.ndarray]:
        """((N, 3) antenna positions at ``time_s`` (N,), (N,) bool inside the log's span):
        the position interpolated, plus the tool-frame ``offset_m`` (3,) rotated by the
        interpolated orientation when given (it needs orientations)."""
        t = np.asarray(time_s, float)
        inside = (t >= self.time_s[0]) & (t <= self.time_s[-1])
        tc = np.clip(t, self.time_s[0], self.time_s[-1])
        pos = np.column_stack([np.interp(tc, self.time_s, self.position_m[:, i])
                               for i in range(3)])
        if offset_m is not None:
            from scipy.spatial.transform import Slerp

            if self.rotation is None:
                raise InputError("antenna offset: the pose log has no orientations (qx..qw)")
            pos = pos + Slerp(self.time_s, self.rotation)(tc).apply(np.asarray(offset_m, float))
        return pos, inside
