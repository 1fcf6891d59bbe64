"""What the robot is asked to find: the searcher's only knowledge of the target, or of
each target of an order."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TargetDescription:
    """The target item.

    Attributes:
        dims_m: (3,) bounding-box edge lengths, meters (any order).
        epc: its RFID tag's EPC when the target is tagged, else None.
        color: how to recognise it in RGB ("red", as in the paper; an order's targets
            differ in color).
    """

    dims_m: tuple[float, float, float]
    epc: str | None = None
    color: str = "red"

    def __post_init__(self) -> None:
        d = np.asarray(self.dims_m, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise ValueError(f"dims_m: expected 3 positive sizes, got {self.dims_m}")


def as_order(targets: TargetDescription | Sequence[TargetDescription],
             ) -> tuple[TargetDescription, ...]:  # fmt: skip
    """The targets to retrieve, as a tuple: one target is an order of one.

    Raises:
        ValueError: an empty order, or two targets of one color (they could not be told
            apart).
    """
    order = (targets,) if isinstance(targets, TargetDescription) else tuple(targets)
    if not order:
        raise ValueError("targets: give at least one target")
    colors = [t.color for t in order]
    if len(set(colors)) < len(colors):
        raise ValueError(f"targets: two targets of one color ({', '.join(colors)})")
    return order
