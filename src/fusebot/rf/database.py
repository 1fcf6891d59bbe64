"""The tag database: what item each EPC is stuck on (paper Sec. III: "a database with the
shapes of all RFID-tagged items", e.g. from the manufacturer)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TaggedItem:
    """A tagged item's record.

    Attributes:
        epc: 24 hex digits.
        name: what the item is.
        dims_m: (3,) bounding-box edge lengths, meters (any order; kernels use min and max).
    """

    epc: str
    name: str
    dims_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        d = np.asarray(self.dims_m, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise ValueError(f"dims_m: expected 3 positive sizes for {self.epc}, got {self.dims_m}")


class TagDatabase:
    """EPC -> :class:`TaggedItem`."""

    def __init__(self, items: Iterable[TaggedItem] = ()) -> None:
        self._items = {i.epc: i for i in items}

    def __contains__(self, epc: object) -> bool:
        return epc in self._items

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self):
        return iter(self._items.values())

    def get(self, epc: str) -> TaggedItem | None:
        return self._items.get(epc)
