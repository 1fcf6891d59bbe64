"""RFID tag localization from channel measurements (paper Sec. IV-B and VI).

Searcher code: never imports the world.
"""

from fusebot.rf.config import LocalizerConfig
from fusebot.rf.estimate import (
    Axis,
    AxisQuality,
    LineCoordinates,
    Localization,
    Quality,
    SearchVolume,
    TagEstimate,
)
from fusebot.rf.localize import localize_tag, localize_tags, offset_groups, remove_offsets
from fusebot.rf.overburden import EFFECTIVE_INDEX, ExcessModel, Overburden

__all__ = [
    "Axis",
    "AxisQuality",
    "EFFECTIVE_INDEX",
    "ExcessModel",
    "LineCoordinates",
    "Localization",
    "LocalizerConfig",
    "Overburden",
    "Quality",
    "SearchVolume",
    "TagEstimate",
    "localize_tag",
    "localize_tags",
    "offset_groups",
    "remove_offsets",
]
