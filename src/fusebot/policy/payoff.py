"""Expected-payoff extraction: beyond the paper's Alg. 1.

On the same RF-Visual belief as FuseBot (every frame integrated, the region under a
removed item re-observed, tags that left the pile gone), two choices change:

- **Where to look**: candidate areas ranked by the probability mass they hold, not by
  their mean (the paper's rule ranks a small dense pocket above a pile holding most of the
  mass).
- **What to remove**: the mask with the largest expected payoff, the target mass it would
  uncover (Eq. 1's score) times the chance its grasp succeeds, rather than Eq. 3's hard
  threshold. The default grasp predictor's quality is that chance already (its learned
  grasp-success model, :mod:`fusebot.perception.grasp_success`); for a predictor whose
  quality is not a probability, :class:`GraspSuccess` maps it through a calibration
  measured on its own runs. With each
  action costing one and a failed grasp uncovering nothing, the one-step lookahead on the
  expected number of remaining actions, ``1 + (1 - p s / S) E`` for a remaining cost ``E``
  that no single removal changes much, is minimised by the same mask, so the lookahead
  adds no rule of its own here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fusebot.mapping import TagBodyKernels, TagBodyModel, candidate_areas
from fusebot.perception.grasp_success import GraspSuccess
from fusebot.policy.base import Choice, SearchMaps, WorkAreaView, graspable_masks
from fusebot.policy.fusebot import mask_scores


@dataclass(frozen=True)
class ExpectedPayoffPolicy:
    """Look where the most probability mass is; remove the mask maximising score x
    calibrated grasp success (ties: the lowest label). ``tag_bodies``: what the RF-Visual
    map takes the tagged items to fill."""

    gamma: float = 0.95
    grasp_success: GraspSuccess = field(default_factory=GraspSuccess)
    name: str = "expected-payoff"
    uses_rf: bool = True
    tag_bodies: TagBodyModel = field(default_factory=TagBodyKernels)

    def looks(self, maps: SearchMaps, rng: np.random.Generator) -> list[np.ndarray]:
        areas = sorted(candidate_areas(maps.occupancy), key=lambda a: -a.total_probability)
        return [a.center_m[:2] for a in areas]

    def choose(self, view: WorkAreaView, rng: np.random.Generator) -> Choice | None:
        grasps = graspable_masks(view)
        if not grasps:
            return None
        scores = mask_scores(view, self.gamma)
        payoff = {m: scores[m] * self.grasp_success(q) for m, (_, q) in grasps.items()}
        chosen = max(payoff, key=lambda m: payoff[m])
        command, quality = grasps[chosen]
        return Choice(command, chosen, payoff[chosen], quality, payoff)
