"""RF-Visual mapping: visual uncertainty, RF kernels, occupancy distribution (paper Sec. IV).

Searcher code: never imports the world.
"""

from fusebot.mapping.kernels import rf_certainty, rf_kernel, target_kernel
from fusebot.mapping.occupancy import (
    CandidateArea,
    OccupancyMap,
    candidate_areas,
    occupancy_distribution,
)
from fusebot.mapping.visual import VisualMap

__all__ = [
    "CandidateArea",
    "OccupancyMap",
    "VisualMap",
    "candidate_areas",
    "occupancy_distribution",
    "rf_certainty",
    "rf_kernel",
    "target_kernel",
]
