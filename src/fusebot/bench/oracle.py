"""The oracle: a policy that knows the truth (benchmark only; the searcher never sees it)."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from fusebot.policy import Choice, SearchMaps, WorkAreaView, graspable_masks
from fusebot.sim.truth import column_stack, covering_objects, objects_above
from fusebot.sim.world import World

#: Cells of a mask probed with a vertical ray to tell which object it shows.
PROBES_PER_MASK = 12


@dataclass(frozen=True)
class OraclePolicy:
    """Looks at the first target still on the table and removes, among the masks in view,
    one showing an object that covers a target still on the table: first the covers that
    nothing lies on (a cover pinned under another cannot come up before it does; what lies
    on it is a cover too), among those the masks whose best grasp beats ``tau``
    (FuseBot's), then one lying directly on a target, then one lying on more of them, the
    best grasp breaking ties. It goes through the same perception and grasping as every
    policy, so it is an executed bound, not a count:
    :func:`fusebot.sim.truth.order_oracle_actions` is the count."""

    world: World
    tau: float = 0.8
    name: str = "oracle"
    uses_rf: bool = False

    def targets(self) -> list[int]:
        """The targets still on the table, in the order's order."""
        return [t for t in self.world.target_indices if not self.world.removed[t]]

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        return [self.world.positions_m()[t, :2] for t in self.targets()[:1]]

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        targets = self.targets()
        on = [objects_above(self.world, t) for t in targets]
        direct = set().union(*on)
        covers = direct.union(*(covering_objects(self.world, t) for t in targets))
        best: tuple[tuple[bool, bool, int, float], Choice] | None = None
        for mask, (command, quality) in graspable_masks(view).items():
            shown = self.shown_object(view, mask)
            if shown not in covers:
                continue
            free = not objects_above(self.world, shown) - set(targets)
            lies_on = sum(shown in above for above in on)
            rank = (free, quality > self.tau, lies_on, quality)
            if best is None or rank > best[0]:
                best = (rank, Choice(command, mask, float(lies_on > 0), quality))
        return None if best is None else best[1]

    def shown_object(self, view: WorkAreaView, mask: int) -> int:
        """Index of the object most of the mask's probed cells show on top (-1: none)."""
        rows, cols = np.nonzero(view.labels == mask)
        pick = np.linspace(0, len(rows) - 1, min(PROBES_PER_MASK, len(rows))).astype(int)
        tops = [stack[0] if (stack := column_stack(self.world, x, y)) else -1
                for x, y in view.heightmap.xy_m(rows[pick], cols[pick])]
        return Counter(tops).most_common(1)[0][0]
