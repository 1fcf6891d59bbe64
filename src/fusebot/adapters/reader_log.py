"""Reads from a real RFID reader's log, with the arm's poses, as :class:`RFIDReads`.

Two CSV files, each with a header row:

- **reads**: ``timestamp, epc, antenna, channel`` *or* ``frequency``, ``phase, rssi``, one
  row per read, in the reader's own units (:data:`READER_UNITS`): for an Impinj reader
  over LLRP, the read's ``FirstSeenTimestampUTC`` (microseconds), its EPC (hex, kept in
  upper case), the 1-based ``AntennaID``, the 1-based ``ChannelIndex`` into the region's
  channel table, ``ImpinjRFPhaseAngle`` (0-4095 over 2 pi) and ``ImpinjPeakRSSI``
  (centi-dBm); for a
  ThingMagic reader (Mercury API), ``getTime()`` (milliseconds), the 1-based antenna,
  ``getFrequency()`` (kHz), ``getPhase()`` (degrees, 0-180: the pi ambiguity) and
  ``getRssi()`` (dBm); ``si`` is seconds, Hz, radians and dBm.
- **poses**: ``timestamp_s, x_m, y_m, z_m`` of the reader antenna's phase center in the
  world frame (the table's, z up from its top), optionally with ``qx, qy, qz, qw``, the
  tool's orientation, when the positions are the tool's and the antenna sits at a fixed
  offset from it. Rows in time order, on the reader's clock (shift it with
  ``clock_offset_s``).

Each read's antenna position is the pose log interpolated at its time (linear in
position, spherical in orientation); reads outside the pose log's time span are dropped
and counted. Bad input is an ``InputError`` naming the file, the line and the column.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from fusebot.geometry import PoseLog
from fusebot.robot import RFIDReads
from fusebot.task import checked_epc
from fusebot.validation import InputError, read_text

#: The FCC channel table (ChannelIndex 1 ... 50), Hz.
FCC_CHANNELS_HZ = tuple(902.75e6 + 0.5e6 * i for i in range(50))
#: The ETSI lower-band high-power channel table (ChannelIndex 1 ... 4), Hz.
ETSI_CHANNELS_HZ = (865.7e6, 866.3e6, 866.9e6, 867.5e6)


@dataclass(frozen=True)
class ReaderUnits:
    """How a reader reports: each column's unit, as a factor to SI.

    Attributes:
        timestamp_s: seconds per timestamp unit.
        phase_rad: radians per phase unit.
        phase_period_rad: the reported phase's period (pi for readers with the pi
            ambiguity); tell the localizer (``LocalizerConfig.phase_period_rad``).
        rssi_db: dB per RSSI unit.
        frequency_hz: Hz per frequency unit (for a ``frequency`` column).
        channels_hz: the channel table a ``channel`` column indexes (1-based), if any.
        first_antenna: the number of the first antenna port (it becomes port 0).
    """

    timestamp_s: float
    phase_rad: float
    phase_period_rad: float
    rssi_db: float
    frequency_hz: float
    channels_hz: tuple[float, ...] | None
    first_antenna: int


#: Unit conventions by reader family; ``impinj-etsi`` indexes the ETSI table.
READER_UNITS: dict[str, ReaderUnits] = {
    "impinj": ReaderUnits(1e-6, 2 * np.pi / 4096, 2 * np.pi, 0.01, 1.0, FCC_CHANNELS_HZ, 1),
    "impinj-etsi": ReaderUnits(1e-6, 2 * np.pi / 4096, 2 * np.pi, 0.01, 1.0, ETSI_CHANNELS_HZ,
                               1),
    "thingmagic": ReaderUnits(1e-3, np.pi / 180, np.pi, 1.0, 1e3, None, 1),
    "si": ReaderUnits(1.0, 1.0, 2 * np.pi, 1.0, 1.0, None, 0),
}


def read_pose_log(path: str | Path) -> PoseLog:
    """The pose log at ``path`` (module doc)."""
    rows, names = _rows(path, "poses", ("timestamp_s", "x_m", "y_m", "z_m"))
    quat = ("qx", "qy", "qz", "qw")
    has_rotation = all(q in names for q in quat)
    time, position, quats = [], [], []
    for line, row in rows:
        time.append(_number(path, line, row, "timestamp_s"))
        position.append([_number(path, line, row, c) for c in ("x_m", "y_m", "z_m")])
        if has_rotation:
            quats.append([_number(path, line, row, q) for q in quat])
    if len(time) < 2:
        raise InputError(f"{path}: need at least 2 poses, got {len(time)}")
    time_s = np.asarray(time)
    if np.any(np.diff(time_s) <= 0):
        bad = int(np.argmax(np.diff(time_s) <= 0)) + 1
        raise InputError(f"{path} line {rows[bad][0]}: timestamp_s: not after the row before")
    rotation = None
    if has_rotation:
        q = np.asarray(quats)
        norms = np.linalg.norm(q, axis=1)
        if np.any(np.abs(norms - 1) > 1e-3):
            bad = int(np.argmax(np.abs(norms - 1) > 1e-3))
            raise InputError(f"{path} line {rows[bad][0]}: qx..qw: not a unit quaternion")
        rotation = Rotation.from_quat(q)
    return PoseLog(time_s, np.asarray(position), rotation)


#: The largest antenna number a log may name (LLRP's AntennaID is 16 bits).
MAX_ANTENNA_ID = 65535


def read_reader_log(path: str | Path, units: ReaderUnits) -> RFIDReads:
    """The reads at ``path`` (module doc) in SI units; ``antenna_m`` is NaN (the pose log
    fills it in, :func:`load_reads`)."""
    rows, names = _rows(path, "reads", ("timestamp", "epc", "antenna", "phase", "rssi"))
    by_channel = "channel" in names
    if not by_channel and "frequency" not in names:
        raise InputError(f"{path}: needs a 'channel' or a 'frequency' column")
    if by_channel and units.channels_hz is None:
        raise InputError(f"{path}: a 'channel' column needs a reader with a channel table "
                         "(impinj, impinj-etsi)")
    columns: dict[str, list] = {k: [] for k in ("epc", "t", "port", "f", "phase", "rssi")}
    for line, row in rows:
        epc = checked_epc(row["epc"].strip(), f"{path} line {line}: epc")
        antenna = _number(path, line, row, "antenna")
        if antenna != int(antenna) or not units.first_antenna <= antenna <= MAX_ANTENNA_ID:
            raise InputError(f"{path} line {line}: antenna: not a port number "
                             f"{units.first_antenna}-{MAX_ANTENNA_ID}: {row['antenna']!r}")
        if by_channel:
            index = _number(path, line, row, "channel")
            if index != int(index) or not 1 <= index <= len(units.channels_hz):
                raise InputError(f"{path} line {line}: channel: not an index 1-"
                                 f"{len(units.channels_hz)}: {row['channel']!r}")
            frequency = units.channels_hz[int(index) - 1]
        else:
            frequency = _number(path, line, row, "frequency") * units.frequency_hz
            if frequency <= 0:
                raise InputError(f"{path} line {line}: frequency: must be positive")
        columns["epc"].append(epc)
        columns["t"].append(_number(path, line, row, "timestamp"))
        columns["port"].append(int(antenna))
        columns["f"].append(frequency)
        columns["phase"].append(_number(path, line, row, "phase"))
        columns["rssi"].append(_number(path, line, row, "rssi"))
    return reads_in_si(columns["epc"], columns["port"], columns["f"], columns["phase"],
                       columns["rssi"], columns["t"], units)


def reads_in_si(epc, antenna, frequency_hz, phase, rssi, timestamp,
                units: ReaderUnits) -> RFIDReads:
    """Reads as a reader gives them, (N,) each: antenna numbers from
    ``units.first_antenna``, phase, RSSI and timestamp in ``units``, the frequency already
    in Hz; as :class:`RFIDReads` in SI units, ``antenna_m`` NaN (the reader's file or the
    live reader's reports, alike)."""
    n = len(epc)
    return RFIDReads(np.array(epc, dtype=str), np.full((n, 3), np.nan),
                     np.asarray(frequency_hz, dtype=float),
                     np.mod(np.asarray(phase, dtype=float) * units.phase_rad,
                            units.phase_period_rad),
                     np.asarray(rssi, dtype=float) * units.rssi_db,
                     np.asarray(timestamp, dtype=float) * units.timestamp_s,
                     np.asarray(antenna, dtype=int) - units.first_antenna)


def channel_indices(frequency_hz: np.ndarray, channels_hz) -> np.ndarray:
    """(N,) the 1-based index of each (N,) frequency in the table ``channels_hz``.

    Raises:
        InputError: a frequency is more than 1 Hz from every channel of the table.
    """
    table = np.asarray(channels_hz, dtype=float)
    index = np.argmin(np.abs(np.asarray(frequency_hz)[:, None] - table[None]), axis=1)
    if np.any(np.abs(table[index] - frequency_hz) > 1.0):
        raise InputError("reads.frequency_hz: not all in the reader's channel table")
    return index + 1


def load_reads(
    reads_path: str | Path, poses_path: str | Path, units: ReaderUnits,
    clock_offset_s: float = 0.0, antenna_offset_m=None,
) -> tuple[RFIDReads, int]:
    """The reader log's reads with each antenna position from the pose log at the read's
    time (``clock_offset_s`` added to the reader's timestamps first; ``antenna_offset_m``
    (3,): the antenna in the tool frame, for a log of tool poses). Returns (the reads
    inside the pose log's span, how many were dropped outside it).

    Raises:
        InputError: a malformed file (named, with the line and column), or no read within
            the pose log's span.
    """
    if not np.isfinite(clock_offset_s):
        raise InputError(f"clock_offset_s: must be finite, got {clock_offset_s}")
    if antenna_offset_m is not None:
        offset = np.asarray(antenna_offset_m, float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise InputError(f"antenna_offset_m: expected 3 finite numbers, got {offset}")
    reads = read_reader_log(reads_path, units)
    time_s = reads.timestamp_s + clock_offset_s
    position, inside = read_pose_log(poses_path).antenna_at(time_s, antenna_offset_m)
    if not inside.any():
        raise InputError(f"{reads_path}: no read falls within the pose log's time span "
                         f"({poses_path}); check the clocks (clock_offset_s)")
    located = dataclasses.replace(reads, antenna_m=position, timestamp_s=time_s)
    return located.select(inside), int((~inside).sum())


def write_reader_log(reads: RFIDReads, path: str | Path, units: ReaderUnits) -> None:
    """Write ``reads`` as a reads CSV in ``units`` (a ``channel`` column when the units
    have a channel table, every frequency in it, else ``frequency``): the inverse of
    :func:`read_reader_log`, for sample logs and tests."""
    if units.channels_hz is not None:
        channel_column = "channel"
        channel_values = channel_indices(reads.frequency_hz, units.channels_hz).astype(str)
    else:
        channel_column = "frequency"
        channel_values = [f"{f / units.frequency_hz:.6f}" for f in reads.frequency_hz]
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["timestamp", "epc", "antenna", channel_column, "phase", "rssi"])
        for i in range(len(reads)):
            out.writerow([f"{reads.timestamp_s[i] / units.timestamp_s:.6f}", reads.epc[i],
                          int(reads.antenna_port[i]) + units.first_antenna, channel_values[i],
                          f"{reads.phase_rad[i] / units.phase_rad:.6f}",
                          f"{reads.rssi_dbm[i] / units.rssi_db:.3f}"])


def write_pose_log(time_s: np.ndarray, position_m: np.ndarray, path: str | Path) -> None:
    """Write a pose log of antenna positions (P,) times, (P, 3) world positions."""
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["timestamp_s", "x_m", "y_m", "z_m"])
        for t, p in zip(time_s, position_m, strict=True):
            out.writerow([f"{t:.6f}", *(f"{v:.6f}" for v in p)])


