"""The informed row: FuseBot's own policy given the targets' true voxels as its
distribution (benchmark only; the searcher never sees it).

Every map the searcher can build is at best this one: the distribution that puts all its
mass where the targets are. So the informed row needs the fewest actions any map can lead
FuseBot's extraction to, and the **search room** of a suite, RF off ÷ informed, says how
much a better map (RF's, or any other) can still save there.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from fusebot.bench.ceiling import TrueTagBodies
from fusebot.mapping import OccupancyMap
from fusebot.policy import Choice, FuseBotPolicy, SearchMaps, WorkAreaView
from fusebot.sim.world import World


@dataclass(frozen=True)
class InformedPolicy:
    """Looks over the targets still on the table and chooses as :class:`FuseBotPolicy`
    (Eqs. 1-3) does, on a distribution that is each remaining target's true share of every
    voxel, normalized, their mean for an order (as
    :func:`~fusebot.mapping.order_distribution` weighs the targets)."""

    world: World
    name: str = "fusebot-informed"
    uses_rf: bool = False
    extraction: FuseBotPolicy = field(default_factory=FuseBotPolicy)

    def truth(self, occupancy: OccupancyMap) -> OccupancyMap:
        """``occupancy`` with its distribution replaced by the targets' true voxels."""
        bodies = TrueTagBodies(self.world)
        shares = [bodies.share(occupancy.grid, [t]) for t in self.targets()]
        shares = [s / s.sum() for s in shares if s.sum() > 0]
        if not shares:
            return occupancy
        probability = np.mean(shares, axis=0).astype(np.float32)
        zero = np.zeros_like(probability)
        return OccupancyMap(occupancy.grid, occupancy.visual, zero, probability, probability)

    def targets(self) -> list[int]:
        """The targets still on the table."""
        return [t for t in self.world.target_indices if not self.world.removed[t]]

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        """(2,) world xy of the remaining targets, in the order's order."""
        return [self.world.positions_m()[t, :2] for t in self.targets()]

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        informed = dataclasses.replace(view, occupancy=self.truth(view.occupancy))
        return self.extraction.choose(informed, rng)
