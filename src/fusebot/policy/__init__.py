"""Extraction policies: RF-Visual extraction (paper Alg. 1) and the baselines.

Searcher code: never imports the world.
"""

from fusebot.policy.base import Choice, Policy, WorkAreaView, best_grasp_in
from fusebot.policy.fusebot import FuseBotPolicy, mask_scores

__all__ = ["Choice", "FuseBotPolicy", "Policy", "WorkAreaView", "best_grasp_in", "mask_scores"]
