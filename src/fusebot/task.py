"""What the robot is asked to find: the searcher's only knowledge of the target."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TargetDescription:
    """The target item.

    Attributes:
        dims_m: (3,) bounding-box edge lengths, meters (any order).
        epc: its RFID tag's EPC when the target is tagged, else None.
        color: how to recognise it in RGB ("red", as in the paper).
    """

    dims_m: tuple[float, float, float]
    epc: str | None = None
    color: str = "red"

    def __post_init__(self) -> None:
        d = np.asarray(self.dims_m, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise ValueError(f"dims_m: expected 3 positive sizes, got {self.dims_m}")
