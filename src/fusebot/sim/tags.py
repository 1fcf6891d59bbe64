"""Which items carry RFID tags, chosen once the piles have settled, from a random stream of
their own: tags never change the world.

A tag is a sticker: it has no mass and no geometry in the physics, so the same seed builds
the same piles whatever the number of tags or where they are placed, and a suite can search
one world with 0, 3 or 9 tags, or with its tags touching the target, on the far side of its
pile or in other piles. The stream (:func:`tag_rng`) is spawned from the scenario's seed
apart from the stream that plans the piles; it draws a priority order of the distractors,
every item's EPC and every item's mounting face, all independent of the tag count, so the
tagged set of ``n`` tags is the first ``n`` of one order (the 3-5 set holds the 1-2 set).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from fusebot.sim.layout import Tag, random_epc
from fusebot.sim.scenario import Scenario, ScenarioError, TagPlacement
from fusebot.sim.world import World

#: Spawn key of the tag stream (the pile plan's streams are keyed by attempt instead).
TAG_STREAM = 1
#: How far a distractor's geometry may be from the target's and still be looked at as
#: touching it, meters (a tolerance for resting contact).
TOUCH_M = 0.005


#: The scenario fields that only say which items carry tags (and how a world is named).
TAG_FIELDS = ("name", "tagged_distractors", "tag_placement", "target_tagged")


def world_key(scenario: Scenario) -> str:
    """What the physical world of ``scenario`` depends on: equal keys build the same piles
    (the scenario without :data:`TAG_FIELDS`), as JSON."""
    return scenario.model_dump_json(exclude=set(TAG_FIELDS))


def tag_rng(seed: int) -> np.random.Generator:
    """The tag stream of a scenario ``seed``: independent of the streams that build piles."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(TAG_STREAM,)))


def attach_tags(world: World, scenario: Scenario) -> None:
    """Give ``scenario.tagged_distractors`` distractors of the settled ``world`` a tag, as
    ``scenario.tag_placement`` asks (and every target of the order that is tagged), the
    placements relative to the order's first target:

    - ``random``: the first of the stream's priority order;
    - ``other_piles``: the first of that order among the piles without the target;
    - ``touching``: nearest the target first (surface to surface), so the first touches it
      wherever something does;
    - ``opposite``: the target's pile, farthest across its center from the target first,
      then the other piles in the stream's order where the pile has too few.

    Raises:
        ScenarioError: fewer distractors than requested where the placement allows them.
    """
    rng = tag_rng(scenario.seed)
    n_items = len(world.objects)
    targets = scenario.order()
    order = len(targets) + rng.permutation(n_items - len(targets))
    epcs = [random_epc(rng) for _ in range(n_items)]
    faces = rng.integers(6, size=n_items)
    chosen = _ordered_candidates(world, scenario.tag_placement, order)
    n = scenario.tagged_distractors
    if len(chosen) < n:
        raise ScenarioError(
            f"tagged_distractors: {n} requested but only {len(chosen)} distractors are in "
            f"piles allowed by tag_placement {scenario.tag_placement.value!r}"
        )
    tagged = set(chosen[:n]) | {k for k, t in enumerate(targets) if t.tagged}
    world.objects = tuple(
        dataclasses.replace(o, tag=Tag(epcs[o.index], _mount(o.kind.tag_mounts_m[faces[o.index]]))
                            if o.index in tagged else None)  # any tag it had is taken off
        for o in world.objects
    )


def _mount(point: np.ndarray) -> tuple[float, float, float]:
    return tuple(float(v) for v in point)


def _ordered_candidates(world: World, placement: TagPlacement, order: np.ndarray) -> list[int]:
    """Distractor indices that ``placement`` allows, in the order tags are given to them."""
    piles = np.array([o.pile for o in world.objects])
    target_pile = piles[0]
    order = [int(i) for i in order]
    if placement is TagPlacement.RANDOM:
        return order
    others = [i for i in order if piles[i] != target_pile]
    if placement is TagPlacement.OTHER_PILES:
        return others
    same = [i for i in order if piles[i] == target_pile]
    if placement is TagPlacement.TOUCHING:
        gap = {i: surface_gap_m(world, 0, i) for i in same}
        return sorted(same, key=lambda i: gap[i]) + others
    # OPPOSITE: how far each lies across the pile's center from the target.
    pos = world.positions_m()[:, :2]
    center = pos[[0, *same]].mean(axis=0)
    toward = pos[0] - center
    toward /= max(float(np.linalg.norm(toward)), 1e-9)
    across = {i: float((pos[i] - center) @ toward) for i in same}
    return sorted(same, key=lambda i: across[i]) + others


def surface_gap_m(world: World, a: int, b: int, max_m: float = 0.5) -> float:
    """The smallest distance between the geometry of objects ``a`` and ``b``, meters (0 or
    less where they touch or interpenetrate; ``max_m`` where they are farther apart)."""
    m, d = world.model, world.data
    geoms_a = np.flatnonzero(world.object_of_geom == a)
    geoms_b = np.flatnonzero(world.object_of_geom == b)
    return min(
        (float(mujoco.mj_geomDistance(m, d, int(ga), int(gb), max_m, None))
         for ga in geoms_a for gb in geoms_b),
        default=max_m,
    )


def touching(world: World, index: int) -> bool:
    """Whether object ``index`` touches the target, within :data:`TOUCH_M`."""
    return surface_gap_m(world, 0, index) <= TOUCH_M
