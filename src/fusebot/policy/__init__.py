"""Extraction policies: RF-Visual extraction (paper Alg. 1) and the baselines.

Searcher code: never imports the world.
"""

from fusebot.policy.base import (
    TARGET_MASK,
    Choice,
    Policy,
    SearchMaps,
    WorkAreaView,
    best_grasp_in,
    best_scored,
    graspable_masks,
    heap_looks,
    heap_mask,
)
from fusebot.policy.fusebot import FuseBotPolicy, candidate_looks, mask_scores
from fusebot.policy.payoff import ExpectedPayoffPolicy, GraspSuccess
from fusebot.policy.simple import LargestFirstPolicy, NaivePolicy, RandomPolicy
from fusebot.policy.xray import XRayPolicy, xray_distribution

__all__ = [
    "TARGET_MASK",
    "Choice",
    "ExpectedPayoffPolicy",
    "FuseBotPolicy",
    "GraspSuccess",
    "LargestFirstPolicy",
    "NaivePolicy",
    "Policy",
    "RandomPolicy",
    "SearchMaps",
    "WorkAreaView",
    "XRayPolicy",
    "best_grasp_in",
    "best_scored",
    "candidate_looks",
    "graspable_masks",
    "heap_looks",
    "heap_mask",
    "mask_scores",
    "xray_distribution",
]
