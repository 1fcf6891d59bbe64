"""Expected-payoff extraction: beyond the paper's Alg. 1 (issue 14).

On the same RF-Visual belief as FuseBot (every frame integrated, the region under a
removed item re-observed, tags that left the pile gone), two choices change:

- **Where to look**: candidate areas ranked by the probability mass they hold, not by
  their mean (the paper's rule ranks a small dense pocket above a pile holding most of the
  mass).
- **What to remove**: the mask with the largest expected payoff, the target mass it would
  uncover (Eq. 1's score) times the chance its grasp succeeds (its predicted quality),
  rather than Eq. 3's hard threshold. With each action costing one and a failed grasp
  uncovering nothing, the one-step lookahead on the expected number of remaining actions,
  ``1 + (1 - q s / S) E`` for a remaining cost ``E`` that no single removal changes much,
  is minimised by the same mask, so the lookahead adds no rule of its own here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fusebot.mapping import candidate_areas
from fusebot.policy.base import Choice, SearchMaps, WorkAreaView, graspable_masks
from fusebot.policy.fusebot import mask_scores


@dataclass(frozen=True)
class ExpectedPayoffPolicy:
    """Look where the most probability mass is; remove the mask maximising score x grasp
    quality (ties: the lowest label)."""

    gamma: float = 0.95
    name: str = "expected-payoff"
    uses_rf: bool = True

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        areas = sorted(candidate_areas(maps.occupancy), key=lambda a: -a.total_probability)
        return [a.center_m[:2] for a in areas]

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        grasps = graspable_masks(view)
        if not grasps:
            return None
        scores = mask_scores(view, self.gamma)
        payoff = {m: scores[m] * q for m, (_, q) in grasps.items()}
        chosen = max(payoff, key=lambda m: payoff[m])
        command, quality = grasps[chosen]
        return Choice(command, chosen, payoff[chosen], quality, payoff)