def _rows(path: str | Path, field: str, required: tuple[str, ...],
          ) -> tuple[list[tuple[int, dict]], list]:
    """((line number, row) for every data row, the header's column names) of a CSV file
    (the ``field`` of the input, for its errors) that must have the ``required`` columns."""
    reader = csv.DictReader(io.StringIO(read_text(path, field), newline=""))
    names = [n.strip() for n in reader.fieldnames or []]
    reader.fieldnames = names
    missing = [c for c in required if c not in names]
    if missing:
        has = ", ".join(names).replace("\r", "\\r").replace("\n", "\\n")
        raise InputError(f"{path}: missing column(s) {', '.join(missing)} "
                         f"(has {has or 'no header'})")
    rows = [(reader.line_num, row) for row in reader]
    for line, row in rows:
        extra = row.pop(None, [])  # cells past the header's, a list; missing ones are None
        cells = sum(value is not None for value in row.values()) + len(extra)
        if cells != len(names):
            raise InputError(f"{path} line {line}: {cells} cells where the header has "
                             f"{len(names)} columns (cut short?)")
    if not rows:
        raise InputError(f"{path}: no rows")
    return rows, names


def _number(path, line: int, row: dict, column: str) -> float:
    """``row[column]`` as a finite float, else an InputError naming the place."""
    text = row.get(column)
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{path} line {line}: {column}: not a number: {text!r}") from None
    if not np.isfinite(value):
        raise InputError(f"{path} line {line}: {column}: not finite: {text!r}")
    return value
