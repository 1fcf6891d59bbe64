"""Adapters between FuseBot and the field's tools and data: real reader logs in.

Above the searcher: nothing in the searcher imports them (the import contract).
"""

from fusebot.adapters.reader_log import (
    READER_UNITS,
    PoseLog,
    ReaderUnits,
    load_reads,
    read_pose_log,
    read_reader_log,
    write_pose_log,
    write_reader_log,
)

__all__ = [
    "READER_UNITS",
    "PoseLog",
    "ReaderUnits",
    "load_reads",
    "read_pose_log",
    "read_reader_log",
    "write_pose_log",
    "write_reader_log",
]
