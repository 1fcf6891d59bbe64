"""What the robot is asked to find, and what it is told of the pile: the searcher's only
knowledge of the target (or of each target of an order), and the tag database of the
tagged items it may meet (paper Sec. III: "a database with the shapes of all
RFID-tagged items", e.g. from the manufacturer)."""

from __future__ import annotations

import string
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fusebot.validation import InputError, read_toml


def _check_dims(dims_m, field: str = "dims_m") -> None:
    """InputError naming ``field`` unless ``dims_m`` is 3 finite positive sizes."""
    d = np.asarray(dims_m, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise InputError(f"{field}: expected 3 positive sizes, got {dims_m}")


def checked_epc(epc: str, field: str = "epc") -> str:
    """``epc`` in upper case, as the LLRP driver reports EPCs (a file's or an argument's
    case does not matter); InputError naming ``field`` unless it is hex digits."""
    if not isinstance(epc, str) or not epc or not set(epc) <= set(string.hexdigits):
        raise InputError(f"{field}: not hex digits: {epc!r}")
    return epc.upper()


@dataclass(frozen=True)
class TargetDescription:
    """The target item.

    Attributes:
        dims_m: (3,) bounding-box edge lengths, meters (any order).
        epc: its RFID tag's EPC when the target is tagged (hex digits, kept in upper
            case), else None.
        color: how to recognise it in RGB ("red", as in the paper; an order's targets
            differ in color).
    """

    dims_m: tuple[float, float, float]
    epc: str | None = None
    color: str = "red"

    def __post_init__(self) -> None:
        _check_dims(self.dims_m)
        if self.epc is not None:
            object.__setattr__(self, "epc", checked_epc(self.epc))


def as_order(targets: TargetDescription | Sequence[TargetDescription],
             ) -> tuple[TargetDescription, ...]:
    """The targets to retrieve, as a tuple: one target is an order of one.

    Raises:
        InputError: an empty order, or two targets of one color (they could not be told
            apart).
    """
    order = (targets,) if isinstance(targets, TargetDescription) else tuple(targets)
    if not order:
        raise InputError("targets: give at least one target")
    colors = [t.color for t in order]
    if len(set(colors)) < len(colors):
        raise InputError(f"targets: two targets of one color ({', '.join(colors)})")
    return order


@dataclass(frozen=True)
class TaggedItem:
    """A tagged item's record.

    Attributes:
        epc: its tag's EPC (hex digits, kept in upper case).
        name: what the item is.
        dims_m: (3,) bounding-box edge lengths, meters (any order; kernels use min and max).
    """

    epc: str
    name: str
    dims_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        object.__setattr__(self, "epc", checked_epc(self.epc))
        _check_dims(self.dims_m, f"dims_m of {self.epc}")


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


def read_tag_database(path: str | Path) -> TagDatabase:
    """The tagged items of an items file (TOML), one table each; a file without one is an
    empty database (a pile with no tagged items)::

        [[item]]
        epc = "E2801160600002054CC2A2F1"
        name = "book"
        dims_m = [0.2, 0.15, 0.03]

    EPCs are kept in upper case, as the LLRP driver reports them (a file's case does not
    matter).

    Raises:
        InputError: no such file, not TOML, an unknown or missing field, an EPC that is not
            hex digits or is given twice, or sizes that are not 3 positive numbers; the
            message names the item (``item[K].field``, K from 0).
    """
    from pydantic import BaseModel, ConfigDict, ValidationError

    class _Item(BaseModel):
        model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
        epc: str
        name: str
        dims_m: tuple[float, float, float]

    class _ItemsFile(BaseModel):
        model_config = ConfigDict(extra="forbid")
        item: list[_Item] = []

    try:
        items = _ItemsFile.model_validate(read_toml(path, "items")).item
    except ValidationError as err:
        e = err.errors()[0]
        where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in e["loc"])[1:]
        why = "unknown field" if e["type"] == "extra_forbidden" else e["msg"]
        raise InputError(f"{path}: {where}: {why}") from None
    database: dict[str, TaggedItem] = {}
    for k, i in enumerate(items):
        epc = checked_epc(i.epc, f"{path}: item[{k}].epc")
        if epc in database:
            first = list(database).index(epc)
            raise InputError(f"{path}: item[{k}].epc: {epc} is item[{first}]'s too")
        _check_dims(i.dims_m, f"{path}: item[{k}].dims_m")
        database[epc] = TaggedItem(epc, i.name, i.dims_m)
    return TagDatabase(database.values())
