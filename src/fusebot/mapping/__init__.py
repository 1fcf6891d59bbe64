"""RF-Visual mapping: visual uncertainty, RF kernels, occupancy distribution (paper Sec. IV).

Searcher code: never imports the world.
"""

from fusebot.mapping.kernels import (
    AMBIGUOUS_WEIGHT,
    TagKernel,
    rf_certainty,
    rf_kernel,
    target_kernel,
)
from fusebot.mapping.occupancy import (
    NO_ROOM,
    CandidateArea,
    OccupancyMap,
    candidate_areas,
    occupancy_distribution,
    order_distribution,
)
from fusebot.mapping.tag_bodies import PaperKernels, TagBodyKernels, TagBodyModel
from fusebot.mapping.visual import VisualMap

__all__ = [
    "AMBIGUOUS_WEIGHT",
    "NO_ROOM",
    "CandidateArea",
    "OccupancyMap",
    "PaperKernels",
    "TagBodyKernels",
    "TagBodyModel",
    "TagKernel",
    "VisualMap",
    "candidate_areas",
    "occupancy_distribution",
    "order_distribution",
    "rf_certainty",
    "rf_kernel",
    "target_kernel",
]
