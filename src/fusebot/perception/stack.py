"""The work-area perception stack a search runs: a segmenter, a grasp predictor and a
target detector, each replaceable (docs/policies.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

from fusebot.perception.grasp import AnalyticGrasps, GraspPredictor
from fusebot.perception.segmentation import DepthSegmenter, Segmenter
from fusebot.perception.target import ColorDetector


@dataclass(frozen=True)
class Perception:
    """The work-area perception stack; each part is replaceable. The detector is turned
    to each target of an order in turn (``detector.for_target(target)``)."""

    segmenter: Segmenter = field(default_factory=DepthSegmenter)
    grasps: GraspPredictor = field(default_factory=AnalyticGrasps)
    detector: ColorDetector = field(default_factory=ColorDetector)
