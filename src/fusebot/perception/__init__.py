"""Perception at the work area: target detection, depth segmentation, grasp quality.

Paper Sec. V. Searcher code: never imports the world.
"""

from fusebot.perception.grasp import AnalyticGrasps, GraspPredictor
from fusebot.perception.grasp_map import GraspMap
from fusebot.perception.heightmap import (
    HeightMap,
    heightmap_from_frame,
    top_surface,
    update_surface,
)
from fusebot.perception.segmentation import DepthSegmenter, Segmenter
from fusebot.perception.stack import Perception
from fusebot.perception.target import ColorDetector

__all__ = [
    "AnalyticGrasps",
    "DepthSegmenter",
    "GraspMap",
    "GraspPredictor",
    "ColorDetector",
    "HeightMap",
    "Perception",
    "Segmenter",
    "heightmap_from_frame",
    "top_surface",
    "update_surface",
]
