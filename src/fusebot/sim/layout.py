"""Planning a scenario's objects before physics: kinds, colors, piles, spawn poses.

Tags are not planned here: they are chosen on the settled piles from a stream of their own
(:mod:`fusebot.sim.tags`), so they never change the world."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fusebot.sim.catalog import (
    CATALOG,
    HIDEABLE_KINDS,
    TARGET_COLORS,
    ItemKind,
    distractor_rgba,
    item_kind,
)
from fusebot.sim.scenario import (
    PILE_GAP_M,
    Scenario,
    Visibility,
    pile_radius_m,
)


@dataclass(frozen=True)
class Tag:
    """An RFID tag stuck on an item.

    Attributes:
        epc: 96-bit EPC as 24 hex digits.
        mount_m: (3,) mounting point in the item's body frame, on its surface.
    """

    epc: str
    mount_m: tuple[float, float, float]


@dataclass(frozen=True)
class ObjectSpec:
    """One item to spawn.

    Attributes:
        index: position in the world's object list (the order's targets first).
        kind: catalog entry.
        rgba: color.
        pile: index of the pile it is dropped on.
        tag: its RFID tag, if any (:func:`fusebot.sim.tags.attach_tags` gives a scenario's).
        drop_xy_m: (2,) where on the table it is dropped, world frame.
        drop_rank: drop order; lower ranks are dropped first and end up lower in the pile.
        drop_quat: (4,) orientation it is dropped with, MuJoCo (w, x, y, z).
        cover_of: the hidden item (its index) it is dropped to hide: aimed at whatever of
            it still shows; None for any other item.
        order_index: its place in the order, for a target; None for a distractor.
        hidden: whether the pile was built to hide it (:func:`plan_layout`), whatever it
            turned out to be: an occluded target is one of these.
    """

    index: int
    kind: ItemKind
    rgba: tuple[float, float, float, float]
    pile: int
    tag: Tag | None
    drop_xy_m: tuple[float, float]
    drop_rank: float
    drop_quat: tuple[float, float, float, float]
    cover_of: int | None = None
    order_index: int | None = None
    hidden: bool = False

    @property
    def is_target(self) -> bool:
        return self.order_index is not None

    @property
    def name(self) -> str:
        """``target`` (the order's first), ``target1``, ``target2`` or ``objNN_kind``."""
        if self.is_target:
            return f"target{self.order_index or ''}"
        return f"obj{self.index:02d}_{self.kind.name}"


@dataclass(frozen=True)
class PileLayout:
    """Where the piles are and what is dropped on them, in drop order."""

    centers_m: np.ndarray  # (P, 2) pile centers on the table
    radii_m: np.ndarray  # (P,) spawn disc radii
    objects: tuple[ObjectSpec, ...]  # sorted by index


#: Spread of the drop points around a pile's center, in pile radii (a heap, not a disc).
HEAP_SPREAD = 0.45
#: A pile hides one of its items for every this many it holds, and at least one.
ITEMS_PER_HIDDEN = 8
#: How far a pile's hidden items lie from its center, in pile radii: one hidden item, or
#: several spread evenly around the center (apart, each with a ring of its own).
HIDDEN_OFFSET = {"one": 0.0, "several": 0.5}
#: Shares of the items that hide one hidden item dropped before it (the heap it lies on)
#: and then around it; the remaining items are dropped to cover it.
BASE_FRACTION = 0.2
RING_FRACTION = 0.25
#: Items always left to cover a hidden item, however small its share of its pile.
MIN_COVER = 4


def hidden_counts(sizes: Sequence[int], at_least: int = 1) -> list[int]:
    """How many items each pile of ``sizes`` items hides: one per
    :data:`ITEMS_PER_HIDDEN` items, rounded, at least one; where that makes fewer than
    ``at_least`` in all (an order's hidden targets), one more in the largest piles in
    turn. Depends on the sizes alone, never on what a pile holds."""
    counts = [max(1, int(np.floor(n / ITEMS_PER_HIDDEN + 0.5))) for n in sizes]
    by_size = sorted(range(len(sizes)), key=lambda p: -sizes[p])
    for k in range(max(0, at_least - sum(counts))):
        counts[by_size[k % len(sizes)]] += 1
    return counts


def _pile_centers(scenario: Scenario, radii: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Pile centers in a row along the workspace's long axis, each in a slot as wide as the
    pile needs (plus the free space shared out), jittered within its slot."""
    ws = scenario.workspace
    sx, sy = ws.size_m
    long_axis = 0 if sx >= sy else 1
    length, width = (sx, sy) if long_axis == 0 else (sy, sx)
    need = 2 * radii + 2 * PILE_GAP_M
    slots = need + max(length - need.sum(), 0.0) / len(radii)
    starts = -length / 2 + np.concatenate([[0.0], np.cumsum(slots)[:-1]])
    centers = np.zeros((len(radii), 2))
    for i, r in enumerate(radii):
        free_long = max(slots[i] / 2 - r - PILE_GAP_M, 0.0)
        free_wide = max(width / 2 - r - PILE_GAP_M, 0.0)
        along = starts[i] + slots[i] / 2 + rng.uniform(-free_long, free_long)
        across = rng.uniform(-free_wide, free_wide)
        centers[i, long_axis], centers[i, 1 - long_axis] = along, across
    return centers + ws.center_m[:2]


def _resting_quat(
    kind: ItemKind, rng: np.random.Generator | None
) -> tuple[float, float, float, float]:
    """An orientation with the item's thinnest bounding-box axis roughly vertical (lying on
    its largest face, either side up), a random yaw and up to 15 degrees of tilt, as an item
    tossed on a pile lands; with no ``rng``, exactly flat and unrotated. MuJoCo (w, x, y, z).
    """
    thin = int(np.argmin(kind.dims_m))
    to_z = {0: Rotation.from_euler("y", 90, degrees=True),
            1: Rotation.from_euler("x", 90, degrees=True),
            2: Rotation.identity()}[thin]
    if rng is None:
        x, y, z, w = to_z.as_quat()
        return (float(w), float(x), float(y), float(z))
    flip = Rotation.from_euler("x", 180 * rng.integers(2), degrees=True)
    tilt = Rotation.from_rotvec(np.append(rng.normal(size=2), 0.0) * np.radians(15 / 2))
    yaw = Rotation.from_euler("z", rng.uniform(0, 360), degrees=True)
    x, y, z, w = (yaw * tilt * flip * to_z).as_quat()
    return (float(w), float(x), float(y), float(z))


def random_epc(rng: np.random.Generator) -> str:
    """A 96-bit EPC as 24 hex digits, with the Impinj-style E200 prefix."""
    return "E200" + rng.bytes(10).hex().upper()


def plan_layout(scenario: Scenario, rng: np.random.Generator) -> PileLayout:
    """Choose the items and where to drop them; no item carries a tag yet.

    Every pile is planned alike, whatever it will hold: its size is one of the
    scenario's :meth:`~fusebot.sim.scenario.Scenario.pile_sizes`, dealt to the piles at
    random; it hides :func:`hidden_counts` of its items, of the kinds a target may be
    (:data:`HIDEABLE_KINDS`), each laid on a heap of the pile's items, ringed and
    covered (:func:`_bury`); its other items are dropped as a heap in random order. Only
    then are the order's targets drawn among the items: an occluded target uniformly among
    every pile's hidden items, a partly visible or visible one among the others, and
    each takes its kind and its color. Everything else is drawn the same whichever items
    the targets turn out to be (the targets have a stream of their own, and the drop
    order breaks ties by the plan, not by the index), so a world whose targets end as
    their scenario asks (checked after physics) gives no sign of which hidden item is
    a target: each is as likely as any other that ended hidden. The order's targets
    come first (indices ``0 .. K-1``)."""
    order = scenario.order()
    soft = scenario.soft_items
    sizes = np.array(scenario.pile_sizes())[rng.permutation(scenario.piles)]
    occluded = sum(t.visibility is Visibility.OCCLUDED for t in order)
    counts = hidden_counts(sizes.tolist(), occluded)
    pile = np.repeat(np.arange(scenario.piles), sizes)  # plan order: pile by pile,
    hidden = np.concatenate([np.arange(n) < h for n, h in zip(sizes, counts, strict=True)])
    n = len(pile)  # each pile's hidden items first
    names = sorted(CATALOG)
    drawn = [HIDEABLE_KINDS[rng.integers(len(HIDEABLE_KINDS))] if h else
             names[rng.integers(len(names))] for h in hidden]
    slots = _target_slots(order, hidden, np.random.default_rng(rng.integers(2**63)))
    for spec, slot in zip(order, slots, strict=True):
        drawn[slot] = spec.kind
    kinds = [item_kind(name, soft) for name in drawn]
    footprints = np.array([k.footprint_area_m2 for k in kinds])
    radii = np.array([pile_radius_m(footprints[pile == p].sum()) for p in range(scenario.piles)])
    centers = _pile_centers(scenario, radii, rng)
    # Where in its pile each item lands (offset from the pile center, in radii) and when
    # it is dropped (rank; lower drops first and ends up lower): a heap, concentrated
    # toward the pile center, but for the hidden items and what hides them.
    offsets = np.clip(rng.normal(scale=HEAP_SPREAD, size=(n, 2)), -0.9, 0.9)
    ranks = rng.uniform(1.0, 2.0, size=n)
    cover_of = np.full(n, -1)
    for p in range(scenario.piles):
        members = np.flatnonzero(pile == p)
        buried, others = members[hidden[members]], rng.permutation(members[~hidden[members]])
        turn = rng.uniform(0.0, 2 * np.pi) + 2 * np.pi * np.arange(len(buried)) / len(buried)
        reach = HIDDEN_OFFSET["one" if len(buried) == 1 else "several"]
        for j, item in enumerate(buried):
            offsets[item] = reach * np.array([np.cos(turn[j]), np.sin(turn[j])])
            covers = _bury(kinds, item, others[j :: len(buried)].tolist(), radii[p], offsets,
                           ranks, rng)
            cover_of[covers] = item
    drop_rank = np.empty(n)
    drop_rank[np.lexsort((np.arange(n), ranks))] = np.arange(n)  # ties broken by the plan
    quats = [_resting_quat(kind, rng) for kind in kinds]
    colors = [distractor_rgba(rng, len(order)) for _ in range(n)]

    plan = [*slots, *(i for i in range(n) if i not in slots)]  # index -> plan slot
    index_of = {slot: i for i, slot in enumerate(plan)}
    objects = []
    for i, slot in enumerate(plan):
        xy = centers[pile[slot]] + offsets[slot] * radii[pile[slot]]
        target = i < len(order)
        objects.append(
            ObjectSpec(
                index=i, kind=kinds[slot], rgba=TARGET_COLORS[i][1] if target else colors[slot],
                pile=int(pile[slot]), tag=None, drop_xy_m=(float(xy[0]), float(xy[1])),
                drop_rank=float(drop_rank[slot]), drop_quat=quats[slot],
                cover_of=index_of[cover_of[slot]] if cover_of[slot] >= 0 else None,
                order_index=i if target else None, hidden=bool(hidden[slot]),
            )
        )
    return PileLayout(centers, radii, tuple(objects))


def _target_slots(order: Sequence, hidden: np.ndarray, rng: np.random.Generator) -> list[int]:
    """The plan slots the order's targets take, in order: an occluded target's drawn
    uniformly among the hidden items not yet taken, any other's among the rest."""
    free = {True: list(np.flatnonzero(hidden)), False: list(np.flatnonzero(~hidden))}
    slots = []
    for spec in order:
        pool = free[spec.visibility is Visibility.OCCLUDED]
        slots.append(int(pool.pop(int(rng.integers(len(pool))))))
    return slots


def _bury(
    kinds: list[ItemKind],
    item: int,
    others: list[int],
    radius_m: float,
    offsets: np.ndarray,
    ranks: np.ndarray,
    rng: np.random.Generator,
) -> list[int]:
    """Plan drops that hide ``item`` as a person would, with the pile's items ``others``:
    some first (the heap it is laid on), a ring of them around it, then the largest first,
    each aimed at what of it still shows until it is hidden and on the heap after that.
    So it ends up just hidden, not at the bottom under every item of its pile. Edits
    ``offsets`` (in pile radii) and ``ranks`` in place; returns the covering items."""
    n_ring = int(np.ceil(RING_FRACTION * len(others)))
    n_base = max(0, min(int(BASE_FRACTION * len(others)), len(others) - n_ring - MIN_COVER))
    base, ring = others[:n_base], others[n_base : n_base + n_ring]
    cover = sorted(others[n_base + n_ring :], key=lambda i: -kinds[i].footprint_area_m2)
    for k, i in enumerate(base):
        ranks[i] = 0.01 * k / len(base)  # the heap the item is laid on
    ranks[item] = 0.02
    reach = np.max(kinds[item].dims_m[:2]) / 2
    for k, i in enumerate(ring):
        ang = 2 * np.pi * k / len(ring) + rng.uniform(-0.3, 0.3)
        dist = reach + np.min(kinds[i].dims_m[:2]) / 2 + 0.005
        offsets[i] = offsets[item] + dist / radius_m * np.array([np.cos(ang), np.sin(ang)])
        ranks[i] = 0.1 + 0.01 * k
    for k, i in enumerate(cover):
        ranks[i] = 0.5 + 0.01 * k  # dropped over what still shows; see World.build_piles
    return cover


def handmade_layout(
    items: Sequence[tuple[str, tuple[float, float]]],
    tagged: Sequence[int] = (),
    rng: np.random.Generator | None = None,
    soft: bool = False,
) -> PileLayout:
    """A tiny scene with a known answer, for tests and examples.

    Args:
        items: (catalog kind, (x, y) drop point in meters), dropped in this order lying flat;
            the first is the (red) target.
        tagged: indices of the items that carry a tag, mounted on the main part's +x face
            (top, side or bottom, depending on how the item rests).
        rng: EPCs and distractor colors; a fixed default keeps the scene reproducible.
        soft: the articulated models of the soft items (:func:`item_kind`).
    """
    rng = rng if rng is not None else np.random.default_rng(0)
    objects = []
    for i, (name, xy) in enumerate(items):
        kind = item_kind(name, soft)
        mount = tuple(float(v) for v in kind.tag_mounts_m[0])
        tag = Tag(random_epc(rng), mount) if i in tagged else None
        objects.append(
            ObjectSpec(
                index=i, kind=kind, rgba=TARGET_COLORS[0][1] if i == 0 else distractor_rgba(rng),
                pile=0, tag=tag, drop_xy_m=(float(xy[0]), float(xy[1])), drop_rank=float(i),
                drop_quat=_resting_quat(kind, None), order_index=0 if i == 0 else None,
            )
        )
    centers = np.mean([xy for _, xy in items], axis=0, keepdims=True)
    return PileLayout(centers, np.array([0.1]), tuple(objects))
