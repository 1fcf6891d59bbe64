"""Planning a scenario's objects before physics: kinds, colors, piles, spawn poses.

Tags are not planned here: they are chosen on the settled piles from a stream of their own
(:mod:`fusebot.sim.tags`), so they never change the world."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from fusebot.sim.catalog import CATALOG, TARGET_COLORS, ItemKind, distractor_rgba, item_kind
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
        cover_of: the target (its index) it is dropped to hide: aimed at whatever of it
            still shows; None for any other item.
        order_index: its place in the order, for a target; None for a distractor.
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
#: Shares of the target pile's items dropped before an occluded target (the heap it lies
#: on) and then around it; the remaining items are dropped to cover it.
BASE_FRACTION = 0.4
RING_FRACTION = 0.25
#: Items always left to cover the target, however small its pile.
MIN_COVER = 3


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
            2: Rotation.identity()}[thin]  # fmt: skip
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
    """Choose the items and where to drop them so the settled pile honours each target's
    visibility (checked later, after physics); no item carries a tag yet. The order's
    targets come first (indices ``0 .. K-1``), target ``k`` in the ``k``-th pile from
    the first target's."""
    names = sorted(CATALOG)
    soft = scenario.soft_items
    order = scenario.order()
    n_targets = len(order)
    kinds = [item_kind(t.kind, soft) for t in order] + [
        item_kind(names[i], soft) for i in rng.integers(len(names), size=scenario.distractors)
    ]
    target_pile = int(rng.integers(scenario.piles))
    # Distractors dealt to piles in the sizes the scenario prescribes (target's pile first).
    sizes = scenario.pile_sizes()
    piles = np.empty(len(kinds), dtype=int)
    for k in range(n_targets):
        piles[k] = (target_pile + k) % scenario.piles
        sizes[k % scenario.piles] -= 1  # the targets themselves
    pile_of = [(target_pile + k) % scenario.piles for k, n in enumerate(sizes) for _ in range(n)]
    piles[n_targets + rng.permutation(scenario.distractors)] = pile_of

    radii = np.array(
        [pile_radius_m(sum(k.footprint_area_m2 for k, p in zip(kinds, piles, strict=True)
                           if p == i)) for i in range(scenario.piles)]
    )  # fmt: skip
    centers = _pile_centers(scenario, radii, rng)

    # Where in its pile each object lands (offset from the pile center, in radii) and when it
    # is dropped (rank; lower drops first and ends up lower).
    target_dir = rng.normal(size=2)
    target_dir /= np.linalg.norm(target_dir)
    offsets = np.zeros((len(kinds), 2))
    ranks = np.zeros(len(kinds))  # every target's is set by its visibility below
    ranks[n_targets - 1 :] = rng.uniform(1.0, 2.0, size=len(kinds) - n_targets + 1)  # as for one
    # A heap: drop points concentrate toward the pile center.
    offsets[n_targets:] = np.clip(rng.normal(scale=HEAP_SPREAD,
                                             size=(len(kinds) - n_targets, 2)), -0.9, 0.9)
    cover: dict[int, int] = {}
    for t, spec in enumerate(order):
        # Targets sharing a pile lie apart, spread around its center.
        turn = 2 * np.pi * (t // scenario.piles) / -(-n_targets // scenario.piles)
        direction = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
        vis = spec.visibility
        offsets[t] = direction @ target_dir * {Visibility.OCCLUDED: 0.3, Visibility.PARTIAL: 0.6,
                                               Visibility.VISIBLE: 0.3}[vis]  # fmt: skip
        ranks[t] = {Visibility.OCCLUDED: 0.0, Visibility.PARTIAL: 1.6,
                    Visibility.VISIBLE: 3.0}[vis]  # fmt: skip
    for t, spec in enumerate(order):
        if spec.visibility is Visibility.OCCLUDED:
            mates = [u for u in range(n_targets) if piles[u] == piles[t]]
            share = _bury_target(kinds, piles, t, n_targets, radii[piles[t]], offsets, ranks,
                                 rng, mates.index(t), len(mates))  # fmt: skip
            cover.update(dict.fromkeys(share, t))

    objects = []
    for i, kind in enumerate(kinds):
        xy = centers[piles[i]] + offsets[i] * radii[piles[i]]
        rgba = TARGET_COLORS[i][1] if i < n_targets else distractor_rgba(rng, n_targets)
        objects.append(
            ObjectSpec(
                index=i, kind=kind, rgba=rgba, pile=int(piles[i]), tag=None,
                drop_xy_m=(float(xy[0]), float(xy[1])), drop_rank=float(ranks[i]),
                drop_quat=_resting_quat(kind, rng), cover_of=cover.get(i),
                order_index=i if i < n_targets else None,
            )
        )  # fmt: skip
    return PileLayout(centers, radii, tuple(objects))


def _bury_target(
    kinds: list[ItemKind],
    piles: np.ndarray,
    target: int,
    n_targets: int,
    radius_m: float,
    offsets: np.ndarray,
    ranks: np.ndarray,
    rng: np.random.Generator,
    share: int = 0,
    shares: int = 1,
) -> list[int]:
    """Plan drops that hide ``target`` as a person would: some items first (the heap the
    target is laid on), a ring of items around it, then the largest items first, each aimed
    at what of the target still shows until it is hidden and on the heap after that. So the
    target ends up just hidden, not at the bottom under every item of its pile. Of the
    pile's distractors it takes every ``shares``-th from ``share`` on (targets sharing a
    pile share its items). Edits ``offsets`` (in pile radii) and ``ranks`` in place;
    returns the covering items."""
    same = [int(i) for i in rng.permutation(len(kinds))
            if i >= n_targets and piles[i] == piles[target]][share::shares]  # fmt: skip
    n_ring = int(np.ceil(RING_FRACTION * len(same)))
    n_base = max(0, min(int(BASE_FRACTION * len(same)), len(same) - n_ring - MIN_COVER))
    base, ring, cover = same[:n_base], same[n_base : n_base + n_ring], same[n_base + n_ring :]
    cover.sort(key=lambda i: -kinds[i].footprint_area_m2)
    for k, i in enumerate(base):
        ranks[i] = 0.01 * k / len(base)  # the heap the target is laid on
    ranks[target] = 0.02
    reach = np.max(kinds[target].dims_m[:2]) / 2
    for k, i in enumerate(ring):
        ang = 2 * np.pi * k / len(ring) + rng.uniform(-0.3, 0.3)
        dist = reach + np.min(kinds[i].dims_m[:2]) / 2 + 0.005
        offsets[i] = offsets[target] + dist / radius_m * np.array([np.cos(ang), np.sin(ang)])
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
        )  # fmt: skip
    centers = np.mean([xy for _, xy in items], axis=0, keepdims=True)
    return PileLayout(centers, np.array([0.1]), tuple(objects))
